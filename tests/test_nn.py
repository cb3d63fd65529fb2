"""NN predictor, auto-tuner and NNP-PID on the twin (torch, CPU)."""

import math

import numpy as np
import pytest
import torch

import controllers
from controllers import WEIGHTS_DIR, ControllerConfigError
from controllers.nn_predictor import CranePredictor
from controllers.nn_training import train_predictor
from controllers.nnp_pid import NnpPid, load_tuner, save_tuner
from twin import runner
from twin.config import preset
from twin.mcap_log import read_log
from twin.training import generate_data

SHIPPED = WEIGHTS_DIR / "predictor.pt"


@pytest.fixture(scope="module")
def small_data():
    return generate_data(preset("paper"), 3000, seed=11)


def test_predictor_beats_zero_order_hold_on_held_out_data(small_data):
    plant = {"control_period": 0.01, "M_x": 4.2, "m": 10.0, "f_x_max": 40.0, "v_max": 0.5}
    d = small_data
    pred, report = train_predictor(d["u"], d["theta"], d["speed"], d["starts"], plant,
                                   epochs=20, seed=1)
    for name in ("angle", "speed"):
        m = report["models"][name]
        assert m["test_mse"] < m["zoh_baseline_mse"] / 2, (name, m)
    assert report["test_samples"] == 600


def test_shipped_weights_load_and_predict_two_steps():
    pred = CranePredictor.load(SHIPPED)
    assert pred.training["test"]["angle"]["test_mse"] < 1e-6  # the paper's claim, on held-out data
    u = torch.tensor([5.0, 5.0, 5.0], dtype=torch.float64, requires_grad=True)
    out = pred.predict(u, torch.zeros(8, dtype=torch.float64), torch.zeros(8, dtype=torch.float64), 1.0)
    out["x"].backward()
    x, speed = float(out["x"].detach()), float(out["speed"].detach())
    assert x > 1.0 and speed > 0  # pushed forward, it moves forward
    assert float(u.grad[0]) > 0  # the Jacobian dy/du the tuner learns through


def test_weights_for_another_crane_are_refused(tmp_path):
    pred = CranePredictor.load(SHIPPED)
    plant = runner.plant_info(preset("paper").with_overrides(sim={"control_period": 0.02}))
    with pytest.raises(ControllerConfigError, match="control_period"):
        pred.check_plant(plant, "w.pt")
    light = runner.plant_info(preset("paper").with_overrides(container={"mass": 1.1}))
    with pytest.raises(ControllerConfigError, match="m=1.1"):
        pred.check_plant(light, "w.pt")
    pred.check_plant(runner.plant_info(preset("paper-15kg")), "w.pt")  # the paper's own case
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not torch")
    with pytest.raises(ControllerConfigError, match="not predictor weights"):
        CranePredictor.load(junk)
    with pytest.raises(ControllerConfigError, match="cranetwin train"):
        CranePredictor.load(tmp_path / "missing.pt")


def test_tuner_weights_of_the_wrong_shape_are_refused(tmp_path):
    path = tmp_path / "tuner.pt"
    save_tuner({"hidden.weight": torch.zeros(10, 15), "out.weight": torch.zeros(15, 10)}, path, {})
    with pytest.raises(ControllerConfigError, match="wrong shape"):
        load_tuner(path)


@pytest.fixture(scope="module")
def nnp_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("nnp") / "nnp.mcap"
    ctrl = controllers.make("nnp-pid")
    runner.run_episode("transfer_wind", ctrl, preset("paper"), 0, out, time_limit=8.0)
    return read_log(out)


def test_nnp_pid_tunes_online_and_stays_stable(nnp_log):
    gains = nnp_log.topic("/controller/gains")
    assert len(gains) == 800
    names = [k for k in gains[0] if k != "t"]
    table = np.array([[g[k] for k in names] for g in gains])
    assert np.all(np.isfinite(table)) and table.min() >= 0
    # the online updates change the gains (measured: the setpoint weight position.beta by 2e-3,
    # which is what acts on the setpoint step) ...
    beta = table[:, names.index("position.beta")]
    assert np.ptp(beta) > 1e-3
    assert np.sum(np.ptp(table, axis=0) > 1e-6) >= 5
    sway = np.degrees([s["theta_x"] for s in nnp_log.topic("/crane/state")])
    assert np.abs(sway).max() < 5.0  # ... and the loop stays stable
    assert nnp_log.status == "complete"
    pred = nnp_log.topic("/controller/prediction")
    states = nnp_log.topic("/crane/state")
    # the 2-step prediction made at step k lands near the state two steps later
    err = [abs(pred[k]["x_hat"] - states[k + 2]["x"]) for k in range(100, 700)]
    assert max(err) < 5e-3


def test_nnp_pid_falls_back_when_the_tuner_goes_nan(tmp_path):
    ctrl = controllers.make("nnp-pid")
    original = NnpPid.__call__
    calls = {"n": 0}

    def poisoned(self, obs):
        calls["n"] += 1
        if calls["n"] == 50:
            with torch.no_grad():
                self.tuner.out.bias.fill_(float("nan"))
        return original(self, obs)

    ctrl.__class__ = type("Poisoned", (NnpPid,), {"__call__": poisoned})
    out = tmp_path / "nan.mcap"
    runner.run_episode("transfer", ctrl, preset("paper"), 0, out, time_limit=2.0)
    log = read_log(out)
    events = log.topic("/controller/event")
    assert events and "restored" in events[0]["event"]
    assert all(math.isfinite(v) for g in log.topic("/controller/gains") for v in g.values())
    assert log.status == "complete"
