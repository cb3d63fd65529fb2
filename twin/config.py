"""Validated crane configuration: the numbers every run starts from.

A :class:`CraneConfig` holds the rig geometry, masses, damping, actuator and motion limits and the
simulation rates. Presets are named (``paper``, ``paper-15kg``); a TOML file may override any
field (``cranetwin run --config my_rig.toml``). Every field is checked on load so a bad value ends
in one line naming the file and field, never in a MuJoCo traceback.

Units are SI throughout: m, kg, s, N, N s/m.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from twin.errors import UserError

#: Mass MuJoCo gets for a body the paper treats as massless (a zero mass is rejected by the
#: compiler for moving bodies). 1e-6 kg against a 4.2 kg trolley is a 2.4e-7 relative change.
NEGLIGIBLE_MASS = 1e-6


#: The rope pivot hangs this far below the rail height (models/crane.xml) [m].
PIVOT_DROP = 0.03


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Rig(_Section):
    """Frame of the lab ATC simulator, Sec. 6.1 (W3580 x D540 x H1640 mm)."""

    length: float = Field(3.58, gt=0, description="travel rail length along x [m]")
    depth: float = Field(0.54, gt=0, description="traverse span along y [m]")
    height: float = Field(1.64, gt=0, description="rail height; the rope pivot hangs below it [m]")


class Container(_Section):
    """The load. Sec. 6.1 box W600 x D240 x H130 mm, 10 kg (Table 3) or 15 kg (Sec. 5)."""

    mass: float = Field(10.0, gt=0, description="container mass m [kg]")
    size: tuple[float, float, float] = Field(
        (0.60, 0.24, 0.13), description="full box size along x, y, z [m]"
    )

    @model_validator(mode="after")
    def _positive_size(self) -> "Container":
        if any(not (s > 0) for s in self.size):
            raise ValueError("size: every side must be > 0 m")
        return self


class Masses(_Section):
    """Moving masses behind the paper's M_x, M_y, M_l of Eq. 4.

    M_x = gantry + trolley + drive_x, M_y = trolley + drive_y, M_l = drive_l: the drive terms are
    the equivalent masses of motors and gear trains, put on the joints as MuJoCo armature.
    """

    trolley: float = Field(4.2, gt=0, description="trolley mass [kg] (Table 3)")
    gantry: float = Field(0.0, ge=0, description="gantry mass moved in x only [kg]")
    drive_x: float = Field(0.0, ge=0, description="equivalent drive mass on travel [kg]")
    drive_y: float = Field(0.0, ge=0, description="equivalent drive mass on traverse [kg]")
    drive_l: float = Field(2.0, gt=0, description="equivalent hoist drum/motor mass M_l [kg]")


class Damping(_Section):
    """Viscous coefficients of Rayleigh's function, Eq. 7, plus an optional sway damping."""

    D_x: float = Field(5.0, ge=0, description="travel damping [N s/m]")
    D_y: float = Field(5.0, ge=0, description="traverse damping [N s/m]")
    D_l: float = Field(10.0, ge=0, description="hoist damping [N s/m]")
    sway: float = Field(0.0, ge=0, description="hinge damping on both sway axes [N m s/rad]")


class Limits(_Section):
    """Actuator saturation and the motion limits references and planners must respect.

    Chosen for the paper's rig (no values are given there): 40 N moves 14.2 kg at 2.8 m/s^2,
    far past a_max, so the limit only bites on violent commands; 300 N holds a 15 kg container
    (147 N) with twice that in reserve for hoisting.
    """

    f_x: float = Field(40.0, gt=0, description="travel force limit [N]")
    f_y: float = Field(40.0, gt=0, description="traverse force limit [N]")
    f_l: float = Field(300.0, gt=0, description="hoist force limit [N]")
    v_max: float = Field(0.5, gt=0, description="travel speed limit [m/s]")
    a_max: float = Field(0.5, gt=0, description="travel acceleration limit [m/s^2]")
    hoist_v_max: float = Field(0.2, gt=0, description="hoist speed limit [m/s]")
    hoist_a_max: float = Field(0.3, gt=0, description="hoist acceleration limit [m/s^2]")
    rope_min: float = Field(0.25, gt=0, description="shortest rope length l [m]")
    rope_max: float = Field(1.35, gt=0, description="longest rope length l [m]")
    sway_max_deg: float = Field(
        45.0, gt=0, le=80, description="sway beyond this is reported as a runaway [deg]"
    )


class Sim(_Section):
    """Integration and control rates."""

    timestep: float = Field(0.001, gt=0, le=0.05, description="physics step [s]")
    control_period: float = Field(0.01, gt=0, le=1.0, description="controller period [s]")
    integrator: str = Field("RK4", pattern="^(Euler|RK4|implicit|implicitfast)$")
    g: float = Field(9.8, gt=0, description="gravitational acceleration [m/s^2] (Table 3)")

    @model_validator(mode="after")
    def _period_is_multiple(self) -> "Sim":
        ratio = self.control_period / self.timestep
        if ratio < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(
                f"control_period: {self.control_period} s is not a whole multiple of "
                f"timestep {self.timestep} s; pick a timestep that divides it"
            )
        return self

    @property
    def substeps(self) -> int:
        return int(round(self.control_period / self.timestep))


class CraneConfig(_Section):
    """Everything the twin needs to build a crane. See docs/model.md for each choice."""

    name: str = "paper"
    rig: Rig = Rig()
    container: Container = Container()
    masses: Masses = Masses()
    damping: Damping = Damping()
    limits: Limits = Limits()
    sim: Sim = Sim()
    rope_length: float = Field(1.0, gt=0, description="initial rope length l0 [m]")
    point_mass: bool = Field(
        False, description="Sec. 2 assumptions: point-mass load at the rope end, massless rope"
    )

    @model_validator(mode="after")
    def _consistent(self) -> "CraneConfig":
        lim = self.limits
        if lim.rope_min >= lim.rope_max:
            raise ValueError("limits.rope_min: must be below limits.rope_max")
        if not lim.rope_min <= self.rope_length <= lim.rope_max:
            raise ValueError(
                f"rope_length: {self.rope_length} m lies outside "
                f"[{lim.rope_min}, {lim.rope_max}] m of limits.rope_min/rope_max"
            )
        if lim.rope_max + self.container.size[2] > self.rig.height - PIVOT_DROP + 1e-9:
            raise ValueError("limits.rope_max: the container would go through the floor; shorten it")
        return self

    # -- the paper's lumped parameters ----------------------------------------------------------
    @property
    def M_x(self) -> float:
        return self.masses.gantry + self.masses.trolley + self.masses.drive_x

    @property
    def M_y(self) -> float:
        return self.masses.trolley + self.masses.drive_y

    @property
    def M_l(self) -> float:
        return self.masses.drive_l

    def paper_parameters(self) -> dict[str, float]:
        """The lumped parameters of Eqs. 4-12 as a plain dict (keys as in the paper)."""
        return {
            "M_x": self.M_x,
            "M_y": self.M_y,
            "M_l": self.M_l,
            "m": self.container.mass,
            "D_x": self.damping.D_x,
            "D_y": self.damping.D_y,
            "D_l": self.damping.D_l,
            "g": self.sim.g,
        }

    def with_overrides(self, **sections: dict[str, Any]) -> "CraneConfig":
        """A copy with some fields replaced, validated again (``container={"mass": 15}``)."""
        return CraneConfig.model_validate(_merged(self.model_dump(), sections))


PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "paper-15kg": {"name": "paper-15kg", "container": {"mass": 15.0}},
    # The lab rig of ../shared/rig-recordings (rig-parameters.json): measured trolley 2.0 kg,
    # container 1.128 kg, g 9.81; the rig authors' fitted trolley and cable damping. A 2-D rig:
    # the traverse is not driven. Its small load is taken as a point mass (its free swing
    # matches the coupled point-mass period, recordings README). Twin x = recorded x + 0.3 m.
    "lab-gantry-2d": {
        "name": "lab-gantry-2d",
        "rig": {"length": 1.9, "depth": 0.2, "height": 0.9},
        "container": {"mass": 1.128, "size": (0.08, 0.08, 0.06)},
        "masses": {"trolley": 2.0, "gantry": 0.0, "drive_l": 0.5},
        "damping": {"D_x": 7.70, "D_y": 7.70, "D_l": 3.36, "sway": 0.0},
        "limits": {"f_x": 60.0, "f_y": 20.0, "f_l": 60.0, "v_max": 0.6, "a_max": 1.5,
                   "hoist_v_max": 0.3, "hoist_a_max": 1.0, "rope_min": 0.2, "rope_max": 0.75},
        "sim": {"g": 9.81},
        "rope_length": 0.45,
        "point_mass": True,
    },
}


def preset(name: str) -> CraneConfig:
    """Return a named preset; ``paper`` is Table 3 and Sec. 6.1."""
    if name not in PRESETS:
        raise UserError(f"unknown preset '{name}'; choose one of: {', '.join(PRESETS)}")
    return CraneConfig.model_validate(PRESETS[name])


_FIELD_PREFIX = re.compile(r"^([a-z_]+(?:\.[a-z_]+)*): ")


def _first_error(exc: ValidationError) -> str:
    """'field 'a.b': what is wrong; the fix' from pydantic's first error."""
    err = exc.errors()[0]
    loc = [str(p) for p in err["loc"]]
    msg = err["msg"].removeprefix("Value error, ")
    named = _FIELD_PREFIX.match(msg)  # our validators start with the field they judge
    if named:
        loc += [named.group(1)] if "." not in named.group(1) else []
        loc = loc if "." not in named.group(1) else named.group(1).split(".")
        msg = msg[named.end():]
    if "input" in err and err["type"] != "value_error" and not isinstance(err["input"], dict):
        msg += f" (got {err['input']!r})"
    if "; " not in msg:
        msg += "; fix that value"
    return f"field '{'.'.join(loc) or 'config'}': {msg}"


def validate(data: dict[str, Any], source: str = "config") -> CraneConfig:
    """Validate a config mapping; a bad field raises :class:`UserError` naming it."""
    try:
        return CraneConfig.model_validate(data)
    except ValidationError as exc:
        raise UserError(f"{source}: {_first_error(exc)}") from None


def read_toml(path: str | Path, kind: str) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable or malformed ``kind`` file is a UserError."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise UserError(f"{path}: no such {kind} file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read {kind} file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{path}: not valid TOML ({exc})") from None


def _merged(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` laid over it, one level of sections deep."""
    out = dict(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out


def load(path: str | Path | None = None, base: str = "paper") -> CraneConfig:
    """Load a TOML file over a preset. ``None`` gives the preset itself."""
    cfg = preset(base)
    if path is None:
        return cfg
    return validate(_merged(cfg.model_dump(), read_toml(path, "config")), str(path))
