"""The paper's Table 4-7 measures, computed from a logged run. Definitions in docs/metrics.md."""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from controllers.trajectory import min_transfer_time
from twin.errors import UserError
from twin.mcap_log import LogContents

#: Position settling band: this fraction of the move distance, but never below MIN_BAND_M
#: (7.5 mm for the paper's 1.5 m move; the 2 % of textbooks would be 30 mm, a container width
#: of slack that lets a swinging load count as "settled").
BAND_FRACTION = 0.005
MIN_BAND_M = 0.002
#: Swing settling band [deg]: the residual sway we aim below.
SWAY_BAND_DEG = 0.1


def settling_time(t: np.ndarray, error: np.ndarray, band: float) -> float | None:
    """First time after which ``|error| <= band`` holds to the end of the record.

    Parameters
    ----------
    t : ndarray
        Sample times [s], increasing.
    error : ndarray
        Signal minus its final value or target, same length.
    band : float
        Half-width of the tolerance band, in the units of ``error``.

    Returns
    -------
    float or None
        Settling time [s] measured from ``t[0]``; None if the last sample is outside the band.
    """
    outside = np.nonzero(np.abs(error) > band)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(t) - 1:
        return None
    return float(t[last + 1] - t[0])


def _range(values: np.ndarray) -> list[float] | None:
    """[min, max], or None for an empty selection (e.g. "after settling" of an unsettled run)."""
    return [float(values.min()), float(values.max())] if len(values) else None


def transfer_metrics(
    t: Sequence[float],
    x: Sequence[float],
    theta_x: Sequence[float],
    target: float,
    start: float,
    *,
    v_max: float | None = None,
    a_max: float | None = None,
    band_fraction: float = BAND_FRACTION,
    sway_band_deg: float = SWAY_BAND_DEG,
) -> dict[str, Any]:
    """Table 4-7 measures of one move along x.

    Returns a dict with ``position_settling_time_s``, ``position_error_m`` (final),
    ``position_error_range_m`` (after settling), ``sway_range_deg`` (whole run),
    ``sway_amplitude_after_settling_deg``, ``swing_settling_time_s``, ``settling_time_s``
    (position and swing both in their bands) and, given the limits, ``time_optimal_s`` and
    ``settling_over_time_optimal`` (``settling_time_s`` over it).
    """
    t, x, th = (np.asarray(a, dtype=float) for a in (t, x, theta_x))
    distance = abs(target - start)
    band = max(band_fraction * distance, MIN_BAND_M)
    err = x - target
    t_settle = settling_time(t, err, band)
    sway_deg = np.degrees(th)
    after = t - t[0] >= (t_settle if t_settle is not None else math.inf)
    out: dict[str, Any] = {
        "move_distance_m": distance,
        "settling_band_m": band,
        "position_settling_time_s": t_settle,
        "position_error_m": float(err[-1]),
        "position_error_range_m": _range(err[after]),
        "sway_range_deg": _range(sway_deg),
        "sway_amplitude_after_settling_deg": _range(sway_deg[after]),
        "swing_settling_time_s": settling_time(t, sway_deg, sway_band_deg),
        "sway_band_deg": sway_band_deg,
        # Done = in the position band and the sway band together, to the end of the record.
        "settling_time_s": settling_time(
            t, np.maximum(np.abs(err) / band, np.abs(sway_deg) / sway_band_deg), 1.0),
        "duration_s": float(t[-1] - t[0]),
    }
    if v_max and a_max and distance > 0:
        t_opt = min_transfer_time(distance, v_max, a_max)
        out["time_optimal_s"] = t_opt
        done = out["settling_time_s"]
        out["settling_over_time_optimal"] = None if done is None else done / t_opt
    return out


def from_log(log: LogContents, **kwargs: Any) -> dict[str, Any]:
    """Metrics of a cranetwin log; the target and start come from its reference and state."""
    states = log.topic("/crane/state")
    refs = log.topic("/crane/reference")
    if len(states) < 2:
        raise UserError(f"{log.path}: fewer than two /crane/state messages; nothing to measure")
    if not refs or "target_x" not in refs[-1]:
        raise UserError(f"{log.path}: no /crane/reference with target_x; was it written by cranetwin run?")
    t = [s["t"] for s in states]
    x = [s["x"] for s in states]
    th = [s["theta_x"] for s in states]
    run = log.run
    result = transfer_metrics(t, x, th, refs[-1]["target_x"], x[0],
                              v_max=run.get("v_max"), a_max=run.get("a_max"), **kwargs)
    result["theta_y_range_deg"] = _range(np.degrees([s["theta_y"] for s in states]))
    result["status"] = log.status
    result["truncated"] = log.truncated
    result["task"] = run.get("task")
    result["controller"] = run.get("controller")
    return result


def _fmt(v: Any) -> str:
    if v is None:
        return "not settled"  # every None in the table follows from a move that never settled
    if isinstance(v, list):
        return " ~ ".join(_fmt(x) for x in v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


ROWS = [
    ("Position settling time [s]", "position_settling_time_s"),
    ("Position error, final [m]", "position_error_m"),
    ("Position error after settling [m]", "position_error_range_m"),
    ("Swing angle range [deg]", "sway_range_deg"),
    ("Amplitude of swing after settling [deg]", "sway_amplitude_after_settling_deg"),
    ("Swing settling time (0.1 deg) [s]", "swing_settling_time_s"),
    ("Settled, position and swing [s]", "settling_time_s"),
    ("Time-optimal bound [s]", "time_optimal_s"),
    ("Settling / time-optimal", "settling_over_time_optimal"),
]


def markdown_table(m: dict[str, Any]) -> str:
    """The paper's Table 4-7 layout as a Markdown table for one run."""
    title = f"{m.get('task')} / {m.get('controller')} ({m.get('status')})"
    lines = [f"| Measure | {title} |", "|---|---|"]
    lines += [f"| {label} | {_fmt(m.get(key))} |" for label, key in ROWS if key in m]
    return "\n".join(lines)
