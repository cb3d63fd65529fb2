"""Replay of a rig recording in the twin, and the fit measures.

Kinematic mode: the twin's trolley and hoist are servoed along the recorded trolley position and
rope length (stiff PD plus the recorded acceleration as feed-forward); the physics makes the sway,
which is compared with the recorded one. Command mode: the recorded motor commands drive the
twin through the drive model of :mod:`twin.drive` (the trolley is then a free body pushed by its
motor, with stick-slip friction), and all three channels are compared. Measures per channel:
NRMSE (RMS error over the recorded signal's standard deviation), correlation, and for the sway
the error of the dominant period.

Mapping (rig -> twin): x = trolley_position + X_OFFSET (the rig's zero sits at its end stop),
l = cable_length, theta_x = RIG_SWAY_SIGN * sway_angle; y and theta_y are not recorded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from twin.config import CraneConfig, preset
from twin.crane import make_physics
from twin.drive import (DriveParams, lagged, measured_volts_per_count, pwm_to_voltage,
                         rope_length_from_voltage, trolley_force)
from twin.errors import UserError
from twin.recording import RIG_SWAY_SIGN, Recording

X_OFFSET = 0.3
#: Servo bandwidth of the replayed axes [rad/s] and its damping ratio.
SERVO_OMEGA, SERVO_ZETA = 60.0, 1.0


#: Below this standard deviation a channel does not move (encoder resolution): no NRMSE.
STILL = 2e-3


def nrmse(sim: np.ndarray, rec: np.ndarray) -> float | None:
    """RMS of (sim - rec) over the standard deviation of rec; None for a channel that barely
    moves (its standard deviation is quantisation, and the ratio would mean nothing)."""
    sd = float(np.std(rec))
    return float(np.sqrt(np.mean((sim - rec) ** 2)) / sd) if sd > STILL else None


def correlation(sim: np.ndarray, rec: np.ndarray) -> float | None:
    if np.std(sim) <= STILL / 10 or np.std(rec) <= STILL:
        return None
    return float(np.corrcoef(sim, rec)[0, 1])


def dominant_period(t: np.ndarray, y: np.ndarray) -> float:
    """Period [s] of the strongest spectral peak (0.3 - 5 Hz), parabolic-interpolated."""
    dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], dt)
    v = np.interp(grid, t, y)
    v = (v - v.mean()) * np.hanning(len(v))
    n = 8 * len(v)
    spec = np.abs(np.fft.rfft(v, n))
    freqs = np.fft.rfftfreq(n, dt)
    band = (freqs > 0.3) & (freqs < 5.0)
    k = int(np.flatnonzero(band)[np.argmax(spec[band])])
    a, b, c = spec[k - 1], spec[k], spec[k + 1]
    shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    return float(1.0 / ((k + shift) * (freqs[1] - freqs[0])))


def _smoothed(t: np.ndarray, y: np.ndarray, grid: np.ndarray, width: int = 7):
    v = np.interp(grid, t, y)
    k = np.ones(width) / width
    v_s = np.convolve(np.pad(v, width // 2, mode="edge"), k, "valid")
    vd = np.gradient(v_s, grid)
    vdd = np.gradient(np.convolve(np.pad(vd, width // 2, mode="edge"), k, "valid"), grid)
    return v, vd, vdd


@dataclass(frozen=True)
class RigParams:
    """Calibrated corrections (``cranetwin calibrate``): hinge damping of the sway [N m s/rad],
    an offset added to the recorded rope length [m] (pivot and load-centre geometry the encoder
    does not see), the sway sensor's lag [s] (the logged sway is a first-order-lagged reading
    of the angle, as the logged voltage lags its PWM) and the drive constants of command
    mode."""

    sway_damping: float = 0.0
    length_offset: float = 0.0
    sway_sensor_lag: float = 0.0
    drive: DriveParams = DriveParams()


def check_rig(rec: Recording, cfg: CraneConfig, params: RigParams = RigParams()) -> None:
    """The rig must reach what the recording did: its travel and rope ranges cover the
    recorded trolley positions and rope lengths (in twin coordinates)."""
    from twin.model import travel_range

    lo, hi = travel_range(cfg)
    x = rec.channels["trolley_position"] + X_OFFSET
    length = rec.channels["rope_length"] + params.length_offset
    for column, values, (a, b), unit in (
            ("trolley_position", x, (lo, hi), "travel"),
            ("rope_length", length, (cfg.limits.rope_min, cfg.limits.rope_max), "rope range")):
        if values.min() < a - 1e-9 or values.max() > b + 1e-9:
            raise UserError(
                f"{rec.label}: column '{column}' runs {values.min():.3f}-{values.max():.3f} m in "
                f"twin coordinates, outside rig '{cfg.name}' {unit} {a:.3f}-{b:.3f} m; pass the "
                "--rig the recording was made on (lab-gantry-2d for ../shared/rig-recordings)")


def _start(rec: Recording, cfg: CraneConfig, t_range, params: RigParams):
    """Control grid, recorded (x, l, theta_x) on it in twin coordinates, and a physics placed
    at the recorded state of the first instant."""
    check_rig(rec, cfg, params)
    t_all = rec.t
    lo, hi = t_range or (float(t_all[0]), float(t_all[-1]))
    grid = np.arange(lo, hi, cfg.sim.control_period)
    x, xd, xdd = _smoothed(t_all, rec.channels["trolley_position"] + X_OFFSET, grid)
    l, ld, ldd = _smoothed(t_all, rec.channels["rope_length"] + params.length_offset, grid)
    th = RIG_SWAY_SIGN * np.interp(grid, t_all, rec.channels["sway_angle"])
    th_d = np.gradient(th, grid)
    physics = make_physics(cfg)
    physics.set_q([x[0], cfg.rig.depth / 2, l[0], th[0], 0.0],
                  [xd[0], 0.0, ld[0], th_d[0], 0.0])
    return grid, (x, xd, xdd), (l, ld, ldd), th, physics


def _hoist_servo(cfg: CraneConfig):
    mass_l = cfg.M_l + cfg.container.mass
    return mass_l, mass_l * SERVO_OMEGA**2, 2 * SERVO_ZETA * mass_l * SERVO_OMEGA


def _measure(grid, sim, recorded, params: RigParams) -> dict[str, Any]:
    """Fit measures of sim against recorded; the simulated sway is first read through the
    sway sensor's lag, as the rig's logger would have recorded it."""
    sim = sim.copy()
    sim[:, 2] = lagged(grid, sim[:, 2], params.sway_sensor_lag)
    out = {"t": grid, "sim": sim - [0.0, params.length_offset, 0.0],
           "recorded": recorded - [0.0, params.length_offset, 0.0], "channels": {}}
    for i, name in enumerate(("trolley_position", "rope_length", "sway_angle")):
        out["channels"][name] = {"nrmse": nrmse(out["sim"][:, i], out["recorded"][:, i]),
                                 "corr": correlation(out["sim"][:, i], out["recorded"][:, i])}
    p_sim, p_rec = dominant_period(grid, sim[:, 2]), dominant_period(grid, recorded[:, 2])
    out["channels"]["sway_angle"].update(
        period_s=p_sim, recorded_period_s=p_rec, period_error=(p_sim - p_rec) / p_rec)
    return out


def kinematic_replay(rec: Recording, cfg: CraneConfig | None = None,
                     t_range: tuple[float, float] | None = None,
                     params: RigParams = RigParams()) -> dict[str, Any]:
    """Replay ``rec`` (optionally only t_range) with trolley and hoist servoed along it; return
    the simulated and recorded channels on the control grid plus the fit measures."""
    cfg = (cfg or preset("lab-gantry-2d")).with_overrides(damping={"sway": params.sway_damping})
    grid, (x, xd, xdd), (l, ld, ldd), th, physics = _start(rec, cfg, t_range, params)
    m, g = cfg.container.mass, cfg.sim.g
    mass_x = cfg.M_x + m
    kp_x, kd_x = mass_x * SERVO_OMEGA**2, 2 * SERVO_ZETA * mass_x * SERVO_OMEGA
    mass_l, kp_l, kd_l = _hoist_servo(cfg)
    sim = np.zeros((len(grid), 3))
    for k in range(len(grid)):
        q, qd = physics.q(), physics.q_dot()
        sim[k] = (q[0], q[2], q[3])
        f_x = mass_x * xdd[k] + kp_x * (x[k] - q[0]) + kd_x * (xd[k] - qd[0])
        f_l = mass_l * ldd[k] - m * g + kp_l * (l[k] - q[2]) + kd_l * (ld[k] - qd[2])
        physics.data.ctrl[:] = [f_x, 0.0, f_l]
        physics.step(cfg.sim.substeps)
    return _measure(grid, sim, np.stack([x, l, th], axis=1), params)


def drive_inputs(rec: Recording, grid: np.ndarray, drive: DriveParams):
    """Trolley and hoist motor voltages [V] on grid, from the channels the drive model uses
    (:mod:`twin.drive`); the hoist is None when nothing commanded it."""
    ch = rec.channels
    if "pwm_trolley" in ch:
        # a trial that logs its voltage tells its own supply; others use the calibrated scale
        own = (measured_volts_per_count(ch["pwm_trolley"], ch["trolley_voltage"])
               if "trolley_voltage" in ch else None)
        scale = replace(drive, volts_per_count=own) if own else drive
        v_trolley = pwm_to_voltage(np.interp(grid, rec.t, ch["pwm_trolley"]), scale)
    elif "trolley_voltage" in ch:
        v_trolley = np.interp(grid, rec.t, ch["trolley_voltage"])
    else:
        raise UserError(f"{rec.label}: column 'pwm_trolley_motor' (or a trolley voltage) is "
                        "needed for --mode command; use --mode kinematic for this recording")
    if "hoist_voltage" in ch and np.any(ch["hoist_voltage"] != 0):
        v_hoist = np.interp(grid, rec.t, ch["hoist_voltage"])
    elif "pwm_hoist" in ch and np.any(ch["pwm_hoist"] != 0):
        v_hoist = pwm_to_voltage(np.interp(grid, rec.t, ch["pwm_hoist"]), drive, hoist=True)
    else:
        v_hoist = None
    return v_trolley, v_hoist


def command_replay(rec: Recording, cfg: CraneConfig | None = None,
                   t_range: tuple[float, float] | None = None,
                   params: RigParams = RigParams()) -> dict[str, Any]:
    """Replay ``rec`` from its motor commands through the drive model; every channel is the
    twin's own prediction from the state at the first instant."""
    cfg = (cfg or preset("lab-gantry-2d")).with_overrides(damping={"sway": params.sway_damping})
    drive = params.drive
    grid, (x, _, _), (l, _, _), th, physics = _start(rec, cfg, t_range, params)
    v_trolley, v_hoist = drive_inputs(rec, grid, drive)
    # the drive replaces the servo: its damping, reflected mass and stick-slip sit on the joint
    physics.named.model.dof_damping["travel"] = drive.drive_damping
    physics.named.model.dof_armature["travel"] = drive.drive_mass
    physics.named.model.dof_frictionloss["travel"] = drive.coulomb
    if v_hoist is None:
        l_cmd, ld_cmd = np.full(len(grid), l[0]), np.zeros(len(grid))
    else:
        l_cmd, ld_cmd = rope_length_from_voltage(grid, v_hoist, l[0], drive)
    force = trolley_force(v_trolley, drive)
    # the motor pushes through qfrc_applied, not the actuator: its ctrlrange is the servo's
    # limit, and the authors' constants ask for kN against kN of back-EMF
    travel_dof = int(physics.model.jnt_dofadr[physics.model.joint("travel").id])
    m, g = cfg.container.mass, cfg.sim.g
    _, kp_l, kd_l = _hoist_servo(cfg)
    sim = np.zeros((len(grid), 3))
    for k in range(len(grid)):
        q, qd = physics.q(), physics.q_dot()
        if not np.all(np.isfinite(q)):
            raise UserError(f"{rec.label}: command replay diverged at t = {grid[k]:.2f} s; "
                            "check the drive parameters in --params")
        sim[k] = (q[0], q[2], q[3])
        f_l = -m * g + kp_l * (l_cmd[k] - q[2]) + kd_l * (ld_cmd[k] - qd[2])
        physics.data.qfrc_applied[travel_dof] = force[k]
        physics.data.ctrl[:] = [0.0, 0.0, f_l]
        physics.step(cfg.sim.substeps)
    return _measure(grid, sim, np.stack([x, l, th], axis=1), params)


REPLAYS = {"kinematic": kinematic_replay, "command": command_replay}


def move_segments(rec: Recording, speed: float = 0.03, min_gap: float = 1.0) -> list[tuple[float, float]]:
    """Time spans from one move's start to the next's (the last to the end of the record)."""
    grid = np.arange(rec.t[0], rec.t[-1], 0.01)
    _, v, _ = _smoothed(rec.t, rec.channels["trolley_position"], grid, width=15)
    _, vl, _ = _smoothed(rec.t, rec.channels["rope_length"], grid, width=15)
    moving = (np.abs(v) > speed) | (np.abs(vl) > speed)
    starts, last_move = [], -math.inf
    for t, mv in zip(grid, moving):
        if mv:
            if t - last_move > min_gap:
                starts.append(float(t))
            last_move = t
    starts = [max(float(rec.t[0]), s - 0.2) for s in starts] or [float(rec.t[0])]
    ends = starts[1:] + [float(rec.t[-1])]
    return [(a, b) for a, b in zip(starts, ends) if b - a > 2.0]


def _r(v):
    return None if v is None else round(float(v), 4)


def replay_report(rec: Recording, cfg: CraneConfig | None = None,
                  params: RigParams = RigParams(), mode: str = "kinematic") -> dict[str, Any]:
    """The `cranetwin replay --json` object for one recording."""
    replay = REPLAYS[mode]
    whole = replay(rec, cfg, params=params)
    segments = []
    for a, b in move_segments(rec):
        seg = replay(rec, cfg, (a, b), params)
        segments.append({"t0": round(a, 3), "t1": round(b, 3),
                         **{k: {kk: _r(vv) for kk, vv in v.items()}
                            for k, v in seg["channels"].items()}})
    channels = {}
    for name, m in whole["channels"].items():
        seg_vals = [s[name]["nrmse"] for s in segments if s[name]["nrmse"] is not None]
        channels[name] = {**{k: _r(v) for k, v in m.items()},
                          "segment_nrmse": _r(float(np.mean(seg_vals))) if seg_vals else None}
    return {"file": str(rec.source), "sheet": rec.sheet, "mode": mode,
            "params": {"sway_damping": params.sway_damping, "length_offset": params.length_offset,
                       "sway_sensor_lag": params.sway_sensor_lag,
                       **({"drive": params.drive.as_dict()} if mode == "command" else {})},
            "channels": channels, "segments": segments, "_series": whole}


def plot_replay(reports: list[dict[str, Any]], path) -> None:
    """Recorded against simulated trolley position, rope length and sway, one column a trial."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, len(reports), figsize=(5 * len(reports), 7), squeeze=False,
                             sharex="col")
    labels = ("x [m]", "l [m]", "theta_x [deg]")
    for col, r in enumerate(reports):
        series = r["_series"]
        t = series["t"]
        for row in range(3):
            ax = axes[row, col]
            scale = 180 / math.pi if row == 2 else 1.0
            ax.plot(t, series["recorded"][:, row] * scale, lw=1.0, label="recorded")
            ax.plot(t, series["sim"][:, row] * scale, lw=1.0, label="twin")
            ax.set_ylabel(labels[row])
            ax.grid(alpha=0.3)
        axes[0, col].set_title(f"{Path(r['file']).name} {r['sheet']}".strip(), fontsize=9)
        axes[2, col].set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


RIG_RECORDED = {"title": "cranetwin.RigRecorded", "type": "object", "properties": {
    k: {"type": "number"} for k in ("t", "x", "l", "theta_x")}}


def write_replay_mcap(report: dict[str, Any], path: Path, overwrite: bool) -> None:
    """A replay as MCAP: the twin on /crane/state, the recording on /rig/recorded (twin
    coordinates, so both plot on one axis in Foxglove), the fit measures in the metadata."""
    from twin.mcap_log import METADATA_RUN, RunLog

    series = report["_series"]
    with RunLog(path, overwrite=overwrite) as log:
        log.add_topic("/rig/recorded", RIG_RECORDED)
        log.metadata(METADATA_RUN, {"task": "replay", "controller": report["mode"],
                                    "source": report["file"], "sheet": report["sheet"],
                                    "channels": report["channels"], "schema_version": 1})
        for k, t in enumerate(series["t"]):
            x, l, th = (float(v) for v in series["sim"][k])
            log.write("/crane/state", float(t), {"t": float(t), "x": x, "y": 0.0, "l": l,
                                                 "theta_x": th, "theta_y": 0.0})
            xr, lr, thr = (float(v) for v in series["recorded"][k])
            log.write("/rig/recorded", float(t), {"t": float(t), "x": xr, "l": lr, "theta_x": thr})
