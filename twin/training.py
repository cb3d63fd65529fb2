"""Training data from the twin, and the `cranetwin train` job (Sec. 6.2).

The plant is excited by the baseline sway-PID moving between random targets with a random
force dither on top, so the data cover accelerating, coasting, braking and swinging. Samples are
taken at the control rate: u(t) the travel force applied over [t, t + T], theta_x(t), x_dot(t).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable

import numpy as np

from controllers.base import PlantInfo
from controllers.nn_predictor import fingerprint
from controllers.nn_training import train_predictor
from controllers.pid import HandTunedPid
from twin import crane
from twin.config import CraneConfig
from twin.errors import UserError
from twin.model import travel_range
from twin.runner import plant_info, simulate

EPISODE_SECONDS = 20.0


class _Exciter:
    """Sway-PID between random targets, plus a piecewise-constant random force dither."""

    def __init__(self, rng: np.random.Generator, x_range: tuple[float, float], dither: float):
        self.rng, self.x_range, self.dither = rng, x_range, dither
        self.inner = HandTunedPid()
        self._next_move = 0.0
        self._next_dither = 0.0
        self._dither = 0.0

    def reset(self, obs, plant: PlantInfo) -> None:
        self.plant = plant

    def __call__(self, obs) -> np.ndarray:
        t = float(obs["time"][0])
        if t >= self._next_move:
            target = obs["target"].copy()
            target[0] = self.rng.uniform(*self.x_range)
            self.inner.reset({**obs, "target": target}, self.plant)
            self._next_move = t + self.rng.uniform(3.0, 7.0)
        if t >= self._next_dither:
            self._dither = self.rng.uniform(-self.dither, self.dither)
            self._next_dither = t + self.rng.uniform(0.05, 0.6)
        f = self.inner(obs)
        f[0] += self._dither
        return f


def generate_data(cfg: CraneConfig, samples: int, seed: int,
                  progress: Callable[[int, int], None] | None = None) -> dict[str, np.ndarray]:
    """``samples`` control steps of excited motion on the ``transfer`` task's crane."""
    rng = np.random.default_rng(seed)
    lo, hi = travel_range(cfg)
    u, theta, speed, starts = [], [], [], []
    episode = 0
    while len(u) < samples:
        env = crane.load("transfer", cfg, seed + episode, time_limit=EPISODE_SECONDS)
        ts = env.reset()
        plant = plant_info(env.task.cfg)
        ctrl = _Exciter(rng, (lo + 0.2, hi - 0.2), dither=0.3 * plant.f_x_max)
        ctrl.reset(ts.observation, plant)
        first = True
        while not ts.last() and len(u) < samples:
            obs = ts.observation
            action = ctrl(obs)
            ts = env.step(action)
            u.append(float(env.physics.applied_force()[0]))
            theta.append(float(obs["sway"][0]))
            speed.append(float(obs["velocity"][0]))
            starts.append(first)
            first = False
            if progress is not None and len(u) % 500 == 0:
                progress(len(u), samples)
        episode += 1
    return {"u": np.array(u), "theta": np.array(theta), "speed": np.array(speed),
            "starts": np.array(starts, dtype=bool)}


def pretrain_tuner(cfg: CraneConfig, predictor: Path, episodes: int, seed: int,
                   log: Callable[[str], None]) -> tuple[dict, list[dict]]:
    """Online learning of the auto-tuner on the twin before first use (Sec. 6.2).

    Each episode continues from the last one's weights: transfers of the 10 kg container and
    of the 15 kg one under Eq. 21 wind, alternating. Returns the weights and per-episode peaks.
    """
    from controllers.nnp_pid import NnpPid

    state, history = None, []
    for k in range(episodes):
        task = "transfer" if k % 2 == 0 else "transfer_wind"
        ctrl = NnpPid(predictor, seed=seed)
        if state is not None:
            ctrl.initial_state = state
        run = simulate(task, ctrl, cfg, seed + k)
        state = {key: v.clone() for key, v in ctrl.tuner_state().items()}
        peak = float(np.degrees(np.abs(run["q"][:, 3]).max()))
        history.append({"episode": k, "task": task, "peak_sway_deg": peak, "events": ctrl.events})
        log(f"tuner episode {k + 1}/{episodes} ({task}): peak sway {peak:.2f} deg")
    return state, history


def train(cfg: CraneConfig, out_dir: Path, *, samples: int = 10_000, epochs: int = 50,
          tuner_episodes: int = 0, seed: int = 0, overwrite: bool = False,
          log: Callable[[str], None] = print) -> dict:
    """Generate data, fit the predictor, pretrain the tuner; save weights and a report."""
    from controllers.nnp_pid import save_tuner

    out_dir = Path(out_dir)
    target = out_dir / "predictor.pt"
    for path in (target, out_dir / "tuner.pt"):
        if path.exists() and not overwrite:
            raise UserError(f"{path}: exists; pass --overwrite or choose another -o")
    if samples < 500:
        raise UserError(f"--samples: {samples} is too few to train on; use at least 500")
    if epochs < 1:
        raise UserError(f"--epochs: must be >= 1, got {epochs}")
    t0 = time.perf_counter()
    data = generate_data(cfg, samples, seed,
                         progress=lambda n, total: log(f"data {n}/{total} samples"))
    plant = plant_info(cfg)

    def show(label: str, epoch: int, total: int, loss: float) -> None:
        if epoch == total or epoch % 10 == 0:
            log(f"train {label} epoch {epoch}/{total} loss {loss:.3e}")

    pred, report = train_predictor(data["u"], data["theta"], data["speed"], data["starts"],
                                   fingerprint(plant), epochs=epochs, seed=seed, progress=show)
    report["config"] = cfg.name
    pred.training["config"] = cfg.model_dump(mode="json")
    pred.save(target)
    if tuner_episodes > 0:
        state, history = pretrain_tuner(cfg, target, tuner_episodes, seed, log)
        save_tuner(state, out_dir / "tuner.pt", {"episodes": history, "seed": seed})
        report["tuner_pretraining"] = history
    report["wall_s"] = round(time.perf_counter() - t0, 2)
    (out_dir / "train_report.json").write_text(json.dumps(report, indent=2) + "\n")
    return report
