"""Metric definitions (docs/metrics.md) on signals whose answers are known."""

import math

import numpy as np
import pytest

from controllers.trajectory import Trapezoid, min_transfer_time
from twin.metrics import settling_time, transfer_metrics
from twin.cli import main


def test_settling_time_of_a_first_order_step():
    t = np.linspace(0, 10, 10001)
    y = 1 - np.exp(-t)  # enters a 2 % band at ln(50)
    assert settling_time(t, y - 1, 0.02) == pytest.approx(math.log(50), abs=2e-3)
    assert settling_time(t, y - 1, 2.0) == 0.0
    assert settling_time(t, np.where(t > 9.99, 1.0, 0.0), 0.5) is None  # leaves at the end


def test_transfer_metrics_on_a_decaying_swing():
    t = np.linspace(0, 20, 2001)
    x = np.clip(t / 5, 0, 1) * 1.5 + 0.5
    theta = np.radians(2.0) * np.exp(-0.5 * t) * np.sin(3 * t)
    m = transfer_metrics(t, x, theta, target=2.0, start=0.5, v_max=0.5, a_max=0.5)
    assert m["move_distance_m"] == 1.5 and m["settling_band_m"] == pytest.approx(0.0075)
    assert m["position_settling_time_s"] == pytest.approx(5 * (1 - 0.0075 / 1.5), abs=0.011)
    assert m["position_error_m"] == pytest.approx(0.0, abs=1e-12)
    assert m["sway_range_deg"][1] <= 2.0 and m["sway_range_deg"][0] < 0
    swing = m["swing_settling_time_s"]
    assert 2.0 * math.exp(-0.5 * swing) == pytest.approx(0.1, rel=0.1)
    assert m["settling_time_s"] == pytest.approx(max(m["position_settling_time_s"], swing), abs=0.01)
    assert m["time_optimal_s"] == pytest.approx(4.0)
    assert m["settling_over_time_optimal"] == pytest.approx(m["settling_time_s"] / 4.0)


def test_min_transfer_time_and_trapezoid():
    assert min_transfer_time(1.5, 0.5, 0.5) == pytest.approx(4.0)
    assert min_transfer_time(0.1, 0.5, 0.5) == pytest.approx(2 * math.sqrt(0.2))
    prof = Trapezoid(0.5, 2.0, 0.5, 0.5, t0=1.0)
    assert prof.sample(0.0) == (0.5, 0.0, 0.0)
    assert prof.sample(3.0)[1] == pytest.approx(0.5)
    assert prof.sample(5.0) == (2.0, 0.0, 0.0)
    ts = np.linspace(1.0, 5.0, 4001)
    pos = np.array([prof.sample(t)[0] for t in ts])
    vel = np.array([prof.sample(t)[1] for t in ts])
    assert np.all(np.diff(pos) >= 0) and vel.max() <= 0.5 + 1e-12
    assert np.allclose(np.gradient(pos, ts), vel, atol=2e-3)


def test_metrics_command_json(tmp_path, capsys):
    import json

    log = tmp_path / "m.mcap"
    assert main(["run", "-o", str(log), "--time-limit", "12"]) == 0
    capsys.readouterr()
    assert main(["metrics", str(log), "--json"]) == 0
    m = json.loads(capsys.readouterr().out)
    assert m["status"] == "complete" and m["task"] == "transfer" and m["controller"] == "pid"
    for key in ("position_settling_time_s", "position_error_m", "sway_range_deg",
                "sway_amplitude_after_settling_deg", "time_optimal_s"):
        assert key in m
    # the fixed-gain 2-DOF PID settles the paper's 1.5 m move (7.5 mm and 0.1 deg): 9.67 s
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 11.0
    assert abs(m["position_error_m"]) < 0.0075
