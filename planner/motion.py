"""The motion the crane executes for a plan: axis-separated legs, horizontal legs ZV-shaped.

The planner's knots may join a rise or a descent with travel (Fig. 2's combined sections BC and
DE). Executed as such, a swinging load would lag off the straight line. So each sloped segment
a -> b is flown as two legs -- **up first** when it rises (lift to b's height, then travel),
**travel first** when it descends (travel at a's height, then lower). Both legs stay in free
space whenever the sloped segment does, because every obstacle is a stack standing on the
ground: the legs are never lower than the segment above any point.

Vertical legs are rest-to-rest trapezoids under the hoist limits. Horizontal legs are
trapezoids under the travel limits convolved with a ZV shaper tuned to the load's swing at that
height, so the load arrives still; the lag of a swinging load then lies along the leg's own
line, and the next leg waits until the shaped motion is over.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from controllers.shaping import ShapedProfile, zv_shaper
from controllers.trajectory import Trapezoid
from planner.plan import TimedPath


def axis_separated(knots: Sequence[Sequence[float]]) -> np.ndarray:
    """Knots with every sloped segment split into vertical and horizontal legs (see above)."""
    k = np.asarray(knots, dtype=float)
    out = [k[0]]
    for a, b in zip(k[:-1], k[1:]):
        flat = math.hypot(b[0] - a[0], b[1] - a[1]) > 1e-9
        dz = b[2] - a[2]
        if flat and dz > 1e-9:
            out.append(np.array([a[0], a[1], b[2]]))
        elif flat and dz < -1e-9:
            out.append(np.array([b[0], b[1], a[2]]))
        out.append(b)
    return np.array(out)


class ExecutedPath(TimedPath):
    """Time-parameterised container-centre reference of the axis-separated legs.

    ``pendulum_length(z)`` gives the load's equivalent pendulum length [m] when its centre is at
    height z; it sets each horizontal leg's shaper.
    """

    def __init__(self, knots, v_max: float, a_max: float, hoist_v_max: float,  # noqa: PLW0231
                 hoist_a_max: float, pendulum_length: Callable[[float], float], g: float,
                 t0: float = 0.0):
        # Not TimedPath.__init__: the legs differ; sampling and breakpoints are shared.
        self.knots = axis_separated(knots)
        self.legs = []
        t = t0
        for a, b in zip(self.knots[:-1], self.knots[1:]):
            d = b - a
            length = float(np.linalg.norm(d))
            if length < 1e-12:
                continue
            u = d / length
            if abs(u[2]) > 0.5:  # vertical leg
                prof = Trapezoid(0.0, length, hoist_v_max, hoist_a_max, t)
                duration = prof.duration
            else:
                omega = math.sqrt(g / pendulum_length(a[2]))
                prof = ShapedProfile(Trapezoid(0.0, length, v_max, a_max, t), *zv_shaper(omega))
                duration = prof.duration
            self.legs.append((t, a, u, prof))
            t += duration
        self.t0, self.duration = t0, t - t0
