"""The paper's 2-DOF PID (Eq. 20) in its discrete incremental form (Eq. 22), three loops.

Per loop, with e = r - y, sample period T and continuous-time gains Kp, Ki, Kd:

    du = Kp ((1 - alpha) de - alpha dy) + Ki T e + (Kd / T) ((1 - beta) d2e - beta d2y)

where d is the first and d2 the second backward difference. This is Eq. 22 term by term: alpha
moves proportional action from the error to the measurement (alpha = 1: I-PD), beta does the
same for the derivative (beta = 1: derivative on measurement only, no setpoint kick). Gains are
continuous-time, so a change of control period keeps the loop's behaviour (sample-time
independence).

Loops and actuators (Eq. 22 prints one u summing the three loops; on the crane's three drives):

* position loop (x; and y with the same gains, the axes being decoupled and symmetric, Sec. 2.2)
  and angle loop (theta_x; theta_y for y) both act on the trolley drive:
  f_x = u_position - u_angle. The angle loop's setpoint is 0; with positive gains a load
  swinging ahead (theta > 0) pulls the trolley after it, which removes swing energy (Eq. 11).
* length loop (l) acts on the hoist, starting from the holding force -m g (Eq. 10).

Outputs are integrated increments clipped to the force limits: the velocity form cannot wind up.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from controllers.base import ControllerConfigError, PlantInfo, require_finite
from controllers.trajectory import Trapezoid

LOOPS = ("position", "angle", "length")
PARAMS = ("kp", "ki", "kd", "alpha", "beta")
#: Names of the 15 parameters in vector order, e.g. ``position.kp`` .. ``length.beta``.
GAIN_NAMES = tuple(f"{loop}.{p}" for loop in LOOPS for p in PARAMS)


@dataclass(frozen=True)
class LoopGains:
    """Continuous-time gains of one loop: kp [N/u], ki [N/(u s)], kd [N s/u], alpha, beta [-]."""

    kp: float
    ki: float
    kd: float
    alpha: float = 0.0
    beta: float = 0.0


@dataclass(frozen=True)
class TwoDofGains:
    """The 15 parameters of Eq. 22. Defaults: the fixed-gain "PID" row.

    Tuned on the twin by a grid over position kp, ki, kd, alpha and angle kp, kd (192 runs of
    ``transfer``, best settling time): 9.67 s with swing -3.5 ~ 2.0 deg on the step setpoint,
    next to the paper's 9.75 s (Table 4).
    """

    position: LoopGains = LoopGains(kp=28.0, ki=12.0, kd=32.0, alpha=0.8, beta=1.0)
    angle: LoopGains = LoopGains(kp=0.0, ki=0.0, kd=30.0, alpha=0.0, beta=0.0)
    length: LoopGains = LoopGains(kp=3000.0, ki=500.0, kd=400.0, alpha=0.0, beta=1.0)

    def vector(self) -> np.ndarray:
        return np.array([getattr(getattr(self, loop), p) for loop in LOOPS for p in PARAMS])

    @classmethod
    def from_vector(cls, v: Sequence[float]) -> "TwoDofGains":
        v = np.asarray(v, dtype=float)
        if v.shape != (15,):
            raise ControllerConfigError(f"2-DOF PID gains: need 15 numbers, got shape {v.shape}")
        loops = [LoopGains(*v[5 * i: 5 * i + 5].tolist()) for i in range(3)]
        return cls(*loops)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = "gains") -> "TwoDofGains":
        """From ``{"position": {"kp": ..}, ..}`` (TOML tables) over the defaults."""
        unknown = sorted(set(data) - set(LOOPS))
        if unknown:
            raise ControllerConfigError(
                f"{where}: unknown loop '{unknown[0]}'; loops are {', '.join(LOOPS)}")
        base = cls()
        loops = {}
        for loop in LOOPS:
            values = dict(data.get(loop, {}))
            bad = sorted(set(values) - set(PARAMS))
            if bad:
                raise ControllerConfigError(
                    f"{where}: unknown field '{loop}.{bad[0]}'; fields are {', '.join(PARAMS)}")
            require_finite({f"{loop}.{k}": v for k, v in values.items()}, where)
            merged = {**asdict(getattr(base, loop)), **{k: float(v) for k, v in values.items()}}
            for w in ("alpha", "beta"):
                if not 0.0 <= merged[w] <= 1.0:
                    raise ControllerConfigError(f"{where}: field '{loop}.{w}' must lie in [0, 1]")
            loops[loop] = LoopGains(**merged)
        return cls(**loops)

    def as_dict(self) -> dict[str, dict[str, float]]:
        return {loop: asdict(getattr(self, loop)) for loop in LOOPS}


class IncrementalLoop:
    """Memory of one Eq. 22 loop: the last two errors and measurements."""

    __slots__ = ("e1", "e2", "y1", "y2")

    def __init__(self, e0: float, y0: float):
        self.e1 = self.e2 = e0
        self.y1 = self.y2 = y0

    def increment(self, g: LoopGains, e: float, y: float, period: float) -> float:
        de, dy = e - self.e1, y - self.y1
        d2e = e - 2 * self.e1 + self.e2
        d2y = y - 2 * self.y1 + self.y2
        du = (g.kp * ((1 - g.alpha) * de - g.alpha * dy) + g.ki * period * e
              + g.kd / period * ((1 - g.beta) * d2e - g.beta * d2y))
        self.e2, self.e1 = self.e1, e
        self.y2, self.y1 = self.y1, y
        return du

    @staticmethod
    def sensitivity(e: float, y: float, e1: float, e2: float, y1: float, y2: float,
                    g: LoopGains, period: float) -> np.ndarray:
        """d(du)/d(kp, ki, kd, alpha, beta): Eq. 22 is linear in the gains (for the tuner)."""
        de, dy = e - e1, y - y1
        d2e, d2y = e - 2 * e1 + e2, y - 2 * y1 + y2
        return np.array([
            (1 - g.alpha) * de - g.alpha * dy,
            period * e,
            ((1 - g.beta) * d2e - g.beta * d2y) / period,
            g.kp * (-de - dy),
            g.kd / period * (-d2e - d2y),
        ])


class TwoDofPid:
    """The paper's fixed-gain 2-DOF PID (CLI name ``pid``), Eqs. 20 and 22.

    ``reference``: ``step`` (the paper's experiment: the setpoint jumps to the target, the
    2-DOF weights soften the kick) or ``trapezoid`` (a rest-to-rest profile under v_max, a_max).
    """

    name = "pid"

    def __init__(self, gains: TwoDofGains | None = None, reference: str = "step"):
        if reference not in ("step", "trapezoid"):
            raise ControllerConfigError(f"reference: '{reference}' is not step or trapezoid")
        self.gains = gains or TwoDofGains()
        self.reference_kind = reference
        self.reference: dict[str, float] = {}

    def config(self) -> dict[str, Any]:
        return {"reference": self.reference_kind, **self.gains.as_dict()}

    def reset(self, observation: Mapping[str, np.ndarray], plant: PlantInfo) -> None:
        self.plant = plant
        pos = observation["position"].tolist()
        sway = observation["sway"].tolist()
        target = observation["target"].tolist()
        self._t0 = float(observation["time"][0])
        self._target = target
        self._start = pos
        self._profiles = [Trapezoid(pos[i], target[i], v, a, self._t0) for i, (v, a) in
                          enumerate(((plant.v_max, plant.a_max), (plant.v_max, plant.a_max),
                                     (plant.hoist_v_max, plant.hoist_a_max)))]
        # Memories as if the crane had rested here with its setpoint on itself: the move's
        # setpoint change is then seen by the first increment, as Eq. 22 sees a step.
        self._pos = [IncrementalLoop(0.0, pos[i]) for i in range(2)]
        self._ang = [IncrementalLoop(-sway[i], sway[i]) for i in range(2)]
        self._len = IncrementalLoop(0.0, pos[2])
        self._u = [0.0, 0.0, -plant.m * plant.g]
        self._limits = (plant.f_x_max, plant.f_y_max, plant.f_l_max)

    def _setpoints(self, t: float) -> list[float]:
        if self.reference_kind == "step":
            return list(self._target)
        return [p.sample(t)[0] for p in self._profiles]

    def loop_state(self) -> list[tuple[float, float, float, float]]:
        """(e1, e2, y1, y2) of the x position, theta_x angle and length loops, for the tuner."""
        return [(lp.e1, lp.e2, lp.y1, lp.y2) for lp in (self._pos[0], self._ang[0], self._len)]

    def __call__(self, observation: Mapping[str, np.ndarray], gains: TwoDofGains | None = None
                 ) -> np.ndarray:
        g = gains or self.gains
        T = self.plant.control_period
        t = float(observation["time"][0])
        pos = observation["position"].tolist()
        sway = observation["sway"].tolist()
        r = self._setpoints(t)
        du = [0.0, 0.0, 0.0]
        for axis in range(2):
            du[axis] = (self._pos[axis].increment(g.position, r[axis] - pos[axis], pos[axis], T)
                        - self._ang[axis].increment(g.angle, -sway[axis], sway[axis], T))
        du[2] = self._len.increment(g.length, r[2] - pos[2], pos[2], T)
        for i in range(3):
            self._u[i] = min(max(self._u[i] + du[i], -self._limits[i]), self._limits[i])
        self.reference = {
            "x": r[0], "y": r[1], "l": r[2], "theta_x": 0.0, "theta_y": 0.0,
            "x_dot": 0.0, "y_dot": 0.0, "l_dot": 0.0,
            "target_x": self._target[0], "target_y": self._target[1], "target_l": self._target[2],
        }
        if self.reference_kind == "trapezoid":
            for key, prof in zip(("x_dot", "y_dot", "l_dot"), self._profiles):
                self.reference[key] = prof.sample(t)[1]
        return np.array(self._u)
