"""Command replay through the drive model, drive calibration and replay logs, on the real rig
recordings read in place from ../shared/rig-recordings/."""

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from twin.calibrate import load_params
from twin.cli import main
from twin.drive import DriveParams, dead_banded, from_rig_parameters, rope_length_from_voltage

RIG = Path(__file__).resolve().parents[2] / "shared" / "rig-recordings"
STEPS = RIG / "trolley-step-pwm700-2024-06-08.xlsx"
needs_rig = pytest.mark.skipif(not RIG.is_dir(), reason=f"rig recordings not found at {RIG}")


def test_dead_band_and_hoist_stiction_are_pure_and_signed():
    assert dead_banded(np.array([-5.0, -2.0, 0.0, 2.9, 4.0]), 3.0).tolist() == [-2, 0, 0, 0, 1]
    t = np.arange(0, 4, 0.01)
    p = DriveParams(rope_speed_per_volt=0.02, hoist_dead_band=3.0, hoist_lag=0.05)
    chatter = np.where(np.arange(len(t)) % 2 == 0, 10.0, -9.0)  # mean 0.5 V < dead band
    length, _ = rope_length_from_voltage(t, chatter, 0.5, p)
    assert abs(length[-1] - 0.5) < 2e-3  # the drum averages the chatter and does not slip
    length, speed = rope_length_from_voltage(t, np.full(len(t), 8.0), 0.5, p)
    assert speed[-1] == pytest.approx(0.1, rel=1e-3) and length[-1] > 0.8


@needs_rig
def test_default_drive_is_the_rig_authors_parameter_file():
    d = from_rig_parameters(RIG / "rig-parameters.json")
    ours = DriveParams()
    for name in ("force_per_volt", "drive_damping", "drive_mass", "rope_speed_per_volt",
                 "hoist_lag", "dead_band"):
        assert getattr(ours, name) == pytest.approx(getattr(d, name), rel=1e-4), name


@needs_rig
def test_command_replay_on_every_recording(tmp_path, capsys):
    """Every file replays in command mode; the step trials' trolley moves the right way."""
    for path in sorted(RIG.glob("*.xlsx")) + sorted(RIG.glob("*.csv")):
        out = tmp_path / f"{path.stem}.mcap"
        assert main(["replay", str(path), "--mode", "command", "--json", "-o", str(out)]) == 0
        reports = json.loads(capsys.readouterr().out)
        reports = reports if isinstance(reports, list) else [reports]
        for r in reports:
            assert r["mode"] == "command" and set(r["channels"]) == {
                "trolley_position", "rope_length", "sway_angle"}
            assert "drive" in r["params"] and "period_error" in r["channels"]["sway_angle"]
    steps = sorted(tmp_path.glob("trolley-step*_Sheet1_2.mcap"))
    assert steps, sorted(p.name for p in tmp_path.iterdir())
    with open(steps[0], "rb") as f:
        reader = make_reader(f)
        twin_x = [json.loads(m.data)["x"] for _, ch, m in reader.iter_messages()
                  if ch.topic == "/crane/state"]
    assert twin_x[-1] > twin_x[0] + 0.1  # the recorded PWM pushes the twin forward


@needs_rig
def test_drive_calibration_improves_command_replay_on_unseen_trials(tmp_path, capsys):
    params = tmp_path / "params.toml"
    assert main(["calibrate", f"{STEPS}[Sheet1]", "--stage", "drive", "--max-evaluations", "12",
                 "-o", str(params)]) == 0
    drive = load_params(params, "lab-gantry-2d").drive
    assert drive.force_per_volt < DriveParams().force_per_volt  # fitted, not the defaults
    capsys.readouterr()

    def trolley_nrmse(extra):
        assert main(["replay", str(STEPS), "--sheet", "Sheet1_2", "--mode", "command",
                     "--json", *extra]) == 0
        return json.loads(capsys.readouterr().out)["channels"]["trolley_position"]["nrmse"]

    before, after = trolley_nrmse([]), trolley_nrmse(["--params", str(params)])
    assert after < 0.5 * before  # measured with 12 evaluations: 0.75 -> 0.2x


@needs_rig
def test_imported_mcap_keeps_the_commands_for_command_replay(tmp_path, capsys):
    out = tmp_path / "step.mcap"
    assert main(["import", str(STEPS), "--sheet", "Sheet1", "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["replay", str(out), "--mode", "command", "--json"]) == 0
    from_mcap = json.loads(capsys.readouterr().out)
    assert main(["replay", str(STEPS), "--sheet", "Sheet1", "--mode", "command", "--json"]) == 0
    from_xlsx = json.loads(capsys.readouterr().out)
    for ch in ("trolley_position", "sway_angle"):
        assert from_mcap["channels"][ch]["nrmse"] == pytest.approx(
            from_xlsx["channels"][ch]["nrmse"], rel=0.05)


def test_bad_params_file_is_one_line(tmp_path, capsys):
    bad = tmp_path / "p.toml"
    bad.write_text('rig = "lab-gantry-2d"\n[drive]\nforce_per_vol = 1.0\n')
    assert main(["replay", str(bad.with_name("none.xlsx")), "--params", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "drive.force_per_vol' is unknown" in err and "\n" not in err


@needs_rig
def test_a_rig_that_cannot_reach_the_recording_is_refused(capsys):
    assert main(["replay", str(STEPS), "--sheet", "Sheet1", "--rig", "paper"]) == 2
    err = capsys.readouterr().err.strip()
    assert "[Sheet1]: column 'trolley_position'" in err and "rig 'paper' travel" in err
    assert "\n" not in err
