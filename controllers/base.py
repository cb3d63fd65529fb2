"""What every controller is: observations in, actuator forces out.

Controllers never import the twin. What they may know of the plant arrives as a
:class:`PlantInfo` of plain numbers (the same values the MCAP metadata record carries).
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields
from typing import Any, Mapping, Protocol

import numpy as np


class ControllerConfigError(ValueError):
    """A controller's configuration is unusable; the message names the field."""


@dataclass(frozen=True)
class PlantInfo:
    """Nominal plant numbers a controller may use, SI units.

    ``M_x .. g`` are the lumped parameters of Eqs. 4-12; ``f_*_max`` the actuator saturation;
    ``v_max, a_max`` the travel (x) speed and acceleration limits, ``hoist_*`` those of l;
    ``load_com_offset`` [m] how far the load's centre hangs below the rope end and
    ``load_inertia`` [kg m^2] its inertia about that centre for the theta_x swing (0 and 0 for
    the point mass).
    """

    M_x: float
    M_y: float
    M_l: float
    m: float
    D_x: float
    D_y: float
    D_l: float
    g: float
    f_x_max: float
    f_y_max: float
    f_l_max: float
    v_max: float
    a_max: float
    hoist_v_max: float
    hoist_a_max: float
    control_period: float
    load_com_offset: float = 0.0
    load_inertia: float = 0.0

    def pendulum_length(self, l: float) -> float:
        """Equivalent simple-pendulum length [m] of the load on rope ``l`` [m].

        With the pivot's motion prescribed, the swing frequency is sqrt(g / L) with
        L = (m c^2 + I) / (m c), c = l + load_com_offset and I the load's inertia about its
        centre for the swing axis. A point load gives L = l.
        """
        c = l + self.load_com_offset
        return (self.m * c * c + self.load_inertia) / (self.m * c)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "PlantInfo":
        names = [f.name for f in fields(cls) if f.name in data or f.default is MISSING]
        missing = [n for n in names if n not in data]
        if missing:
            raise ControllerConfigError(f"plant info lacks {', '.join(missing)}")
        return cls(**{n: float(data[n]) for n in names})

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


class Controller(Protocol):
    """A discrete-time crane controller.

    ``reset`` is called once with the first observation; ``__call__`` once per control period
    with the observation dict of :mod:`twin.crane` and returns ``(f_x, f_y, f_l)`` [N].
    ``reference`` is what it tracked at the last call (logged to ``/crane/reference``).

    Optional: ``extra_topics`` (topic -> JSON schema) and ``extra_messages()`` (topic ->
    payload, called after each step) let a controller log its own channels, e.g. tuned gains.
    """

    name: str
    reference: dict[str, float]

    def reset(self, observation: Mapping[str, np.ndarray], plant: PlantInfo) -> None: ...

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray: ...

    def config(self) -> dict[str, Any]: ...


def require_finite(values: Mapping[str, float], where: str) -> None:
    """Raise :class:`ControllerConfigError` naming the first NaN/inf entry."""
    for key, value in values.items():
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ControllerConfigError(f"{where}: field '{key}' must be a finite number, got {value!r}")
