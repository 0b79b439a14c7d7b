"""state.packed: the engine's arrays copied side by side into one block, each on a cache line."""

import mmap

import numpy as np
import pytest

from granpois.state import HUGE_PAGE, packed


def _arrays(n):
    rng = np.random.default_rng(3)
    return [rng.random((n, 8)), rng.integers(-5, 5, size=(n, 7)), np.zeros((0, 4)), rng.random(n) > 0.5,
            rng.integers(0, 9, size=3)]


@pytest.mark.parametrize("n", [5, 50000])  # a small block, and one past a huge page (4.5 MB)
def test_packed_copies_are_equal_aligned_and_disjoint(n):
    arrays = _arrays(n)
    out = packed(arrays)
    for a, b in zip(arrays, out):
        assert b.dtype == a.dtype and b.shape == a.shape
        np.testing.assert_array_equal(b, a)
        assert b.ctypes.data % 64 == 0
        assert b.flags.writeable and b.flags.c_contiguous
    out[1][...] = 7  # each copy its own memory: writing one leaves its input and its neighbours alone
    np.testing.assert_array_equal(out[0], arrays[0])
    np.testing.assert_array_equal(out[3], arrays[3])
    assert not np.any(arrays[1] == 7)
    spans = sorted((b.ctypes.data, b.ctypes.data + b.nbytes) for b in out if b.nbytes)
    assert all(end <= start for (_, end), (start, _) in zip(spans, spans[1:]))


@pytest.mark.skipif(not hasattr(mmap, "MADV_HUGEPAGE"), reason="no transparent huge pages on this OS")
def test_a_large_block_starts_on_a_huge_page():
    # whether the kernel backs it with huge pages is its choice; starting on one is ours
    out = packed(_arrays(50000))
    assert sum(b.nbytes for b in out) > HUGE_PAGE
    assert out[0].ctypes.data % HUGE_PAGE == 0
