"""`cranetwin sweep`: Monte-Carlo robustness runs over :mod:`twin.scenarios`, on a local
process pool or as Ray tasks, into one CSV table (one row per episode) that ``--resume`` reads.

Every row depends only on (seed, index, controller, duration), so any backend, worker count or
interruption gives the same table: rows are written as they finish (append + flush, so a killed
sweep keeps them) and the table is rewritten sorted at the end.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

import controllers
from twin import metrics
from twin.errors import UserError
from twin.runner import check_state, plant_info
from twin.scenarios import NOMINAL_MASS, ReusableTwin, Scenario, sample

SCENARIO_COLUMNS = list(Scenario.__dataclass_fields__)
METRIC_COLUMNS = ["settling_time_s", "position_settling_time_s", "swing_settling_time_s",
                  "position_error_m", "peak_sway_deg", "residual_sway_deg",
                  "settling_over_time_optimal"]
COLUMNS = ["controller", *SCENARIO_COLUMNS, "status", "error", *METRIC_COLUMNS]
TABLE, MANIFEST = "episodes.csv", "sweep.json"
#: Test hook: CRANETWIN_SWEEP_FAULT=crash:7 kills the worker process running scenario 7,
#: diverge:7 makes the controller return NaN there (both checked in tests/test_sweep.py).
FAULT_ENV = "CRANETWIN_SWEEP_FAULT"


class NominalController:
    """A controller that is told the nominal container mass, whatever the plant carries."""

    def __init__(self, inner):
        self.inner = inner

    def reset(self, observation, plant) -> None:
        scale = NOMINAL_MASS / plant.m
        self.inner.reset(observation, replace(plant, m=NOMINAL_MASS,
                                              load_inertia=plant.load_inertia * scale))

    def __call__(self, observation):
        return self.inner(observation)

    def __getattr__(self, name):
        return getattr(self.inner, name)


def _fault(index: int) -> str | None:
    kind, _, at = os.environ.get(FAULT_ENV, "").partition(":")
    return kind if at and int(at) == index else None


def episode_row(twin: ReusableTwin, controller_name: str, sc: Scenario) -> dict[str, Any]:
    """Run one scenario on a (reused) twin; a divergence gives a failed row, not an exception."""
    row: dict[str, Any] = {"controller": controller_name, **sc.as_dict(), "status": "ok",
                           "error": ""}
    fault = _fault(sc.index)
    if fault == "crash":
        os._exit(70)  # what a segfaulting worker looks like to the pool
    cfg = twin.retarget(sc)
    env = twin.env
    controller = NominalController(controllers.make(controller_name))
    timestep = env.reset()
    controller.reset(timestep.observation, plant_info(cfg))
    physics = env.physics
    t, x, th = [0.0], [physics.q()[0]], [physics.q()[3]]
    try:
        while not timestep.last():
            action = np.asarray(controller(timestep.observation), dtype=float)
            if fault == "diverge":
                action = np.full(3, np.nan)
            if action.shape != (3,) or not np.all(np.isfinite(action)):
                raise FloatingPointError(f"controller returned {action!r} at "
                                         f"t={physics.data.time:.3f} s")
            timestep = env.step(action)
            q, qd = physics.q(), physics.q_dot()
            problem = check_state([physics.data.time, *q, *qd], cfg)
            if problem:
                raise FloatingPointError(f"{problem} at t={physics.data.time:.3f} s")
            t.append(float(physics.data.time))
            x.append(float(q[0]))
            th.append(float(q[3]))
    except Exception as exc:  # noqa: BLE001 -- any failure of one episode is that row's result
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}"[:300])
        return row
    lim = cfg.limits
    m = metrics.transfer_metrics(t, x, th, float(env.task.target[0]), float(env.task.start[0]),
                                 v_max=lim.v_max, a_max=lim.a_max)
    after = m["sway_amplitude_after_settling_deg"]
    row.update({k: m.get(k) for k in METRIC_COLUMNS if k in m})
    row["peak_sway_deg"] = float(np.max(np.abs(np.degrees(th))))
    row["residual_sway_deg"] = None if after is None else float(max(abs(a) for a in after))
    return row


# --- one twin per worker process ------------------------------------------------------------

_TWINS: dict[float, ReusableTwin] = {}


def run_task(task: tuple[str, int, int, float]) -> dict[str, Any]:
    """Pool / Ray entry point: (controller, seed, index, duration) -> row. The twin is built
    on the first call in a process and reused for every later one."""
    name, seed, index, duration = task
    if duration not in _TWINS:
        _TWINS[duration] = ReusableTwin(time_limit=duration)
    return episode_row(_TWINS[duration], name, sample(seed, index))


def failed_row(task: tuple[str, int, int, float], error: str) -> dict[str, Any]:
    name, seed, index, _ = task
    return {"controller": name, **sample(seed, index).as_dict(), "status": "failed",
            "error": error}


# --- the table --------------------------------------------------------------------------------

def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a sweep table; a last line cut short by a killed sweep is dropped."""
    if not path.exists():
        return []
    with open(path, newline="") as f:
        lines = f.read().splitlines()
    if not lines:
        return []
    if lines[0].split(",") != COLUMNS:
        raise UserError(f"{path}: header is not a cranetwin sweep table's; choose another -o")
    rows = []
    for rec in csv.DictReader(lines):
        if None in rec or any(v is None for v in rec.values()) or rec["status"] not in ("ok", "failed"):
            continue
        rows.append(rec)
    return rows


class TableWriter:
    def __init__(self, path: Path, fresh: bool):
        self.path = path
        new = fresh or not path.exists()
        self._f = open(path, "w" if new else "a", newline="")
        if not new:  # a killed sweep may have left half a line: end it so it is dropped, not glued
            with open(path, "rb") as f:
                f.seek(max(0, path.stat().st_size - 1))
                if f.read(1) not in (b"\n", b""):
                    self._f.write("\n")
        self._w = csv.writer(self._f)
        if new:
            self._w.writerow(COLUMNS)
            self._f.flush()

    def write(self, row: dict[str, Any]) -> None:
        self._w.writerow([_cell(row.get(c)) for c in COLUMNS])
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def finalise_table(path: Path) -> list[dict[str, str]]:
    """Rewrite the table sorted by (controller, index), one row each (atomic rename)."""
    rows = {(r["controller"], int(r["index"])): r for r in read_table(path)}
    ordered = [rows[k] for k in sorted(rows)]
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS)
        w.writeheader()
        w.writerows(ordered)
    tmp.replace(path)
    return ordered


# --- progress ---------------------------------------------------------------------------------

class Progress:
    """'[####      ] 120/400 episodes, 3.2/s, ETA 1m27s' on stderr; a new line every 10 %
    when stderr is not a terminal (CI logs)."""

    def __init__(self, total: int, done: int = 0, stream=sys.stderr):
        self.total, self.done, self.start_done = total, done, done
        self.t0, self.stream = time.monotonic(), stream
        self.tty = stream is not None and stream.isatty()
        self._last_decile = -1

    def step(self, n: int = 1) -> None:
        self.done += n
        rate = (self.done - self.start_done) / max(time.monotonic() - self.t0, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        eta = "?" if not math.isfinite(left) else f"{int(left // 60)}m{int(left % 60):02d}s"
        if self.stream is None:
            return
        frac = self.done / max(self.total, 1)
        line = (f"[{'#' * int(30 * frac):<30}] {self.done}/{self.total} episodes, "
                f"{rate:.2f}/s, ETA {eta}")
        if self.tty:
            self.stream.write("\r" + line + ("\n" if self.done >= self.total else ""))
        elif int(frac * 10) > self._last_decile or self.done >= self.total:
            self._last_decile = int(frac * 10)
            self.stream.write(line + "\n")
        self.stream.flush()


@dataclass
class SweepSpec:
    controllers: tuple[str, ...]
    samples: int
    seed: int
    duration: float

    def tasks(self) -> list[tuple[str, int, int, float]]:
        return [(c, self.seed, i, self.duration) for c in self.controllers
                for i in range(self.samples)]

    def manifest(self) -> dict[str, Any]:
        return {"controllers": list(self.controllers), "samples": self.samples, "seed": self.seed,
                "duration_s": self.duration, "distribution": "twin.scenarios v1"}


def prepare(out: Path, spec: SweepSpec, resume: bool, overwrite: bool) -> set[tuple[str, int]]:
    """Check -o against --resume / --overwrite; return the (controller, index) already done."""
    for name in spec.controllers:
        if name not in controllers.names():
            raise UserError(f"--controller: unknown controller '{name}'; choose from "
                            f"{', '.join(controllers.names())}")
    table, manifest = out / TABLE, out / MANIFEST
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: is a file; -o names a folder for the sweep")
    if resume:
        if not manifest.exists():
            raise UserError(f"{manifest}: no sweep to resume here; drop --resume to start one")
        old = json.loads(manifest.read_text())
        for key in ("seed", "duration_s", "distribution"):
            if old.get(key) != spec.manifest()[key]:
                raise UserError(f"{manifest}: field '{key}' is {old.get(key)!r}, this sweep "
                                f"asks {spec.manifest()[key]!r}; resume with the same options")
        return {(r["controller"], int(r["index"])) for r in read_table(table)}
    if (table.exists() or manifest.exists()) and not overwrite:
        raise UserError(f"{out}: holds a sweep; pass --resume to finish it, --overwrite to "
                        "replace it, or choose another -o")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{out}: cannot create ({exc.strerror}); choose a writable -o") from None
    return set()


def run_sweep(out: Path, spec: SweepSpec, backend: Callable[..., Iterable[dict]],
              resume: bool = False, overwrite: bool = False, progress: bool = True,
              **backend_kwargs) -> list[dict[str, str]]:
    """Run every task not already in the table through ``backend``; return the final table."""
    out = Path(out)
    done = prepare(out, spec, resume, overwrite)
    pending = [t for t in spec.tasks() if (t[0], t[2]) not in done]
    manifest = out / MANIFEST
    merged = spec.manifest()
    if resume and manifest.exists():  # a resumed sweep may add controllers or samples
        old = json.loads(manifest.read_text())
        merged["controllers"] = sorted(set(old["controllers"]) | set(spec.controllers))
        merged["samples"] = max(old["samples"], spec.samples)
    manifest.write_text(json.dumps(merged, indent=2) + "\n")
    writer = TableWriter(out / TABLE, fresh=not resume)
    bar = Progress(len(spec.tasks()), len(spec.tasks()) - len(pending),
                   stream=sys.stderr if progress else None)
    try:
        for row in backend(pending, **backend_kwargs):
            writer.write(row)
            bar.step()
    finally:
        writer.close()
    return finalise_table(out / TABLE)
