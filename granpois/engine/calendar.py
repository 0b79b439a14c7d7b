"""The event calendar: a sorted run of the near future over buckets of the far future.

Every particle has one next-event time, `event_t[i]` (inf if none). Time is cut into buckets of
width `delta` from `t0` (bucket k holds [t0 + k delta, t0 + (k + 1) delta), the bounds computed the
same way everywhere, so a time's bucket is exact). Events of the current bucket `cur` (and any
earlier) are kept sorted in the run `run_key[HEAD:SIZE]`, `run_id[...]`: ~`BUCKET_EVENTS` entries,
in L1, so taking the first event is an index step and the next ones are known exactly (the loop
prefetches their rows). Later events are appended to one of `nb` cyclic buckets, or to the overflow
bucket beyond `cur + nb`. When the run is used up, the next bucket is sorted into it.

Why a calendar and not a binary heap over all particles: docs/engine.md.

Entries are never removed: an entry is valid while its key is the particle's `event_t` (and, in a
bucket, while that time still falls in the bucket). A rescheduled particle leaves a stale entry
behind, dropped when its bucket is sorted into the run or when it reaches the run's head; a particle
rescheduled twice into one bucket has two equal entries, and the second is stale once the first
has been processed. Buckets are chains of 64-byte chunks of `CHUNK_IDS` ids, taken from a free list;
when chunks or run space run short, the calendar is rebuilt from `event_t`.

Interface (each takes the `Calendar` bundle c, engine.bundles): `cal_first(c)` (returns the run's
head h: the earliest event is particle `c.run_id[h]` at `c.run_key[h]`), `cal_reschedule_top(i, t,
c)` for the particle at the head, `cal_push(i, t, c)` for any other, `cal_build(c)`, `new_calendar`.
The width adapts: after `ADAPT_EVERY` buckets (or that many
buckets' worth of events) the events per bucket are counted and, if off by more than 4x, the
calendar is rebuilt with a new width. Events come in the order of their times whatever the width
(ties apart, which exact times do not have), so neither the width nor a rebuild changes a trajectory.
"""

import math

import numpy as np

from .jit import inlined, kernel, prefetch, stack_floats, stack_ints

INF = math.inf
FAR = 1 << 62  # the bucket of an infinite time
BUCKET_EVENTS = 32  # events per bucket the width aims at: the run's length (16 and 64: the same speed)
ADAPT_EVERY = 256  # buckets between checks of the width
CHUNK_IDS = 15  # ids per chunk; its 16th int32 links the chunk to the next one
BIN_SORT_MAX = 128  # runs up to this long are sorted by bins (`_bin_sort`; stack space: 24 bytes each) ...
SORT_BINS = 128  # ... into this many bins
SORT_BINS_1 = SORT_BINS + 1  # (a literal for the stack array of their starts)

# cal (int64) slots
SIZE, CUR, FREE, NFREE, OVMIN, NBUCKETED, ADVANCES, POPS, HEAD = range(9)
NCAL = 9
# cal_t (float64) slots
T0, DELTA, INV_DELTA = 0, 1, 2
NCAL_T = 3


@inlined
def _bound(k, cal_t):
    """Lower bound of bucket k (the one expression every bucket test uses)."""
    return cal_t[T0] + k * cal_t[DELTA]


@inlined
def bucket_of(t, cal_t):
    """The bucket of time t: k with _bound(k) <= t < _bound(k + 1); FAR if t = inf, -FAR if NaN."""
    if t != t:
        return -FAR  # into the run, so that the loop meets it at once and stops
    if t == INF:
        return FAR
    q = (t - cal_t[T0]) * cal_t[INV_DELTA]
    if q >= 1e15:
        return FAR - 1
    k = int(math.floor(q))
    while t < _bound(k, cal_t):
        k -= 1
    while t >= _bound(k + 1, cal_t):
        k += 1
    return k


@inlined
def _run_insert(run_key, run_id, cal, t, i):
    """Insert (t, i) into the sorted run, after the entries not later than t: searched from the end,
    since new times are mostly late. (A NaN goes to the front, where the loop meets it at once.)"""
    p = cal[SIZE]
    head = cal[HEAD]
    cal[SIZE] = p + 1
    while p > head and not run_key[p - 1] <= t:
        run_key[p] = run_key[p - 1]
        run_id[p] = run_id[p - 1]
        p -= 1
    run_key[p] = t
    run_id[p] = i


@kernel
def _sort_run(run_key, run_id, lo, hi):
    """Sort entries lo:hi by key in place, a NaN first: a bucket's few dozen by bins (`_bin_sort`),
    more (a whole calendar's first bucket) by Shell's sort with Knuth's gaps (n^1.5 at worst)."""
    if hi - lo <= BIN_SORT_MAX:
        _bin_sort(run_key, run_id, lo, hi)
        return
    gap = 1
    while gap < (hi - lo) // 3:
        gap = 3 * gap + 1
    while gap > 0:
        for p in range(lo + gap, hi):
            t, i = run_key[p], run_id[p]
            q = p
            while q >= lo + gap and _before(t, run_key[q - gap]):
                run_key[q] = run_key[q - gap]
                run_id[q] = run_id[q - gap]
                q -= gap
            run_key[q] = t
            run_id[q] = i
        gap //= 3


@inlined
def _before(a, b):
    """Key a sorts before key b: a < b, and a NaN before any number."""
    return a < b or (a != a and b == b)


@inlined
def _bin_sort(run_key, run_id, lo, hi):
    """Sort at most BIN_SORT_MAX entries lo:hi stably: a counting sort into SORT_BINS bins across the
    keys' range, then an insertion pass, which finds the entries nearly in order (it moves only those
    that share a bin) and puts a NaN first, where the loop meets it at once. (A plain insertion
    sort's compares are coin tosses to the branch predictor: docs/engine.md.)"""
    n = hi - lo
    keys = stack_floats(BIN_SORT_MAX)
    ids = stack_ints(BIN_SORT_MAX)
    bins = stack_ints(BIN_SORT_MAX)
    start = stack_ints(SORT_BINS_1)
    kmin, kmax = INF, -INF
    for p in range(n):
        t = run_key[lo + p]
        keys[p], ids[p] = t, run_id[lo + p]
        kmin = t if t < kmin else kmin  # (a NaN is never taken)
        kmax = t if t > kmax else kmax
    scale = SORT_BINS / (kmax - kmin) if kmax > kmin else 0.0
    for b in range(SORT_BINS + 1):
        start[b] = 0
    for p in range(n):
        u = (keys[p] - kmin) * scale
        b = int(min(max(u, 0.0), SORT_BINS - 1.0)) if u == u else 0
        bins[p] = b
        start[b + 1] += 1
    for b in range(SORT_BINS):
        start[b + 1] += start[b]
    for p in range(n):
        d = start[bins[p]]
        start[bins[p]] = d + 1
        run_key[lo + d], run_id[lo + d] = keys[p], ids[p]
    for p in range(lo + 1, hi):
        t, i = run_key[p], run_id[p]
        q = p
        while q > lo and _before(t, run_key[q - 1]):
            run_key[q], run_id[q] = run_key[q - 1], run_id[q - 1]
            q -= 1
        run_key[q], run_id[q] = t, i


@inlined
def _head_fill(m):
    """Entries in the newest chunk of a bucket of m > 0 entries (the older ones are full)."""
    return m - CHUNK_IDS * ((m - 1) // CHUNK_IDS)


@inlined
def _append(bucket, chunk, cal, slot, i):
    """Append particle i to bucket slot `slot` (a fresh chunk from the free list when full).
    bucket[slot] = (newest chunk, entries)."""
    c = bucket[slot, 0]
    m = bucket[slot, 1]
    f = _head_fill(m) if m > 0 else 0
    if c < 0 or f == CHUNK_IDS:
        new = cal[FREE]
        cal[FREE] = chunk[new, CHUNK_IDS]
        cal[NFREE] -= 1
        chunk[new, CHUNK_IDS] = c
        c, f = new, 0
        bucket[slot, 0] = c
    chunk[c, f] = i
    bucket[slot, 1] = m + 1


@inlined
def _place(i, t, k, run_key, run_id, bucket, chunk, cal):
    """File particle i's entry (time t, bucket k) in the run, a bucket or the overflow."""
    nb = bucket.shape[0] - 1
    cur = cal[CUR]
    if k <= cur:
        _run_insert(run_key, run_id, cal, t, i)
    elif k - cur < nb:
        _append(bucket, chunk, cal, k & (nb - 1), i)
        cal[NBUCKETED] += 1
    else:
        _append(bucket, chunk, cal, nb, i)
        cal[OVMIN] = min(cal[OVMIN], k)


@inlined
def cal_push(i, t, c):
    """Set particle i's next event to time t in calendar c (its old entry, wherever it is, goes stale)."""
    c.event_t[i] = t
    _place(i, t, bucket_of(t, c.cal_t), c.run_key, c.run_id, c.bucket, c.chunk, c.cal)


@inlined
def cal_reschedule_top(i, t, c):
    """Set the next event of particle i, whose entry is the run's head in calendar c, to time t."""
    cal = c.cal
    if c.run_id[cal[HEAD]] != i:  # only if another event came in before this one (a NaN time)
        cal_push(i, t, c)
        return
    c.event_t[i] = t
    cal[POPS] += 1
    cal[HEAD] += 1
    _place(i, t, bucket_of(t, c.cal_t), c.run_key, c.run_id, c.bucket, c.chunk, cal)


@inlined
def _free_chunk(c, chunk, cal):
    """Put chunk c on the free list; returns the chunk it linked to."""
    nxt = chunk[c, CHUNK_IDS]
    chunk[c, CHUNK_IDS] = cal[FREE]
    cal[FREE] = c
    cal[NFREE] += 1
    return nxt


@kernel
def _free_chain(c, chunk, cal):
    while c >= 0:
        c = _free_chunk(c, chunk, cal)


@kernel
def _redistribute(run_key, run_id, event_t, bucket, chunk, cal, cal_t):
    """Move the overflow's entries that now fall within the buckets' reach into them (or the run);
    the others go back into the overflow. Each chunk is freed as soon as its ids are read, so the
    entries it held can take its place: the pass needs at most one new chunk per bucket it opens.
    (Freed at the end, the pass needed room for the worst case, and a calendar without it was rebuilt
    instead: in the 3D box at N = 4000, nu = 0.4, every ~4000 events, as a fifth of the next-event
    times lie beyond the buckets' reach.)"""
    nb = bucket.shape[0] - 1
    c, m = bucket[nb, 0], bucket[nb, 1]
    if c < 0:
        return
    f = _head_fill(m)
    bucket[nb, 0], bucket[nb, 1] = -1, 0
    cal[OVMIN] = FAR
    ids = stack_ints(CHUNK_IDS)
    while c >= 0:
        for q in range(f):
            ids[q] = chunk[c, q]
        nxt = _free_chunk(c, chunk, cal)
        for q in range(f):
            i = ids[q]
            t = event_t[i]
            _place(i, t, bucket_of(t, cal_t), run_key, run_id, bucket, chunk, cal)
        c, f = nxt, CHUNK_IDS


@kernel
def _transfer(run_key, run_id, event_t, bucket, chunk, cal, cal_t):
    """Move the valid entries of bucket cal[CUR] into the run and sort it; free its chunks. False if
    the run could overflow (then nothing is moved)."""
    nb = bucket.shape[0] - 1
    cur = cal[CUR]
    slot = cur & (nb - 1)
    c, m = bucket[slot, 0], bucket[slot, 1]
    if c < 0:
        return True
    if cal[SIZE] + m + 4 > run_key.shape[0]:
        return False
    f = _head_fill(m)
    bucket[slot, 0], bucket[slot, 1] = -1, 0
    cal[NBUCKETED] -= m
    lo, hi = _bound(cur, cal_t), _bound(cur + 1, cal_t)
    first = c
    size = cal[SIZE]
    while c >= 0:
        nxt = chunk[c, CHUNK_IDS]
        if nxt >= 0:
            prefetch(chunk, nxt)
        for q in range(f):  # the times are loaded independently: start them all first
            prefetch(event_t, chunk[c, q])
        for q in range(f):  # every entry written, kept only if valid (else stale: i went elsewhere)
            i = chunk[c, q]
            t = event_t[i]
            run_key[size], run_id[size] = t, i
            size += (lo <= t) & (t < hi)
        c, f = nxt, CHUNK_IDS
    cal[SIZE] = size
    _free_chain(first, chunk, cal)
    _sort_run(run_key, run_id, cal[HEAD], cal[SIZE])
    return True


@kernel
def _rebuild(run_key, run_id, event_t, bucket, chunk, cal, cal_t, delta):
    """Empty everything and file every particle's time again, with buckets of width delta from the
    earliest time."""
    n = event_t.shape[0]
    t0 = INF
    for i in range(n):
        if event_t[i] < t0:
            t0 = event_t[i]
    if t0 == INF:
        t0 = 0.0
    cal_t[T0] = t0
    # a width below ~1e-12 of the clock would make empty buckets of equal bounds
    cal_t[DELTA] = max(delta, 1e-12 * max(1.0, abs(t0)))
    cal_t[INV_DELTA] = 1.0 / cal_t[DELTA]  # only for a first guess of a bucket: the bounds decide
    nchunks = chunk.shape[0]
    for c in range(nchunks):
        chunk[c, CHUNK_IDS] = c + 1 if c + 1 < nchunks else -1
    cal[FREE], cal[NFREE] = 0, nchunks
    bucket[:, 0], bucket[:, 1] = -1, 0
    cal[SIZE], cal[HEAD], cal[CUR], cal[OVMIN], cal[NBUCKETED] = 0, 0, 0, FAR, 0  # (the width's counts go on)
    for i in range(n):
        t = event_t[i]
        k = bucket_of(t, cal_t)
        if k <= 0:  # the run is sorted once, below
            run_key[cal[SIZE]], run_id[cal[SIZE]] = t, i
            cal[SIZE] += 1
        else:
            _place(i, t, k, run_key, run_id, bucket, chunk, cal)
    _sort_run(run_key, run_id, 0, cal[SIZE])


@kernel
def _adapted_width(cal, cal_t):
    """The bucket width for BUCKET_EVENTS events per bucket, from the events and buckets since the
    last check (ADAPT_EVERY of either); 0 if the width is within 4x of that."""
    per_bucket = cal[POPS] / cal[ADVANCES]
    cal[POPS], cal[ADVANCES] = 0, 0
    if BUCKET_EVENTS / 4 <= per_bucket <= 4 * BUCKET_EVENTS:
        return 0.0
    return cal_t[DELTA] * min(max(BUCKET_EVENTS / max(per_bucket, 1e-3), 1.0 / 16), 16.0)


@kernel
def _next_bucket(run_key, run_id, event_t, bucket, chunk, cal, cal_t):
    """With the run used up: sort the next bucket into it. False if no event is left anywhere."""
    nb = bucket.shape[0] - 1
    was = cal[CUR]
    if cal[NBUCKETED] == 0:  # nothing before the overflow: jump to its first bucket
        if cal[OVMIN] == FAR:
            return False  # only infinite times are left
        if cal[OVMIN] == FAR - 1:  # times beyond the buckets' numbering: start them afresh
            _rebuild(run_key, run_id, event_t, bucket, chunk, cal, cal_t, cal_t[DELTA])
            return True
        cal[CUR] = max(cal[CUR], cal[OVMIN] - 1)
    cal[CUR] += 1
    cal[ADVANCES] += cal[CUR] - was  # buckets passed, for the width's check
    if cal[OVMIN] - cal[CUR] < nb // 2:
        m = bucket[nb, 1]  # each entry may go into the run, or open a chunk in a bucket (+1: the overflow)
        if cal[NFREE] < min(m, nb + 1) + 4 or cal[SIZE] + m + 4 > run_key.shape[0]:
            _rebuild(run_key, run_id, event_t, bucket, chunk, cal, cal_t, cal_t[DELTA])
            return True
        _redistribute(run_key, run_id, event_t, bucket, chunk, cal, cal_t)
    if not _transfer(run_key, run_id, event_t, bucket, chunk, cal, cal_t):  # too many for the run: narrower
        _rebuild(run_key, run_id, event_t, bucket, chunk, cal, cal_t, cal_t[DELTA] / 16)
        return True
    if cal[ADVANCES] >= ADAPT_EVERY or cal[POPS] >= ADAPT_EVERY * BUCKET_EVENTS:
        width = _adapted_width(cal, cal_t)
        if width > 0.0:
            _rebuild(run_key, run_id, event_t, bucket, chunk, cal, cal_t, width)
    return True


@inlined
def cal_first(c):
    """Make the run's head of calendar c the earliest event and return its index (-1: there is none).
    Inlined: the head is most often valid (see docs/engine.md)."""
    run_key, run_id, event_t, cal = c.run_key, c.run_id, c.event_t, c.cal
    h = cal[HEAD]
    size = cal[SIZE]
    while h < size and run_key[h] != event_t[run_id[h]] and run_key[h] == run_key[h]:
        h += 1  # a stale entry (its particle was rescheduled): skipped here, not by a call to _settle
    cal[HEAD] = h
    if h < size and cal[NFREE] >= 4 and size + 4 <= run_key.shape[0]:
        return h
    return _settle(c.run_key, c.run_id, c.event_t, c.bucket, c.chunk, c.cal, c.cal_t)


@kernel
def _settle(run_key, run_id, event_t, bucket, chunk, cal, cal_t):
    """`cal_first` past its fast path: drops stale entries, moves buckets in, and compacts the
    calendar when its chunks or run space run short (two entries per event at most are added
    before the next call)."""
    if cal[NFREE] < 4:
        _rebuild(run_key, run_id, event_t, bucket, chunk, cal, cal_t, cal_t[DELTA])
    if cal[SIZE] + 4 > run_key.shape[0]:
        _rebuild(run_key, run_id, event_t, bucket, chunk, cal, cal_t, cal_t[DELTA] / 16)
    while True:
        h = cal[HEAD]
        if h < cal[SIZE]:
            if run_key[h] == event_t[run_id[h]] or run_key[h] != run_key[h]:
                return h
            cal[HEAD] = h + 1
        else:
            cal[HEAD], cal[SIZE] = 0, 0
            if not _next_bucket(run_key, run_id, event_t, bucket, chunk, cal, cal_t):
                return -1


@kernel
def cal_build(c):
    """File every particle's event_t afresh into calendar c; the width is kept, or on a first build
    chosen for BUCKET_EVENTS events per bucket (each particle has about one event per mean time ahead)."""
    event_t, cal_t = c.event_t, c.cal_t
    width = cal_t[DELTA]
    if not width > 0.0:
        n = event_t.shape[0]
        t0 = INF
        for i in range(n):
            if event_t[i] < t0:
                t0 = event_t[i]
        total, finite = 0.0, 0
        for i in range(n):
            if event_t[i] < INF:
                total += event_t[i] - t0
                finite += 1
        width = BUCKET_EVENTS * total / finite / n if finite > 0 and total > 0.0 else 1.0
    _rebuild(c.run_key, c.run_id, event_t, c.bucket, c.chunk, c.cal, cal_t, width)


def calendar_sizes(n: int) -> tuple[int, int, int]:
    """(run capacity, buckets, chunks) for n particles. Buckets: the power of two in (n / 16, n / 8]
    (at least 64), so they reach 2n to 4n events ahead, where a particle's next event is ~0.7n events
    ahead on average; chunks: every particle once, plus as many stale entries, plus a partly filled
    chunk per bucket (~15 bytes per particle with the bucket rows)."""
    nb = 64
    while 2 * nb <= n // 8:
        nb *= 2
    return n + 4 * CHUNK_IDS + 8, nb, 2 * (n // CHUNK_IDS) + nb + 16


def new_calendar(n: int) -> dict[str, np.ndarray]:
    """Empty calendar arrays for n particles (cal_build fills them)."""
    cap, nb, nchunks = calendar_sizes(n)
    return dict(run_key=np.full(cap, INF), run_id=np.zeros(cap, dtype=np.int64), event_t=np.full(n, INF),
                bucket=np.full((nb + 1, 2), -1, dtype=np.int32),
                chunk=np.full((nchunks, CHUNK_IDS + 1), -1, dtype=np.int32), cal=np.zeros(NCAL, dtype=np.int64),
                cal_t=np.zeros(NCAL_T, dtype=np.float64))
