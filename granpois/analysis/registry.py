"""The analyses of a run directory (bin, vdf, spectrum) by name: their options, and compute-and-write.

One `Analysis` per command: `parse` reads its options from an argument string, a list of words or a
dict (defaults filled in; a bad option is a ConfigError naming it), `run` computes it, writes its
tables and reports what it found through a `Reporter`. The command line (granpois.cli.analyses) and
the sweep point runner (granpois.sweep.point) both go through here, so an option means the same in
`granpois bin RUN_DIR --smooth 3` and in `[sweep.analyses] bin = "--smooth 3"`.

Only click (whose parser reads the options) is imported at the top; numpy, h5py and the analysis
modules load in `run`, so the command line stays instant.
"""

from __future__ import annotations

import dataclasses
import shlex
from pathlib import Path
from typing import Callable

import click

from ..errors import ConfigError


def _quiet(text: str) -> None:
    """A reporter line nobody reads."""


@dataclasses.dataclass(frozen=True)
class Reporter:
    """Where an analysis' lines go: `say` the findings (window, bins, values; dropped by --quiet),
    `warn` warnings and notices (never dropped), `out` the files written."""

    say: Callable[[str], None] = _quiet
    warn: Callable[[str], None] = _quiet
    out: Callable[[str], None] = _quiet


@dataclasses.dataclass(frozen=True)
class Analysis:
    """One analysis: its name, the summary file that marks it done, its options (click parameters, as
    on the command line) and the function that runs it on parsed option values."""

    name: str
    summary: str
    params: tuple
    _run: Callable = dataclasses.field(repr=False)

    def parse(self, args: str | list | tuple | dict = "") -> dict:
        """Option values by parameter name, defaults filled in, from `--smooth 3`-style text or words, or
        from a dict of parameter names (unknown names are errors). Raises ConfigError on bad options."""
        if isinstance(args, dict):
            unknown = sorted(set(args) - {p.name for p in self.params})
            if unknown:
                raise ConfigError(f"granpois {self.name} has no option {unknown[0]!r}; its options: "
                                  + ", ".join(p.name for p in self.params))
            words = []
            for p in self.params:
                if p.name in args:
                    values = args[p.name] if p.multiple else [args[p.name]]
                    for v in values:
                        words += ([p.opts[0]] if v else []) if p.is_flag else [p.opts[0], str(v)]
        else:
            try:
                words = shlex.split(args) if isinstance(args, str) else [str(w) for w in args]
            except ValueError as exc:
                raise ConfigError(f"options {args!r}: {exc}") from None
        command = click.Command(self.name, params=list(self.params), add_help_option=False)
        try:
            with command.make_context(f"granpois {self.name}", list(words)) as ctx:
                return dict(ctx.params)
        except click.ClickException as exc:
            raise ConfigError(f"{exc.format_message()} (options of granpois {self.name}: {shlex.join(words)!r})") from None

    def run(self, run_dir, values: dict, command: str | None = None, report: Reporter = Reporter()) -> list[Path]:
        """Compute the analysis of `run_dir` with option values from `parse` and write its tables into the
        run directory, or into values["out"] (created if missing; the run directory is then only read);
        `command` is recorded in them. Returns the paths written. Raises ConfigError / RunDirError on bad options or run directories, other
        GranpoisErrors when the analysis fails."""
        run_dir = Path(run_dir)
        if command is None:
            command = shlex.join(["granpois", self.name, str(run_dir)])
        if values.get("quiet"):
            report = dataclasses.replace(report, say=_quiet)
        out = Path(values["out"]) if values.get("out") is not None else run_dir
        if values.get("plot") and out != run_dir:
            raise ConfigError(f"--plot with --out {out}: figures are drawn beside the tables of a run directory; "
                              f"draw them there, or leave --out out")
        if values.get("plot"):  # a missing matplotlib is reported before any work is done
            from ..plots import require_matplotlib

            require_matplotlib()
        if out != run_dir:
            try:
                out.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise ConfigError(f"--out {out}: cannot create it ({exc.strerror})") from None
        paths = self._run(run_dir, values, command, report, out)
        if values.get("plot"):
            from .. import plots

            for png in getattr(plots, f"plot_{self.name}")(run_dir, **self._plot_keys(values)):
                report.out(f"wrote {png}")
        return paths

    def _plot_keys(self, values: dict) -> dict:
        return {"at": values["at"]} if self.name == "spectrum" and values.get("at") else {}


def report_window_and_bins(result, command: str, report: Reporter, options: str, errors: str) -> None:
    """The window, bins, notes and warnings of a binned analysis (bin, vdf)."""
    w, b, g = result.window, result.block, result.grid
    report.say(f"window: t = {w['t_from']:.6g} .. {w['t_to']:.6g} ({w['frames']} frames; {w['chosen']}: {w['rule']})")
    where = " x ".join(f"{n} along {a}" for n, a in zip(g.shape, g.names)) if g.axes else "1 (the whole box)"
    report.say(f"bins: {where}; {options}; {errors} from {b['n_blocks']} blocks of {b['frames']} frames "
               f"(t = {b['time']:.4g})")
    for text in result.notes:
        report.say(f"note: {text}")
    for text in result.warnings:
        report.warn(f"granpois {command}: warning: {text}")


# --- bin ---------------------------------------------------------------------------------------------
_WINDOW = (
    click.Option(["--from", "t_from"], type=float, metavar="T0",
                 help="Window start (default: the end of the transient detected from E(t))."),
    click.Option(["--to", "t_to"], type=float, metavar="T1", help="Window end (default: the last frame)."),
    click.Option(["--fluct"], type=click.Choice(["mean", "instant"]), default="mean", show_default=True,
                 help="Fluctuations about the time-averaged bin mean, or the instantaneous one (eq. 2.23)."),
)
_BLOCK = click.Option(["--block"], type=int, metavar="FRAMES",
                      help="Frames per block for the error bars (default: automatic).")
_QUIET = click.Option(["--quiet", "-q"], is_flag=True, help="Print only warnings and errors.")
_OUT = click.Option(["--out"], type=click.Path(file_okay=False, path_type=Path), metavar="DIR",
                    help="Write the tables into DIR (created if missing) instead of RUN_DIR, which is then only "
                         "read (e.g. a read-only run directory).")


def _plot(what: str) -> click.Option:
    return click.Option(["--plot"], is_flag=True, help=f"Also draw {what} (needs granpois[plot]).")


def _run_bin(run_dir: Path, v: dict, command: str, report: Reporter, out: Path) -> list[Path]:
    from . import profiles
    from .binning import parse_counts

    opts = profiles.BinOptions(bins=parse_counts(v["bins"], "--bins"), t_from=v["t_from"], t_to=v["t_to"],
                               fluct=v["fluct"], average=v["average"], smooth=v["smooth"], wall_fit=v["wall_fit"],
                               block=v["block"])
    result = profiles.compute(run_dir, opts)
    report_window_and_bins(result, "bin", report, f"fluct {v['fluct']}, average {v['average']}, smooth {v['smooth']}",
                           "error bars")
    previous = profiles.previous_bin(out)
    paths = profiles.write(result, command, out_dir=out)
    if previous:
        report.warn(f"granpois bin: replaced {previous}")
    val, err = result.whole, result.whole_err
    pm = lambda k: f"{val[k]:.4g} +- {err[k]:.2g}"  # noqa: E731
    report.say(f"Q = {pm('Q')}; Kn = {val['Kn_enskog_mean']:.4g} (Enskog, mean nu), {pm('Kn_enskog_centre')} "
               f"(Enskog, centre nu), {pm('Kn_peculiar')} (measured: peculiar speed x free time)")
    for side in [k.split(".")[0] for k in val if k.endswith("_walls.U_w")]:
        report.say(f"walls {side[0]}: U_w = {pm(side + '.U_w')}, T_w = {pm(side + '.T_w')}, dU/dn = "
                   f"{pm(side + '.dUx_dn')}, dT/dn = {pm(side + '.dT_dn')}")
    report.out(f"wrote {', '.join(p.name for p in paths)} in {out}")
    return paths


BIN = Analysis("bin", "summary.toml", (
    click.Option(["--bins"], metavar="N|NY,NZ", help="Bins across the walls (NY,NZ: a y-z grid in the duct); "
                 "default: width between d and 2d (thesis eq. 2.22); periodic: one bin."),
    *_WINDOW,
    click.Option(["--average"], type=click.Choice(["weighted", "literal"]), default="weighted", show_default=True,
                 help="Density-weighted averages over all samples, or time averages of per-frame bin means "
                      "(eqs. 2.24-2.25)."),
    click.Option(["--smooth"], type=int, default=1, show_default=True, metavar="N",
                 help="Running average over N bins (eqs. 3.4, 4.7); 1 = none."),
    click.Option(["--wall-fit"], type=int, default=5, show_default=True, metavar="K",
                 help="Bins from each wall in the quadratic fit of the wall gradients dU/dy, dT/dy."),
    _BLOCK, _OUT, _QUIET, _plot("fields.png and energy.png"),
), _run_bin)


# --- vdf ---------------------------------------------------------------------------------------------
def _run_vdf(run_dir: Path, v: dict, command: str, report: Reporter, out: Path) -> list[Path]:
    from . import vdf as analysis
    from .binning import parse_counts

    grid, pick = _vdf_spellings(v, report)
    chosen = tuple(t for t in pick.split(",")) if pick is not None else None
    if chosen is not None and not all(t.strip() for t in chosen):
        raise ConfigError(f"--pick {pick!r}: an empty entry in the list")
    opts = analysis.VdfOptions(bins=chosen, nbins=parse_counts(grid, "--bins"), t_from=v["t_from"], t_to=v["t_to"],
                               fluct=v["fluct"], block=v["block"], c_range=v["c_range"], width=v["width"],
                               threshold=v["threshold"], min_count=v["min_count"], peak_smooth=v["peak_smooth"],
                               peak_sigma=v["peak_sigma"])
    r = analysis.compute(run_dir, opts)
    report_window_and_bins(r, "vdf", report, f"fluct {v['fluct']}", "moment errors")
    for c in r.chosen[:12]:
        report.say(_vdf_bin_line(r, c))
    if len(r.chosen) > 12:
        report.say(f"... and {len(r.chosen) - 12} more bins (see vdf_tails.csv, vdf_summary.toml)")
    paths, previous = analysis.write(r, command, out_dir=out)
    if previous:
        report.warn(f"granpois vdf: replaced {previous}")
    names = [p.name for p in paths]
    shown = ", ".join(names) if len(names) <= 10 else ", ".join(names[:3] + ["..."] + names[-3:])
    report.out(f"wrote {shown} in {out}")
    return paths


def _vdf_spellings(v: dict, report: Reporter) -> tuple:
    """(grid, bins to write) from --bins and --pick, and from the spellings before they were renamed
    (--nbins for the grid; --bins with bin names or `all` for the bins to write), with a warning."""
    grid, pick = v["bins"], v["pick"]
    if grid is not None and not all(part.strip().isdigit() for part in grid.split(",")) and pick is None:
        report.warn(f"granpois vdf: warning: --bins {grid}: bins to write are --pick now (--bins is the grid, as in "
                    "granpois bin); read as --pick")
        grid, pick = None, grid
    if v["nbins"] is not None:
        if grid is not None:
            raise ConfigError(f"--nbins {v['nbins']} and --bins {grid}: the grid is --bins (--nbins is its old name); "
                              "give one")
        report.warn("granpois vdf: warning: --nbins is deprecated: the bin grid is --bins, as in granpois bin")
        grid = v["nbins"]
    return grid, pick


def _vdf_bin_line(r, c: dict) -> str:
    """One chosen bin's skewness, kurtosis, tail exponents and modality (or why it is not estimated)."""
    flat, parts = c["flat"], []
    if "not_estimated" in c:
        return f"{c['label']} (bin {c['index']}, {int(r.samples[flat])} samples): not estimated ({c['not_estimated']})"
    for a, comp in enumerate(r.components):
        fits = {t["side"]: t for t in r.tails if t["bin"] == c["label"] and t["component"] == comp
                and t["method"] == "direct"}
        alpha = "/".join(f"{fits[s]['alpha']:.3g}+-{fits[s]['alpha_err']:.2g}" if fits[s]["alpha"] is not None
                         else "-" for s in ("left", "right"))
        parts.append(f"{comp}: skew {r.moments['skewness'][a, flat]:+.3f}+-{r.errors['skewness'][a, flat]:.2g}"
                     f" kurt {r.moments['kurtosis'][a, flat]:.3f}+-{r.errors['kurtosis'][a, flat]:.2g}"
                     f" alpha(L/R) {alpha}")
    pk = r.peaks[c["label"]].get("y", {})
    bimodal = (f"P(u_y) bimodal, peaks at c = {pk['c'][0]:.3g}, {pk['c'][1]:.3g}" if pk.get("kind") == "bimodal"
               else "P(u_y) unimodal")
    return f"{c['label']} (bin {c['index']}, {int(r.samples[flat])} samples): " + "; ".join(parts) + f"; {bimodal}"


VDF = Analysis("vdf", "vdf_summary.toml", (
    click.Option(["--bins"], metavar="N|NY,NZ", help="The bin grid, as in `granpois bin`: bins across the walls "
                 "(NY,NZ: a y-z grid in the duct); default: width between d and 2d (thesis eq. 2.22)."),
    click.Option(["--pick"], metavar="LIST|all", help="Bins to write distributions for: names (wall, "
                 "intermediate, centre; in the duct also corner, wall-centre) and 1-based indices (I, or IY:IZ in "
                 "the duct), comma-separated, or all. Default: wall, intermediate, centre (duct: + corner, "
                 "wall-centre). Moments are written for every bin."),
    click.Option(["--nbins"], metavar="N|NY,NZ", hidden=True, help="Deprecated: the old name of --bins."),
    *_WINDOW,
    _BLOCK,
    click.Option(["--range", "c_range"], type=float, default=10.0, show_default=True, metavar="C",
                 help="Histogram of c = u/sigma over [-C, C]."),
    click.Option(["--width"], type=float, default=0.1, show_default=True, metavar="DC",
                 help="Histogram bin width in c."),
    click.Option(["--threshold"], type=float, default=1.0, show_default=True, metavar="C0",
                 help="Tails are |c| > C0 (thesis: 1), fitted left and right separately."),
    click.Option(["--min-count"], type=int, default=10, show_default=True, metavar="K",
                 help="Counts per tail point (far-tail bins are merged to reach it); a tail needs 4 bins with K "
                      "counts next to the threshold, or it is not fitted."),
    click.Option(["--peak-smooth"], type=float, default=0.1, show_default=True, metavar="H",
                 help="S.d. (in c) of the Gaussian kernel that smooths P before looking for peaks; 0 = none."),
    click.Option(["--peak-sigma"], type=float, default=5.0, show_default=True, metavar="S",
                 help="Bimodal if the dip between two peaks is at least S standard errors deep."),
    _OUT, _QUIET, _plot("vdf_<bin>.png and vdf_moments.png"),
), _run_vdf)


# --- spectrum ----------------------------------------------------------------------------------------
def _run_spectrum(run_dir: Path, v: dict, command: str, report: Reporter, out: Path) -> list[Path]:
    from .spectrum import HEURISTIC, Options, run_spectrum

    t_from = v["t_from"] if v["t_from"] is not None else _steady_start(run_dir, v["t_to"], report)
    options = Options(t_from=t_from, t_to=v["t_to"], at=tuple(v["at"]), grid=tuple(v["grid"]),
                      slices=tuple(v["slices"]), wall_span=v["wall_span"], top=v["top"],
                      peak_fraction=v["peak_fraction"], min_snr=v["min_snr"])
    summary = run_spectrum(run_dir, options, command=command, out_dir=out)
    info = summary["spectrum"]
    tell = _quiet if v["quiet"] else report.out
    counts = ", ".join(f"{k} {n}" for k, n in summary["label_counts"].items() if n)
    tell(f"spectrum: {info['frames']} frames (t = {info['first_time']:.6g} to {info['last_time']:.6g}), "
         f"{len(summary['slices'])} slice(s); labels: {counts}")
    tell(f"note: {HEURISTIC}")
    paths = [out / name for name in summary["outputs"].values()] + [out / "spectrum_summary.toml"]
    for path in paths:
        report.out(f"wrote {path}")
    return paths


def _steady_start(run_dir: Path, t_to: float | None, report: Reporter) -> float | None:
    """The start of the window as bin and vdf choose it without --from (the end of the transient of E(t));
    None (every frame) when the run has fewer than two frames or no kinetic_energy observable."""
    from .frames import open_run
    from .profiles import BinOptions, read_energy, time_window

    run = open_run(run_dir)
    energy = read_energy(run)
    if run.n_frames < 2 or energy is None:
        return None
    try:
        _, _, window = time_window(run, BinOptions(t_to=t_to), energy)
    except ConfigError:  # a window too short to choose in: the analysis reports it
        return None
    report.say(f"window: from t = {window['t_from']:.6g} ({window['chosen']}: {window['rule']})")
    return window["t_from"]


SPECTRUM = Analysis("spectrum", "spectrum_summary.toml", (
    *_WINDOW[:2],  # --from, --to as bin and vdf take them
    click.Option(["--at", "at"], type=float, multiple=True, metavar="T",
                 help="Write the density fields and full spectra of the frame nearest T to spectrum.h5 (repeatable)."),
    click.Option(["--grid", "grid"], multiple=True, metavar="[PLANE=]N1,N2",
                 help="Cells of the density grid along the plane's two axes (xy, xz, yz; repeatable). "
                      "Default: cells of width closest to 1.5 d within [d, 2d] (eq. 2.22)."),
    click.Option(["--slices", "slices"], multiple=True, metavar="[PLANE=]N[:I,J,...]",
                 help="3D: N slabs across the plane's normal axis and the 1-based slabs analysed, e.g. 30:7,15,22 "
                      "(repeatable per plane). Default: an odd N of width per eq. 2.22, the centre slab and two "
                      "equidistant from it."),
    click.Option(["--wall-span"], type=click.Choice(["centres", "walls"]), default="centres", show_default=True,
                 help="Walled axes gridded over [d/2, W-d/2] where centres can be, or wall to wall [0, W]."),
    click.Option(["--top"], type=int, default=5, show_default=True, help="Leading modes written per slice and frame."),
    click.Option(["--peak-fraction"], type=float, default=0.2, show_default=True,
                 help="Peaks below this fraction of the leading power are secondary (noise), not dominant."),
    click.Option(["--min-snr"], type=float, default=10.0, show_default=True,
                 help="A dominant mode's power is at least this many times its shot noise (randomly placed "
                      "particles)."),
    _OUT, _QUIET, _plot("spectrum_labels.png and the (k1, k2) maps of the --at frames (else of the last frame)"),
), _run_spectrum)

ANALYSES = {a.name: a for a in (BIN, SPECTRUM, VDF)}  # the order in which a sweep point runs them


def get(name: str) -> Analysis:
    """The analysis called `name`; ConfigError naming the ones there are otherwise."""
    try:
        return ANALYSES[name]
    except KeyError:
        raise ConfigError(f"no analysis {name!r}; there are: {', '.join(ANALYSES)}") from None
