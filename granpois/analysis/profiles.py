"""`granpois bin`: mean fields per bin, whole-run quantities and their error bars (thesis §2.5, ch. 3-4).

One pass over the window's frames, in chunks (frames.iter_frames): per frame, one np.bincount per
quantity gives each bin's count and sums of v_a and v_a^2 (binning.per_frame_sums); these per-frame
sums are added into consecutive sub-blocks of `base` frames. Memory is the sub-block table (bounded
by ACC_BYTES) plus one chunk, whatever the run's length.

Every output is a function of block sums (`_fields`, `_derive`), so its standard error comes from a
delete-one-block jackknife over blocks of B frames: theta_(b) recomputed with block b left out,
SE^2 = (M-1)/M sum_b (theta_(b) - mean)^2. This covers ratios (U = sum v / count), differences
(T = <v^2> - U^2), smoothing and fits alike. B is chosen by the blocking method (Flyvbjerg & Petersen
1989) with the automatic plateau criterion of Lee et al. (2011), as in pyblock: blocks of m sub-blocks,
m = 1, 2, 4, ... while at least MIN_BLOCKS blocks remain; take the smallest m with
m^3 > 2 M0 (SE_m / SE_1)^4 (M0 sub-blocks; (SE_m/SE_1)^2 estimates 2 tau_int), pooled as the median
over bins for count, Ux and T and the largest m over those fields. `--block B` sets B instead.

Definitions (per bin, over the window; c_t the bin's count in frame t, S_t = sum of v_a over it):
  weighted (default): U_a = sum_t S_t / sum_t c_t; literal: U_a = <S_t / c_t> over frames with c_t > 0
  (eqs. 2.24-2.25 read literally; undefined for empty frames, which it skips).
  --fluct mean: u = v - U (the time-averaged bin mean), T_aa = <v_a^2> - U_a^2;
  --fluct instant: u = v - S_t/c_t (eq. 2.23), so T_aa excludes the frame-to-frame wandering of the bin
  mean (density waves, plugs) and a single particle in a bin contributes zero; T_instant <= T_mean.
  T = sum_a T_aa / dim; n = <c_t> / bin volume; nu = n v_p (eqs. 2.26, 2.32).
"""

from __future__ import annotations

import dataclasses
import math
import shlex
from pathlib import Path

import numpy as np

from ..errors import ConfigError, RunDirError
from ..io import STRESS_OBSERVABLE as STRESS
from . import kinetic, output, stats
from .binning import AXIS_NAMES, BinGrid, per_frame_sums, requested_grid
from .frames import RunInfo, iter_frames, open_run, read_observable
from .stats import jackknife_se, leave_one_out, merge_blocks

ACC_BYTES = 64 * 2**20  # sub-block table
MAX_SUBBLOCKS = 2**15
MIN_BLOCKS = 8
BAND_SIGMAS = 3.0
BLOCK_FIELDS = ("count", "Ux", "T")
OBSERVABLE_INCREMENTS = ("path_length", "pair_collisions", "wall_collisions")


def stress_grouping(run: RunInfo, grid: BinGrid) -> int:
    """Engine stress bins per analysis bin (0: the run's stress bins do not fit these bins).

    The engine sums the collisional stress in `stress_bins` uniform bins across y; they fit a y-only
    grid whose bin count divides stress_bins.
    """
    nsb = run.config.stress_bins
    if nsb <= 0 or grid.axes != (1,) or nsb % grid.counts[0]:
        return 0
    return nsb // grid.counts[0]


@dataclasses.dataclass(frozen=True)
class BinOptions:
    """Options of `granpois bin` (see the CLI help); validate() raises ConfigError on a bad one."""

    bins: tuple | None = None  # bins per binned axis; None: eq. 2.22
    t_from: float | None = None  # None: after the transient detected from E(t)
    t_to: float | None = None  # None: the last frame
    fluct: str = "mean"  # mean | instant
    average: str = "weighted"  # weighted | literal
    smooth: int = 1  # running average over this many bins (eqs. 3.4, 4.7); 1 = none
    wall_fit: int = 5  # bins of the profile in the wall-gradient fit
    block: int | None = None  # frames per block; None: automatic
    chunk_frames: int | None = None  # frames per read; None: frames.CHUNK_BYTES

    def validate(self) -> None:
        if self.fluct not in ("mean", "instant"):
            raise ConfigError(f"--fluct {self.fluct!r}: allowed: mean, instant")
        if self.average not in ("weighted", "literal"):
            raise ConfigError(f"--average {self.average!r}: allowed: weighted, literal")
        if self.smooth < 1:
            raise ConfigError(f"--smooth {self.smooth}: must be >= 1 (1 = no smoothing)")
        if self.wall_fit < 2:
            raise ConfigError(f"--wall-fit {self.wall_fit}: must be >= 2 bins")
        if self.block is not None and self.block < 1:
            raise ConfigError(f"--block {self.block}: must be >= 1 frame")
        if self.t_from is not None and self.t_to is not None and self.t_from >= self.t_to:
            raise ConfigError(f"--from {self.t_from:g} --to {self.t_to:g}: the window is empty (need from < to)")


# --- transient ---------------------------------------------------------------------------------
def detect_transient(times: np.ndarray, E: np.ndarray) -> tuple[int, str]:
    """Index of the first frame of the steady state of E(t), and a sentence saying how it was found.

    Band: mean +- BAND_SIGMAS standard deviations of E over the second half of the series. A frame of
    the first half is transient if E lies outside the band there and also in the frame before (or it
    is the first frame): a lone noise excursion is not a transient, a relaxation lasts several frames.
    The window starts at the frame after the last transient frame (at the latest, mid-series).
    """
    n = len(E)
    if n < 8:
        return 0, f"only {n} frames: no transient detection, the window starts at the first frame"
    half = n // 2
    tail = E[half:]
    mu, sd = float(tail.mean()), float(tail.std())
    band = BAND_SIGMAS * sd + 1e-12 * abs(mu)
    out = np.abs(E[:half] - mu) > band
    persistent = out & np.concatenate(([True], out[:-1]))
    hits = np.flatnonzero(persistent)
    i0 = int(hits[-1]) + 1 if len(hits) else 0
    rule = (f"E(t) stays within its steady band {mu:.6g} +- {band:.3g} (mean +- {BAND_SIGMAS:g} sd of the "
            f"second half) from t = {times[i0]:.6g} on")
    if abs(tail[: len(tail) // 2].mean() - tail[len(tail) // 2:].mean()) > sd:
        rule += ("; warning: the mean of E(t) differs between the last two quarters of the series by more than "
                 "its standard deviation: the run may not be steady yet, or E(t) fluctuates slowly compared with it")
    return i0, rule


# --- accumulation ------------------------------------------------------------------------------
def _quantities(dim: int, nb: int, opts: BinOptions, stress: bool = False) -> dict:
    """Shapes (after the sub-block axis) of the per-sub-block sums."""
    q = {"frames": (), "c": (nb,), "occ": (nb,), "s1": (dim, nb), "s2": (dim, nb), "sxy": (nb,),
         "speed": (), "E": (), "dtime": ()}
    if stress:
        q["d_stress"] = (nb, 3)
    q.update({"d_" + name: () for name in OBSERVABLE_INCREMENTS})
    if opts.fluct == "instant":
        q.update(inst=(dim, nb), instxy=(nb,))
    if opts.average == "literal":
        q.update(m1=(dim, nb), q2=(dim, nb), m1sq=(dim, nb), qxy=(nb,), m1xy=(nb,))
    return q


class Accumulator:
    """Per-sub-block sums of the per-frame bin sums of frames i0 <= i < i1."""

    def __init__(self, run: RunInfo, grid: BinGrid, i0: int, i1: int, opts: BinOptions):
        self.run, self.grid, self.i0, self.opts = run, grid, i0, opts
        self.n_frames = i1 - i0
        self.stress_group = stress_grouping(run, grid)
        shapes = _quantities(run.dim, grid.n_bins, opts, stress=self.stress_group > 0)
        per_block = sum(int(np.prod(s)) for s in shapes.values()) * 8
        cap = max(MIN_BLOCKS, min(MAX_SUBBLOCKS, ACC_BYTES // per_block))
        if opts.block is not None:
            self.base = opts.block
            if math.ceil(self.n_frames / self.base) > cap:
                raise ConfigError(f"--block {opts.block}: {math.ceil(self.n_frames / self.base)} blocks in the "
                                  f"window; at most {cap} fit the memory budget: use --block >= "
                                  f"{math.ceil(self.n_frames / cap)}")
        else:
            self.base = max(1, math.ceil(self.n_frames / cap))
        self.m0 = math.ceil(self.n_frames / self.base)
        self.sums = {k: np.zeros((self.m0,) + s) for k, s in shapes.items()}
        self._last = None  # observables of the previous frame (for increments)

    def add(self, chunk) -> None:
        """Add a chunk of frames (frames.FrameChunk)."""
        dim, nb, opts = self.run.dim, self.grid.n_bins, self.opts
        k = len(chunk.times)
        v = chunk.velocity
        index = self.grid.assign(chunk.position)
        comps = [v[..., a] for a in range(dim)]
        c, sums = per_frame_sums(index, nb, comps + [w * w for w in comps] + [comps[0] * comps[1]])
        s1 = np.stack(sums[:dim], axis=1)  # (k, dim, nb)
        s2 = np.stack(sums[dim:2 * dim], axis=1)
        occupied = c > 0
        safe = np.where(occupied, c, 1.0)[:, None, :]
        inst_mean = s1 / safe  # instantaneous bin mean (0 in an empty bin)
        per_frame = {"frames": np.ones(k), "c": c, "occ": occupied.astype(np.float64), "s1": s1, "s2": s2,
                     "sxy": sums[2 * dim]}
        if opts.fluct == "instant":
            per_frame["inst"] = s1 * inst_mean
            per_frame["instxy"] = s1[:, 0] * inst_mean[:, 1]
        if opts.average == "literal":
            per_frame.update(m1=inst_mean, q2=s2 / safe, m1sq=inst_mean**2, qxy=per_frame["sxy"] / safe[:, 0],
                             m1xy=inst_mean[:, 0] * inst_mean[:, 1])
        # peculiar speed about the instantaneous bin mean, for the measured mean free path
        u = v - np.take_along_axis(inst_mean.transpose(0, 2, 1), index[..., None], axis=1)
        per_frame["speed"] = np.sqrt(np.einsum("knd,knd->kn", u, u)).sum(axis=1)
        obs = chunk.observables
        ke = obs.get("kinetic_energy")
        per_frame["E"] = 2.0 * ke / (dim * self.run.n) if ke is not None else np.full(k, np.nan)
        for name in ("time",) + OBSERVABLE_INCREMENTS:
            series = chunk.times if name == "time" else obs.get(name)
            key = "dtime" if name == "time" else "d_" + name
            if series is None:
                per_frame[key] = np.full(k, np.nan)
                continue
            series = np.asarray(series, dtype=np.float64)
            prev = self._last.get(name, series[0]) if self._last is not None else series[0]
            per_frame[key] = np.diff(series, prepend=prev)  # frame i0 adds nothing
        if self.stress_group:
            series = np.asarray(obs[STRESS], dtype=np.float64)  # (k, stress_bins, 3), cumulative
            series = series.reshape(k, nb, self.stress_group, 3).sum(axis=2)
            prev = self._last[STRESS] if self._last is not None else series[0]
            per_frame["d_stress"] = np.diff(series, axis=0, prepend=prev[None])
            obs = {**obs, STRESS: series}
        increments = OBSERVABLE_INCREMENTS + ((STRESS,) if self.stress_group else ())
        self._last = {"time": chunk.times[-1], **{n: np.asarray(obs[n])[-1] for n in increments if n in obs}}
        block = (chunk.start - self.i0 + np.arange(k)) // self.base
        keys, first = np.unique(block, return_index=True)
        for name, value in per_frame.items():
            self.sums[name][keys] += np.add.reduceat(value, first, axis=0)


# --- fields ------------------------------------------------------------------------------------
def _fields(s: dict, grid: BinGrid, dim: int, opts: BinOptions) -> dict:
    """Per-bin fields (batch, n_bins) from (batch of) sums."""
    with np.errstate(invalid="ignore", divide="ignore"):
        frames = s["frames"][:, None]
        count = s["c"] / frames
        n = count / grid.volume
        f = {"count": count, "n": n, "nu": n * kinetic.particle_volume(dim)}
        if opts.average == "weighted":
            U = s["s1"] / s["c"][:, None, :]
            if opts.fluct == "mean":
                Taa = s["s2"] / s["c"][:, None, :] - U**2
                Txy = s["sxy"] / s["c"] - U[:, 0] * U[:, 1]
            else:
                Taa = (s["s2"] - s["inst"]) / s["c"][:, None, :]
                Txy = (s["sxy"] - s["instxy"]) / s["c"]
        else:
            occ = s["occ"][:, None, :]
            U = s["m1"] / occ
            Taa = s["q2"] / occ - (U**2 if opts.fluct == "mean" else s["m1sq"] / occ)
            Txy = (s["qxy"] - (U[:, 0] * U[:, 1] * s["occ"] if opts.fluct == "mean" else s["m1xy"])) / s["occ"]
        for a in range(dim):
            f["U" + AXIS_NAMES[a]] = U[:, a]
        f["T"] = Taa.mean(axis=1)
        for a in range(dim):
            f["T" + 2 * AXIS_NAMES[a]] = Taa[:, a]
        f["Txy"] = Txy  # <c_x c_y> about the same mean as the diagonal; the kinetic shear stress is n Txy
        if "d_stress" in s:
            coll = s["d_stress"] / (s["dtime"][:, None, None] * grid.volume)  # (batch, nb, 3): xx, xy, yy
            f["Pxy_coll"] = coll[..., 1]
            f["Pxy"] = n * f["Txy"] + coll[..., 1]
            f["Pxx"] = n * Taa[:, 0] + coll[..., 0]
            f["Pyy"] = n * Taa[:, 1] + coll[..., 2]
            f["N1"] = f["Pxx"] - f["Pyy"]  # first normal-stress difference (its own jackknife: the two correlate)
        f["empty_frac"] = 1.0 - s["occ"] / frames
    return f


STRESS_FIELDS = ("Pxy_coll", "Pxy", "Pxx", "Pyy", "N1")


def field_names(dim: int, stress: bool = False) -> list:
    """Columns of fields.csv that carry an error, in order (the stress tensor when the run summed it)."""
    comps = AXIS_NAMES[:dim]
    names = ["count", "n", "nu"] + ["U" + a for a in comps] + ["T"] + ["T" + 2 * a for a in comps] + ["Txy"]
    return names + list(STRESS_FIELDS) if stress else names


def _running_mean(x: np.ndarray, n: int, axes: tuple) -> np.ndarray:
    """Forward running mean over n consecutive entries along each of `axes` (eqs. 3.4, 4.7, with n
    terms: the thesis' sum from j = i to i + n has n + 1); length - n + 1 entries remain per axis."""
    for axis in axes:
        x = np.lib.stride_tricks.sliding_window_view(x, n, axis=axis).mean(axis=-1)
    return x


def _profile(fields: dict, coords: dict, grid: BinGrid, smooth: int):
    """The profile as written: fields (batch, rows) and coordinates (rows,), smoothed if asked."""
    if smooth == 1:
        return fields, coords, grid.shape
    shape = grid.shape
    axes = tuple(range(1, 1 + len(shape)))
    out = {k: _running_mean(v.reshape((v.shape[0],) + shape), smooth, axes) for k, v in fields.items()}
    new_shape = next(iter(out.values())).shape[1:]
    out = {k: v.reshape(v.shape[0], -1) for k, v in out.items()}
    cs = {k: _running_mean(v.reshape((1,) + shape), smooth, axes).ravel() for k, v in coords.items()}
    return out, cs, new_shape


# --- whole-run quantities ----------------------------------------------------------------------
def _central(x: np.ndarray, axis: int) -> np.ndarray:
    """Value at the centre along an axis: the middle entry, or the mean of the two middle ones."""
    n = x.shape[axis]
    idx = [n // 2] if n % 2 else [n // 2 - 1, n // 2]
    return np.take(x, idx, axis=axis).mean(axis=axis)


def _line(v: np.ndarray, shape: tuple, axis_pos: int) -> np.ndarray:
    """1D profile (batch, n_axis) along binned axis number axis_pos, through the centre of the others."""
    x = v.reshape((v.shape[0],) + shape)
    for other in reversed(range(len(shape))):
        if other != axis_pos:
            x = _central(x, other + 1)
    return x


def _wall(T, U, s, wall_fit: int) -> dict:
    """Wall-bin values and wall gradients of one wall; rows ordered from the wall (distance s) inward.

    Gradients along the inward normal n (distance from the wall): the derivative at the wall bin's
    centre of a least-squares polynomial (quadratic; linear if only 2 bins) over the first wall_fit bins.
    """
    out = {"U_w": U[:, 0], "T_w": T[:, 0]}
    k_fit = min(wall_fit, len(s))
    if k_fit >= 2:
        deg = min(2, k_fit - 1)
        out["dUx_dn"] = stats.slope_at(s[:k_fit], U[:, :k_fit], deg, s[0])
        out["dT_dn"] = stats.slope_at(s[:k_fit], T[:, :k_fit], deg, s[0])
    else:
        out["dUx_dn"] = out["dT_dn"] = np.full(T.shape[0], np.nan)
    return out


NORMALISED_SLIP = ("U_w_over_U0", "dUx_dn_over_U0", "T_w_over_T0", "dT_dn_over_T0")


def _normalised_slip(wall: dict, U_0, T_0) -> dict:
    """The wall values of thesis ch. 4 in centre units: U_w/U_0 (wall-bin over centre velocity), the
    slip gradient d(U/U_0)/dn at the wall bin (dUx_dn / U_0; along the inward normal, so positive for a
    flow faster inside than at the wall), T_w/T_0 and d(T/T_0)/dn. Per batch row, so they get jackknife
    errors."""
    return {"U_w_over_U0": wall["U_w"] / U_0, "dUx_dn_over_U0": wall["dUx_dn"] / U_0,
            "T_w_over_T0": wall["T_w"] / T_0, "dT_dn_over_T0": wall["dT_dn"] / T_0}


def _peak(T, s, centre_dist: float) -> tuple[dict, str]:
    """Temperature maximum between one wall and the centre; rows from the wall (distance s) to the centre.

    The hottest row, refined by the vertex of the parabola through it and its two neighbours when it
    is an interior row; its distance from the centreline y_max. Kind: interior (a bimodal peak), wall
    (hottest at the wall row) or centre (hottest at the centre row: no bimodality on this side).
    """
    n_half = len(s)
    k = np.argmax(np.where(np.isnan(T), -np.inf, T), axis=1)
    rows = np.arange(T.shape[0])
    interior = (k > 0) & (k < n_half - 1)
    s_peak, T_peak = s[k], T[rows, k]
    if n_half >= 3:
        kc = np.clip(k, 1, n_half - 2)
        a, b, c = T[rows, kc - 1], T[rows, kc], T[rows, kc + 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            delta = np.clip(np.nan_to_num((a - c) / (2.0 * (a - 2.0 * b + c))), -0.5, 0.5)
        s_peak = np.where(interior, s[kc] + delta * (s[1] - s[0]), s_peak)
        T_peak = np.where(interior, b - (a - c) * delta / 4.0, T_peak)
    kind = "wall" if k[0] == 0 else ("interior" if interior[0] else "centre")
    return {"T_max": T_peak, "y_max": centre_dist - s_peak}, kind


def _halves(v: np.ndarray, coord: np.ndarray, edge: float) -> dict:
    """The two halves of a 1D profile (batch, n), each ordered from its wall to the centre (the centre
    row belongs to both when n is odd), with the rows' distances from that wall."""
    n = len(coord)
    half = slice(0, n // 2 + n % 2)
    return {"low": (v[:, half], coord[half]), "high": (v[:, ::-1][:, half], edge - coord[::-1][half])}


def _derive(s: dict, raw: dict, coords: dict, prof: dict, pcoords: dict, pshape: tuple, run: RunInfo,
            grid: BinGrid, opts: BinOptions) -> tuple[dict, dict]:
    """Whole-run quantities (name -> (batch,)) and labels (side -> peak kind) from sums and profiles."""
    dim, cfg = run.dim, run.config
    W = float(run.edges[1])
    V = float(np.prod(run.edges))
    out = {}
    with np.errstate(invalid="ignore", divide="ignore"):
        nu_bar = (raw["nu"] * grid.volume).sum(axis=1) / V
        flux = (np.nan_to_num(raw["nu"] * raw["Ux"]) * grid.volume).sum(axis=1) / (V / W)  # int nu U dy
        out["Q"] = flux / (nu_bar * math.sqrt(cfg.g) * W**1.5) if cfg.g > 0 else np.full_like(flux, np.nan)
        out["nu_mean"] = nu_bar
        out["E_mean"] = s["E"] / s["frames"]
        out["T_mean"] = (np.nan_to_num(raw["T"]) * raw["count"]).sum(axis=1) / raw["count"].sum(axis=1)
        # centre of the profile as written (the central bin, or the mean of the 2 or 4 central bins)
        centre = {}
        for name in ("nu", "Ux", "T"):
            x = prof[name].reshape((prof[name].shape[0],) + pshape)
            for axis in reversed(range(len(pshape))):
                x = _central(x, axis + 1)
            centre[name] = x
        out["nu_0"], out["U_0"], out["T_0"] = centre["nu"], centre["Ux"], centre["T"]
        out["lambda_enskog_mean"] = kinetic.mean_free_path_enskog(nu_bar, dim)
        out["lambda_enskog_centre"] = kinetic.mean_free_path_enskog(centre["nu"], dim)
        pairs = s["d_pair_collisions"]
        out["lambda_path"] = s["d_path_length"] / (2.0 * pairs)
        out["lambda_path_with_walls"] = s["d_path_length"] / (2.0 * pairs + s["d_wall_collisions"])
        out["free_time"] = run.n * s["dtime"] / (2.0 * pairs)
        out["mean_peculiar_speed"] = s["speed"] / (run.n * s["frames"])
        out["lambda_peculiar"] = out["mean_peculiar_speed"] * out["free_time"]
        for name in ("lambda_enskog_mean", "lambda_enskog_centre", "lambda_path", "lambda_path_with_walls",
                     "lambda_peculiar"):
            out["Kn" + name[len("lambda"):]] = out[name] / W
    labels = {}
    for pos, axis in enumerate(grid.axes):
        if not run.walls[axis]:
            continue
        name, edge = AXIS_NAMES[axis], float(run.edges[axis])
        # wall values and gradients from the unsmoothed bins (a running mean moves its first row
        # (n-1)/2 bins away from the wall); temperature peaks from the profile as written
        y_raw = _line(coords[name][None], grid.shape, pos)[0]
        y_prof = _line(pcoords[name][None], pshape, pos)[0]
        T_raw = _halves(_line(raw["T"], grid.shape, pos), y_raw, edge)
        U_raw = _halves(_line(raw["Ux"], grid.shape, pos), y_raw, edge)
        T_prof = _halves(_line(prof["T"], pshape, pos), y_prof, edge)
        for side in ("low", "high"):
            key = f"{name}_{side}"
            values = _wall(T_raw[side][0], U_raw[side][0], T_raw[side][1], opts.wall_fit)
            peak, labels[key] = _peak(T_prof[side][0], T_prof[side][1], edge / 2.0)
            values.update(peak)
            with np.errstate(invalid="ignore", divide="ignore"):
                values["T_max_over_T0"] = peak["T_max"] / out["T_0"]
                values["y_max_over_lambda0"] = peak["y_max"] / out["lambda_enskog_centre"]
                values.update(_normalised_slip(values, out["U_0"], out["T_0"]))
            out.update({f"{key}.{k}": v for k, v in values.items()})
        for k in ("U_w", "T_w", "dUx_dn", "dT_dn") + NORMALISED_SLIP:
            out[f"{name}_walls.{k}"] = 0.5 * (out[f"{name}_low.{k}"] + out[f"{name}_high.{k}"])
    return out, labels


# --- the analysis ------------------------------------------------------------------------------
@dataclasses.dataclass
class BinResult:
    """Everything `granpois bin` computes; `write()` puts it into the run directory."""

    run: RunInfo
    grid: BinGrid
    options: BinOptions
    window: dict
    block: dict
    coords: dict  # name -> (rows,)
    fields: dict  # name -> (rows,)
    errors: dict  # name -> (rows,)
    whole: dict  # name -> float
    whole_err: dict  # name -> float
    labels: dict  # wall side -> peak kind
    energy: tuple  # (t, E, in_window) of all frames
    notes: list
    warnings: list


def read_energy(run: RunInfo):
    """(t, E) of every frame, E = 2 kinetic_energy / (dim N) (eqs. 2.28, 2.34); None without the observable."""
    ke = read_observable(run, "kinetic_energy")
    if ke is None:
        return None
    return np.asarray(ke[0], dtype=np.float64), 2.0 * np.asarray(ke[1], dtype=np.float64) / (run.dim * run.n)


def time_window(run: RunInfo, opts: BinOptions, energy) -> tuple[int, int, dict]:
    """Frame range [i0, i1) of the window of `opts` (t_from, t_to; the transient detected from the
    `energy` series (read_energy) without t_from) and its description; ConfigError if it is unusable.
    Shared by bin and vdf."""
    if run.n_frames == 0:
        raise RunDirError(f"{run.path}: the run has no frames yet (nothing to analyse)")
    t_first, t_last = float(run.times[0]), float(run.times[-1])
    avail = f"frames cover t = {t_first:.6g} .. {t_last:.6g}"
    if opts.t_from is not None and opts.t_from > t_last:
        raise ConfigError(f"--from {opts.t_from:g}: after the last frame ({avail})")
    if opts.t_to is not None and opts.t_to < t_first:
        raise ConfigError(f"--to {opts.t_to:g}: before the first frame ({avail})")
    _, i1 = run.window(None, opts.t_to)
    if opts.t_from is not None:
        i0, _ = run.window(opts.t_from, None)
        chosen, rule = "given", f"--from {opts.t_from:g}"
    elif energy is None:
        i0, chosen, rule = 0, "all", "no kinetic_energy observable: window starts at the first frame"
    else:
        t_e, E = energy
        k = min(i1, len(E))
        i0, rule = detect_transient(t_e[:k], E[:k])
        chosen = "auto"
    if i1 - i0 < 2:
        raise ConfigError(f"window t = {opts.t_from if opts.t_from is not None else t_first:g} .. "
                         f"{opts.t_to if opts.t_to is not None else t_last:g} holds {i1 - i0} frame(s); need >= 2 ({avail})")
    window = {"t_from": float(run.times[i0]), "t_to": float(run.times[i1 - 1]), "frames": i1 - i0,
              "first_frame": i0, "chosen": chosen, "rule": rule}
    return i0, i1, window


MEAN_FLOW_BLOCKS_PER_TAU = 20  # batch-means variance bias ~ tau / B


def _mean_flow(sums: dict) -> np.ndarray:
    """Mean stream-wise velocity of all particles per sub-block: the flow's slowest mode, which the
    mass flux Q and the wall slip follow (it relaxes on the viscous time across the channel)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums["s1"][:, 0, :].sum(axis=-1) / sums["c"].sum(axis=-1)


def choose_block(acc: Accumulator, grid: BinGrid, dim: int, opts: BinOptions) -> tuple[int, dict, list]:
    """Sub-blocks per block (m) by the blocking plateau criterion; returns m, a report, warnings.
    Shared by bin and vdf (vdf's moments use the same blocks)."""
    F, base, m0 = acc.n_frames, acc.base, acc.m0
    if opts.block is not None:
        n_blocks = max(1, F // base)
        warn = [] if n_blocks >= MIN_BLOCKS else [f"--block {base}: only {n_blocks} blocks; error bars are unreliable"]
        return 1, {"method": f"given: --block {base}", "levels": []}, warn
    levels = stats.blocking_levels(F, base, MIN_BLOCKS)
    se = {}
    for m in levels:
        f = _fields(leave_one_out(merge_blocks(acc.sums, m, F, base)), grid, dim, opts)
        se[m] = {k: jackknife_se(f[k]) for k in BLOCK_FIELDS}
    report = {"levels_frames": [m * base for m in levels], "choice_by_field": {}}
    choice, warnings, met = 1, [], True
    for name in BLOCK_FIELDS:
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = [float(np.nanmedian((se[m][name] / se[1][name]) ** 2)) if np.any(se[1][name] > 0) else 1.0
                     for m in levels]
        plateau = stats.blocking_plateau(levels, ratio, m0)
        pick = plateau or levels[-1]
        met &= plateau is not None
        report["choice_by_field"][name] = pick * base
        choice = max(choice, pick)
    # The mean flow (Q, the wall slip) decorrelates far slower than a bin's own noise, which the median
    # over bins hides: blocks must also be >= MEAN_FLOW_BLOCKS_PER_TAU integrated times of it.
    tau = stats.integrated_time(_mean_flow(acc.sums))
    need = next((m for m in levels if m >= MEAN_FLOW_BLOCKS_PER_TAU * tau), None)
    report["mean_flow_tau_int_frames"] = float(f"{tau * base:.4g}")
    report["choice_by_field"]["mean flow"] = (need or levels[-1]) * base
    met &= need is not None
    choice = max(choice, need or levels[-1])
    if not met:
        why = "" if need is not None else (
            f" (the mean flow, which Q and the wall slip follow, is correlated over {tau * base:.3g} frames and needs "
            f"blocks of {MEAN_FLOW_BLOCKS_PER_TAU * tau * base:.0f})")
        warnings.append(f"the window ({F} frames) is too short for the blocking criterion{why}: error bars from the "
                        f"longest blocks tried ({levels[-1] * base} frames, {F // (levels[-1] * base)} blocks) may "
                        f"be underestimates; run longer or set --block")
    report["method"] = ("automatic: blocking (Flyvbjerg-Petersen) with the Lee et al. (2011) criterion "
                        "B^3 > 2 N (SE_B/SE_1)^4, median over bins, max over count, Ux, T; and blocks >= "
                        f"{MEAN_FLOW_BLOCKS_PER_TAU} integrated correlation times of the mean flow (Geyer's initial "
                        "positive sequence), which sets the errors of Q and the wall slip")
    return choice, report, warnings


def compute(run_dir, opts: BinOptions = BinOptions()) -> BinResult:
    """Run the bin analysis on a run directory; ConfigError for bad options or window."""
    opts.validate()
    run = run_dir if isinstance(run_dir, RunInfo) else open_run(run_dir)
    grid = requested_grid(run, opts.bins)
    if opts.smooth > min(grid.shape):
        raise ConfigError(f"--smooth {opts.smooth}: more than the {min(grid.shape)} bins along an axis")
    energy = read_energy(run)
    i0, i1, window = time_window(run, opts, energy)
    notes, warnings = [], []
    if "warning" in window["rule"]:
        warnings.append(window["rule"].split("; warning: ")[1])

    acc = Accumulator(run, grid, i0, i1, opts)
    stress = (STRESS,) if acc.stress_group else ()
    for chunk in iter_frames(run, i0, i1, chunk_frames=opts.chunk_frames,
                             observables=("kinetic_energy",) + OBSERVABLE_INCREMENTS + stress):
        acc.add(chunk)
    if np.isnan(acc.sums["d_pair_collisions"]).any():
        notes.append("run.h5 has no pair_collisions/path_length observables: measured mean free paths are nan")

    m, block_report, block_warn = choose_block(acc, grid, run.dim, opts)
    warnings += block_warn
    s = leave_one_out(merge_blocks(acc.sums, m, acc.n_frames, acc.base))
    raw = _fields(s, grid, run.dim, opts)
    coords = grid.coords()
    prof, pcoords, pshape = _profile(raw, coords, grid, opts.smooth)
    whole, labels = _derive(s, raw, coords, prof, pcoords, pshape, run, grid, opts)
    B = m * acc.base
    n_blocks = max(1, acc.n_frames // B)
    frame_dt = float(np.median(np.diff(run.times[i0:i1]))) if i1 - i0 > 1 else float("nan")
    block = {"frames": B, "time": float(f"{B * frame_dt:.12g}"), "n_blocks": n_blocks, **block_report}
    fields = {k: v[0] for k, v in prof.items()}
    errors = {k: jackknife_se(v) for k, v in prof.items()}
    in_window = None
    if energy is not None:
        in_window = (energy[0] >= window["t_from"]) & (energy[0] <= window["t_to"])
    return BinResult(run, grid, opts, window, block, pcoords, fields, errors,
                     {k: float(v[0]) for k, v in whole.items()},
                     {k: float(jackknife_se(v)) for k, v in whole.items()}, labels,
                     (energy[0], energy[1], in_window) if energy is not None else None, notes, warnings)


# --- output ------------------------------------------------------------------------------------
def units(dim: int) -> dict:
    """Unit of every output column (d = m = g = 1)."""
    u = {"y": "d", "z": "d", "count": "particles per frame", "n": f"d^-{dim}", "nu": "1",
         "T": "g d", "empty_frac": "1", "t": "sqrt(d/g)", "E": "g d", "in_window": "1 = inside the window"}
    for a in AXIS_NAMES[:dim]:
        u["U" + a] = "sqrt(g d)"
        u["T" + 2 * a] = "g d"
    u["Txy"] = "g d"
    for name in STRESS_FIELDS:
        u[name] = f"m g d^{1 - dim}"
    return u


def options_line(opts: BinOptions, grid: BinGrid, window: dict) -> str:
    bins = "x".join(map(str, grid.shape)) + (" (" + ",".join(grid.names) + ")" if grid.axes else " (whole box)")
    return (f"t = {window['t_from']:.6g} .. {window['t_to']:.6g} ({window['frames']} frames), bins {bins}, "
            f"fluct {opts.fluct}, average {opts.average}, smooth {opts.smooth}")


OUTPUTS = ("fields.csv", "energy.csv", "summary.toml")


def previous_bin(run_dir: Path) -> str | None:
    """One line describing the outputs of an earlier `bin` in run_dir, or None if there are none."""
    present = [name for name in OUTPUTS if (Path(run_dir) / name).exists()]
    if not present:
        return None
    return output.describe(present, output.previous(Path(run_dir) / "summary.toml", "granpois_bin"))


def _fields_csv(r: BinResult) -> str:
    dim = r.run.dim
    u = units(dim)
    names = list(r.coords)
    stress = "Pxy" in r.fields
    cols = list(names)
    for name in field_names(dim, stress):
        cols += [name, name + "_err"]
    cols.append("empty_frac")
    comments = [f"granpois bin of {r.run.dir}: {options_line(r.options, r.grid, r.window)}; see summary.toml",
                "units: " + ", ".join(f"{c} [{u[c[:-4]]}]" if c.endswith("_err") else f"{c} [{u[c]}]" for c in cols)
                + "; <name>_err = standard error (block jackknife)"]
    rows = []
    for i in range(len(r.coords[names[0]])):
        vals = [r.coords[c][i] for c in names]
        for name in field_names(dim, stress):
            vals += [r.fields[name][i], r.errors[name][i]]
        vals.append(r.fields["empty_frac"][i])
        rows.append(vals)
    return output.csv_text(comments, cols, rows)


def _energy_csv(r: BinResult) -> str:
    u = units(r.run.dim)
    if r.energy is None:
        return output.csv_text(["granpois bin: run.h5 has no kinetic_energy observable"], ["t", "E", "in_window"], ())
    t, E, inw = r.energy
    comments = ["granpois bin: E(t) = sum_i |v_i|^2 / (dim N) per particle (thesis eqs. 2.28, 2.34), from "
                "/observables/kinetic_energy, every frame",
                f"units: t [{u['t']}], E [{u['E']}], in_window [{u['in_window']}]"]
    return output.csv_text(comments, ["t", "E", "in_window"], ([a, b, int(c)] for a, b, c in zip(t, E, inw)))


def write(result: BinResult, command: str, out_dir: Path | None = None) -> list:
    """Write fields.csv, energy.csv and summary.toml into out_dir (default: the run directory),
    replacing an earlier bin's, all three together, so they always come from one invocation; returns
    the paths."""
    texts = {"fields.csv": _fields_csv(result), "energy.csv": _energy_csv(result),
             "summary.toml": summary_toml(result, command)}
    return output.write_all(Path(out_dir) if out_dir is not None else result.run.dir, texts)


def _nest(flat: dict, errs: dict) -> dict:
    out = {}
    for key, value in flat.items():
        parts = key.split(".")
        d = out
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
        d[parts[-1] + "_err"] = errs[key]
    return out


def resolved_command(r: BinResult) -> str:
    """The command that repeats this analysis exactly: window, bins and block length made explicit."""
    o = r.options
    bins = ",".join(map(str, r.grid.counts)) if r.grid.axes else None
    parts = [f"granpois bin {shlex.quote(str(r.run.dir))}", f"--from {r.window['t_from']:.17g}", f"--to {r.window['t_to']:.17g}"]
    if bins:
        parts.append(f"--bins {bins}")
    parts += [f"--fluct {o.fluct}", f"--average {o.average}", f"--smooth {o.smooth}", f"--wall-fit {o.wall_fit}",
              f"--block {r.block['frames']}"]
    return " ".join(parts)


def summary_toml(r: BinResult, command: str) -> str:
    whole = dict(r.whole)
    walls = {k: v for k, v in whole.items() if "." in k}
    scalars = {k: v for k, v in whole.items() if "." not in k}
    kn = {k: scalars.pop(k) for k in list(scalars) if k.startswith(("lambda", "Kn", "free_time", "mean_peculiar"))}
    centre = {k: scalars.pop(k) for k in ("nu_0", "U_0", "T_0")}
    doc = {
        "granpois_bin": output.provenance(command, r.run, OUTPUTS, resolved_command(r)),
        "options": {"bins": list(r.grid.shape), "binned_axes": list(r.grid.names) if r.grid.axes else [],
                    "fluct": r.options.fluct, "average": r.options.average, "smooth": r.options.smooth,
                    "wall_fit": r.options.wall_fit,
                    "block": r.options.block if r.options.block is not None else "auto",
                    "from": r.options.t_from if r.options.t_from is not None else "auto",
                    "to": r.options.t_to if r.options.t_to is not None else "last frame"},
        "window": r.window,
        "bins": {"shape": list(r.grid.shape), "axes": list(r.grid.names),
                 "width": [r.grid.width(a) for a in r.grid.axes] or [r.run.edges[1]],
                 "bin_volume": r.grid.volume, "rows_written": len(next(iter(r.coords.values())))},
        "blocks": r.block,
        "flow": _nest(scalars, r.whole_err),
        "centre": _nest(centre, r.whole_err),
        "mean_free_path": _nest(kn, r.whole_err),
        "walls": {},
        "notes": r.notes, "warnings": r.warnings,
    }
    doc["flow"]["Q_definition"] = "int nu U_x dy / (nu_mean sqrt(g) W^1.5) (eq. 3.3; per unit depth in 3D)"
    doc["mean_free_path"]["definitions"] = {
        "lambda_enskog_mean": "Enskog lambda_0/g(d) at the box's mean volume fraction",
        "lambda_enskog_centre": "Enskog lambda_0/g(d) at the centreline volume fraction nu_0 (lambda_0 of bimodality)",
        "lambda_path": "measured: distance travelled (lab frame, includes the mean flow) / (2 x pair collisions)",
        "lambda_path_with_walls": "measured: distance travelled / (2 x pair + wall collisions)",
        "lambda_peculiar": "measured: mean peculiar speed (about the instantaneous bin mean) x mean free time "
                           "N dt / (2 x pair collisions)",
        "Kn": "lambda / W for each lambda",
    }
    for key, value in _nest(walls, r.whole_err).items():
        if key in r.labels:
            value["peak"] = r.labels[key]
        doc["walls"][key] = value
    return output.toml_text(doc)
