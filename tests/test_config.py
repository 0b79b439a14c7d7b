"""Config parsing and validation: defaults, ranges, round trips, overrides."""

import math
import re
from pathlib import Path

import pytest

from granpois import config as C
from granpois.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def test_defaults_resolve_every_key():
    cfg = C.from_dict({})
    assert set(cfg.to_dict()) == set(C.KEYS)
    assert cfg.dim == 2 and cfg.beta_w_span == cfg.beta_w


@pytest.mark.parametrize("geometry, dim, walls", [("channel", 2, (False, True)), ("plates", 3, (False, True, False)),
                                                   ("duct", 3, (False, True, True)), ("periodic", 2, (False, False))])
def test_geometry_fixes_dim_and_walls(geometry, dim, walls):
    cfg = C.from_dict({"geometry": geometry})
    assert cfg.dim == dim and cfg.walls == walls and len(cfg.box) == dim


def test_number_of_particles_follows_nu():
    cfg = C.from_dict({"geometry": "plates", "nu": 0.15, "W_d": 60.0, "L_W": 2.0, "D_W": 1.0})
    expected = 0.15 * 120 * 60 * 60 / (math.pi / 6)
    assert cfg.n_particles == round(expected)
    assert abs(cfg.nu_realised - 0.15) < 1e-5


def test_toml_round_trip(tmp_path):
    cfg = C.from_dict({"geometry": "duct", "e_n": 0.8, "beta_w": 0.3, "beta_w_span": -0.2, "D_W": 0.5})
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    assert C.load(path) == cfg
    assert C.load(path).hash() == cfg.hash()


def test_hash_ignores_run_length_but_not_physics():
    cfg = C.from_dict({})
    assert cfg.replace(t_end=1e4, frame_dt=3.0).hash() == cfg.hash()
    assert cfg.replace(e_n=0.5).hash() != cfg.hash()


@pytest.mark.parametrize("raw, key", [
    ({"e_n": 1.5}, "e_n"), ({"e_n": -0.1}, "e_n"), ({"e_w": 2.0}, "e_w"), ({"beta_w": -1.01}, "beta_w"),
    ({"geometry": "plates", "beta_w_span": 1.5}, "beta_w_span"), ({"nu": 0.0}, "nu"), ({"nu": "a lot"}, "nu"),
    ({"geometry": "tube"}, "geometry"), ({"frame_dt": -1.0}, "frame_dt"), ({"checkpoint_dt": 0.0}, "checkpoint_dt"),
    ({"t_c": -1e-9}, "t_c"), ({"g": -1.0}, "g"), ({"seed": 1.5}, "seed"), ({"seed": True}, "seed"),
    ({"W_d": 0.9}, "W_d"), ({"W_d": 4.0, "L_W": 0.5}, "L_W"), ({"geometry": "plates", "W_d": 4.0, "D_W": 0.5}, "D_W"),
    ({"geometry": "channel", "dim": 3}, "dim"), ({"geometry": "periodic", "dim": 4}, "dim"),
    ({"beta_w_span": 0.3}, "beta_w_span"), ({"t_end": 0.0}, "t_end"), ({"cell_size": 0.5}, "cell_size"),
    ({"colour": "red"}, "colour"),
])
def test_bad_values_name_the_key(raw, key):
    with pytest.raises(ConfigError, match=re.escape(key)):
        C.from_dict(raw)


def test_nu_above_lattice_capacity_is_a_config_error():
    from granpois.state import lattice_positions
    import numpy as np

    cfg = C.from_dict({"geometry": "plates", "nu": 0.6, "W_d": 10.0, "L_W": 1.0, "D_W": 1.0})
    with pytest.raises(ConfigError, match=r"nu = 0.6: .*cubic lattice places at most \d+"):
        lattice_positions(cfg, np.random.default_rng(0))


def test_override_parsing():
    assert C.parse_override("e_n=0.8") == ("e_n", 0.8)
    assert C.parse_override("geometry=duct") == ("geometry", "duct")
    assert C.parse_override('geometry="plates"') == ("geometry", "plates")
    assert C.parse_override("seed = 7") == ("seed", 7)
    with pytest.raises(ConfigError, match="unknown key 'nope'"):
        C.parse_override("nope=1")
    with pytest.raises(ConfigError, match="key=value"):
        C.parse_override("e_n")


def test_load_errors_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        C.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("e_n = = 1")
    with pytest.raises(ConfigError, match="bad.toml: not valid TOML"):
        C.load(bad)
    nested = tmp_path / "nested.toml"
    nested.write_text("[walls]\nbeta = 1\n")
    with pytest.raises(ConfigError, match=r"table \[walls\]"):
        C.load(nested)


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.toml")), ids=lambda p: p.name)
def test_shipped_configs_are_valid(path):
    if "[sweep]" in path.read_text():  # a sweep config: `granpois sweep` reads it, `run` refuses it
        from granpois import sweep

        with pytest.raises(ConfigError, match=f"this is a sweep config: granpois sweep {path}"):
            C.load(path)
        assert all(point.config.n_particles >= 1 for point in sweep.read(path).points)
        return
    cfg = C.load(path)
    assert cfg.n_particles >= 1


def test_config_reference_documents_every_key():
    reference = (ROOT / "docs" / "config.md").read_text()
    for key in C.KEYS:
        assert f"| `{key}` |" in reference, key
