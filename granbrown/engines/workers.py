"""Independent units of work (replicas) run one after another or in worker processes."""
import multiprocessing
import os
import pickle
import sys
import warnings
from contextlib import contextmanager
from concurrent.futures import ProcessPoolExecutor, as_completed

from ..errors import GranbrownError
from ..parallel import distribute, world_size


@contextmanager
def _workers_skip_the_script():
    """Start "spawn" workers that do not import the user's script. A spawned worker re-imports
    `__main__` (by its file, or its module name under `python -m`) before it runs anything, so a
    script that calls run_scene at its top level, without `if __name__ == "__main__":`, would run
    again in every worker and break the pool. The units are granbrown functions, which need
    nothing from `__main__`: while the workers start, `__main__` names no file to import."""
    main = sys.modules.get("__main__")
    saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if main is not None and k in main.__dict__}
    try:
        if saved:
            main.__dict__.pop("__file__", None)
            main.__spec__ = None
        yield
    finally:
        if main is not None:
            main.__dict__.pop("__file__", None)
            main.__dict__.update(saved)


#: how often a worker looks whether the process that started it is still there (seconds), where
#: the kernel cannot be asked to end it (not Linux)
PARENT_POLL_S = 1.0
_PR_SET_PDEATHSIG = 1


def _exit_with_parent(parent):
    """Worker initializer: the worker ends when its parent does. A parent killed by a signal
    (SIGTERM, SIGKILL, the end of a batch job) cleans up nothing, and its workers would run on to
    the end of their units (hours of a long replica) with no one to take the result. On Linux
    the kernel kills the worker with its parent (prctl PR_SET_PDEATHSIG; a compiled kernel holds
    the GIL, so a watching thread would wait for it); elsewhere a thread polls, which acts between
    kernel calls. The signal follows the thread that started the worker: run_units starts its
    workers from the thread it is called in, for the pool's whole life (no max_tasks_per_child)."""
    armed = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal
            armed = ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
        except Exception:                   # no prctl to be had: the thread below
            armed = False
    if os.getppid() != parent:                      # the parent died before the signal was armed
        os._exit(1)
    if armed:
        return
    import threading
    import time

    def watch():
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="granbrown-parent-watch").start()


def _check_not_bootstrapping():
    """Under "spawn" (Windows): a worker re-importing a script that starts a run at its top level."""
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise GranbrownError("run_scene was called while a worker process was importing your script: put the "
                             "calls under `if __name__ == \"__main__\":` (worker processes import the script again)")


def _unit_with_warnings(function, *args):
    """function(*args) in a worker process, with the warnings it raised (message, category): a
    worker's stderr bypasses the parent's display of warnings and the run's record."""
    with warnings.catch_warnings(record=True) as caught:
        result = function(*args)
    return result, [(str(w.message), _sendable(w.category)) for w in caught]


def _sendable(category):
    try:
        pickle.dumps(category)
        return category
    except Exception:                 # a category defined where the parent cannot import it
        return UserWarning


def _result_of(future):
    """A worker's result, its warnings raised again here (shown and recorded as this process's)."""
    result, caught = future.result()
    for message, category in caught:
        warnings.warn(message, category)
    return result


def run_units(function, arguments, workers, bar):
    """[function(*a) for a in arguments], in `workers` processes at once (0: one per core; 1, or
    under mpiexec: in this process). Each unit depends only on its arguments, so the results
    are the same either way; they come back in the order of `arguments`."""
    if world_size() > 1:
        workers = 1
    _check_not_bootstrapping()
    workers = min(workers or os.cpu_count() or 1, len(arguments))
    if workers <= 1:
        results = []
        for args in arguments:
            results.append(function(*args))
            bar.update(1)
        return results
    ctx = multiprocessing.get_context("spawn")      # no fork after MPI or numba threads started here
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_exit_with_parent,
                             initargs=(os.getpid(),)) as pool:
        with _workers_skip_the_script():            # the workers start at the submits
            futures = [pool.submit(_unit_with_warnings, function, *args) for args in arguments]
        for future in as_completed(futures):
            future.result()
            bar.update(1)
        return [_result_of(f) for f in futures]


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
