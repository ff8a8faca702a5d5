"""The edmd event calendar (a 4-ary indexed heap): after any sequence of key changes its first
entry is the earliest event, every parent is no later than its children, and `where` points
each particle at its own entry."""
import numpy as np
import pytest

from granbrown.engines.edmd import calendar


def _check(heap, hk, where, keys):
    n = heap.size
    assert np.array_equal(np.sort(heap), np.arange(n))
    assert np.array_equal(where[heap], np.arange(n))
    assert np.array_equal(hk, keys[heap])
    children = np.arange(1, n)
    assert np.all(hk[(children - 1) // 4] <= hk[children])
    assert hk[0] == keys.min()


@pytest.mark.parametrize("n", [1, 2, 5, 17, 3025])
def test_heap_order_holds_through_random_key_changes(n):
    rng = np.random.default_rng(n)
    keys = rng.random(n)
    heap, hk, where = np.zeros(n, np.int64), np.zeros(n), np.zeros(n, np.int64)
    calendar.build(heap, hk, where, keys)
    _check(heap, hk, where, keys)
    for _ in range(5 * n + 20):
        i = int(rng.integers(n)) if rng.random() < 0.5 else int(heap[0])     # the earliest, as the run does
        keys[i] = np.inf if rng.random() < 0.05 else keys[i] + rng.normal()
        calendar.set_key(heap, hk, where, i, keys[i])
    _check(heap, hk, where, keys)
