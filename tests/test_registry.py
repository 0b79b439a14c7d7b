"""The analysis registry: options parsed the same from words, text and dicts; bad options are one
ConfigError naming them; a sweep's [sweep.analyses] options are checked when the sweep is read."""

import pytest

from granpois.analysis import registry
from granpois.errors import ConfigError


def test_text_words_and_dict_give_the_same_values():
    text = registry.VDF.parse("--width 0.2 --nbins 4 -q --from 3")
    words = registry.VDF.parse(["--width", "0.2", "--nbins", "4", "--quiet", "--from", "3"])
    mapping = registry.VDF.parse({"width": 0.2, "nbins": "4", "quiet": True, "t_from": 3.0})
    assert text == words == mapping
    assert text["width"] == 0.2 and text["nbins"] == "4" and text["t_from"] == 3.0 and text["quiet"] is True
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
