"""DC drive model of the lab rig: PWM counts -> motor voltage -> trolley force / rope speed.

Trolley (a belt on a DC motor; Sec. 2's force F_x made physical)::

    V     = volts_per_count * pwm, clipped at +-supply           [V]
    V_eff = sign(V) * max(|V| - dead_band, 0)                      [V]   (activation threshold)
    F_x   = force_per_volt * V_eff - drive_damping * x_dot         [N]
          + Coulomb friction (MuJoCo frictionloss on the travel joint: real stick-slip)
          + the drive's reflected mass (MuJoCo armature)

For an armature-controlled motor with torque constant k_t, back-EMF constant k_e, resistance R
and pulley radius r, force_per_volt = k_t / (R r) and the back-EMF part of drive_damping is
k_t k_e / (R r^2). Back-EMF and bearing viscosity are both linear in x_dot, so position data
cannot tell them apart: they are fitted as one ``drive_damping``. The rig's driver brakes at
zero PWM (the trolley stops within 0.3 s of PWM 0 in every step trial), which this term gives.

Hoist: the drum holds the 11 N load with PWM 0 in every trolley trial (rope within 3 mm over
21 s), so static friction at the drum exceeds the load; it is modelled as a speed source behind
stiction, not a torque source::

    V_avg = V_hoist lagged by hoist_lag (the drum's inertia averages the PWM)   [V]
    l_dot = rope_speed_per_volt * sign(V_avg) * max(|V_avg| - hoist_dead_band, 0)  [m/s]

The lag comes before the dead band because break-away depends on the mechanically averaged
torque: a chattering command whose mean is under the threshold does not move the drum.

Which input drives each axis: the trolley PWM, else the trolley voltage (the PlotJuggler export
has no PWM topic of its own); the hoist voltage where recorded (on the hoist steps the rope moves
with the voltage, not with the logged PWM), else the hoist PWM.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np


@dataclass(frozen=True)
class DriveParams:
    """Drive constants. The defaults are the rig authors' own (rig-parameters.json, mapped by
    :func:`from_rig_parameters`; their constants are fitted, not measured, and only their
    ratios are plausible: 68.6 t of reflected rotor for a 2 kg trolley); ``cranetwin
    calibrate`` replaces them. Dead bands are the rig's measured activation thresholds; the
    V/count scales are the median V/PWM of the step trials, which log both."""

    volts_per_count: float = 0.0130      # V per trolley PWM count
    hoist_volts_per_count: float = 0.029  # V per hoist PWM count
    supply: float = 13.3                 # V: the driver's rail
    dead_band: float = 3.0               # V, trolley_motor_activation_threshold_voltage
    force_per_volt: float = 3417.66      # N/V = k_t / (R r)
    drive_damping: float = 100777.3      # N s/m = k_t k_e / (R r^2) + b_motor / r^2 + b_trolley
    coulomb: float = 0.0                 # N: the authors' model has no Coulomb friction
    drive_mass: float = 68606.6          # kg = J_rotor / r^2
    hoist_dead_band: float = 3.0         # V, hoist_motor_activation_threshold_voltage
    rope_speed_per_volt: float = 0.024296  # m/s per V: steady state of the authors' hoist
    hoist_lag: float = 0.58007            # s: (J / r^2) / (k_t k_e / (R r^2) + b / r^2)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


def pwm_to_voltage(pwm: np.ndarray | float, p: DriveParams, hoist: bool = False) -> np.ndarray:
    """Motor voltage [V] of PWM counts, saturated at the supply rail."""
    scale = p.hoist_volts_per_count if hoist else p.volts_per_count
    return np.clip(np.asarray(pwm, dtype=float) * scale, -p.supply, p.supply)


def measured_volts_per_count(pwm: np.ndarray, volts: np.ndarray) -> float | None:
    """Median V / PWM over samples where the motor is on and its voltage settled (the logged
    voltage lags the PWM by about 0.25 s, so edges are left out); None with too few samples.
    Per recording it is that trial's supply: Sheet1_1 of the trolley steps ran at 2.4 % more
    volts per count than Sheet1, which with Coulomb friction at about 80 % of the drive force
    is 17 % more speed."""
    pwm, volts = np.asarray(pwm, dtype=float), np.asarray(volts, dtype=float)
    on = (np.abs(pwm) > 100) & (np.abs(volts) > 5.0) & (np.sign(pwm) == np.sign(volts))
    return float(np.median(volts[on] / pwm[on])) if on.sum() > 50 else None


def dead_banded(volts: np.ndarray | float, threshold: float) -> np.ndarray:
    """Voltage above the motor's activation threshold [V], zero below it (sign kept)."""
    v = np.asarray(volts, dtype=float)
    return np.sign(v) * np.maximum(np.abs(v) - threshold, 0.0)


def trolley_force(volts: np.ndarray | float, p: DriveParams) -> np.ndarray:
    """Drive force [N] on the trolley before back-EMF (that acts as joint damping)."""
    return p.force_per_volt * dead_banded(volts, p.dead_band)


def lagged(t: np.ndarray, y: np.ndarray, tau: float) -> np.ndarray:
    """First-order lag of y(t) with time constant tau [s], starting at y[0] (backward Euler:
    stable for any sample spacing); tau <= 0 returns y."""
    y = np.asarray(y, dtype=float)
    if tau <= 0:
        return y
    out = np.empty_like(y)
    out[0] = y[0]
    for k in range(1, len(t)):
        a = (t[k] - t[k - 1]) / (tau + t[k] - t[k - 1])
        out[k] = out[k - 1] + a * (y[k] - out[k - 1])
    return out


def rope_length_from_voltage(t: np.ndarray, volts: np.ndarray, l0: float,
                             p: DriveParams) -> tuple[np.ndarray, np.ndarray]:
    """Rope length [m] and speed [m/s] of the hoist behind stiction, integrated on t."""
    v_avg = lagged(t, np.concatenate([[0.0], np.asarray(volts, dtype=float)[1:]]), p.hoist_lag)
    speed = p.rope_speed_per_volt * dead_banded(v_avg, p.hoist_dead_band)
    length = float(l0) + np.concatenate([[0.0], np.cumsum(np.diff(t) * speed[1:])])
    return length, speed


def from_rig_parameters(path) -> DriveParams:
    """The drive of a rig-parameters.json (the lab rig authors' format), as DriveParams."""
    import json

    from twin.errors import UserError

    try:
        table = json.loads(open(path).read())["gantry_crane_system_model"]["parameters"]
        v = {k: float(e["value"]) for k, e in table.items()}
        t_kt, t_ke, t_r, t_rad = (v[f"trolley_motor_{k}"] for k in (
            "torque_constant", "back_emf_constant", "resistance", "pulley_radius"))
        h_kt, h_ke, h_r, h_rad = (v[f"hoist_motor_{k}"] for k in (
            "torque_constant", "back_emf_constant", "resistance", "pulley_radius"))
        t_damp = (t_kt * t_ke / (t_r * t_rad**2) + v["trolley_motor_damping_coefficient"]
                  / t_rad**2 + v["trolley_damping_coefficient"])
        h_damp = h_kt * h_ke / (h_r * h_rad**2) + v["hoist_motor_damping_coefficient"] / h_rad**2
        return DriveParams(
            dead_band=v["trolley_motor_activation_threshold_voltage"],
            force_per_volt=t_kt / (t_r * t_rad), drive_damping=t_damp,
            drive_mass=v["trolley_motor_rotator_inertia"] / t_rad**2,
            hoist_dead_band=v["hoist_motor_activation_threshold_voltage"],
            rope_speed_per_volt=h_kt / (h_r * h_rad) / h_damp,
            hoist_lag=v["hoist_motor_rotator_inertia"] / h_rad**2 / h_damp)
    except (OSError, ValueError) as exc:
        raise UserError(f"{path}: cannot read rig parameters ({exc})") from None
    except (KeyError, TypeError) as exc:
        raise UserError(f"{path}: field {exc} missing; a rig-parameters.json needs the "
                        "trolley_motor_* and hoist_motor_* entries") from None
