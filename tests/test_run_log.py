"""`cranetwin run` end to end: the MCAP contract read back by the mcap library's own reader."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader

from twin.cli import main
from twin.mcap_log import read_log
from twin.schemas import COMMAND_FIELDS, REFERENCE_FIELDS, STATE_FIELDS, WIND_FIELDS

RUN_KEYS = {"M_x", "M_y", "M_l", "m", "D_x", "D_y", "D_l", "g", "point_mass", "f_x_max", "f_y_max",
            "f_l_max", "v_max", "a_max", "hoist_v_max", "hoist_a_max", "timestep",
            "control_period", "task", "controller", "controller_config", "seed", "versions"}


def _run(tmp_path, name, *extra, task="transfer"):
    out = tmp_path / f"{name}.mcap"
    code = main(["run", "--task", task, "--controller", "pid", "--seed", "3", "-o", str(out), *extra])
    return code, out


def _messages(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        msgs = [(ch.topic, sch.name, sch.encoding, ch.message_encoding, m.log_time, json.loads(m.data))
                for sch, ch, m in reader.iter_messages()]
        meta = {m.name: {k: json.loads(v) for k, v in m.metadata.items()} for m in reader.iter_metadata()}
    return msgs, meta


@pytest.fixture(scope="module")
def wind_log(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wind")
    code, out = _run(tmp, "wind", "--time-limit", "4", "--wind-p", "0.05", task="transfer_wind")
    assert code == 0
    return out


def test_every_topic_and_the_metadata_record(wind_log):
    msgs, meta = _messages(wind_log)
    by_topic = {}
    for topic, schema, enc, msg_enc, _, data in msgs:
        by_topic.setdefault(topic, []).append(data)
        assert enc == "jsonschema" and msg_enc == "json"
    assert set(by_topic) == {"/crane/state", "/crane/command", "/crane/reference",
                             "/disturbance/wind", "/tf", "/scene"}
    assert set(by_topic["/crane/state"][0]) == set(STATE_FIELDS)
    assert set(by_topic["/crane/command"][0]) == set(COMMAND_FIELDS)
    assert set(by_topic["/crane/reference"][0]) == set(REFERENCE_FIELDS)
    assert set(by_topic["/disturbance/wind"][0]) == set(WIND_FIELDS)
    # control rate: 4 s at 100 Hz, plus the initial state
    assert len(by_topic["/crane/state"]) == 401 and len(by_topic["/crane/command"]) == 400
    frames = {t["child_frame_id"] for t in by_topic["/tf"][10]["transforms"]}
    assert frames == {"gantry", "trolley", "container"}
    ids = {e["id"] for e in by_topic["/scene"][0]["entities"]}
    assert {"rig", "gantry", "trolley", "container"} <= ids
    assert any(abs(w["f_x"]) > 0.1 for w in by_topic["/disturbance/wind"])
    run = meta["cranetwin"]
    assert RUN_KEYS <= set(run)
    assert run["m"] == 15.0 and run["task"] == "transfer_wind" and run["seed"] == 3
    assert run["versions"]["mujoco"] == "4.0.1"
    assert run["wind"]["p"] == 0.05 and run["wind"]["omega"] == 1.0
    assert meta["cranetwin.status"]["status"] == "complete"


def test_commands_are_applied_forces_within_limits(wind_log):
    msgs, meta = _messages(wind_log)
    run = meta["cranetwin"]
    for topic, *_, data in msgs:
        if topic == "/crane/command":
            assert abs(data["f_x"]) <= run["f_x_max"] and abs(data["f_l"]) <= run["f_l_max"]
    holds = [d["f_l"] for t, *_, d in msgs if t == "/crane/command"]
    assert sum(holds) / len(holds) == pytest.approx(-15.0 * 9.8, rel=0.05)  # holds the load


def test_same_seed_same_log(tmp_path):
    assert _run(tmp_path, "a", "--time-limit", "2")[0] == 0
    assert _run(tmp_path, "b", "--time-limit", "2")[0] == 0
    a, meta_a = _messages(tmp_path / "a.mcap")
    b, meta_b = _messages(tmp_path / "b.mcap")
    assert a == b and meta_a == meta_b


def test_refuses_to_overwrite_unless_told(tmp_path, capsys):
    code, out = _run(tmp_path, "x", "--time-limit", "0.5")
    assert code == 0
    before = out.read_bytes()
    capsys.readouterr()
    code, _ = _run(tmp_path, "x", "--time-limit", "0.5")
    err = capsys.readouterr().err
    assert code == 2 and "exists" in err and "--overwrite" in err and err.count("\n") == 1
    assert out.read_bytes() == before
    assert _run(tmp_path, "x", "--time-limit", "0.5", "--overwrite")[0] == 0


def test_runaway_is_reported_and_the_log_kept(tmp_path, capsys):
    gains = tmp_path / "bad_gains.toml"
    gains.write_text("[position]\nkp = -3000.0\nkd = 0.0\n")  # positive feedback: runs away
    code, out = _run(tmp_path, "runaway", "--gains", str(gains))
    err = capsys.readouterr().err
    assert code == 2
    assert "diverged" in err and "runaway" in err and str(out) in err and err.count("\n") == 1
    log = read_log(out)
    assert log.status == "diverged" and not log.truncated
    states = log.topic("/crane/state")
    assert 10 < len(states) < 2001
    assert log.metadata["cranetwin.status"]["t"] == pytest.approx(states[-1]["t"])


def test_killed_run_leaves_a_readable_log(tmp_path):
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "twin.cli", "run", "--task", "transfer", "-o", str(out),
         "--time-limit", "400"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and (not out.exists() or out.stat().st_size < 200_000):
            time.sleep(0.2)
        assert proc.poll() is None, "run ended before it could be killed"
        time.sleep(1.5)  # over a wall second: the writer must have flushed in between
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    log = read_log(out)
    assert log.status == "unfinished" and log.truncated
    assert log.run["task"] == "transfer"
    states = log.topic("/crane/state")
    assert len(states) > 500
    ts = [s["t"] for s in states]
    assert ts == sorted(ts)


class _NanAfter:
    """A controller that goes bad mid-run, as a buggy plug-in would."""

    name = "nan-after"

    def __init__(self, steps):
        self.steps, self.reference = steps, {}
        from controllers.pid import HandTunedPid

        self.inner = HandTunedPid()

    def config(self):
        return {"steps": self.steps}

    def reset(self, observation, plant):
        self.inner.reset(observation, plant)

    def __call__(self, observation):
        out = self.inner(observation)
        self.reference = self.inner.reference
        self.steps -= 1
        return out * float("nan") if self.steps < 0 else out


def test_nan_command_stops_the_run_and_keeps_the_log(tmp_path):
    from twin.config import preset
    from twin.errors import DivergenceError
    from twin.runner import run_episode

    out = tmp_path / "nan.mcap"
    with pytest.raises(DivergenceError, match="finite") as err:
        run_episode("transfer", _NanAfter(120), preset("paper"), 0, out)
    assert err.value.log_path == out
    log = read_log(out)
    assert log.status == "diverged" and len(log.topic("/crane/state")) == 121
    assert all(v == v for s in log.topic("/crane/state") for v in s.values())  # no NaN logged


def test_state_checks_catch_nan_and_runaway():
    from twin.config import preset
    from twin.runner import check_state

    cfg = preset("paper")
    calm = [1.0, 1.0, 0.27, 1.0, 0.01, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0]
    assert check_state(calm, cfg) is None
    assert "NaN" in check_state([*calm[:4], float("nan"), *calm[5:]], cfg)
    assert "runaway" in check_state([*calm[:4], 1.2, *calm[5:]], cfg)  # 69 deg
    assert "runaway" in check_state([*calm[:6], 9.0, *calm[7:]], cfg)  # 9 m/s
