"""The event calendar (engine/calendar.py): an indexed binary min-heap, checked against its invariants.

After every update: each entry is no earlier than its parent, heap_pos inverts heap_id, and the top
is the earliest of all the times set (ties excepted, exact comparison: the keys are the same floats).
"""

import numpy as np
import pytest

from granpois.engine.calendar import heap_build, heap_update, new_heap


def check(heap_key, heap_id, heap_pos, times):
    n = len(times)
    assert np.all(heap_key[1:] >= heap_key[(np.arange(1, n) - 1) // 2])  # heap order
    np.testing.assert_array_equal(heap_pos[heap_id], np.arange(n))  # positions invert ids
    np.testing.assert_array_equal(heap_key, times[heap_id])  # every particle's key is its own time
    assert heap_key[0] == times.min()


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 8, 100, 101])  # odd and even sizes: a last entry with and without a sibling
def test_random_updates_keep_the_heap_valid(n):
    rng = np.random.default_rng(n)
    times = rng.exponential(size=n)
    heap = new_heap(n)
    heap_build(*heap, times.copy())
    check(*heap, times)
    for _ in range(40 * n):
        i = int(rng.integers(n))
        times[i] = rng.choice([times.min() + rng.exponential(), rng.exponential() * 3, np.inf, times.min()])
        heap_update(*heap, i, times[i])
        check(*heap, times)
