"""`granpois vdf`: velocity distribution functions per bin, their moments, tails and peaks (thesis §3.3, §5.2).

Methods, conventions and the rules behind every number: docs/vdf.md. In short, two passes over the
window's frames, each streamed in chunks (frames.iter_frames), so memory does not grow with the run:

1. the bin pass of `granpois bin` (profiles.Accumulator: the same bins, window and fluctuation
   options): per-bin count, sum v and sum v^2 per sub-block. They give the bin mean U (--fluct mean),
   the spread sigma_i of every bin and component, and the block length by bin's blocking rule
   (profiles.choose_block);
2. the fluctuation pass: u = v - U (or minus the frame's own bin mean, --fluct instant); per block of
   B frames the power sums sum u^k, k = 0..4, of every bin and component (moments and their
   block-jackknife errors), and for the chosen bins the histogram of c = u_i / sigma_i on a fixed grid,
   kept per group of consecutive blocks (the jackknife of the histogram, tail fits and peaks).

Shapes: power sums (blocks, 5, dim, n_bins); histograms (groups, chosen, dim, hist bins); per-bin
arrays (dim, n_bins). Bins are flat indices in BinGrid order (y slowest, z fastest); labels are 1-based
("7", or "IY:IZ" in a y-z grid), as `--pick` takes them. Everything is vectorised with np.bincount.

Moments (eqs. 3.5-3.6) over the m samples (particle-frames) of a bin: sigma^2 = sum (u - <u>)^2 / (m - 1),
skewness = sum (u - <u>)^3 / ((m - 1) sigma^3), kurtosis = sum (u - <u>)^4 / ((m - 1) sigma^4) (3 for a
Gaussian). Tails: P(c) = C exp(-gamma |c|^alpha) beyond |c| = threshold, left and right separately, by
the double-logarithm method (straight line of ln(-ln(P/C)) against ln|c|, C chosen to make it
straightest) and by a direct Poisson maximum-likelihood fit of the histogram counts; both refitted
with each block group left out for their errors.

Modules by concern: `bins` (which bins), `moments` (the fluctuation pass, moments, histograms), `tails`
(tail fits), `peaks` (peak finding), `run` (options, the analysis, its result), `tables` (output files).
"""

from .bins import NAMES_GRID, NAMES_LINE, index_label, named_bins, select_bins
from .moments import FluctuationPass, density, gaussian_reference, histogram_edges, moments
from .peaks import PEAK_RANGE, find_peaks
from .run import MIN_SAMPLES, VdfOptions, VdfResult, compute
from .tables import TAIL_COLUMNS, outputs, previous_vdf, summary_toml, write
from .tails import METHODS, MIN_FIT_POINTS, PARAMS, SIDES, fit_direct, fit_double_log, tail_fits

__all__ = ["FluctuationPass", "METHODS", "MIN_FIT_POINTS", "MIN_SAMPLES", "NAMES_GRID", "NAMES_LINE", "PARAMS",
           "PEAK_RANGE", "SIDES", "TAIL_COLUMNS", "VdfOptions", "VdfResult", "compute", "density", "find_peaks",
           "fit_direct", "fit_double_log", "gaussian_reference", "histogram_edges", "index_label", "moments",
           "named_bins", "outputs", "previous_vdf", "select_bins", "summary_toml", "tail_fits", "write"]
