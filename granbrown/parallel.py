"""Runs under `mpiexec -n R` (or `srun`): the independent units of a run spread over the ranks.

A unit is what an engine checkpoints on its own: a DSMC chunk of trajectory batches, an edmd
replica, an md replica. Unit k of U goes to rank group k mod G (a group is one rank, or
`ranks_per_replica` ranks that run one LAMMPS replica together), every unit seeded by its own
index, so the merged result cannot depend on R. Rank 0 gathers the units' results, merges
them in unit order and writes; a rank that raises is reported by rank 0 in one line naming
the rank and its unit, and every rank leaves (no one waits at a barrier for a rank that
failed). MPI is mpi4py on the MPICH library the `lammps[mpi]` wheel brings, loaded before
mpi4py or LAMMPS (engines/md/lammps_loader.preload_mpi).
"""
from __future__ import annotations

import os
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass, field

from .errors import GranbrownError, SimulationError

_SIZE_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "SLURM_STEP_NUM_TASKS")
_RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "SLURM_PROCID")
#: testing the failure path: the unit with this index raises on whichever rank runs it
FAIL_UNIT_VARIABLE = "GRANBROWN_TEST_FAIL_UNIT"


#: the longest wait of a rank for the slowest one (load imbalance); rank 0's time exchanging
#: and merging the results
TIMINGS = ("imbalance_s", "communication_s", "merge_s")


class RankFailed(GranbrownError):
    """Another rank failed; rank 0 reports it, the others leave quietly."""
    collective = True


def collective(err):
    """Mark an error every rank raises at the same point (nothing is left waiting)."""
    err.collective = True
    return err


def _from_launcher(names, default):
    """The first of the launcher's variables that is set (MPICH, Open MPI, Slurm)."""
    return next((int(os.environ[n]) for n in names if n in os.environ), default)


def _launched_size() -> int:
    return _from_launcher(_SIZE_VARIABLES, 1)


@dataclass
class World:
    """MPI_COMM_WORLD through mpi4py, or a one-rank stand-in when not launched by mpiexec."""
    comm: object = None
    rank: int = 0
    size: int = 1
    timings: dict = field(default_factory=lambda: dict.fromkeys(TIMINGS, 0.0))

    @property
    def is_root(self):
        return self.rank == 0

    def barrier(self):
        if self.comm is not None:
            self.comm.Barrier()

    def gather(self, value):
        return [value] if self.comm is None else self.comm.gather(value, root=0)

    def bcast(self, value):
        return value if self.comm is None else self.comm.bcast(value, root=0)

    def split(self, color):
        return None if self.comm is None else self.comm.Split(color, self.rank)

    def ranks_on_this_node(self):
        if self.comm is None:
            return 1
        from mpi4py import MPI
        node = self.comm.Split_type(MPI.COMM_TYPE_SHARED)
        size = node.Get_size()
        node.Free()
        return size


_world: World | None = None


def world() -> World:
    global _world
    if _world is None:
        if _launched_size() > 1:
            from .engines.md.lammps_loader import preload_mpi
            preload_mpi()
            try:
                from mpi4py import MPI
            except ImportError:
                raise collective(GranbrownError(
                    f"launched by an MPI launcher with {_launched_size()} ranks, but mpi4py is not installed; "
                    "pip install mpi4py (it runs on the MPICH of the lammps[mpi] wheel)")) from None
            comm = MPI.COMM_WORLD
            _world = World(comm=comm, rank=comm.Get_rank(), size=comm.Get_size())
        else:
            _world = World()
    return _world


def rank() -> int:
    """World rank, from the launcher's environment (no MPI start-up needed to ask)."""
    return _from_launcher(_RANK_VARIABLES, 0)


def is_root() -> bool:
    return rank() == 0


def world_size() -> int:
    return _launched_size()


def threads_per_rank() -> int:
    """Cores for this rank's numba threads: NUMBA_NUM_THREADS if the user set it; the cores the
    launcher bound this rank to (Slurm's --cpus-per-task); else the node's cores shared out
    among its ranks."""
    if "NUMBA_NUM_THREADS" in os.environ:
        return int(os.environ["NUMBA_NUM_THREADS"])
    node = os.cpu_count() or 1
    bound = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else node
    if bound < node:
        return bound
    return max(1, node // world().ranks_on_this_node())


# ---- the communicator of the unit being run (md: a replica's rank group) --------------

_unit_comm = [None]


@contextmanager
def unit_communicator(comm):
    _unit_comm.append(comm)
    try:
        yield
    finally:
        _unit_comm.pop()


def unit_comm():
    """The communicator LAMMPS should run the current unit on (None: MPI_COMM_WORLD)."""
    return _unit_comm[-1]


def self_comm():
    """A one-rank communicator for work every rank does alike (e.g. the two-disk contact
    calibration), or None when not under MPI."""
    w = world()
    if w.comm is None:
        return None
    from mpi4py import MPI
    return MPI.COMM_SELF


def is_unit_root() -> bool:
    """This rank writes the current unit's files: rank 0 of its group (or of the world)."""
    comm = unit_comm()
    return comm.Get_rank() == 0 if comm is not None else is_root()


# ---- spreading units over the ranks -----------------------------------------------------

def check_ranks(units, what, group=1):
    """A clear error (the same on every rank, before any work) for launcher settings that
    cannot use every rank."""
    w = world()
    if w.size % group:
        raise collective(GranbrownError(
            f"md.ranks_per_replica = {group} must divide the number of MPI ranks; got {w.size} ranks"))
    groups = w.size // group
    if groups > units:
        raise collective(GranbrownError(f"{w.size} MPI ranks in {groups} group(s) but only {units} {what}: some ranks would have "
                             f"nothing to do; launch at most {units * group} ranks"))


def distribute(function, units, run_serial, group=1, what="units"):
    """Run `function(*args)` for every (key, args) in `units` over the ranks, in groups of
    `group` ranks (the function then runs inside `unit_communicator(group_comm)`).

    Serial (no mpiexec): `run_serial(units)` runs them (a process pool, or in turn). Returns on
    rank 0 {key: result} of every unit (from the group roots); on other ranks None."""
    w = world()
    if w.size == 1:
        return run_serial(units)
    check_ranks(len(units), what, group)
    groups = w.size // group
    color = w.rank // group
    comm = w.split(color)                 # the rank group's communicator (one rank: its own)
    mine, failure = {}, None
    fail_unit = os.environ.get(FAIL_UNIT_VARIABLE)
    for k, (key, args) in enumerate(units):
        if k % groups != color:
            continue
        try:
            if fail_unit is not None and str(key) == fail_unit:
                raise SimulationError(f"failure injected by {FAIL_UNIT_VARIABLE}={fail_unit}")
            with unit_communicator(comm):
                result = function(*args)
            if comm is None or comm.Get_rank() == 0:
                mine[key] = result
        except Exception as err:  # noqa: BLE001 (reported by rank 0 with the rank and unit, then re-raised there)
            failure = (w.rank, key, f"{type(err).__name__}: {err}".splitlines()[0],
                       traceback.format_exc(limit=3))
            break
    start = time.perf_counter()
    w.barrier()
    waited = time.perf_counter() - start        # this rank's wait for the slowest one
    start = time.perf_counter()
    gathered = w.gather((mine, failure, waited))
    if comm is not None:
        comm.Free()
    status = None
    if w.is_root:
        failures = [f for _, f, _ in gathered if f is not None]
        w.timings["imbalance_s"] += max(t for _, _, t in gathered)
        status = failures[0] if failures else None
    status = w.bcast(status)
    w.timings["communication_s"] += time.perf_counter() - start
    if status is not None:
        rank_, key, message, _ = status
        if w.is_root:
            raise collective(SimulationError(
                f"MPI rank {rank_} failed on {what.removesuffix('s')} {key}: {message} (finished units are saved; "
                "rerun with --resume)"))
        raise RankFailed(f"rank {rank_} failed")
    if not w.is_root:
        return None
    start = time.perf_counter()
    merged = {}
    for part, _, _ in gathered:
        merged.update(part)
    w.timings["merge_s"] += time.perf_counter() - start
    return merged


def finish():
    """The end of a run on every rank: rank 0, once it has written the results, tells the
    others, which wait for that word."""
    w = world()
    if w.size > 1:
        w.bcast("done")


def abort_others(err):
    """Rank 0 failed where the other ranks cannot know (between collective steps): say it in
    one line and take every rank down, rather than leave them waiting."""
    w = world()
    if w.size > 1 and w.is_root and not getattr(err, "collective", False):
        import sys
        print(f"granbrown: error: {err}", file=sys.stderr, flush=True)
        w.comm.Abort(2)
