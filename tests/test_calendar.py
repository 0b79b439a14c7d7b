"""The event calendar (engine/calendar.py), checked against the plain minimum of the times set.

After every update, the calendar's first event must be the earliest of all particles' times (exact
comparison: the keys are the same floats; ties broken either way), whatever the mix of near, far,
infinite and repeated times, and however often buckets, the overflow and rebuilds come into play.
"""

import numpy as np
import pytest

from granpois.engine.calendar import (BIN_SORT_MAX, BUCKET_EVENTS, CUR, DELTA, NFREE, SIZE, _sort_run, bucket_of,
                                      cal_build, cal_first, cal_push, cal_reschedule_top, new_calendar)
from granpois.engine.bundles import Calendar


def _calendar(times):
    c = new_calendar(len(times))
    c["event_t"][:] = times
    arrays = Calendar(**c)
    cal_build(arrays)
    return c, arrays


def _drive(n, steps, seed, scale=1.0, inf_share=0.0, partner_share=0.4, arrays=None):
    """Pop the first event, reschedule it, and now and then another particle, checking each pop."""
    rng = np.random.default_rng(seed)
    c, arrays = arrays or _calendar(rng.exponential(scale, n))
    times, now = c["event_t"], 0.0
    for _ in range(steps):
        h = cal_first(arrays)
        if not np.isfinite(times).any():
            assert h == -1
            return c, now
        i, t = c["run_id"][h], c["run_key"][h]
        assert t == times[i] == times.min() and t >= now
        now = t
        if rng.random() < partner_share:
            j = int(rng.integers(n))
            if j != i:  # sometimes into the current bucket, sometimes far beyond the buckets' reach
                cal_push(j, np.inf if rng.random() < inf_share else now + rng.exponential(scale) *
                         rng.choice([0.001, 1.0, 10.0, 1000.0]), arrays)
        ti = np.inf if rng.random() < inf_share else now + rng.exponential(scale) * rng.choice([0.0, 0.01, 1, 3, 50])
        cal_reschedule_top(i, ti, arrays)
    return c, now


@pytest.mark.parametrize("n", [1, 2, 3, 10, 100, 1000])
def test_the_first_event_is_always_the_earliest(n):
    _drive(n, 20000, n)


def test_infinite_times_and_a_calendar_that_runs_dry():
    _drive(300, 30000, 1, inf_share=0.05)  # runs until every time is inf, then reports none


def test_the_width_adapts_to_the_time_scale_without_changing_the_order():
    for scale in (1e-7, 1e5):
        rng = np.random.default_rng(4)
        c, arrays = _calendar(rng.exponential(scale, 2000))
        c["cal_t"][DELTA] *= 1e4 if scale > 1 else 1e-4  # a width far off: rebuilt to the event rate's
        cal_build(arrays)
        c, now = _drive(2000, 60000, 2, scale=scale, arrays=(c, arrays))
        per_bucket = c["cal_t"][DELTA] * 60000 / now  # events per bucket at the run's mean rate
        assert BUCKET_EVENTS / 8 < per_bucket < 8 * BUCKET_EVENTS, per_bucket


def test_bucket_bounds_are_exact():
    """A time is in bucket k iff t0 + k delta <= t < t0 + (k + 1) delta, computed one way everywhere."""
    c, _ = _calendar(np.array([0.3]))
    cal_t = c["cal_t"]
    cal_t[0], cal_t[1], cal_t[2] = 0.3, 0.1, 1.0 / 0.1
    for k in range(1, 2000):
        bound = cal_t[0] + k * cal_t[DELTA]
        assert bucket_of(bound, cal_t) == k
        assert bucket_of(np.nextafter(bound, -np.inf), cal_t) == k - 1
    assert bucket_of(np.inf, cal_t) > 10**15 and bucket_of(np.nan, cal_t) < -10**15


def test_a_nan_time_comes_first():
    c, arrays = _calendar(np.linspace(1.0, 2.0, 50))
    cal_push(7, np.nan, arrays)  # the loop must meet it at once, to stop with its error
    h = cal_first(arrays)
    assert c["run_id"][h] == 7 and np.isnan(c["run_key"][h])


def test_stale_entries_never_fill_the_calendar():
    """Rescheduling the same few particles over and over leaves stale entries in buckets; the chunk
    pool and the run are compacted before they run out."""
    rng = np.random.default_rng(5)
    n = 64
    c, arrays = _calendar(rng.exponential(1.0, n))
    for _ in range(200000):
        h = cal_first(arrays)
        i, t = c["run_id"][h], c["run_key"][h]
        assert t == c["event_t"].min()
        # (numba does not check bounds: a pool or run overrun would show here first)
        assert c["cal"][NFREE] >= 0 and c["cal"][SIZE] <= len(c["run_key"])
        for j in rng.integers(n, size=3):
            if j != i:
                cal_push(int(j), t + rng.exponential(1.0), arrays)
        cal_reschedule_top(i, t + rng.exponential(1.0), arrays)


@pytest.mark.parametrize("outlier", [False, True])
@pytest.mark.parametrize("n", [1, 2, 15, 16, 17, 37, 128, 129, 300])
def test_the_run_sort_orders_ties_stably_and_a_nan_first(n, outlier):
    """Up to BIN_SORT_MAX entries are sorted by bins and an insertion pass, beyond it by Shell's sort:
    both give the keys in order with a NaN first, and the first keeps equal keys in the order they
    came. With an outlier most keys share one bin, and the insertion pass does all the sorting."""
    rng = np.random.default_rng(n)
    keys = rng.choice(rng.random(max(1, n // 3)), n)  # many ties
    if n > 2:
        keys[n // 2] = np.nan
    if outlier and n > 3:
        keys[1] = 1e12
    ids = np.arange(n, dtype=np.int64)
    run_key, run_id = np.concatenate([[7.0], keys, [9.0]]), np.concatenate([[-5], ids, [-6]])
    _sort_run(run_key, run_id, 1, n + 1)
    assert run_key[0] == 7.0 and run_key[-1] == 9.0 and run_id[0] == -5 and run_id[-1] == -6  # outside: untouched
    out_k, out_i = run_key[1:-1], run_id[1:-1]
    assert sorted(out_i.tolist()) == ids.tolist()  # every entry once
    np.testing.assert_array_equal(out_k, keys[out_i])  # with its own key
    nan = np.isnan(out_k)
    assert nan.sum() == np.isnan(keys).sum() and (not nan.any() or nan[0])
    assert np.all(np.diff(out_k[~nan]) >= 0)
    if n <= BIN_SORT_MAX:
        order = np.lexsort((ids, np.where(np.isnan(keys), -np.inf, keys)))
        np.testing.assert_array_equal(out_i, order)


def test_far_times_come_back_from_the_overflow_without_rebuilds():
    """A fifth of the times beyond the buckets' reach (as in the engine, whose next-event times have a
    long tail): the overflow is moved into the buckets as they come within reach, chunk by chunk,
    and never forces a rebuild of the whole calendar (a rebuild restarts its bucket count)."""
    rng = np.random.default_rng(6)
    n = 4000
    far = lambda size: np.where(rng.random(size) < 0.2, 40.0, 1.0) * rng.exponential(1.0, size)  # noqa: E731
    c, arrays = _calendar(far(n))
    cur, times, now = c["cal"][CUR], c["event_t"], 0.0
    for step in range(80000):
        h = cal_first(arrays)
        # (the first ~20000 events: the width adapts from the dense start to the steady rate)
        assert step < 20000 or c["cal"][CUR] >= cur, f"rebuilt at step {step}"
        cur = c["cal"][CUR]
        i, t = c["run_id"][h], c["run_key"][h]
        assert t == times[i] == times.min() and t >= now
        now = t
        cal_reschedule_top(i, t + far(1)[0], arrays)
    assert c["cal"][CUR] > 4 * (len(c["bucket"]) - 1)  # the buckets went round several times since
