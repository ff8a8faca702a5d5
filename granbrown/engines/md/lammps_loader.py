"""Import the `lammps` module from the PyPI wheel without LD_LIBRARY_PATH.

The wheel's liblammps.so needs MPICH's libmpi.so.12, which the `mpich` wheel puts in the
environment's lib/ folder, outside the loader's search path. Loading that file with
RTLD_GLOBAL before the first `lammps.lammps()` lets the dynamic linker resolve it.
"""
from __future__ import annotations

import ctypes
import importlib.metadata as md
import sys
from pathlib import Path

_preloaded: list[str] = []


def _libmpi_candidates():
    try:
        files = md.files("mpich") or []
        for f in files:
            if Path(str(f)).name == "libmpi.so.12":
                yield Path(f.locate()).resolve()
    except md.PackageNotFoundError:
        pass
    yield Path(sys.prefix) / "lib" / "libmpi.so.12"


def preload_mpi() -> str | None:
    """Load libmpi.so.12 globally once; return its path, or None if no MPICH wheel is there."""
    if _preloaded:
        return _preloaded[0]
    for path in _libmpi_candidates():
        if path.is_file():
            ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
            _preloaded.append(str(path))
            return str(path)
    return None


def lammps_module():
    """The `lammps` module, importable and instantiable."""
    preload_mpi()
    import lammps
    return lammps


def is_lammps_error(err) -> bool:
    """The `lammps` module raises a bare Exception (or its MPIAbortException) for a failed
    command; anything else is a bug of ours and must propagate."""
    return type(err) is Exception or type(err).__name__ == "MPIAbortException"


def new_lammps(args=("-log", "none", "-screen", "none", "-nocite"), comm=None):
    """A fresh LAMMPS instance (quiet by default)."""
    lmp = lammps_module()
    return lmp.lammps(cmdargs=list(args), comm=comm) if comm is not None else lmp.lammps(cmdargs=list(args))
