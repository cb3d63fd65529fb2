"""Rest-to-rest reference profiles under speed and acceleration limits."""

from __future__ import annotations

import math
from dataclasses import dataclass


def min_transfer_time(distance: float, v_max: float, a_max: float) -> float:
    """Rigid-body minimum time of a rest-to-rest move (bang-coast-bang).

    Parameters
    ----------
    distance : float
        Move length [m]; the sign is ignored.
    v_max : float
        Speed limit [m/s].
    a_max : float
        Acceleration limit [m/s^2].

    Returns
    -------
    float
        d / v_max + v_max / a_max when the move reaches v_max, else 2 sqrt(d / a_max) [s].
    """
    d = abs(distance)
    if d * a_max >= v_max**2:
        return d / v_max + v_max / a_max
    return 2.0 * math.sqrt(d / a_max)


@dataclass(frozen=True)
class Trapezoid:
    """Trapezoidal-velocity move from ``start`` to ``end`` beginning at ``t0``.

    ``sample(t)`` gives (position [m], velocity [m/s], acceleration [m/s^2]).
    """

    start: float
    end: float
    v_max: float
    a_max: float
    t0: float = 0.0

    @property
    def duration(self) -> float:
        return min_transfer_time(self.end - self.start, self.v_max, self.a_max)

    def breakpoints(self) -> list[float]:
        """Times [s] where the acceleration jumps."""
        dist = abs(self.end - self.start)
        if dist == 0:
            return []
        v = min(self.v_max, math.sqrt(dist * self.a_max))
        t_acc, T = v / self.a_max, self.duration
        return [self.t0, self.t0 + t_acc, self.t0 + T - t_acc, self.t0 + T]

    def sample(self, t: float) -> tuple[float, float, float]:
        d = self.end - self.start
        sign = 1.0 if d >= 0 else -1.0
        dist = abs(d)
        a = self.a_max
        v = min(self.v_max, math.sqrt(dist * a))  # peak speed actually reached
        t_acc = v / a if a > 0 else 0.0
        T = self.duration
        tau = t - self.t0
        if dist == 0 or tau <= 0:
            return self.start, 0.0, 0.0
        if tau >= T:
            return self.end, 0.0, 0.0
        if tau < t_acc:
            s, sd, sdd = 0.5 * a * tau**2, a * tau, a
        elif tau < T - t_acc:
            s, sd, sdd = 0.5 * a * t_acc**2 + v * (tau - t_acc), v, 0.0
        else:
            r = T - tau
            s, sd, sdd = dist - 0.5 * a * r**2, a * r, -a
        return self.start + sign * s, sign * sd, sign * sdd
