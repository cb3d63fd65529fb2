"""Bad input: one line naming what is wrong, exit code 2, no traceback, nothing clobbered."""

import subprocess
import sys

import pytest

from twin.cli import main


def _fails(capsys, argv, *needles):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("cranetwin: error:") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err
    return err


def _toml(tmp_path, text, name="rig.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_negative_mass(tmp_path, capsys):
    cfg = _toml(tmp_path, "[container]\nmass = -10.0\n")
    _fails(capsys, ["run", "-o", str(tmp_path / "a.mcap"), "--config", cfg], cfg, "container.mass")
    assert not (tmp_path / "a.mcap").exists()


def test_zero_rope_length(tmp_path, capsys):
    cfg = _toml(tmp_path, "rope_length = 0.0\n")
    _fails(capsys, ["run", "-o", str(tmp_path / "a.mcap"), "--config", cfg], "rope_length")


def test_timestep_not_dividing_control_period(tmp_path, capsys):
    cfg = _toml(tmp_path, "[sim]\ntimestep = 0.003\n")
    _fails(capsys, ["run", "-o", str(tmp_path / "a.mcap"), "--config", cfg],
           "sim.control_period", "timestep")


def test_unknown_task_and_controller(tmp_path, capsys):
    _fails(capsys, ["run", "--task", "lift", "-o", str(tmp_path / "a.mcap")], "lift", "transfer")
    _fails(capsys, ["run", "--controller", "mpc", "-o", str(tmp_path / "a.mcap")], "mpc", "pid")
    assert not list(tmp_path.iterdir())


def test_bad_gains_files(tmp_path, capsys):
    nan = _toml(tmp_path, "[position]\nkp = nan\n", "nan.toml")
    _fails(capsys, ["run", "-o", str(tmp_path / "a.mcap"), "--gains", nan], nan, "position.kp",
           "finite")
    typo = _toml(tmp_path, "[position]\nkpp = 3.0\n", "typo.toml")
    _fails(capsys, ["run", "-o", str(tmp_path / "a.mcap"), "--gains", typo], "position.kpp")
    loop = _toml(tmp_path, "[speed]\nkp = 3.0\n", "loop.toml")
    _fails(capsys, ["run", "-o", str(tmp_path / "a.mcap"), "--gains", loop], "speed")
    weight = _toml(tmp_path, "[angle]\nalpha = 1.5\n", "weight.toml")
    _fails(capsys, ["run", "-o", str(tmp_path / "a.mcap"), "--gains", weight], "angle.alpha")
    flat = _toml(tmp_path, "kpp = 3.0\n", "flat.toml")
    _fails(capsys, ["run", "--controller", "sway-pid", "-o", str(tmp_path / "a.mcap"),
                    "--gains", flat], "kpp")


def test_unwritable_and_bad_outputs(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _fails(capsys, ["run", "-o", str(blocker / "run.mcap")], "cannot write")
    _fails(capsys, ["run", "-o", str(tmp_path / "run.txt")], ".mcap")
    _fails(capsys, ["run", "-o", str(tmp_path / "a.mcap"), "--video", str(tmp_path / "a.gif")], ".mp4")


def test_metrics_and_render_of_bad_files(tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    _fails(capsys, ["metrics", str(junk)], str(junk), "not an MCAP")
    _fails(capsys, ["metrics", str(tmp_path / "missing.mcap")], "no such log")
    _fails(capsys, ["render", str(junk), "-o", str(tmp_path / "v.mp4")], "not an MCAP")
    assert not (tmp_path / "v.mp4").exists()


@pytest.mark.parametrize("argv", [["run", "--task", "lift", "-o", "x.mcap"], ["metrics", "nope.mcap"]])
def test_console_exit_code_is_2_without_traceback(tmp_path, argv):
    proc = subprocess.run([sys.executable, "-m", "twin.cli", *argv], cwd=tmp_path,
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
