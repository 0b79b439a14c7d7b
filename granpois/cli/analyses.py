"""`granpois bin`, `vdf` and `spectrum RUN_DIR`: the analyses of a run directory and what they print.

bin: mean fields per bin and whole-run quantities; vdf: velocity distributions per bin (docs/VDF.md);
spectrum: density-wave power spectra and pattern labels (docs/SPECTRUM.md). Only click is imported at
the top; numpy, h5py and the analyses load when a command runs, so that `granpois --help` stays
instant. Errors print one line: exit code 2 for bad options or run directories, 1 for other granpois
errors. Registered by granpois.cli.
"""

from __future__ import annotations

from pathlib import Path

import click

from .common import command_line, guarded, run_dir_argument, window_options


def report_window_and_bins(result, command: str, quiet: bool, options: str, errors: str):
    """Print the window, bins, notes and warnings of a binned analysis; returns the `say` it used."""
    say = (lambda text: None) if quiet else (lambda text: click.echo(text, err=True))
    w, b, g = result.window, result.block, result.grid
    say(f"window: t = {w['t_from']:.6g} .. {w['t_to']:.6g} ({w['frames']} frames; {w['chosen']}: {w['rule']})")
    where = " x ".join(f"{n} along {a}" for n, a in zip(g.shape, g.names)) if g.axes else "1 (the whole box)"
    say(f"bins: {where}; {options}; {errors} from {b['n_blocks']} blocks of {b['frames']} frames "
        f"(t = {b['time']:.4g})")
    for text in result.notes:
        say(f"note: {text}")
    for text in result.warnings:
        click.echo(f"granpois {command}: warning: {text}", err=True)
    return say



@click.command("bin")
@run_dir_argument()
@click.option("--bins", metavar="N|NY,NZ", help="Bins across the walls (NY,NZ: a y-z grid in the duct); default: "
              "width between d and 2d (thesis eq. 2.22); periodic: one bin.")
@window_options
@click.option("--average", type=click.Choice(["weighted", "literal"]), default="weighted", show_default=True,
              help="Density-weighted averages over all samples, or time averages of per-frame bin means (eqs. 2.24-2.25).")
@click.option("--smooth", type=int, default=1, show_default=True, metavar="N",
              help="Running average over N bins (eqs. 3.4, 4.7); 1 = none.")
@click.option("--wall-fit", type=int, default=5, show_default=True, metavar="K",
              help="Bins from each wall in the quadratic fit of the wall gradients dU/dy, dT/dy.")
@click.option("--block", type=int, metavar="FRAMES", help="Frames per block for the error bars (default: automatic).")
@click.option("--quiet", "-q", is_flag=True, help="Print only warnings and errors.")
@click.option("--plot", "plot", is_flag=True, help="Also draw fields.png and energy.png (needs granpois[plot]).")
def bin_(run_dir, bins, t_from, t_to, fluct, average, smooth, wall_fit, block, quiet, plot):
    """Mean fields per bin, flow rate, Knudsen number, slip and wall temperature, with error bars.

    Writes fields.csv, energy.csv and summary.toml into RUN_DIR (replacing those of an earlier bin).
    """
    command = command_line(click.get_current_context())

    def action():
        from ..analysis import profiles
        from ..analysis.binning import parse_counts

        if plot:  # a missing matplotlib is reported before any work is done
            from ..plots import require_matplotlib

            require_matplotlib()
        opts = profiles.BinOptions(bins=parse_counts(bins, "--bins"), t_from=t_from, t_to=t_to, fluct=fluct,
                                   average=average, smooth=smooth, wall_fit=wall_fit, block=block)
        result = profiles.compute(run_dir, opts)
        say = report_window_and_bins(result, "bin", quiet, f"fluct {fluct}, average {average}, smooth {smooth}",
                                     "error bars")
        previous = profiles.previous_bin(run_dir)
        paths = profiles.write(result, command)
        if previous:
            click.echo(f"granpois bin: replaced {previous}", err=True)
        v, e = result.whole, result.whole_err
        pm = lambda k: f"{v[k]:.4g} +- {e[k]:.2g}"  # noqa: E731
        say(f"Q = {pm('Q')}; Kn = {v['Kn_enskog_mean']:.4g} (Enskog, mean nu), {pm('Kn_enskog_centre')} (Enskog, "
            f"centre nu), {pm('Kn_peculiar')} (measured: peculiar speed x free time)")
        for side in [k.split(".")[0] for k in v if k.endswith("_walls.U_w")]:
            say(f"walls {side[0]}: U_w = {pm(side + '.U_w')}, T_w = {pm(side + '.T_w')}, dU/dn = "
                f"{pm(side + '.dUx_dn')}, dT/dn = {pm(side + '.dT_dn')}")
        click.echo(f"wrote {', '.join(p.name for p in paths)} in {run_dir}")
        if plot:
            from ..plots import plot_bin

            for png in plot_bin(run_dir):
                click.echo(f"wrote {png}")

    guarded(action)


@click.command("vdf")
@run_dir_argument()
@click.option("--bins", metavar="LIST|all", help="Bins to write distributions for: names (wall, intermediate, "
              "centre; in the duct also corner, wall-centre) and 1-based indices (I, or IY:IZ in the duct), "
              "comma-separated, or all. Default: wall, intermediate, centre (duct: + corner, wall-centre). "
              "Moments are written for every bin.")
@click.option("--nbins", metavar="N|NY,NZ", help="The bin grid, as `granpois bin --bins`: bins across the walls "
              "(NY,NZ: a y-z grid in the duct); default: width between d and 2d (thesis eq. 2.22).")
@window_options
@click.option("--block", type=int, metavar="FRAMES", help="Frames per block for the error bars (default: "
              "automatic, as bin).")
@click.option("--range", "c_range", type=float, default=10.0, show_default=True, metavar="C",
              help="Histogram of c = u/sigma over [-C, C].")
@click.option("--width", type=float, default=0.1, show_default=True, metavar="DC", help="Histogram bin width in c.")
@click.option("--threshold", type=float, default=1.0, show_default=True, metavar="C0",
              help="Tails are |c| > C0 (thesis: 1), fitted left and right separately.")
@click.option("--min-count", type=int, default=10, show_default=True, metavar="K",
              help="Counts per tail point (far-tail bins are merged to reach it); a tail needs 4 bins with K "
              "counts next to the threshold, or it is not fitted.")
@click.option("--peak-smooth", type=float, default=0.1, show_default=True, metavar="H",
              help="S.d. (in c) of the Gaussian kernel that smooths P before looking for peaks; 0 = none.")
@click.option("--peak-sigma", type=float, default=5.0, show_default=True, metavar="S",
              help="Bimodal if the dip between two peaks is at least S standard errors deep.")
@click.option("--quiet", "-q", is_flag=True, help="Print only warnings and errors.")
@click.option("--plot", is_flag=True, help="Also draw vdf_<bin>.png and vdf_moments.png (needs granpois[plot]).")
def vdf(run_dir, bins, nbins, t_from, t_to, fluct, block, c_range, width, threshold, min_count, peak_smooth,
        peak_sigma, quiet, plot):
    """Velocity distributions P(u_i/sigma_i) per bin, kurtosis and skewness, stretched-exponential tails
    and bimodality of P(u_y), with error bars (thesis §3.3, §5.2).

    Writes vdf_<bin>.csv per chosen bin, vdf_moments.csv, vdf_tails.csv and vdf_summary.toml into
    RUN_DIR (replacing those of an earlier vdf).
    """
    command = command_line(click.get_current_context())

    def action():
        if plot:  # before any work: a missing matplotlib must not leave half-rewritten tables
            from ..plots import require_matplotlib

            require_matplotlib()
        from ..analysis import vdf as analysis
        from ..analysis.binning import parse_counts
        from ..errors import ConfigError

        counts = parse_counts(nbins, "--nbins")
        chosen = tuple(t for t in bins.split(",")) if bins is not None else None
        if chosen is not None and not all(t.strip() for t in chosen):
            raise ConfigError(f"--bins {bins!r}: an empty entry in the list")
        opts = analysis.VdfOptions(bins=chosen, nbins=counts, t_from=t_from, t_to=t_to, fluct=fluct, block=block,
                                   c_range=c_range, width=width, threshold=threshold, min_count=min_count,
                                   peak_smooth=peak_smooth, peak_sigma=peak_sigma)
        r = analysis.compute(run_dir, opts)
        say = report_window_and_bins(r, "vdf", quiet, f"fluct {fluct}", "moment errors")
        for slot, c in enumerate(r.chosen[:12]):
            flat = c["flat"]
            parts = []
            for a, comp in enumerate(r.components):
                fits = {(t["side"]): t for t in r.tails if t["bin"] == c["label"] and t["component"] == comp
                        and t["method"] == "direct"}
                alpha = "/".join(f"{fits[s]['alpha']:.3g}+-{fits[s]['alpha_err']:.2g}" if fits[s]["alpha"] is not None
                                 else "-" for s in ("left", "right"))
                parts.append(f"{comp}: skew {r.moments['skewness'][a, flat]:+.3f}+-{r.errors['skewness'][a, flat]:.2g}"
                             f" kurt {r.moments['kurtosis'][a, flat]:.3f}+-{r.errors['kurtosis'][a, flat]:.2g}"
                             f" alpha(L/R) {alpha}")
            pk = r.peaks[c["label"]].get("y", {})
            bimodal = (f"P(u_y) bimodal, peaks at c = {pk['c'][0]:.3g}, {pk['c'][1]:.3g}" if pk.get("kind") == "bimodal"
                       else "P(u_y) unimodal")
            say(f"{c['label']} (bin {c['index']}, {int(r.samples[flat])} samples): " + "; ".join(parts) + f"; {bimodal}")
        if len(r.chosen) > 12:
            say(f"... and {len(r.chosen) - 12} more bins (see vdf_tails.csv, vdf_summary.toml)")
        paths, previous = analysis.write(r, command)
        if previous:
            click.echo(f"granpois vdf: replaced {previous}", err=True)
        names = [p.name for p in paths]
        shown = ", ".join(names) if len(names) <= 10 else ", ".join(names[:3] + ["..."] + names[-3:])
        click.echo(f"wrote {shown} in {run_dir}")
        if plot:
            from ..plots import plot_vdf

            for png in plot_vdf(run_dir):
                click.echo(f"wrote {png}")

    guarded(action)


@click.command("spectrum")
@run_dir_argument()
@click.option("--from", "t_from", type=float, help="Analyse frames with t >= this time (skip the transient).")
@click.option("--to", "t_to", type=float, help="Analyse frames with t <= this time.")
@click.option("--at", "at", type=float, multiple=True, metavar="T",
              help="Write the density fields and full spectra of the frame nearest T to spectrum.h5 (repeatable).")
@click.option("--grid", "grid", multiple=True, metavar="[PLANE=]N1,N2",
              help="Cells of the density grid along the plane's two axes (xy, xz, yz; repeatable). "
                   "Default: cells of width closest to 1.5 d within [d, 2d] (eq. 2.22).")
@click.option("--slices", "slices", multiple=True, metavar="[PLANE=]N[:I,J,...]",
              help="3D: N slabs across the plane's normal axis and the 1-based slabs analysed, e.g. 30:7,15,22 "
                   "(repeatable per plane). Default: an odd N of width per eq. 2.22, the centre slab and two "
                   "equidistant from it.")
@click.option("--wall-span", type=click.Choice(["centres", "walls"]), default="centres", show_default=True,
              help="Walled axes gridded over [d/2, W-d/2] where centres can be, or wall to wall [0, W].")
@click.option("--top", type=int, default=5, show_default=True, help="Leading modes written per slice and frame.")
@click.option("--peak-fraction", type=float, default=0.2, show_default=True,
              help="Peaks below this fraction of the leading power are secondary (noise), not dominant.")
@click.option("--min-snr", type=float, default=10.0, show_default=True,
              help="A dominant mode's power is at least this many times its shot noise (randomly placed particles).")
@click.option("--plot", "plot", is_flag=True, help="Also draw spectrum_labels.png and the (k1, k2) maps of the --at "
              "frames (else of the last frame) (needs granpois[plot]).")
def spectrum(run_dir, t_from, t_to, at, grid, slices, wall_span, top, peak_fraction, min_snr, plot):
    """Density-wave power spectra of a run: dominant modes per slice and a pattern label per frame.

    Writes spectrum_modes.csv, spectrum_keymodes.csv, spectrum_labels.csv and spectrum_summary.toml
    (and spectrum.h5 with --at) into RUN_DIR. The label is a heuristic reading of the modes.
    """
    command = command_line(click.get_current_context())

    def action():
        from ..analysis.spectrum import HEURISTIC, Options, run_spectrum

        if plot:  # a missing matplotlib is reported before any work is done
            from ..plots import require_matplotlib

            require_matplotlib()
        options = Options(t_from=t_from, t_to=t_to, at=tuple(at), grid=tuple(grid), slices=tuple(slices),
                          wall_span=wall_span, top=top, peak_fraction=peak_fraction, min_snr=min_snr)
        summary = run_spectrum(run_dir, options, command=command)
        info = summary["spectrum"]
        counts = ", ".join(f"{k} {v}" for k, v in summary["label_counts"].items() if v)
        click.echo(f"spectrum: {info['frames']} frames (t = {info['first_time']:.6g} to {info['last_time']:.6g}), "
                   f"{len(summary['slices'])} slice(s); labels: {counts}")
        click.echo(f"note: {HEURISTIC}")
        for name in summary["outputs"].values():
            click.echo(f"wrote {Path(run_dir) / name}")
        click.echo(f"wrote {Path(run_dir) / 'spectrum_summary.toml'}")
        if plot:
            from ..plots import plot_spectrum

            for png in plot_spectrum(run_dir):
                click.echo(f"wrote {png}")

    guarded(action)
