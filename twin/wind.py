"""Wind disturbance of Eq. 21."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

#: Harmonic weights of Eq. 21: F = p (3 sin wt + 7 sin 2wt + 5 sin 3wt + 4 sin 4wt).
EQ21_WEIGHTS = (3.0, 7.0, 5.0, 4.0)


def wind_force(t: float, p: float, omega: float) -> float:
    """Wind force magnitude of Eq. 21.

    Parameters
    ----------
    t : float
        Time since the wind started [s].
    p : float
        Wind magnitude [N]; the peak force is 16.04 p.
    omega : float
        Fundamental angular frequency [rad/s].

    Returns
    -------
    float
        Force [N] along the wind direction.
    """
    return p * sum(w * math.sin((k + 1) * omega * t) for k, w in enumerate(EQ21_WEIGHTS))


class Wind(BaseModel):
    """Eq. 21 wind on the container, along a fixed horizontal direction.

    The paper gives no values for p and omega. The default p = 0.005 N peaks at 0.080 N, which
    leans a 15 kg container by atan(0.080 / 147) = 0.031 deg: the +-0.03 deg "amplitude of swing
    after settling" of the paper's Table 5. omega = 1 rad/s gives a 6.3 s gust pattern, slower
    than the 2 s swing. Harder winds: ``--wind-p`` (0.05 N leans it 0.3 deg).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    p: float = Field(0.005, ge=0, description="wind magnitude p [N]")
    omega: float = Field(1.0, gt=0, description="fundamental frequency omega [rad/s]")
    direction: tuple[float, float] = Field((1.0, 0.0), description="horizontal unit vector")

    def force(self, t: float) -> tuple[float, float, float]:
        """World-frame force (f_x, f_y, f_z) on the container at time t [N]."""
        dx, dy = self.direction
        norm = math.hypot(dx, dy) or 1.0
        f = wind_force(t, self.p, self.omega)
        return (f * dx / norm, f * dy / norm, 0.0)


@dataclass(frozen=True)
class NoWind:
    """Still air."""

    def force(self, t: float) -> tuple[float, float, float]:
        return (0.0, 0.0, 0.0)
