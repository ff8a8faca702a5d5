"""Replicas of one md point: one after another, or as parallel LAMMPS processes."""
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

from ...parallel import world_size
from .stages import run_replica


def run_replicas(setup, folders, seeds, workers, bar, resume):
    """Replicas one after another (under mpiexec: LAMMPS splits each over the ranks), or
    `workers` serial LAMMPS processes at once (0: one per core). Each replica depends only on
    its seed, so the records are the same either way."""
    if world_size() > 1:
        workers = 1
    workers = workers or os.cpu_count() or 1
    workers = min(workers, len(folders))
    if workers == 1:
        records = []
        for folder, seed in zip(folders, seeds):
            records.append(run_replica(setup, folder, seed, resume))
            bar.update(1)
        return records
    ctx = multiprocessing.get_context("spawn")      # no fork after MPI was initialised here
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(run_replica, setup, folder, seed, resume) for folder, seed in zip(folders, seeds)]
        for future in as_completed(futures):
            future.result()
            bar.update(1)
        return [f.result() for f in futures]
