"""Independent units of work (replicas) run one after another or in worker processes."""
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

from ..parallel import distribute, world_size


def run_units(function, arguments, workers, bar):
    """[function(*a) for a in arguments], in `workers` processes at once (0: one per core; 1, or
    under mpiexec: in this process). Each unit depends only on its arguments, so the results
    are the same either way; they come back in the order of `arguments`."""
    if world_size() > 1:
        workers = 1
    workers = min(workers or os.cpu_count() or 1, len(arguments))
    if workers <= 1:
        results = []
        for args in arguments:
            results.append(function(*args))
            bar.update(1)
        return results
    ctx = multiprocessing.get_context("spawn")      # no fork after MPI or numba threads started here
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(function, *args) for args in arguments]
        for future in as_completed(futures):
            future.result()
            bar.update(1)
        return [f.result() for f in futures]


def run_replicas(function, arguments, workers, bar, group=1, what="replicas"):
    """{k: function(*arguments[k])}: under mpiexec spread over the ranks (in groups of `group`,
    rank 0 gets them all, the others None), else in `workers` processes; `bar` counts them."""
    def counted(*args):
        result = function(*args)
        bar.update(1)
        return result

    def in_pool(units):
        return dict(zip([k for k, _ in units], run_units(function, [a for _, a in units], workers, bar)))

    return distribute(counted, list(enumerate(arguments)), in_pool, group=group, what=what)
