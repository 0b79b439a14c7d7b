"""state.pack: the engine's arrays copied side by side into one block, each on a cache line."""

import mmap

import numpy as np
import pytest

from granpois.state import HUGE_PAGE, pack, packed_together


def _arrays(n):
    rng = np.random.default_rng(3)
    return {"P": rng.random((n, 8)), "ev": rng.integers(-5, 5, size=(n, 7)), "log": np.zeros((0, 4)),
            "walls": rng.random(n) > 0.5, "ncell": rng.integers(0, 9, size=3)}


@pytest.mark.parametrize("n", [5, 50000])  # a small block, and one past a huge page (4.5 MB)
def test_packed_copies_are_equal_aligned_and_disjoint(n):
    arrays = _arrays(n)
    out = dict(arrays)
    pack(out)
    assert not packed_together(arrays.values()) and packed_together(out.values())
    for name, a in arrays.items():
        b = out[name]
        assert b.dtype == a.dtype and b.shape == a.shape
        np.testing.assert_array_equal(b, a)
        assert b.ctypes.data % 64 == 0
        assert b.flags.writeable and b.flags.c_contiguous
    out["ev"][...] = 7  # each copy its own memory: writing one leaves its input and its neighbours alone
    np.testing.assert_array_equal(out["P"], arrays["P"])
    np.testing.assert_array_equal(out["walls"], arrays["walls"])
    assert not np.any(arrays["ev"] == 7)
    spans = sorted((b.ctypes.data, b.ctypes.data + b.nbytes) for b in out.values() if b.nbytes)
    assert all(end <= start for (_, end), (start, _) in zip(spans, spans[1:]))


@pytest.mark.skipif(not hasattr(mmap, "MADV_HUGEPAGE"), reason="no transparent huge pages on this OS")
def test_a_large_block_starts_on_a_huge_page():
    # whether the kernel backs it with huge pages is its choice; starting on one is ours
    out = _arrays(50000)
    pack(out)
    assert sum(b.nbytes for b in out.values()) > HUGE_PAGE
    assert out["P"].ctypes.data % HUGE_PAGE == 0
