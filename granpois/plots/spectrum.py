"""Density-wave spectra of `granpois spectrum` (docs/spectrum.md): (k1, k2) maps with the dominant modes
marked, next to the density field they come from, and the pattern-label time series.

spectrum_labels.png: the label of every frame (a heuristic reading, see the rule table) and, below,
the significance (folded power / shot noise) of the key modes (0,1), (0,2), (1,0), (1,1), (2,0) of the
reference slice, with the --min-snr line above which a mode can be dominant.

spectrum_<t>_<plane>.png per frame: for each slice of the plane, the number density (top) and the
folded power P(k1, k2) (eq. 5.1, log colour scale, (0,0) removed) with the dominant modes circled.
The frames are those stored in spectrum.h5 (`spectrum --at T`). Without it (or if it is older than
the last `spectrum`: the last frame analysed), or for `plot --at T`, the spectra are recomputed here
from run.h5 with the layout and options spectrum_summary.toml records, by the analysis' own
functions (so the maps are the analysis', not a second implementation).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import LABEL, colorbar, figure, nearest_frames, read_csv, read_toml, time_tag

KMAX = 10  # wave numbers shown per axis


def _options(summary: dict) -> dict:
    from ..analysis import spectrum as sp

    o = summary.get("options", {}) if summary else {}
    return {"grid": tuple(o.get("grid", ())), "slices": tuple(o.get("slices", ())),
            "wall_span": o.get("wall_span", "centres"), "fraction": o.get("peak_fraction", sp.DEFAULT_PEAK_FRACTION),
            "min_snr": o.get("min_snr", sp.DEFAULT_MIN_SNR)}


def _draw_labels(run_dir: Path, summary: dict, out: Path) -> bool:
    from ..analysis import spectrum as sp

    labels = read_csv(run_dir / "spectrum_labels.csv")
    if not labels or len(labels.get("time", ())) == 0:
        return False
    opts = _options(summary)
    with figure(out, "labels") as fig:
        top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(1.0, 1.3))
        order = {name: i for i, name in enumerate(sp.LABELS)}
        y = np.array([order.get(str(v), len(order)) for v in labels["label"]])
        top.plot(labels["time"], y, "o", ms=3, color="k")
        top.set_yticks(range(len(sp.LABELS)), sp.LABELS)
        top.set_ylim(-0.6, len(sp.LABELS) - 0.4)
        top.tick_params(axis="y", which="minor", left=False, right=False)
        top.set_ylabel("pattern label")
        top.set_title("pattern label per frame (heuristic: rule table of docs/spectrum.md)")
        keys_path = run_dir / "spectrum_keymodes.csv"
        if keys_path.exists():
            keys = read_csv(keys_path)
            ref = summary.get("spectrum", {}).get("label_slice") if summary else None
            names = np.unique(keys["slice"]) if "slice" in keys else []
            ref = ref if ref in names else (names[0] if len(names) else None)
            cells = None
            if summary and ref:
                plane = ref.split("@")[0]
                cells = tuple(summary.get("grid", {}).get(plane, {}).get("cells", ())) or None
            sel = keys["slice"] == ref
            mult = sp.multiplicity(cells) if cells else None
            for k, (a, b) in enumerate(sp.KEY_MODES):
                col = f"P_{a}_{b}"
                if col not in keys:
                    continue
                m = mult[a, b] if mult is not None and a < mult.shape[0] and b < mult.shape[1] else 2
                with np.errstate(divide="ignore", invalid="ignore"):
                    snr = keys[col][sel] / (keys["shot_noise"][sel] * m)
                bottom.plot(keys["time"][sel], snr, "-", lw=1.0, color=f"C{k}", label=f"$({a},{b})$")
            bottom.axhline(opts["min_snr"], color="0.4", ls="--", lw=0.9, label=f"min snr {opts['min_snr']:g}")
            bottom.set_yscale("log")
            bottom.set_ylabel(f"significance $P/P_{{\\rm shot}}$ ({ref})")
            bottom.legend(loc="upper left", ncols=3, fontsize=7)
        bottom.set_xlabel(LABEL["t"])
    return True


def _h5_is_current(path: Path, summary: dict) -> bool:
    """spectrum.h5 exists and comes from the same invocation as spectrum_summary.toml (a later `spectrum`
    without --at leaves an older spectrum.h5 in place)."""
    import h5py

    if not path.exists():
        return False
    with h5py.File(path, "r", locking=False) as f:
        command = f.attrs.get("command", "")
    command = command.decode() if isinstance(command, bytes) else str(command)
    return command == summary.get("spectrum", {}).get("command")


def _frames_from_h5(path: Path) -> list:
    """[(time, label, {slice: dict(density, folded, snr, edges1, edges2, axes)})] of spectrum.h5."""
    import h5py

    out = []
    with h5py.File(path, "r", locking=False) as f:
        meta = {}
        for name, g in f["slices"].items():
            axes = [a.decode() if isinstance(a, bytes) else str(a) for a in g.attrs["axes"]]
            meta[name] = {"edges1": g["edges1"][()], "edges2": g["edges2"][()], "axes": axes,
                          "plane": str(g.attrs["plane"]), "lo": float(g.attrs["lo"]), "hi": float(g.attrs["hi"]),
                          "normal": str(g.attrs["normal"])}
        for key in sorted(f["frames"], key=int):
            g = f["frames"][key]
            slices = {}
            for name in g:
                slices[name] = dict(meta[name], density=g[name]["density"][()], folded=g[name]["power_folded"][()],
                                    snr=g[name]["snr_folded"][()])
            out.append((float(g.attrs["time"]), str(g.attrs["label"]), slices))
    return out


def _frames_computed(run_dir: Path, summary: dict, times) -> list:
    """The same as _frames_from_h5 for the frames nearest `times`, recomputed from run.h5."""
    import h5py

    from ..analysis import spectrum as sp
    from ..analysis.frames import open_run, read_at

    run = open_run(run_dir)
    if run.n_frames == 0:
        return []
    o = _options(summary)
    layout = sp.make_layout(run.edges, run.walls, run.geometry, o["grid"], o["slices"], o["wall_span"])
    idx = nearest_frames(run.times, times)
    out = []
    with h5py.File(run.path, "r", locking=False) as f:
        pos = np.asarray(read_at(f["particles/all/position/value"], idx, run.times), dtype=np.float64)
    results = sp.analyse_positions(layout, pos)
    labels = sp.read_labels(layout, results, o["fraction"], o["min_snr"])
    for j, i in enumerate(idx):
        slices = {}
        for plane in layout.planes:
            res = results[plane]
            for k, s in enumerate(layout.slices_of(plane)):
                (a1, a2), (n1, n2) = s.axes, s.cells
                slices[s.name] = {"edges1": np.linspace(*layout.span[a1], n1 + 1),
                                  "edges2": np.linspace(*layout.span[a2], n2 + 1),
                                  "axes": [sp.AXIS_NAMES[a1], sp.AXIS_NAMES[a2]], "plane": plane,
                                  "lo": s.lo, "hi": s.hi, "normal": sp.AXIS_NAMES[s.normal] if s.normal is not None else "",
                                  "density": res.density[j, k], "folded": res.folded[j, k], "snr": res.snr[j, k]}
        out.append((float(run.times[i]), labels[j][0], slices))
    return out


def _draw_frame(run_dir: Path, t: float, label: str, slices: dict, opts: dict, dim: int) -> list:
    from matplotlib.colors import LogNorm

    from ..analysis import spectrum as sp

    paths = []
    planes = sorted({s["plane"] for s in slices.values()}, key=list(sp.PLANE_AXES).index)
    for plane in planes:
        names = [n for n, s in slices.items() if s["plane"] == plane]
        out = run_dir / f"spectrum_{time_tag(t)}_{plane}.png"
        kind = "spectrum2d" if dim == 2 else "spectrum3d"
        with figure(out, kind) as fig:
            axes = fig.subplots(1, 2, squeeze=False) if dim == 2 else fig.subplots(2, len(names), squeeze=False)
            for j, name in enumerate(names):
                s = slices[name]
                a1, a2 = s["axes"]
                dens_ax, map_ax = (axes[0, 0], axes[0, 1]) if dim == 2 else (axes[0, j], axes[1, j])
                nu = s["density"] * (np.pi / 4.0 if dim == 2 else np.pi / 6.0)
                mesh = dens_ax.pcolormesh(s["edges1"], s["edges2"], nu.T, cmap="magma_r")
                dens_ax.set_aspect("equal")
                dens_ax.set_xlabel(LABEL[a1])
                dens_ax.set_ylabel(LABEL[a2])
                where = (f"{name}: ${s['lo']:.3g} \\leq {s['normal']}/d < {s['hi']:.3g}$" if s["normal"]
                         else "the whole $x$-$y$ domain")
                dens_ax.set_title(where)
                colorbar(fig, mesh, dens_ax, r"$\nu$ (cell)")
                folded = np.asarray(s["folded"], dtype=np.float64)
                k1max, k2max = min(folded.shape[0] - 1, KMAX), min(folded.shape[1] - 1, KMAX)
                shown = folded[:k1max + 1, :k2max + 1].copy()
                shown[0, 0] = np.nan
                positive = shown[np.isfinite(shown) & (shown > 0)]
                norm = LogNorm(vmin=positive.min(), vmax=positive.max()) if positive.size else None
                pm = map_ax.pcolormesh(np.arange(k1max + 1), np.arange(k2max + 1),
                                       np.ma.masked_invalid(np.where(shown > 0, shown, np.nan)).T,
                                       shading="nearest", norm=norm, cmap="viridis")
                for a, b in sp.dominant_modes(folded, np.asarray(s["snr"]), opts["fraction"], opts["min_snr"]):
                    if a <= k1max and b <= k2max:
                        map_ax.plot(a, b, "o", ms=11, mfc="none", mec="red", mew=1.4)
                        map_ax.annotate(f"({a},{b})", (a, b), xytext=(6, 6), textcoords="offset points",
                                        color="red", fontsize=7)
                map_ax.set_xlabel(f"$k_{a1}$")
                map_ax.set_ylabel(f"$k_{a2}$")
                map_ax.set_aspect("equal")
                map_ax.tick_params(which="minor", bottom=False, top=False, left=False, right=False)
                unit = "d^{4}" if dim == 2 else "d^{6}"
                colorbar(fig, pm, map_ax, f"folded $P(k_{a1},k_{a2})\\,{unit}$")
            fig.suptitle(f"t = {t:.6g}: {label} (dominant modes circled; label is a heuristic)")
        paths.append(out)
    return paths


def draw(run_dir: Path, at=()) -> list:
    """spectrum_labels.png and the maps; [] if spectrum has not been run (and no `at` times are asked)."""
    run_dir = Path(run_dir)
    summary = read_toml(run_dir / "spectrum_summary.toml")
    paths = []
    if (run_dir / "spectrum_labels.csv").exists():
        out = run_dir / "spectrum_labels.png"
        if _draw_labels(run_dir, summary or {}, out):
            paths.append(out)
    if summary is None:
        return paths
    if at:
        frames = _frames_computed(run_dir, summary, at)
    elif _h5_is_current(run_dir / "spectrum.h5", summary):
        frames = _frames_from_h5(run_dir / "spectrum.h5")
    else:  # the last analysed frame
        frames = _frames_computed(run_dir, summary, [summary.get("spectrum", {}).get("last_time", np.inf)])
    opts = _options(summary or {})
    dim = 3 if any(s["normal"] for _, _, sl in frames for s in sl.values()) else 2
    for t, label, slices in frames:
        paths += _draw_frame(run_dir, t, label, slices, opts, dim)
    return paths
