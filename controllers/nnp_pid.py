"""NN auto-tuner (Fig. 9, Eqs. 23-28) and the NNP-PID controller (Fig. 8).

Each control step:

1. the tuner (15 inputs, 38 sigmoid hidden units, 15 linear outputs) maps, per loop (position,
   angle, length), the error, its change, the predicted output's distance to the setpoint,
   the output and the setpoint (both from the start) to the 15 parameters of Eq. 22;
2. the 2-DOF PID of :mod:`controllers.pid2dof` computes u(t) with them;
3. the NN predictor gives the outputs two steps ahead under u(t) (Fig. 7);
4. the tuner learns online by momentum back-propagation (Eq. 24: learning rate eta, momentum
   epsilon) of E = 1/2 sum w (y_d - y_hat)^2 (Eq. 23), the chain of Eq. 25 running through the
   predictor's Jacobian d y_hat / d u (autograd) and d u / d gains (Eq. 22 is linear in them).

Departures from the paper, each for a reason:

* outputs are offsets around the fixed-gain tuning, g = g0 + s o, clipped to a safe box, and
  the output layer starts at zero: the controller starts as the fixed-gain PID (the paper's
  "initial weights 0.5" make every hidden unit identical and the first gains arbitrary);
* E is in SI units as Eq. 23 prints it, but the default learning rate is eta = 0.03, not the
  paper's 0.9: on the twin (transfer, 10 kg) 0.9 doubles the peak sway (7.5 deg against the
  fixed PID's 3.5 deg, measured), 0.01 lowers it to 3.05 deg and 0.03 to 2.74 deg, settling
  in 10.3 s against 9.7 s -- the paper's own trade (Table 4); the weight gradient is clipped to
  a norm of 1;
* a non-finite tuner output restores the last finite weights and gains and is logged on
  ``/controller/event``: never a NaN into the drive.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch
from torch import nn

from controllers.base import ControllerConfigError, PlantInfo
from controllers.nn_predictor import CranePredictor
from controllers.pid2dof import GAIN_NAMES, IncrementalLoop, LoopGains, TwoDofGains, TwoDofPid

N_FEATURES = 15
HIDDEN = 38
#: Scale of each loop's error in Eq. 23: 1 = SI units (m, rad, m), as the paper prints it.
LOOP_SCALES = (1.0, 1.0, 1.0)
#: Error weights of Eq. 23's three terms.
LOOP_WEIGHTS = (1.0, 1.0, 0.2)
#: Floor of each parameter's adaptation scale (gains that start at 0 may still grow).
_FLOORS = np.array([10, 1, 10, 0.2, 0.2, 10, 0.5, 10, 0.2, 0.2, 500, 100, 100, 0.2, 0.2], float)
_IS_WEIGHT = np.array([p.endswith(("alpha", "beta")) for p in GAIN_NAMES])


def _schema(title: str, names: list[str]) -> dict[str, Any]:
    return {"title": title, "type": "object",
            "properties": {n: {"type": "number"} for n in ["t", *names]}}


class AutoTuner(nn.Module):
    """Fig. 9: 15 inputs, 38 sigmoid hidden units, 15 linear outputs."""

    def __init__(self, seed: int = 0):
        super().__init__()
        torch.manual_seed(seed)
        self.hidden = nn.Linear(N_FEATURES, HIDDEN)
        self.out = nn.Linear(HIDDEN, N_FEATURES)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)
        self.double()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.out(torch.sigmoid(self.hidden(x)))


class NnpPid:
    """NNP-PID (CLI name ``nnp-pid``): predictor + auto-tuner + 2-DOF PID, Fig. 8."""

    name = "nnp-pid"
    extra_topics = {
        "/controller/gains": _schema("cranetwin.Gains", list(GAIN_NAMES)),
        "/controller/prediction": _schema("cranetwin.Prediction",
                                          ["x_hat", "theta_x_hat", "x_dot_hat", "horizon_steps"]),
        "/controller/event": {"title": "cranetwin.ControllerEvent", "type": "object",
                              "properties": {"t": {"type": "number"}, "event": {"type": "string"}}},
    }

    def __init__(self, predictor: str | Path, tuner: str | Path | None = None, *,
                 lr: float = 0.03, momentum: float = 0.5, learn: bool = True,
                 base: TwoDofGains | None = None, seed: int = 0):
        for key, value in (("lr", lr), ("momentum", momentum)):
            if not (math.isfinite(value) and value >= 0):
                raise ControllerConfigError(f"nnp-pid: field '{key}' must be finite and >= 0")
        self.predictor_path = Path(predictor)
        self.tuner_path = Path(tuner) if tuner else None
        self.lr, self.momentum, self.learn, self.seed = lr, momentum, learn, seed
        self.base = base or TwoDofGains()
        self.predictor = CranePredictor.load(self.predictor_path)
        #: Tuner weights to start from (pretraining hands them on between episodes).
        self.initial_state: dict[str, torch.Tensor] | None = None
        self.reference: dict[str, float] = {}
        self._messages: dict[str, dict[str, Any]] = {}

    def config(self) -> dict[str, Any]:
        return {"predictor": str(self.predictor_path), "tuner": str(self.tuner_path or ""),
                "lr": self.lr, "momentum": self.momentum, "learn": self.learn,
                "base_gains": self.base.as_dict(), "predictor_training": self.predictor.training.get("test")}

    # -- set-up ---------------------------------------------------------------------------------
    def reset(self, observation: Mapping[str, np.ndarray], plant: PlantInfo) -> None:
        torch.set_num_threads(1)
        self.predictor.check_plant(plant, str(self.predictor_path))
        self.plant = plant
        self.pid = TwoDofPid(self.base, reference="step")
        self.pid.reset(observation, plant)
        self.tuner = AutoTuner(self.seed)
        if self.initial_state is not None:
            self.tuner.load_state_dict(self.initial_state)
        elif self.tuner_path is not None:
            self.tuner.load_state_dict(load_tuner(self.tuner_path))
        self.opt = torch.optim.SGD(self.tuner.parameters(), lr=self.lr, momentum=self.momentum)
        g0 = self.base.vector()
        self._g0 = torch.as_tensor(g0)
        self._scale = torch.as_tensor(np.where(_IS_WEIGHT, _FLOORS, np.maximum(0.5 * np.abs(g0), _FLOORS)))
        self._lo = torch.as_tensor(np.where(_IS_WEIGHT, 0.0, 0.0))
        self._hi = torch.as_tensor(np.where(_IS_WEIGHT, 1.0, 3.0 * np.abs(g0) + 2 * _FLOORS))
        self._safe_state = {k: v.clone() for k, v in self.tuner.state_dict().items()}
        self._safe_gains = g0.copy()
        pos, sway, vel = (observation[k].tolist() for k in ("position", "sway", "velocity"))
        self._start = pos
        self._target = observation["target"].tolist()
        self._u_hist = np.zeros(3)
        self._theta_hist = np.full(8, sway[0])
        self._speed_hist = np.full(8, vel[0])
        self._prev_err = [self._target[0] - pos[0], -sway[0], self._target[2] - pos[2]]
        self._y_hat = [pos[0], sway[0]]
        self.events = 0

    # -- one control step -----------------------------------------------------------------------
    def _features(self, pos, sway) -> torch.Tensor:
        y = (pos[0], sway[0], pos[2])
        y_d = (self._target[0], 0.0, self._target[2])
        y_hat = (self._y_hat[0], self._y_hat[1], pos[2])
        y0 = (self._start[0], 0.0, self._start[2])
        f = []
        for i, s in enumerate(LOOP_SCALES):
            e = y_d[i] - y[i]
            f += [e / s, (e - self._prev_err[i]) / s * 10, (y_hat[i] - y_d[i]) / s,
                  (y[i] - y0[i]) / s, (y_d[i] - y0[i]) / s]
        return torch.as_tensor(np.clip(f, -10, 10))

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        pos = observation["position"].tolist()
        sway = observation["sway"].tolist()
        vel = observation["velocity"].tolist()
        self._theta_hist = np.concatenate([[sway[0]], self._theta_hist[:-1]])
        self._speed_hist = np.concatenate([[vel[0]], self._speed_hist[:-1]])
        T = self.plant.control_period
        memories = self.pid.loop_state()
        u_prev = list(self.pid._u)

        out = self.tuner(self._features(pos, sway))
        gains_t = torch.minimum(torch.maximum(self._g0 + self._scale * out, self._lo), self._hi)
        gains = gains_t.detach().numpy()
        if not np.all(np.isfinite(gains)):
            self.tuner.load_state_dict(self._safe_state)
            gains = self._safe_gains.copy()
            gains_t = torch.as_tensor(gains)
            self.events += 1
            self._messages["/controller/event"] = {"event": "tuner output not finite; "
                                                   "restored last safe weights and gains"}
        u = self.pid(observation, TwoDofGains.from_vector(gains))

        # Eq. 22 is linear in the gains: u(t) = u(t-1) + S . gains, with S from the loop memories.
        r = self.pid._setpoints(float(observation["time"][0]))
        ys = (pos[0], sway[0], pos[2])
        es = (r[0] - pos[0], -sway[0], r[2] - pos[2])
        sens = [IncrementalLoop.sensitivity(es[i], ys[i], *memories[i], self._loop_gains(gains, i), T)
                for i in range(3)]
        s_lin = torch.as_tensor(np.concatenate(sens))
        sign = torch.as_tensor(np.repeat([1.0, -1.0, 1.0], 5))
        du = s_lin * sign * gains_t
        u_x = u_prev[0] + du[:10].sum()
        u_l = u_prev[2] + du[10:].sum()
        # the applied value, with the gradient of the unsaturated law (none once saturated)
        saturated = abs(u[0]) >= self.plant.f_x_max
        u_now = torch.as_tensor(float(u[0])) if saturated else u_x - u_x.detach() + float(u[0])
        u_hist = torch.cat([u_now.reshape(1), torch.as_tensor(self._u_hist[:2])])
        pred = self.predictor.predict(u_hist, torch.as_tensor(self._theta_hist),
                                      torch.as_tensor(self._speed_hist), pos[0])
        if self.learn:
            self._learn(pred, u_l, pos)
        self._u_hist = np.concatenate([[u[0]], self._u_hist[:-1]])
        self._prev_err = [self._target[0] - pos[0], -sway[0], self._target[2] - pos[2]]
        self._y_hat = [float(pred["x"].detach()), float(pred["theta"].detach())]
        if np.all(np.isfinite(gains)):
            self._safe_gains = gains.copy()
        self.reference = self.pid.reference
        self._messages["/controller/gains"] = dict(zip(GAIN_NAMES, gains.tolist()))
        self._messages["/controller/prediction"] = {
            "x_hat": self._y_hat[0], "theta_x_hat": self._y_hat[1],
            "x_dot_hat": float(pred["speed"].detach()), "horizon_steps": 2}
        return u

    @staticmethod
    def _loop_gains(gains: np.ndarray, loop: int) -> LoopGains:
        return LoopGains(*gains[5 * loop: 5 * loop + 5].tolist())

    def _learn(self, pred: dict[str, torch.Tensor], u_l: torch.Tensor, pos) -> None:
        """Eqs. 23-28: one momentum back-propagation step on the tuner."""
        sx, sa, sl = LOOP_SCALES
        wx, wa, wl = LOOP_WEIGHTS
        T = self.plant.control_period
        # length loop: no predictor, Eq. 10's d l(t+2) / d u = 2 T^2 / (M_l + m)
        l_hat = pos[2] + 2 * T * T / (self.plant.M_l + self.plant.m) * (u_l - u_l.detach())
        E = 0.5 * (wx * ((self._target[0] - pred["x"]) / sx) ** 2
                   + wa * (pred["theta"] / sa) ** 2
                   + wl * ((self._target[2] - l_hat) / sl) ** 2)
        self.opt.zero_grad()
        E.backward()
        nn.utils.clip_grad_norm_(self.tuner.parameters(), 1.0)
        finite = all(torch.all(torch.isfinite(p.grad)) for p in self.tuner.parameters()
                     if p.grad is not None)
        if finite:
            self._safe_state = {k: v.clone() for k, v in self.tuner.state_dict().items()}
            self.opt.step()
        else:
            self.events += 1
            self._messages["/controller/event"] = {"event": "non-finite tuner gradient; step skipped"}

    def extra_messages(self) -> dict[str, dict[str, Any]]:
        out, self._messages = self._messages, {}
        return out

    def tuner_state(self) -> dict[str, torch.Tensor]:
        return self.tuner.state_dict()


def save_tuner(state: dict[str, torch.Tensor], path: str | Path, info: dict[str, Any]) -> None:
    torch.save({"kind": "cranetwin.tuner", "format": 1, "state": state, "info": info}, path)


def load_tuner(path: str | Path) -> dict[str, torch.Tensor]:
    path = Path(path)
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise ControllerConfigError(f"{path}: no tuner weights; make them with `cranetwin train`") from None
    except Exception as exc:
        raise ControllerConfigError(f"{path}: not tuner weights ({type(exc).__name__})") from None
    if not isinstance(blob, dict) or blob.get("kind") != "cranetwin.tuner":
        raise ControllerConfigError(f"{path}: not cranetwin tuner weights")
    state = blob["state"]
    shapes = {"hidden.weight": (HIDDEN, N_FEATURES), "out.weight": (N_FEATURES, HIDDEN)}
    for key, shape in shapes.items():
        if key not in state or tuple(state[key].shape) != shape:
            raise ControllerConfigError(f"{path}: tuner weights of the wrong shape for {key}; "
                                        f"need {shape}")
    return state
