"""Config validation: every bad value is one clear error naming the field."""

import pytest

from twin import config
from twin.errors import UserError


@pytest.mark.parametrize("toml_text, field", [
    ("[container]\nmass = -1.0\n", "container.mass"),
    ("rope_length = 0.0\n", "rope_length"),
    ("[sim]\ntimestep = 0.003\ncontrol_period = 0.01\n", "control_period"),
    ("[masses]\ntrolley = nan\n", "masses.trolley"),
    ("[damping]\nD_z = 1.0\n", "damping.D_z"),
    ("[limits]\nrope_min = 1.2\nrope_max = 1.0\n", "rope_min"),
])
def test_bad_config_names_file_and_field(tmp_path, toml_text, field):
    path = tmp_path / "rig.toml"
    path.write_text(toml_text)
    with pytest.raises(UserError) as err:
        config.load(path)
    message = str(err.value)
    assert str(path) in message and field in message
    assert "\n" not in message


def test_not_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("this is = = not toml")
    with pytest.raises(UserError, match="not valid TOML"):
        config.load(bad)
    with pytest.raises(UserError, match="no such config file"):
        config.load(tmp_path / "missing.toml")


def test_presets_are_table_3_and_sec_6_1():
    cfg = config.preset("paper")
    assert (cfg.masses.trolley, cfg.container.mass, cfg.sim.g) == (4.2, 10.0, 9.8)
    assert (cfg.rig.length, cfg.rig.depth, cfg.rig.height) == (3.58, 0.54, 1.64)
    assert cfg.container.size == (0.60, 0.24, 0.13)
    assert config.preset("paper-15kg").container.mass == 15.0
    assert cfg.paper_parameters()["M_x"] == 4.2
    with pytest.raises(UserError, match="unknown preset"):
        config.preset("nope")


def test_toml_overrides_merge_over_the_preset(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text("[container]\nmass = 12.5\n[sim]\ncontrol_period = 0.02\n")
    cfg = config.load(path)
    assert cfg.container.mass == 12.5 and cfg.sim.substeps == 20
    assert cfg.masses.trolley == 4.2
