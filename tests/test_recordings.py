"""Importers of the real rig recordings, read in place from ../shared/rig-recordings/."""

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from twin.cli import main
from twin.errors import UserError
from twin.recording import load_recordings, sway_sign

RIG = Path(__file__).resolve().parents[2] / "shared" / "rig-recordings"
pytestmark = pytest.mark.skipif(not RIG.is_dir(), reason=f"rig recordings not found at {RIG}")


def test_closed_loop_transfer_workbook():
    (rec,) = load_recordings(RIG / "smc-transfer-2024-09-01-20-24-51.xlsx")
    assert rec.duration == pytest.approx(110.2, abs=0.2) and np.all(np.diff(rec.t) > 0)
    assert {"trolley_position", "rope_length", "sway_angle", "pwm_trolley"} <= set(rec.channels)
    assert any("trolley_voltage: empty" in r for r in rec.repairs)  # reported, not silent
    x, l = rec.channels["trolley_position"], rec.channels["rope_length"]
    assert 1.05 < x.max() < 1.15 and 0.39 < l.min() < 0.41 and 0.54 < l.max() < 0.56


def test_sway_sign_is_established_from_the_data():
    (rec,) = load_recordings(RIG / "smc-transfer-2024-09-01-20-24-51.xlsx")
    assert sway_sign(rec) == -1.0  # the rig counts the lag behind an accelerating trolley as +
    steps = load_recordings(RIG / "trolley-step-pwm700-2024-06-08.xlsx")
    assert [sway_sign(r) for r in steps] == [-1.0, -1.0, -1.0]


def test_multi_sheet_workbook_and_impossible_values():
    trials = load_recordings(RIG / "trolley-step-pwm700-2024-06-08.xlsx")
    assert [r.sheet for r in trials] == ["Sheet1", "Sheet1_1", "Sheet1_2"]
    hoist = load_recordings(RIG / "hoist-extend-step-pwm250-2024-06-08.xlsx", sheet="Sheet1")[0]
    assert any("rope_length: 35 impossible" in r for r in hoist.repairs)
    assert hoist.channels["rope_length"].min() >= 0.2
    fault = [r for r in hoist.repairs if "sensor fault" in r]
    assert len(fault) == 2 and "4.71-5.64 s" in fault[0]  # 0.16 rad steps every 10 ms
    assert np.abs(np.diff(hoist.channels["sway_angle"])).max() < 0.1
    for r in trials:  # healthy trials are left alone
        assert not any("sensor fault" in x for x in r.repairs)
    with pytest.raises(UserError, match="no sheet 'Trial9'"):
        load_recordings(RIG / "hoist-extend-step-pwm250-2024-06-08.xlsx", sheet="Trial9")


def test_plotjuggler_units_and_names_are_repaired_and_reported():
    (rec,) = load_recordings(RIG / "plotjuggler-step-pwm700.csv")
    text = " | ".join(rec.repairs)
    assert "sway_angle: 61% of samples beyond 1.2 rad" in text and "degrees" in text
    assert "hoist_voltage: values to 798 are PWM counts" in text
    assert np.abs(rec.channels["sway_angle"]).max() == pytest.approx(np.radians(6.1), abs=2e-3)
    assert "pwm_trolley" in rec.channels and "hoist_voltage" not in rec.channels


def test_a_column_in_an_unknown_unit_is_refused(tmp_path):
    path = tmp_path / "pj.csv"
    rows = ["__time,/cable_length/data,/sway_angle/data,/trolley_position/data"]
    rows += [f"{0.01 * i:.2f},0.45,{200 * np.sin(i / 5):.3f},0.1" for i in range(60)]
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(UserError, match="sway_angle.*not in the expected unit"):
        load_recordings(path)


def test_synthetic_csv_repairs_are_reported(tmp_path):
    path = tmp_path / "pj.csv"
    rows = ["__time,/cable_length/data,/sway_angle/data,/trolley_position/data"]
    for i in range(50):
        t = 100.0 + 0.01 * i
        rows.append(f"{t:.3f},0.45,{0.01 * np.sin(i / 5):.5f},{0.001 * i:.4f}")
    rows.insert(10, rows[10])  # a duplicate timestamp
    rows.append("100.2,0.45,0.0,0.02")  # a step back in time
    rows.append("100.6,0.01,0.0,0.05")  # an impossible rope length
    rows.append("100.61,0.45,0.0,0.05")
    path.write_text("\n".join(rows) + "\n")
    (rec,) = load_recordings(path)
    text = " | ".join(rec.repairs)
    assert "duplicate timestamp" in text and "backward timestamp" in text
    assert "rope_length: 1 impossible" in text
    assert np.all(np.diff(rec.t) > 0) and rec.channels["rope_length"].min() > 0.4


def test_import_command_writes_our_contract(tmp_path, capsys):
    out = tmp_path / "steps.mcap"
    assert main(["import", str(RIG / "trolley-step-pwm700-2024-06-08.xlsx"), "-o", str(out)]) == 0
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["steps_Sheet1.mcap", "steps_Sheet1_1.mcap", "steps_Sheet1_2.mcap"]
    with open(tmp_path / "steps_Sheet1.mcap", "rb") as f:
        reader = make_reader(f)
        topics = {ch.topic for ch in reader.get_summary().channels.values()}
        first = next(m for _, ch, m in reader.iter_messages() if ch.topic == "/crane/state")
    assert {"/crane/state", "/rig/pwm"} <= topics
    assert b'"theta_x"' in first.data and b'"x_dot"' in first.data
    capsys.readouterr()
    assert main(["import", str(RIG / "trolley-step-pwm700-2024-06-08.xlsx"), "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err


def test_unknown_format_and_missing_file(tmp_path, capsys):
    junk = tmp_path / "rec.parquet"
    junk.write_text("x")
    assert main(["import", str(junk), "-o", str(tmp_path / "o.mcap")]) == 2
    assert "unknown recording format" in capsys.readouterr().err
    assert main(["import", str(tmp_path / "none.xlsx"), "-o", str(tmp_path / "o.mcap")]) == 2
    assert "no such recording" in capsys.readouterr().err


def test_kinematic_replay_of_the_trolley_steps(tmp_path, capsys):
    import json

    plot = tmp_path / "replay.png"
    assert main(["replay", str(RIG / "trolley-step-pwm700-2024-06-08.xlsx"), "--json",
                 "--plot", str(plot)]) == 0
    reports = json.loads(capsys.readouterr().out)
    assert len(reports) == 3 and plot.stat().st_size > 20_000
    for r in reports:
        assert r["mode"] == "kinematic" and r["segments"]
        ch = r["channels"]
        assert set(ch) == {"trolley_position", "rope_length", "sway_angle"}
        assert ch["trolley_position"]["nrmse"] < 0.01  # the servo follows the encoder
        sway = ch["sway_angle"]
        assert sway["corr"] > 0.3  # positive: the sign established from the data holds
        assert abs(sway["period_error"]) < 0.06  # simple-pendulum period, 3-4 % long
        assert "segment_nrmse" in sway


def test_calibration_improves_the_fit_on_data_it_did_not_see(tmp_path, capsys):
    import json

    params = tmp_path / "params.toml"
    steps = RIG / "trolley-step-pwm700-2024-06-08.xlsx"
    assert main(["calibrate", str(steps), "--sheet", "Sheet1", "--stage", "kinematic",
                 "-o", str(params)]) == 0
    text = params.read_text()
    assert "sway_damping" in text and "length_offset" in text
    capsys.readouterr()

    def sway_nrmse(extra):
        assert main(["replay", str(steps), "--sheet", "Sheet1_2", "--json", *extra]) == 0
        return json.loads(capsys.readouterr().out)["channels"]["sway_angle"]["nrmse"]

    before, after = sway_nrmse([]), sway_nrmse(["--params", str(params)])
    assert after < 0.85 * before  # measured: 0.94 -> 0.64 (fit on two sheets)
    assert main(["calibrate", str(steps), "--sheet", "Sheet1", "-o", str(params)]) == 2  # exists
    wrong = tmp_path / "other.toml"
    wrong.write_text('rig = "paper"\nsway_damping = 0.1\n')
    assert main(["replay", str(steps), "--sheet", "Sheet1_2", "--params", str(wrong)]) == 2
    assert "calibrated for 'paper'" in capsys.readouterr().err
