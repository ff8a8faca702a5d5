"""MPI rank of this process when granbrown runs under `mpiexec -n P` (LAMMPS decomposes the
domain across the ranks; only rank 0 writes files and prints)."""
import os

_RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK")          # world ranks (MPICH, Open MPI)


def rank() -> int:
    for name in _RANK_VARIABLES:
        if name in os.environ:
            return int(os.environ[name])
    return 0


def is_root() -> bool:
    return rank() == 0


def world_size() -> int:
    for name in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE"):
        if name in os.environ:
            return int(os.environ[name])
    return 1


def barrier() -> None:
    """Wait for every rank. Under MPICH a rank that exits early takes the others down with it,
    so ranks meet here before leaving; a LAMMPS instance's creation is collective."""
    if world_size() > 1:
        from .engines.md.lammps_loader import new_lammps   # LAMMPS (and MPI) only when running under MPI
        new_lammps().close()
