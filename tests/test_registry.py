"""The analysis registry: options parsed the same from words, text and dicts; bad options are one
ConfigError naming them; a sweep's [sweep.analyses] options are checked when the sweep is read."""

import pytest

from granpois.analysis import registry
from granpois.errors import ConfigError


def test_text_words_and_dict_give_the_same_values():
    text = registry.VDF.parse("--width 0.2 --bins 4 -q --from 3 --pick wall")
    words = registry.VDF.parse(["--width", "0.2", "--bins", "4", "--quiet", "--from", "3", "--pick", "wall"])
    mapping = registry.VDF.parse({"width": 0.2, "bins": "4", "quiet": True, "t_from": 3.0, "pick": "wall"})
    assert text == words == mapping
    assert text["width"] == 0.2 and text["bins"] == "4" and text["t_from"] == 3.0 and text["quiet"] is True
    assert text["c_range"] == 10.0 and text["fluct"] == "mean"  # defaults filled in


def test_multiple_options_collect_every_value():
    values = registry.SPECTRUM.parse("--at 1 --at 2.5 --grid xy=10,4")
    assert values["at"] == (1.0, 2.5) and values["grid"] == ("xy=10,4",)
    assert registry.SPECTRUM.parse({"at": [1.0, 2.5], "grid": ["xy=10,4"]}) == values


@pytest.mark.parametrize("args, message", [
    ("--smoth 3", "No such option '--smoth'"),
    ("--smooth x", "'x' is not a valid integer"),
    ("--fluct sideways", "'sideways' is not one of 'mean', 'instant'"),
    ("--bins '5", "No closing quotation"),
    ({"smoth": 3}, "no option 'smoth'"),
])
def test_bad_options_are_config_errors_naming_them(args, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        registry.BIN.parse(args)


def test_every_analysis_by_name_and_an_unknown_one():
    assert [registry.get(n).name for n in registry.ANALYSES] == ["bin", "spectrum", "vdf"]
    assert registry.get("vdf").summary == "vdf_summary.toml"
    with pytest.raises(ConfigError, match="no analysis 'plot'; there are: bin, spectrum, vdf"):
        registry.get("plot")


def test_a_sweep_with_a_bad_analysis_option_fails_when_read(tmp_path):
    from granpois import sweep

    path = tmp_path / "s.toml"
    path.write_text('geometry = "channel"\nnu = 0.1\nW_d = 10.0\nL_W = 1.0\nt_end = 5.0\n'
                    '[sweep]\ne_n = [0.9]\n[sweep.analyses]\nbin = "--smoth 3"\n')
    with pytest.raises(ConfigError, match=r"\[sweep.analyses\] bin = '--smoth 3': No such option '--smoth'"):
        sweep.read(path)


# --- on a real run: --out, spectrum's window and -q ----------------------------------------------------
CHANNEL = ('geometry = "channel"\nnu = 0.1\nW_d = 10.0\nL_W = 2.0\ne_n = 0.8\nT0 = 20.0\nt_end = 120.0\n'
           'frame_dt = 1.0\n')


@pytest.fixture(scope="module")
def cooling_run(tmp_path_factory):
    """A 2D channel started 20 times hotter than its steady state: E(t) has a transient to detect."""
    from click.testing import CliRunner

    from granpois.cli import main

    tmp = tmp_path_factory.mktemp("registry")
    (tmp / "c.toml").write_text(CHANNEL)
    r = CliRunner().invoke(main, ["run", str(tmp / "c.toml"), "--out", str(tmp / "run"), "-q"])
    assert r.exit_code == 0, r.output
    return tmp / "run"


def snapshot(directory):
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in directory.iterdir()}


@pytest.mark.parametrize("name, args, tables", [
    ("bin", [], {"fields.csv", "energy.csv", "summary.toml"}),
    ("vdf", ["--pick", "centre"], {"vdf_centre.csv", "vdf_moments.csv", "vdf_tails.csv", "vdf_summary.toml"}),
    ("spectrum", [], {"spectrum_modes.csv", "spectrum_keymodes.csv", "spectrum_labels.csv", "spectrum_summary.toml"}),
])
def test_out_writes_the_tables_there_and_leaves_the_run_directory_untouched(cooling_run, tmp_path, name, args, tables):
    """Read-only run directories (as on clusters): --out DIR takes every table; the run directory keeps
    its files, sizes and times. (Tests run as root, whom chmod 0555 does not stop, so the check is that
    nothing in the run directory changes.)"""
    from click.testing import CliRunner

    from granpois.cli import main

    before = snapshot(cooling_run)
    out = tmp_path / "tables" / name
    r = CliRunner().invoke(main, [name, str(cooling_run), "--out", str(out), "-q", *args])
    assert r.exit_code == 0, r.output
    assert snapshot(cooling_run) == before
    assert {p.name for p in out.iterdir()} == tables
    assert f"in {out}" in r.output or f"wrote {out}" in r.output


def test_plot_with_out_is_refused_before_any_work(cooling_run, tmp_path):
    from click.testing import CliRunner

    from granpois.cli import main

    r = CliRunner().invoke(main, ["bin", str(cooling_run), "--out", str(tmp_path / "t"), "--plot"])
    assert r.exit_code == 2 and "--plot with --out" in r.output and not (tmp_path / "t").exists()


def test_spectrum_starts_where_bin_detects_the_end_of_the_transient(cooling_run, tmp_path):
    """Without --from, spectrum's window starts at bin's (the transient of E(t) detected the same way);
    -q leaves out the findings but not the files written."""
    from click.testing import CliRunner

    from granpois.cli import main
    from granpois.config import tomllib

    runner = CliRunner()
    assert runner.invoke(main, ["bin", str(cooling_run), "--out", str(tmp_path / "b"), "-q"]).exit_code == 0
    window = tomllib.loads((tmp_path / "b" / "summary.toml").read_text())["window"]
    assert window["chosen"] == "auto" and window["t_from"] > 0  # the hot start is a transient
    r = runner.invoke(main, ["spectrum", str(cooling_run), "--out", str(tmp_path / "s")])
    assert r.exit_code == 0, r.output
    assert f"window: from t = {window['t_from']:.6g} (auto:" in r.output and "labels:" in r.output
    summary = tomllib.loads((tmp_path / "s" / "spectrum_summary.toml").read_text())
    assert summary["options"]["from"] == window["t_from"] and summary["spectrum"]["frames"] == window["frames"]
    quiet = runner.invoke(main, ["spectrum", str(cooling_run), "--out", str(tmp_path / "q"), "-q"])
    assert quiet.exit_code == 0 and "window:" not in quiet.output and "labels:" not in quiet.output
    assert "wrote " in quiet.output
    given = runner.invoke(main, ["spectrum", str(cooling_run), "--out", str(tmp_path / "g"), "--from", "0"])
    assert given.exit_code == 0 and "window:" not in given.output
    assert tomllib.loads((tmp_path / "g" / "spectrum_summary.toml").read_text())["spectrum"]["frames"] == 121
