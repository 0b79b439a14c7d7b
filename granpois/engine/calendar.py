"""The event calendar: an indexed binary min-heap over particles, keys stored inline.

Every particle owns exactly one entry (its next event time, inf if none). Interface: `heap_build`,
`heap_update(i, t)`, and the top is `heap_id[0]` / `heap_key[0]`. Keys live in the heap array itself
(not looked up through the particle), so a sift touches one array of (key, id) pairs.
"""

import numpy as np

from .jit import kernel, prefetch


@kernel
def _sift_up(heap_key, heap_id, heap_pos, p):
    key = heap_key[p]
    i = heap_id[p]
    while p > 0:
        parent = (p - 1) >> 1
        if heap_key[parent] <= key:
            break
        heap_key[p] = heap_key[parent]
        heap_id[p] = heap_id[parent]
        heap_pos[heap_id[p]] = p
        p = parent
    heap_key[p] = key
    heap_id[p] = i
    heap_pos[i] = p


@kernel
def _sift_down(heap_key, heap_id, heap_pos, p):
    n = heap_key.shape[0]
    key = heap_key[p]
    i = heap_id[p]
    while True:
        child = 2 * p + 1
        if child >= n:
            break
        if 4 * p + 3 < n:  # the grandchildren: the next level loads while this one is compared
            prefetch(heap_key, 4 * p + 3)
            prefetch(heap_id, 4 * p + 3)
        # the smaller child without a branch: which one it is is a coin toss, and a mispredicted
        # branch at every level cost more than the compare (the heap's last entry has no sibling)
        right = child + 1 if child + 1 < n else child
        child += heap_key[right] < heap_key[child]
        if heap_key[child] >= key:
            break
        heap_key[p] = heap_key[child]
        heap_id[p] = heap_id[child]
        heap_pos[heap_id[p]] = p
        p = child
    heap_key[p] = key
    heap_id[p] = i
    heap_pos[i] = p


@kernel
def heap_update(heap_key, heap_id, heap_pos, i, t):
    """Set particle i's event time to t and restore the heap order."""
    p = heap_pos[i]
    old = heap_key[p]
    heap_key[p] = t
    if t < old:
        _sift_up(heap_key, heap_id, heap_pos, p)
    else:
        _sift_down(heap_key, heap_id, heap_pos, p)


@kernel
def heap_build(heap_key, heap_id, heap_pos, times):
    """Fill the heap from per-particle event times (O(N) heapify)."""
    n = times.shape[0]
    for i in range(n):
        heap_key[i] = times[i]
        heap_id[i] = i
        heap_pos[i] = i
    for p in range((n - 2) // 2, -1, -1):
        _sift_down(heap_key, heap_id, heap_pos, p)


def new_heap(n: int):
    """Empty heap arrays for n particles: (heap_key, heap_id, heap_pos)."""
    return (np.full(n, np.inf, dtype=np.float64), np.arange(n, dtype=np.int64), np.arange(n, dtype=np.int64))
