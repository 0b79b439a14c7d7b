"""The decorator of the engine's hot kernels.

`kernel` is numba's njit with the on-disk cache and without the NRT (numba's reference-counting
runtime). The hot kernels only read and write arrays the caller owns; they never allocate. With the
NRT on, numba still emits atomic reference-count updates for array arguments around calls and raise
paths, and in this engine they cost ~40 % of a prediction (measured: a full 27-cell prediction
658 -> 399 ns, a crossing's partial one 412 -> 204 ns, 3D N = 4000). A kernel that allocates
does not compile under `kernel` (numba refuses), so the rule enforces itself; allocating helpers
(renumbering, calendar build) keep plain `njit(cache=True)`.

`inlined` is `kernel` inlined into its caller by numba itself: for the pair scan and the axis events,
which take many array arguments and run several times per prediction (1.14-1.25x, 3D N = 4000).
"""

from numba import njit

kernel = njit(cache=True, _nrt=False)
inlined = njit(cache=True, _nrt=False, inline="always")
