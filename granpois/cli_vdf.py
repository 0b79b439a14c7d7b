"""`granpois vdf RUN_DIR`: velocity distributions per bin, their moments, tails and peaks (docs/VDF.md).

Only click is imported here; numpy, h5py and the analysis load when the command runs, so that
`granpois --help` stays instant. Errors print one line: exit code 2 for bad options or run
directories (ConfigError, RunDirError), 1 for other granpois errors. Registered by granpois.cli.
"""

from __future__ import annotations

from pathlib import Path

import click

from .cli_options import window_options


@click.command("vdf")
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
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
    from .cli import _command_line, report_window_and_bins

    command = _command_line(click.get_current_context(), run_dir)

    def action():
        if plot:  # before any work: a missing matplotlib must not leave half-rewritten tables
            from .plots import require_matplotlib

            require_matplotlib()
        from .analysis import vdf as analysis
        from .analysis.binning import parse_counts
        from .errors import ConfigError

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
            from .plots import plot_vdf

            for png in plot_vdf(run_dir):
                click.echo(f"wrote {png}")

    from .cli import _guarded

    _guarded(action)

