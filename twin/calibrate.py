"""Least-squares calibration of the twin to rig recordings (`cranetwin calibrate`).

Fitted: the sway's hinge damping and a rope-length offset -- the two things the kinematic
replay shows to be wrong (the recorded swing decays and is shorter than the twin's). Both enter
the kinematic replay; the residual is the sway error over every given recording, sampled at the
control rate. Uncertainty: one standard deviation from the Gauss-Newton covariance
(J^T J)^-1 s^2 at the optimum.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from twin.config import CraneConfig
from twin.errors import UserError
from twin.recording import Recording
from twin.replay import RigParams, kinematic_replay, nrmse

BOUNDS = ([0.0, -0.15], [0.3, 0.15])


def calibrate(recs: list[Recording], cfg: CraneConfig, progress=None) -> dict:
    def residual(p: np.ndarray) -> np.ndarray:
        params = RigParams(float(p[0]), float(p[1]))
        out = []
        for rec in recs:
            r = kinematic_replay(rec, cfg, params=params)
            out.append(r["sim"][:, 2] - r["recorded"][:, 2])
        if progress is not None:
            progress(params)
        return np.concatenate(out)

    before = residual(np.array([0.0, 0.0]))
    # start inside the bounds: at the damping bound the first step would not move
    fit = least_squares(residual, np.array([0.01, -0.01]), bounds=BOUNDS, x_scale=[0.01, 0.01],
                        diff_step=0.05, max_nfev=40)
    dof = max(1, len(fit.fun) - len(fit.x))
    s2 = float(fit.fun @ fit.fun) / dof
    try:
        cov = np.linalg.inv(fit.jac.T @ fit.jac) * s2
        sd = np.sqrt(np.diag(cov))
    except np.linalg.LinAlgError:
        sd = np.full(2, math.nan)
    return {
        "sway_damping": float(fit.x[0]), "sway_damping_sd": float(sd[0]),
        "length_offset": float(fit.x[1]), "length_offset_sd": float(sd[1]),
        "rms_before_rad": float(np.sqrt(np.mean(before**2))),
        "rms_after_rad": float(np.sqrt(np.mean(fit.fun**2))),
        "evaluations": int(fit.nfev), "recordings": [r.label for r in recs],
    }


def save_params(result: dict, path: Path, rig: str, overwrite: bool) -> None:
    path = Path(path)
    if path.exists() and not overwrite:
        raise UserError(f"{path}: exists; pass --overwrite or choose another -o")
    lines = [f"# cranetwin calibrate on {', '.join(result['recordings'])}", f'rig = "{rig}"',
             f"sway_damping = {result['sway_damping']!r}  # +- {result['sway_damping_sd']:.3g} N m s/rad",
             f"length_offset = {result['length_offset']!r}  # +- {result['length_offset_sd']:.3g} m",
             f"# sway RMS {result['rms_before_rad']:.4g} -> {result['rms_after_rad']:.4g} rad"]
    path.write_text("\n".join(lines) + "\n")


def load_params(path: Path | None, rig: str) -> RigParams:
    if path is None:
        return RigParams()
    from twin.config import read_toml

    data = read_toml(path, "params")
    if data.get("rig", rig) != rig:
        raise UserError(f"{path}: field 'rig': calibrated for '{data['rig']}', not '{rig}'; "
                        "pass the matching --rig")
    try:
        return RigParams(float(data.get("sway_damping", 0.0)), float(data.get("length_offset", 0.0)))
    except (TypeError, ValueError):
        raise UserError(f"{path}: sway_damping and length_offset must be numbers") from None


def unseen_nrmse(recs: list[Recording], cfg: CraneConfig, params: RigParams) -> list[float]:
    """Whole-recording sway NRMSE of each recording under ``params``."""
    out = []
    for rec in recs:
        r = kinematic_replay(rec, cfg, params=params)
        out.append(nrmse(r["sim"][:, 2], r["recorded"][:, 2]))
    return out
