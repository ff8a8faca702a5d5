"""The event calendar: an indexed binary min-heap with one slot per particle.

heap[k] is the particle at heap position k and hk[k] its event time (kept in heap order, so a
sift compares contiguous keys); where[i] is the position of particle i. Changing one key costs
O(log N); the earliest event is (heap[0], hk[0]).
"""
from .jit import event_kernel


@event_kernel(inline="always")
def sift_up(heap, hk, where, k):
    i, t = heap[k], hk[k]
    while k > 0:
        parent = (k - 1) >> 1
        if hk[parent] <= t:
            break
        heap[k], hk[k] = heap[parent], hk[parent]
        where[heap[k]] = k
        k = parent
    heap[k], hk[k] = i, t
    where[i] = k


@event_kernel(inline="always")
def sift_down(heap, hk, where, k):
    n = heap.shape[0]
    i, t = heap[k], hk[k]
    while True:
        child = 2 * k + 1
        if child >= n:
            break
        if child + 1 < n and hk[child + 1] < hk[child]:
            child += 1
        if hk[child] >= t:
            break
        heap[k], hk[k] = heap[child], hk[child]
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
def key_of(hk, where, i):
    return hk[where[i]]


@event_kernel()
def heapify(heap, hk, where):
    """Restore heap order over all positions (O(N))."""
    for k in range(heap.shape[0] // 2 - 1, -1, -1):
        sift_down(heap, hk, where, k)


@event_kernel()
def build(heap, hk, where, key):
    """Heapify all particles with the event times key[i] (O(N))."""
    for i in range(heap.shape[0]):
        heap[i] = i
        hk[i] = key[i]
        where[i] = i
    heapify(heap, hk, where)
