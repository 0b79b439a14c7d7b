"""The output files of `granpois vdf`: vdf_<bin>.csv per chosen bin, vdf_moments.csv, vdf_tails.csv and
vdf_summary.toml (written through analysis.output)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from .. import output
from .bins import NAMES_GRID, NAMES_LINE, index_label, named_bins
from .moments import gaussian_reference
from .peaks import PEAK_RANGE
from .run import VdfResult
from .tails import MIN_FIT_POINTS

OUTPUT_FIXED = ("vdf_moments.csv", "vdf_tails.csv", "vdf_summary.toml")


def bin_files(result: VdfResult) -> dict:
    """File name -> slot of every chosen bin whose distribution was estimated."""
    return {f"vdf_{c['label']}.csv": slot for slot, c in enumerate(result.chosen) if "not_estimated" not in c}


def outputs(result: VdfResult) -> list:
    return list(bin_files(result)) + list(OUTPUT_FIXED)


def window_line(r: VdfResult) -> str:
    w, g = r.window, r.grid
    shape = " x ".join(f"{n} along {a}" for n, a in zip(g.shape, g.names)) if g.axes else "1 (the whole box)"
    return (f"t = {w['t_from']:.6g} .. {w['t_to']:.6g} ({w['frames']} frames), bins {shape}, fluct {r.options.fluct}")


def _bin_csv(r: VdfResult, slot: int) -> str:
    c = r.chosen[slot]
    comps = r.components
    coords = r.grid.coords()
    at = ", ".join(f"{a} = {coords[a][c['flat']]:.6g}" for a in coords)
    P, P_err, P_block = r.P(slot)
    sig = ", ".join(f"sigma_{a} = {r.sigma_used[i, c['flat']]:.6g}" for i, a in enumerate(comps))
    names = f" ({', '.join(c['names'])})" if c["names"] else ""
    comments = [f"granpois vdf of {r.run.dir}: bin {c['index']}{names} at {at}; {window_line(r)}; "
                f"{int(r.samples[c['flat']])} samples; {sig}; P normalised to unit area over c in "
                f"[{r.edges[0]:g}, {r.edges[-1]:g}]; see vdf_summary.toml",
                "units: c [1] = u_i / sigma_i (histogram bin centre, width "
                f"{r.width:g}); P_<i> [1] density of c_i = n_<i> / (N_in width); P_<i>_err [1] Poisson "
                "sqrt(n_<i>)/(N_in width); P_<i>_err_block [1] block jackknife (includes the samples' time "
                f"correlation; {r.block['histogram_groups']} groups); n_<i> [samples]; gauss [1] the unit Gaussian "
                "averaged over the bin"]
    cols = ["c"]
    for a in comps:
        cols += [f"P_{a}", f"P_{a}_err", f"P_{a}_err_block", f"n_{a}"]
    cols.append("gauss")
    centres = 0.5 * (r.edges[1:] + r.edges[:-1])
    table = [centres]
    for a in range(len(comps)):
        table += [P[a], P_err[a], P_block[a], r.hist[0, slot, a]]
    table.append(gaussian_reference(r.edges))
    return output.csv_text(comments, cols, ([col[k] for col in table] for k in range(len(centres))))


def _moments_csv(r: VdfResult) -> str:
    coords = r.grid.coords()
    names = list(coords)
    cols = ["bin"] + names + ["component", "samples", "n_eff"]
    for k in ("sigma", "skewness", "kurtosis"):
        cols += [k, k + "_err"]
    comments = [f"granpois vdf of {r.run.dir}: moments of u_i per bin and component (thesis eqs. 3.5-3.6); "
                f"{window_line(r)}; errors from {r.block['n_blocks']} blocks of {r.block['frames']} frames",
                "units: bin [1-based index, as --pick takes it], " + ", ".join(f"{a} [d]" for a in names) +
                ", component [x/y/z], samples [particle-frames], n_eff [effective independent samples], sigma "
                "[sqrt(g d)] = sqrt(sum (u - <u>)^2 / (m - 1)), skewness [1], kurtosis [1] (3 for a Gaussian); "
                "<name>_err = standard error (block jackknife)"]
    rows = []
    for b in range(r.grid.n_bins):
        for a, comp in enumerate(r.components):
            vals = [index_label(r.grid, b)] + [coords[n][b] for n in names] + [comp, int(r.samples[b]), r.n_eff[a, b]]
            for k in ("sigma", "skewness", "kurtosis"):
                vals += [r.moments[k][a, b], r.errors[k][a, b]]
            rows.append(vals)
    return output.csv_text(comments, cols, rows)


TAIL_COLUMNS = ("bin", "index", "component", "side", "method", "status", "alpha", "alpha_err", "gamma", "gamma_err",
                "C", "C_err", "c_from", "c_to", "points", "counts", "chi2_dof", "errors")


def _tails_csv(r: VdfResult) -> str:
    o = r.options
    comments = [f"granpois vdf of {r.run.dir}: tails P(c) = C exp(-gamma |c|^alpha) beyond |c| = {o.threshold:g}, "
                f"left (c < 0) and right separately, by the double-log method and by a direct Poisson fit "
                f"(docs/vdf.md); {window_line(r)}; a tail point needs >= {o.min_count} counts",
                "units: all [1] (c = u/sigma); c_from, c_to = fitted range of |c| (histogram bin edges; the direct "
                "fit also uses the empty bins beyond c_to up to the histogram edge); points = histogram bins up to "
                "c_to; counts = samples in them; chi2_dof = weighted chi^2 per degree of freedom; errors = how the "
                "<name>_err were found (block jackknife over refits, or the fit's own); empty = not fitted or not "
                "estimated (status says why)"]
    return output.csv_text(comments, TAIL_COLUMNS, ([t.get(k) for k in TAIL_COLUMNS] for t in r.tails))


def resolved_command(r: VdfResult) -> str:
    """The command that repeats this analysis exactly: window, grid, bins and blocks made explicit."""
    o = r.options
    parts = [f"granpois vdf {shlex.quote(str(r.run.dir))}", f"--from {r.window['t_from']:.17g}",
             f"--to {r.window['t_to']:.17g}"]
    if r.grid.axes:
        parts.append(f"--bins {','.join(map(str, r.grid.counts))}")
    if o.bins is not None and [t.strip().lower() for t in o.bins] == ["all"]:
        parts.append("--pick all")
    else:
        parts.append("--pick " + ",".join(c["label"] if c["label"] in NAMES_GRID else c["index"] for c in r.chosen))
    parts += [f"--fluct {o.fluct}", f"--block {r.block['frames']}", f"--range {o.c_range:g}", f"--width {o.width:g}",
              f"--threshold {o.threshold:g}", f"--min-count {o.min_count}", f"--peak-smooth {o.peak_smooth:g}",
              f"--peak-sigma {o.peak_sigma:g}"]
    return " ".join(parts)


def summary_toml(r: VdfResult, command: str) -> str:
    o, g = r.options, r.grid
    coords = g.coords()
    named = named_bins(g)
    allowed = NAMES_LINE if len(g.shape) == 1 else NAMES_GRID
    bins = []
    for slot, c in enumerate(r.chosen):
        entry = {"label": c["label"], "index": c["index"], "names": c["names"], "file": f"vdf_{c['label']}.csv",
                 **{a: float(coords[a][c["flat"]]) for a in coords}, "samples": int(r.samples[c["flat"]]),
                 "sigma": [float(s) for s in r.sigma_used[:, c["flat"]]],
                 "outside_range": [int(x) for x in r.outside[slot]]}
        if "not_estimated" in c:  # no distribution file; the reason instead
            entry = {**{k: v for k, v in entry.items() if k not in ("file", "outside_range")},
                     "estimated": False, "not_estimated": c["not_estimated"]}
        bins.append(entry)
    doc = {
        "granpois_vdf": output.provenance(command, r.run, outputs(r), resolved_command(r)),
        "options": {"bins": list(o.bins) if o.bins is not None else "default",
                    "nbins": list(g.counts) if o.nbins is not None else "auto", "fluct": o.fluct,
                    "block": o.block if o.block is not None else "auto",
                    "from": o.t_from if o.t_from is not None else "auto",
                    "to": o.t_to if o.t_to is not None else "last frame", "range": o.c_range, "width": o.width,
                    "threshold": o.threshold, "min_count": o.min_count, "peak_smooth": o.peak_smooth,
                    "peak_sigma": o.peak_sigma},
        "window": r.window,
        "grid": {"shape": list(g.shape), "axes": list(g.names), "width": [g.width(a) for a in g.axes] or [r.run.edges[1]],
                 "bin_volume": g.volume, "named": {n: index_label(g, named[n]) for n in allowed}},
        "bins": bins,
        "blocks": r.block,
        "histogram": {"edges": [float(r.edges[0]), float(r.edges[-1])], "width": float(f"{r.width:.12g}"),
                      "n_bins": len(r.edges) - 1, "variable": "c = u_i / sigma_i, sigma_i of the bin over the window",
                      "normalisation": "P = n / (N_in width): unit area over the histogram range (N_in samples in it)",
                      "errors": "P_err: Poisson sqrt(n) / (N_in width); P_err_block: block jackknife over the "
                                "histogram groups (includes the time correlation of the samples)",
                      "gauss": "unit Gaussian averaged over each histogram bin"},
        "moments": {"definitions": "sigma^2 = sum (u-<u>)^2/(m-1); skewness = sum (u-<u>)^3/((m-1) sigma^3); "
                                   "kurtosis = sum (u-<u>)^4/((m-1) sigma^4) (eqs. 3.5-3.6), m samples of the bin",
                    "errors": "delete-one-block jackknife over the blocks above",
                    "n_eff": "samples / max(1, (jackknife SE / independent-sample SE of sigma^2)^2)"},
        "tails": {"threshold": o.threshold, "min_count": o.min_count, "min_points": MIN_FIT_POINTS,
                  "model": "P(c) = C exp(-gamma |c|^alpha), left (c < -threshold) and right (c > threshold) separately",
                  "double_log": "line ln(-ln(P/C)) = ln gamma + alpha ln|c| through the tail's histogram bins (merged "
                                "further out to >= min_count counts per point, each placed where the curve equals its "
                                "average), Poisson-weighted; C chosen to make it straightest",
                  "direct": "Poisson maximum likelihood of the counts of every bin from the threshold to the histogram "
                            "edge, model integrated over each bin",
                  "errors": "block jackknife: both fits repeated with each histogram group left out",
                  "results": "vdf_tails.csv"},
        "peaks": {"rule": f"local maxima of P smoothed by a Gaussian of s.d. {o.peak_smooth:g} in |c| <= {PEAK_RANGE:g}; "
                          f"bimodal if the dip between the highest and another maximum is >= {o.peak_sigma:g} standard "
                          "errors (block jackknife) below the lower of the two; positions c and heights H: vertex of "
                          "a weighted parabola through the raw histogram near each; separation = c2 - c1; u = c sigma",
                  **{label: comps for label, comps in r.peaks.items()}},
        "notes": r.notes, "warnings": r.warnings,
    }
    return output.toml_text(doc)


def previous_vdf(run_dir: Path):
    """The outputs of an earlier vdf in run_dir and a line describing them; ([], None) if there are none."""
    path = Path(run_dir) / "vdf_summary.toml"
    if not path.exists():
        return [], None
    old = output.previous(path, "granpois_vdf")
    if old is None or not isinstance(old.get("outputs"), list):
        return ["vdf_summary.toml"], "vdf_summary.toml"
    files = [f for f in old["outputs"] if isinstance(f, str) and re.fullmatch(r"vdf_[A-Za-z0-9_.-]+\.(csv|toml)", f)]
    return files, output.describe(files, old)


def write(result: VdfResult, command: str, out_dir: Path | None = None) -> tuple:
    """Write vdf_<bin>.csv per chosen bin, vdf_moments.csv, vdf_tails.csv and vdf_summary.toml into out_dir
    (default: the run directory), removing the files of an earlier vdf there that this one does not write
    (so the directory holds one invocation's outputs); returns (paths written, line describing the replaced
    outputs or None)."""
    r = result
    out = Path(out_dir) if out_dir is not None else r.run.dir
    old, described = previous_vdf(out)
    texts = {name: _bin_csv(r, slot) for name, slot in bin_files(r).items()}
    texts.update({"vdf_moments.csv": _moments_csv(r), "vdf_tails.csv": _tails_csv(r),
                  "vdf_summary.toml": summary_toml(r, command)})
    return output.write_all(out, texts, stale=old), described
