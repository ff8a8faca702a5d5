"""How the event loop is compiled.

`event_kernel` is numba's njit without its reference-counting runtime (`_nrt=False`). Every
array passed into an njit function costs an atomic increment and decrement of its reference
count; with a dozen tables passed down at each event, that was a quarter of the run time
(measured with perf at φ = 0.1). The functions compiled this way allocate nothing (numba
refuses to compile an allocation without its runtime), so they need none; the callers that
allocate (schedule_all, the insertion) keep the ordinary njit.
"""
import numba as nb


def event_kernel(**options):
    return nb.njit(cache=True, error_model="numpy", _nrt=False, **options)
