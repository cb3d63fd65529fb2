"""NN predictor of sway angle and trolley motion (Sec. 4.2, Fig. 7, Table 2, Sec. 6.2), in torch.

Two NARX networks, as Sec. 6.2 sets them up: 3 delayed plant inputs, 8 delayed plant outputs,
38 hidden units. One models the sway angle theta_x, the other the trolley **speed** x_dot; the
position comes from the speed through an integrator, because (Sec. 6.2) learning the position
directly did not work. Each network predicts one step ahead; feeding its prediction back gives
the 2-step-ahead prediction of Fig. 7, with the input held over the horizon.

The networks predict the change of their output over a step, scaled, which is what makes a
one-step model learnable to 1e-6 rather than the output itself.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from controllers.base import ControllerConfigError, PlantInfo

N_INPUTS = 3  # delayed plant inputs u(t), u(t-1), u(t-2)
N_OUTPUTS = 8  # delayed plant outputs y(t) .. y(t-7)
HIDDEN = 38
FORMAT_VERSION = 1
#: How far the plant the weights are used on may differ in masses from the one they were
#: trained on: the paper's own robustness case is 10 kg -> 15 kg (+50 %).
MASS_TOLERANCE = 0.6


@dataclass(frozen=True)
class Scales:
    """Normalisation: force [N], angle [rad], speed [m/s], and per-step output changes."""

    force: float
    angle: float
    speed: float
    d_angle: float
    d_speed: float


class NarxNet(nn.Module):
    """y(t+1) - y(t) from [u(t), u(t-1), u(t-2), y(t), .., y(t-7)], all normalised."""

    def __init__(self, hidden: int = HIDDEN):
        super().__init__()
        self.layers = nn.Sequential(nn.Linear(N_INPUTS + N_OUTPUTS, hidden), nn.Tanh(),
                                    nn.Linear(hidden, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x).squeeze(-1)


def fingerprint(plant: PlantInfo) -> dict[str, float]:
    """The plant numbers weights depend on (saved with them, checked on load)."""
    return {"control_period": plant.control_period, "M_x": plant.M_x, "m": plant.m,
            "f_x_max": plant.f_x_max, "v_max": plant.v_max}


class CranePredictor:
    """Angle and speed NARX models with the 2-step-ahead recursion of Fig. 7."""

    def __init__(self, scales: Scales, plant: dict[str, float], hidden: int = HIDDEN,
                 seed: int = 0, training: dict[str, Any] | None = None):
        torch.manual_seed(seed)
        self.scales, self.plant, self.hidden = scales, dict(plant), hidden
        self.angle_net, self.speed_net = NarxNet(hidden), NarxNet(hidden)
        self.training = dict(training or {})

    # -- features ---------------------------------------------------------------------------
    def features(self, u_hist: np.ndarray, y_hist: np.ndarray, y_scale: float) -> np.ndarray:
        """Rows [u(t)..u(t-2), y(t)..y(t-7)] normalised; histories newest first."""
        return np.concatenate([u_hist[..., :N_INPUTS] / self.scales.force,
                               y_hist[..., :N_OUTPUTS] / y_scale], axis=-1)

    def _step(self, net: NarxNet, u: torch.Tensor, y: torch.Tensor, y_scale: float,
              d_scale: float) -> torch.Tensor:
        x = torch.cat([u / self.scales.force, y / y_scale], dim=-1)
        return y[..., 0] + d_scale * net(x)

    def predict(self, u_hist, theta_hist, speed_hist, x_now: float, horizon: int = 2,
                ) -> dict[str, torch.Tensor]:
        """Predictions ``horizon`` steps ahead with u held at u(t).

        ``u_hist`` (>= 3,), ``theta_hist`` and ``speed_hist`` (>= 8,) newest first, as tensors
        (u_hist may require grad: the tuner needs d prediction / d u(t)). Returns tensors
        ``theta``, ``speed``, ``x`` at t + horizon.
        """
        T = self.plant["control_period"]
        u, th, v = u_hist[:N_INPUTS], theta_hist[:N_OUTPUTS], speed_hist[:N_OUTPUTS]
        x = torch.as_tensor(x_now, dtype=torch.float64)
        for _ in range(horizon):
            th_next = self._step(self.angle_net, u, th, self.scales.angle, self.scales.d_angle)
            v_next = self._step(self.speed_net, u, v, self.scales.speed, self.scales.d_speed)
            x = x + 0.5 * T * (v[0] + v_next)  # the integrator of Sec. 6.2
            th = torch.cat([th_next.reshape(1), th[:-1]])
            v = torch.cat([v_next.reshape(1), v[:-1]])
            u = torch.cat([u[:1], u[:-1]])  # input held over the horizon
        return {"theta": th[0], "speed": v[0], "x": x}

    # -- persistence -------------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save({
            "format": FORMAT_VERSION, "kind": "cranetwin.predictor", "hidden": self.hidden,
            "scales": asdict(self.scales), "plant": self.plant, "training": self.training,
            "angle_net": self.angle_net.state_dict(), "speed_net": self.speed_net.state_dict(),
        }, path)
        path.with_suffix(".json").write_text(json.dumps(
            {"scales": asdict(self.scales), "plant": self.plant, "training": self.training},
            indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "CranePredictor":
        path = Path(path)
        try:
            blob = torch.load(path, map_location="cpu", weights_only=True)
        except FileNotFoundError:
            raise ControllerConfigError(
                f"{path}: no predictor weights; make them with `cranetwin train`") from None
        except Exception as exc:  # torch raises many types for a file that is not its own
            raise ControllerConfigError(f"{path}: not predictor weights ({type(exc).__name__})") from None
        if not isinstance(blob, dict) or blob.get("kind") != "cranetwin.predictor":
            raise ControllerConfigError(f"{path}: not cranetwin predictor weights")
        if blob.get("format") != FORMAT_VERSION:
            raise ControllerConfigError(f"{path}: weights format {blob.get('format')}, need "
                                        f"{FORMAT_VERSION}; retrain with `cranetwin train`")
        pred = cls(Scales(**blob["scales"]), blob["plant"], blob["hidden"], training=blob["training"])
        try:
            pred.angle_net.load_state_dict(blob["angle_net"])
            pred.speed_net.load_state_dict(blob["speed_net"])
        except RuntimeError:
            raise ControllerConfigError(f"{path}: weights do not fit a {blob['hidden']}-unit "
                                        "predictor; retrain with `cranetwin train`") from None
        for net in (pred.angle_net, pred.speed_net):
            net.double().eval()
        return pred

    def check_plant(self, plant: PlantInfo, source: str) -> None:
        """Refuse weights trained for another sampling period or a very different crane."""
        now = fingerprint(plant)
        if not math.isclose(now["control_period"], self.plant["control_period"], rel_tol=1e-9):
            raise ControllerConfigError(
                f"{source}: predictor trained at control_period {self.plant['control_period']} s, "
                f"this run uses {now['control_period']} s; retrain with `cranetwin train`")
        for key in ("M_x", "m", "f_x_max"):
            trained, current = self.plant[key], now[key]
            if abs(current - trained) > MASS_TOLERANCE * trained:
                raise ControllerConfigError(
                    f"{source}: predictor trained for {key}={trained:g}, this run has "
                    f"{key}={current:g} (beyond +-{MASS_TOLERANCE:.0%}); retrain with `cranetwin train`")


def training_pairs(u: np.ndarray, y: np.ndarray, episode_starts: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Regressor rows from sampled sequences.

    ``u``, ``y`` (n,) per control step, ``episode_starts`` boolean (n,): histories never reach
    across an episode boundary. Returns u-history (k, 3), y-history (k, 8), y(t+1) (k,) and
    the sample index t of each row.
    """
    lag = max(N_INPUTS, N_OUTPUTS) - 1
    seg = np.cumsum(episode_starts)
    rows = [t for t in range(lag, len(u) - 1) if seg[t - lag] == seg[t + 1]]
    idx = np.array(rows)
    u_hist = np.stack([u[idx - k] for k in range(N_INPUTS)], axis=1)
    y_hist = np.stack([y[idx - k] for k in range(N_OUTPUTS)], axis=1)
    return u_hist, y_hist, y[idx + 1], idx
