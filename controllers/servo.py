"""Force-level tracking of one axis: feed-forward of the moved mass plus PD on the error."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class AxisServo:
    """f = mass a_ref + damping v_ref + bias + kp (r - p) + kd (v_ref - v) + ki int(r - p).

    ``bias`` is a constant feed-forward (the hoist's -m g of Eq. 10). The integral runs only
    while the output is inside ``limit`` (conditional anti-windup).
    """

    mass: float
    damping: float
    kp: float
    kd: float
    ki: float
    limit: float
    period: float
    bias: float = 0.0
    integral: float = 0.0

    def force(self, r: float, v_ref: float, a_ref: float, p: float, v: float,
              extra: float = 0.0) -> float:
        err = r - p
        f = (self.mass * a_ref + self.damping * v_ref + self.bias + extra
             + self.kp * err + self.kd * (v_ref - v) + self.ki * self.integral)
        clipped = min(max(f, -self.limit), self.limit)
        if clipped == f:
            self.integral += err * self.period
        return clipped
