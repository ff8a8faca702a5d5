"""The event calendar: an indexed 4-ary min-heap with one slot per particle.

heap[k] is the particle at heap position k and hk[k] its event time (kept in heap order, so a
sift compares contiguous keys); where[i] is the position of particle i. Changing one key costs
O(log N); the earliest event is (heap[0], hk[0]). Four children per node: half the levels of a
binary heap, and the four keys compared at a level are contiguous: 8 % more collisions per
second than the binary heap at φ = 0.1 and at 0.00104 (N = 3025). A calendar queue bucketed in
time, tried before, was 1.2–1.4× slower than the binary heap at N = 3025. An 8-ary heap (four
levels instead of six at N = 4000) was not measurably faster in 3D.
"""
from .jit import event_kernel


@event_kernel(inline="always")
def sift_up(heap, hk, where, k):
    i, t = heap[k], hk[k]
    while k > 0:
        parent = (k - 1) >> 2
        if hk[parent] <= t:
            break
        heap[k], hk[k] = heap[parent], hk[parent]
        where[heap[k]] = k
        k = parent
    heap[k], hk[k] = i, t
    where[i] = k


@event_kernel(inline="always")
def earliest_child(hk, first, n):
    """(position, key) of the earliest of the children first … first + 3 (fewer at the end of
    the heap); the first of equal keys. A full node is compared without a branch (a minimum of
    four keys in pairs: a branch per child was mispredicted about half the time)."""
    if first + 3 < n:
        a, b, c, d = hk[first], hk[first + 1], hk[first + 2], hk[first + 3]
        left = first + 1 if b < a else first
        low = b if b < a else a
        right = first + 3 if d < c else first + 2
        high = d if d < c else c
        return (right, high) if high < low else (left, low)
    child, best = first, hk[first]
    for c in range(first + 1, n):
        if hk[c] < best:
            child, best = c, hk[c]
    return child, best


@event_kernel(inline="always")
def sift_down(heap, hk, where, k):
    n = heap.shape[0]
    i, t = heap[k], hk[k]
    while True:
        first = 4 * k + 1
        if first >= n:
            break
        child, best = earliest_child(hk, first, n)
        if best >= t:
            break
        heap[k], hk[k] = heap[child], best
        where[heap[k]] = k
        k = child
    heap[k], hk[k] = i, t
    where[i] = k


@event_kernel(inline="always")
def set_key(heap, hk, where, i, t):
    """Give particle i the event time t and restore the heap."""
    k = where[i]
    old = hk[k]
    hk[k] = t
    if t < old:
        sift_up(heap, hk, where, k)
    else:
        sift_down(heap, hk, where, k)


@event_kernel()
def heapify(heap, hk, where):
    """Restore heap order over all positions (O(N))."""
    for k in range((heap.shape[0] - 2) // 4, -1, -1):
        sift_down(heap, hk, where, k)


@event_kernel()
def build(heap, hk, where, key):
    """Heapify all particles with the event times key[i] (O(N))."""
    for i in range(heap.shape[0]):
        heap[i] = i
        hk[i] = key[i]
        where[i] = i
    heapify(heap, hk, where)
