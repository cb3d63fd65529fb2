"""Least-squares calibration of the twin to rig recordings (`cranetwin calibrate`).

Fitted, kinematic stage: the sway's hinge damping, a rope-length offset and the sway sensor's
lag -- what the kinematic replay shows to be wrong (the recorded swing decays, is shorter than
the twin's, and trails and undershoots it at each start and stop of the trolley). All three
enter the kinematic replay; the residual is the sway error over every given recording, sampled at the
control rate. Uncertainty: one standard deviation from the Gauss-Newton covariance
(J^T J)^-1 s^2 at the optimum.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from twin.config import CraneConfig
from twin.drive import measured_volts_per_count, rope_length_from_voltage
from twin.errors import UserError
from twin.recording import Recording
from twin.replay import RigParams, command_replay, drive_inputs, kinematic_replay

KINEMATIC_FIT = ("sway_damping", "length_offset", "sway_sensor_lag")
BOUNDS = ([0.0, -0.15, 0.0], [0.3, 0.15, 1.0])


#: A recording takes part in the sway fit only if its trolley travels: the sway the fit explains
#: is the response to trolley motion; the hoist steps barely swing (std ~5 mrad) and hoist
#: trial 1 has a sensor fault that holds the sway at +0.12 rad for 5 s.
MIN_TROLLEY_TRAVEL = 0.05


def moves_trolley(rec: Recording) -> bool:
    return float(np.ptp(rec.channels["trolley_position"])) > MIN_TROLLEY_TRAVEL


def calibrate(recs: list[Recording], cfg: CraneConfig, progress=None) -> dict:
    given = recs
    recs = [r for r in recs if moves_trolley(r)]
    if not recs:
        raise UserError(f"{given[0].label}: column 'trolley_position' moves less than "
                        f"{MIN_TROLLEY_TRAVEL} m in every recording; the kinematic stage needs "
                        "a trolley move (or pass --stage drive)")

    def residual(p: np.ndarray) -> np.ndarray:
        params = RigParams(**dict(zip(KINEMATIC_FIT, (float(v) for v in p))))
        out = []
        for rec in recs:
            r = kinematic_replay(rec, cfg, params=params)
            out.append(r["sim"][:, 2] - r["recorded"][:, 2])
        if progress is not None:
            progress(params)
        return np.concatenate(out)

    before = residual(np.zeros(len(KINEMATIC_FIT)))
    # start inside the bounds: at the damping bound the first step would not move
    fit = least_squares(residual, np.array([0.01, -0.01, 0.05]), bounds=BOUNDS,
                        x_scale=[0.01, 0.01, 0.05], diff_step=0.05, max_nfev=60)
    sd = _sd_of(fit)
    out = {"rms_before_rad": float(np.sqrt(np.mean(before**2))),
           "rms_after_rad": float(np.sqrt(np.mean(fit.fun**2))),
           "evaluations": int(fit.nfev), "recordings": [r.label for r in given],
           "sway_recordings": [r.label for r in recs]}
    for name, value, sigma in zip(KINEMATIC_FIT, fit.x, sd):
        out[name], out[f"{name}_sd"] = float(value), float(sigma)
    return out


def save_params(result: dict, path: Path, rig: str, overwrite: bool) -> None:
    """params.toml: the kinematic corrections at the top, the drive constants under [drive]."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise UserError(f"{path}: exists; pass --overwrite or choose another -o")
    lines = [f"# cranetwin calibrate on {', '.join(result['recordings'])}", f'rig = "{rig}"',
             f"sway_damping = {result['sway_damping']!r}  # +- {result['sway_damping_sd']:.3g} N m s/rad",
             f"length_offset = {result['length_offset']!r}  # +- {result['length_offset_sd']:.3g} m",
             f"sway_sensor_lag = {result.get('sway_sensor_lag', 0.0)!r}  "
             f"# +- {result.get('sway_sensor_lag_sd', math.nan):.3g} s",
             f"# sway RMS {result['rms_before_rad']:.4g} -> {result['rms_after_rad']:.4g} rad"]
    drive = result.get("drive")
    if drive is not None:
        fit = result.get("drive_fit", {})
        lines.append("\n[drive]  # twin/drive.py; '+-' marks a fitted value with its one sigma")
        for name, value in drive.as_dict().items():
            sd = fit.get(f"{name}_sd")
            lines.append(f"{name} = {float(value)!r}" + (f"  # +- {sd:.3g}" if sd is not None else ""))
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def load_params(path: Path | None, rig: str) -> RigParams:
    if path is None:
        return RigParams()
    from twin.config import read_toml
    from twin.drive import DriveParams

    data = read_toml(path, "params")
    if data.get("rig", rig) != rig:
        raise UserError(f"{path}: field 'rig': calibrated for '{data['rig']}', not '{rig}'; "
                        "pass the matching --rig")
    drive = data.get("drive", {})
    if not isinstance(drive, dict):
        raise UserError(f"{path}: field 'drive' must be a table [drive]")
    unknown = sorted(set(drive) - set(DriveParams.names()))
    if unknown:
        raise UserError(f"{path}: field 'drive.{unknown[0]}' is unknown; known: "
                        f"{', '.join(DriveParams.names())}")
    try:
        values = {k: float(v) for k, v in drive.items()}
        kin = {k: float(data.get(k, 0.0)) for k in KINEMATIC_FIT}
    except (TypeError, ValueError):
        raise UserError(f"{path}: sway_damping, length_offset and [drive] values must be "
                        "numbers") from None
    bad = [k for k, v in values.items() if not np.isfinite(v) or v < 0]
    if bad:
        raise UserError(f"{path}: field 'drive.{bad[0]}' must be a finite number >= 0")
    if kin["sway_sensor_lag"] < 0:
        raise UserError(f"{path}: field 'sway_sensor_lag' must be >= 0 s")
    return RigParams(**kin, drive=DriveParams(**values))


# --- drive constants (command replay) -------------------------------------------------------

#: Fitted trolley drive constants, their bounds and scales (log-space fit: all are positive and
#: span decades in a first guess).
TROLLEY_FIT = ("force_per_volt", "drive_damping", "coulomb", "drive_mass")
TROLLEY_BOUNDS = ([0.05, 0.5, 0.01, 0.01], [1e5, 1e6, 50.0, 1e6])
#: Where the trolley fit starts: a small drive (the authors' constants scale force, damping and
#: rotor together by 1e3-1e4, a direction the data barely sees, so they are a poor start).
TROLLEY_START = (1.0, 5.0, 2.0, 3.0)
HOIST_FIT = ("rope_speed_per_volt", "hoist_dead_band", "hoist_lag")
HOIST_BOUNDS = ([1e-4, 0.0, 0.005], [0.2, 8.0, 2.0])


def fit_volts_per_count(recs: list[Recording], axis: str = "trolley") -> float | None:
    """The V/count scale of ``axis`` over every recording that logs both PWM and voltage."""
    pairs = [(r.channels[f"pwm_{axis}"], r.channels[f"{axis}_voltage"]) for r in recs
             if f"pwm_{axis}" in r.channels and f"{axis}_voltage" in r.channels]
    if not pairs:
        return None
    return measured_volts_per_count(np.concatenate([p for p, _ in pairs]),
                                    np.concatenate([v for _, v in pairs]))


def _sd_of(fit) -> np.ndarray:
    dof = max(1, len(fit.fun) - len(fit.x))
    s2 = float(fit.fun @ fit.fun) / dof
    try:
        return np.sqrt(np.diag(np.linalg.inv(fit.jac.T @ fit.jac) * s2))
    except np.linalg.LinAlgError:
        return np.full(len(fit.x), math.nan)


def calibrate_drive(recs: list[Recording], cfg: CraneConfig, params: RigParams,
                    max_evaluations: int = 100, progress=None) -> dict:
    """Least squares on trolley position of the command replay (trolley constants) and on the
    rope length of the hoist drive (hoist constants), each over the recordings that move it."""
    drive = params.drive
    for axis, name in (("trolley", "volts_per_count"), ("hoist", "hoist_volts_per_count")):
        k = fit_volts_per_count(recs, axis)
        if k is not None:
            drive = replace(drive, **{name: k})
    result: dict = {"volts_per_count": drive.volts_per_count,
                    "hoist_volts_per_count": drive.hoist_volts_per_count}
    trolley = [r for r in recs if moves_trolley(r)
               and ("pwm_trolley" in r.channels or "trolley_voltage" in r.channels)]
    if trolley:
        def residual(z: np.ndarray) -> np.ndarray:
            d = replace(drive, **dict(zip(TROLLEY_FIT, np.exp(z))))
            out = [command_replay(r, cfg, params=replace(params, drive=d))
                   for r in trolley]
            if progress is not None:
                progress("trolley", d)
            return np.concatenate([o["sim"][:, 0] - o["recorded"][:, 0] for o in out])

        before = residual(np.log([max(getattr(drive, n), 0.01) for n in TROLLEY_FIT]))
        lo, hi = (np.log(b) for b in TROLLEY_BOUNDS)
        fit = least_squares(residual, np.log(TROLLEY_START), bounds=(lo, hi),
                            diff_step=0.02, max_nfev=max_evaluations)
        sd = _sd_of(fit) * np.exp(fit.x)  # delta method: sd(exp z) = exp(z) sd(z)
        drive = replace(drive, **dict(zip(TROLLEY_FIT, np.exp(fit.x))))
        result.update({n: float(getattr(drive, n)) for n in TROLLEY_FIT})
        result.update({f"{n}_sd": float(s) for n, s in zip(TROLLEY_FIT, sd)})
        result["trolley_rms_before_m"] = float(np.sqrt(np.mean(before**2)))
        result["trolley_rms_after_m"] = float(np.sqrt(np.mean(fit.fun**2)))
    hoist = [r for r in recs if np.ptp(r.channels["rope_length"]) > 0.05]
    hoist_io = []
    for r in hoist:
        grid = np.arange(r.t[0], r.t[-1], cfg.sim.control_period)
        _, v_hoist = drive_inputs(r, grid, drive)
        if v_hoist is not None:
            hoist_io.append((grid, v_hoist, np.interp(grid, r.t, r.channels["rope_length"])))
    if hoist_io:
        def residual_h(z: np.ndarray) -> np.ndarray:
            d = replace(drive, **dict(zip(HOIST_FIT, z)))
            return np.concatenate([rope_length_from_voltage(g, v, l[0], d)[0] - l
                                   for g, v, l in hoist_io])

        z0 = np.clip([getattr(drive, n) for n in HOIST_FIT], *HOIST_BOUNDS)
        before = residual_h(z0)
        fit = least_squares(residual_h, z0, bounds=HOIST_BOUNDS, x_scale=[0.01, 1.0, 0.05])
        drive = replace(drive, **dict(zip(HOIST_FIT, fit.x)))
        result.update({n: float(v) for n, v in zip(HOIST_FIT, fit.x)})
        result.update({f"{n}_sd": float(s) for n, s in zip(HOIST_FIT, _sd_of(fit))})
        result["rope_rms_before_m"] = float(np.sqrt(np.mean(before**2)))
        result["rope_rms_after_m"] = float(np.sqrt(np.mean(fit.fun**2)))
    result["drive"] = drive
    return result
