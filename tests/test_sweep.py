"""Monte-Carlo sweeps: determinism across backends, resume, faults, Ray, bad addresses."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import controllers
from twin.cli import main
from twin.runner import plant_info
from twin.scenarios import ReusableTwin, sample, scenario_transfer
from twin.sweep import FAULT_ENV, NominalController

DURATION = "8"


def rows(folder: Path) -> list[dict]:
    with open(folder / "episodes.csv", newline="") as f:
        return list(csv.DictReader(f))


def sweep(out, *extra, backend="serial", samples=4, names=("lqr",)):
    args = ["sweep", *sum((["--controller", n] for n in names), []), "--samples", str(samples),
            "--seed", "3", "--duration", DURATION, "--backend", backend, "-o", str(out),
            "--no-report", *extra]
    return main(args)


def test_scenarios_are_a_pure_function_of_seed_and_index():
    a, b = sample(3, 7), sample(3, 7)
    assert a == b and sample(3, 8) != a and sample(4, 7) != a
    draws = [sample(0, i) for i in range(400)]
    masses = np.array([d.mass_kg for d in draws])
    assert 5.0 <= masses.min() and masses.max() <= 20.0 and abs(masses.mean() - 12.5) < 0.6
    winds = np.array([d.wind_p_n for d in draws])
    assert 0.001 <= winds.min() and winds.max() <= 0.2


def test_reused_twin_runs_the_episode_a_fresh_twin_runs():
    def run(env, cfg):
        ts = env.reset()
        c = NominalController(controllers.make("lqr"))
        c.reset(ts.observation, plant_info(cfg))
        q = []
        while not ts.last():
            ts = env.step(c(ts.observation))
            q.append(env.physics.q().copy())
        return np.array(q)

    twin = ReusableTwin(time_limit=3.0)
    sc, other = sample(1, 0), sample(1, 1)
    run(twin.env, twin.retarget(other))  # dirty the twin with another scenario first
    reused = run(twin.env, twin.retarget(sc))
    fresh_env = scenario_transfer(sc.config(), time_limit=3.0,
                                  random=np.random.RandomState(sc.episode_seed),
                                  **sc.task_kwargs())
    assert np.abs(reused - run(fresh_env, sc.config())).max() < 1e-9


def test_local_pool_gives_the_serial_table(tmp_path):
    assert sweep(tmp_path / "serial", names=("lqr", "pid")) == 0
    assert sweep(tmp_path / "pool", "--workers", "2", backend="local", names=("lqr", "pid")) == 0
    serial, pool = rows(tmp_path / "serial"), rows(tmp_path / "pool")
    assert len(serial) == 8 and serial == pool
    assert all(r["status"] == "ok" for r in serial)
    assert any(r["settling_time_s"] for r in serial if r["controller"] == "lqr")


def test_resume_finishes_without_redoing_and_drops_a_cut_line(tmp_path, capsys):
    full, part = tmp_path / "full", tmp_path / "part"
    assert sweep(full, samples=5) == 0
    assert sweep(part, samples=3) == 0
    with open(part / "episodes.csv", "a") as f:
        f.write("lqr,3,3,12.0,0.8")  # a row cut short by a killed sweep
    assert sweep(part, samples=5) == 2  # exists: refused without --resume
    assert "--resume" in capsys.readouterr().err
    before = {r["index"]: r for r in rows(part) if r["status"]}
    assert len(before) == 3
    assert sweep(part, "--resume", samples=5) == 0
    after = rows(part)
    assert after == rows(full)
    assert all(after[int(i)] == r for i, r in before.items())  # finished rows untouched
    assert sweep(part, "--resume", "--duration", "9", samples=5) == 2  # other options: refused


def test_divergence_and_a_dead_worker_are_failed_rows(tmp_path, monkeypatch):
    monkeypatch.setenv(FAULT_ENV, "diverge:1")
    assert sweep(tmp_path / "div", samples=3) == 0
    r = rows(tmp_path / "div")
    assert [x["status"] for x in r] == ["ok", "failed", "ok"]
    assert "FloatingPointError" in r[1]["error"] and "nan" in r[1]["error"]
    monkeypatch.setenv(FAULT_ENV, "crash:2")
    assert sweep(tmp_path / "crash", "--workers", "2", backend="local", samples=4) == 0
    r = rows(tmp_path / "crash")
    assert [x["status"] for x in r] == ["ok", "ok", "failed", "ok"]
    assert "WorkerCrashed" in r[2]["error"]


def test_ray_backend_gives_the_serial_table(tmp_path):
    pytest.importorskip("ray")
    assert sweep(tmp_path / "serial", samples=3) == 0
    assert sweep(tmp_path / "ray", "--workers", "2", backend="ray", samples=3) == 0
    assert rows(tmp_path / "ray") == rows(tmp_path / "serial")


def test_unreachable_ray_address_fails_in_seconds(tmp_path, capsys):
    pytest.importorskip("ray")
    t0 = time.monotonic()
    assert sweep(tmp_path / "r", "--address", "127.0.0.1:9", backend="ray", samples=1) == 2
    err = capsys.readouterr().err
    assert time.monotonic() - t0 < 15 and "no Ray head answers" in err and "\n" == err[-1]
    assert sweep(tmp_path / "r2", "--address", "nohostport", backend="ray", samples=1) == 2


def test_report_plots_and_worst_case_logs(tmp_path):
    out = tmp_path / "s"
    assert main(["sweep", "--controller", "lqr", "--samples", "4", "--duration", DURATION,
                 "--backend", "serial", "-o", str(out)]) == 0
    assert (out / "distributions.png").stat().st_size > 10_000
    assert (out / "failure_map.png").stat().st_size > 10_000
    logs = sorted((out / "worst").glob("lqr-*.mcap"))
    assert len(logs) == 3
    from twin.mcap_log import read_log

    log = read_log(logs[0], topics={"/crane/state"})
    assert log.status == "complete" and len(log.topic("/crane/state")) > 300


def test_ctrl_c_keeps_the_rows_and_resume_finishes(tmp_path):
    out = tmp_path / "int"
    cmd = [sys.executable, "-m", "twin.cli", "sweep", "--controller", "lqr", "--samples", "30",
           "--seed", "3", "--duration", DURATION, "--backend", "serial", "-o", str(out),
           "--no-report"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "MUJOCO_GL": "egl"})
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if (out / "episodes.csv").exists() and len(rows(out)) >= 3:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "--resume" in err
    kept = rows(out)
    assert 3 <= len(kept) < 30
    assert main(["sweep", "--controller", "lqr", "--samples", "30", "--seed", "3", "--duration",
                 DURATION, "--backend", "serial", "-o", str(out), "--no-report",
                 "--resume"]) == 0
    final = rows(out)
    assert [int(r["index"]) for r in final] == list(range(30))
    assert final[: len(kept)] == kept


def test_bad_sweep_input_is_one_line(tmp_path, capsys):
    assert sweep(tmp_path / "a", names=("nope",)) == 2
    assert "unknown controller 'nope'" in capsys.readouterr().err
    assert sweep(tmp_path / "b", "--address", "127.0.0.1:6379") == 2  # not with serial
    assert "--address: only with --backend ray" in capsys.readouterr().err
    assert sweep(tmp_path / "c", "--resume") == 2
    assert "no sweep to resume" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert sweep(tmp_path / "file") == 2
    err = capsys.readouterr().err
    assert "is a file" in err and err.count("\n") == 1


def test_a_ray_worker_that_dies_is_a_failed_row(tmp_path, monkeypatch):
    pytest.importorskip("ray")
    monkeypatch.setenv(FAULT_ENV, "crash:1")  # before ray.init: its workers inherit it
    assert sweep(tmp_path / "r", "--workers", "2", backend="ray", samples=3) == 0
    r = rows(tmp_path / "r")
    assert [x["status"] for x in r] == ["ok", "failed", "ok"]
    assert "WorkerCrashedError" in r[1]["error"]
