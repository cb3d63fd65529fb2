"""Real rig recordings in one in-memory type, from the rig's own formats and our MCAP logs.

Formats: the rig logger's multi-sheet ``.xlsx`` (one trial per sheet), PlotJuggler CSV exports
(one row per message, one column per topic, empty cells between samples), and cranetwin MCAP.
Every repair an importer makes (duplicate or backward timestamps, empty columns, impossible
values) is listed in :attr:`Recording.repairs`; nothing is changed silently.

Channels, SI units and the rig's own signs: ``trolley_position`` [m], ``rope_length`` [m],
``sway_angle`` [rad], ``pwm_trolley``, ``pwm_hoist`` [counts], ``trolley_voltage``,
``hoist_voltage`` [V]. Missing channels are absent from :attr:`Recording.channels`.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twin.errors import UserError

#: Rig logger column -> channel.
XLSX_COLUMNS = {
    "trolley_position": "trolley_position",
    "cable_length": "rope_length",
    "sway_angle": "sway_angle",
    "pwm_trolley_motor": "pwm_trolley",
    "pwm_hoist_motor": "pwm_hoist",
    "trolley_motor_voltage": "trolley_voltage",
    "hoist_motor_voltage": "hoist_voltage",
}
#: PlotJuggler topic -> channel.
CSV_COLUMNS = {
    "/trolley_position/data": "trolley_position",
    "/cable_length/data": "rope_length",
    "/sway_angle/data": "sway_angle",
    "/trolley_motor_voltage/data": "trolley_voltage",
    "/hoist_motor_voltage/data": "hoist_voltage",
}
REQUIRED = ("trolley_position", "rope_length", "sway_angle")
#: The motor channels command replay uses, carried on /rig/pwm by `cranetwin import`.
DRIVE_CHANNELS = ("pwm_trolley", "pwm_hoist", "trolley_voltage", "hoist_voltage")
#: Sign that maps the lab rig's sway_angle onto our theta_x, established by :func:`sway_sign`:
#: -1 on the closed-loop transfer and on all three trolley-step trials (the rig counts the
#: load's lag behind an accelerating trolley as positive).
RIG_SWAY_SIGN = -1.0
#: Above this share of impossible samples a column is in the wrong unit, not glitching.
MAX_IMPOSSIBLE_FRACTION = 0.2
#: Physically possible ranges; a sample outside is a sensor glitch, repaired by interpolation.
PLAUSIBLE = {"trolley_position": (-0.2, 2.0), "rope_length": (0.2, 1.0),
             "sway_angle": (-1.2, 1.2)}


@dataclass
class Recording:
    source: Path
    sheet: str
    t: np.ndarray
    channels: dict[str, np.ndarray]
    repairs: list[str] = field(default_factory=list)

    @property
    def label(self) -> str:
        return f"{self.source.name}[{self.sheet}]" if self.sheet else self.source.name

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0


def _repair(rec: Recording) -> Recording:
    """Fix timestamps and glitches in place, recording each repair."""
    t = rec.t
    order_ok = np.all(np.diff(t) >= 0)
    if not order_ok:
        back = int(np.sum(np.diff(t) < 0))
        idx = np.argsort(t, kind="stable")
        t = t[idx]
        rec.channels = {k: v[idx] for k, v in rec.channels.items()}
        rec.repairs.append(f"{back} backward timestamp step(s): samples re-ordered by time")
    dup = np.concatenate([[False], np.diff(t) <= 0])
    if dup.any():
        keep = ~dup
        rec.repairs.append(f"{int(dup.sum())} duplicate timestamp(s): later sample dropped")
        t = t[keep]
        rec.channels = {k: v[keep] for k, v in rec.channels.items()}
    _fix_units(rec)
    for name, values in list(rec.channels.items()):
        finite = np.isfinite(values)
        if not finite.any():
            del rec.channels[name]
            rec.repairs.append(f"column {name}: empty, dropped")
            continue
        lo, hi = PLAUSIBLE.get(name, (-np.inf, np.inf))
        bad = ~finite | (values < lo) | (values > hi)
        impossible = finite & bad
        if impossible.mean() > MAX_IMPOSSIBLE_FRACTION:
            raise UserError(
                f"{rec.label}: column '{name}': {impossible.mean():.0%} of samples lie outside "
                f"[{lo}, {hi}], so it is not in the expected unit; refusing to guess a repair")
        if bad.any() and (~bad).sum() >= 2:
            n_impossible = int((finite & bad).sum())
            rec.channels[name] = np.interp(t, t[~bad], values[~bad])
            what = []
            if n_impossible:
                what.append(f"{n_impossible} impossible value(s) outside [{lo}, {hi}]")
            if (~finite).any():
                what.append(f"{int((~finite).sum())} gap(s)")
            rec.repairs.append(f"column {name}: {' and '.join(what)} interpolated")
    _repair_rates(rec, t)
    rec.t = t - t[0]
    missing = [c for c in REQUIRED if c not in rec.channels]
    if missing:
        raise UserError(f"{rec.label}: column '{missing[0]}' has no data; a recording needs "
                        f"{', '.join(REQUIRED)}")
    return rec


#: Fastest physically possible change of a channel (per s): a 0.4 m pendulum swinging through
#: 1.2 rad passes the bottom at 5 rad/s; the hoist pays out at 0.3 m/s, the trolley runs 0.6 m/s.
MAX_RATE = {"sway_angle": 10.0, "rope_length": 2.0, "trolley_position": 3.0}
#: Impossible jumps closer than this belong to one sensor fault [s].
FAULT_GAP = 0.5


def _repair_rates(rec: Recording, t: np.ndarray) -> None:
    """Interpolate over spans where a channel jumps faster than it physically can (a sensor
    fault, e.g. hoist-step trial 1 at 4.7-5.8 s: rope and sway stepping 0.06 m and 0.16 rad every
    10 ms while nothing moves), and report each span."""
    for name, limit in MAX_RATE.items():
        v = rec.channels.get(name)
        if v is None or len(v) < 3:
            continue
        # near-duplicate timestamps (0.1 ms) would make any step look fast: 5 ms floor
        rate = np.abs(np.diff(v)) / np.maximum(np.diff(t), 0.005)
        bad = np.flatnonzero(rate > limit) + 1
        if not len(bad):
            continue
        spans, start, last = [], bad[0], bad[0]
        for k in bad[1:]:
            if t[k] - t[last] > FAULT_GAP:
                spans.append((start, last))
                start = k
            last = k
        spans.append((start, last))
        keep = np.ones(len(v), dtype=bool)
        for a, b in spans:
            keep[a - 1:b + 1] = False  # from the last good sample's successor to the last jump
        keep[0] = keep[-1] = True
        rec.channels[name] = np.interp(t, t[keep], v[keep])
        where = ", ".join(f"{t[a] - t[0]:.2f}-{t[b] - t[0]:.2f} s" for a, b in spans)
        rec.repairs.append(f"column {name}: changes faster than {limit:g}/s (sensor fault) at "
                           f"{where}: interpolated over")


#: Above this a "voltage" is not one: the rig's driver rail is 13.3 V.
MAX_VOLTS = 30.0


def _fix_units(rec: Recording) -> None:
    """Columns logged in another unit or under another name, recognised from their values.

    - A sway angle that runs smoothly past 1.2 rad on many samples but stays within 90 is in
      degrees (the PlotJuggler export: +-6.1 for the +-0.1 rad the xlsx logger shows for the
      same PWM-700 step); it is converted.
    - A motor voltage far above the rail is PWM counts. The PlotJuggler export's
      /hoist_motor_voltage runs 0-798 while the rope is still and leads the trolley voltage as
      the trolley PWM does in the xlsx trials; it is relabelled ``pwm_trolley`` when it matches
      the trolley voltage, otherwise dropped.
    """
    sway = rec.channels.get("sway_angle")
    if sway is not None and np.isfinite(sway).any():
        finite = sway[np.isfinite(sway)]
        beyond = float(np.mean(np.abs(finite) > PLAUSIBLE["sway_angle"][1]))
        if beyond > MAX_IMPOSSIBLE_FRACTION and np.max(np.abs(finite)) < 90.0:
            rec.channels["sway_angle"] = np.radians(sway)
            rec.repairs.append(
                f"column sway_angle: {beyond:.0%} of samples beyond 1.2 rad, all within "
                f"+-{np.max(np.abs(finite)):.1f}: read as degrees and converted to rad")
    for name in ("hoist_voltage", "trolley_voltage"):
        v = rec.channels.get(name)
        if v is None or not np.isfinite(v).any() or np.nanmax(np.abs(v)) <= MAX_VOLTS:
            continue
        other = rec.channels.get("trolley_voltage" if name == "hoist_voltage" else "hoist_voltage")
        del rec.channels[name]
        match = (other is not None and "pwm_trolley" not in rec.channels
                 and name == "hoist_voltage" and np.nanstd(other) > 0
                 and np.corrcoef(np.nan_to_num(v), np.nan_to_num(other))[0, 1] > 0.8)
        if match:
            rec.channels["pwm_trolley"] = v
            rec.repairs.append(
                f"column {name}: values to {np.nanmax(np.abs(v)):.0f} are PWM counts, not volts "
                f"(rail 13.3 V), and follow the trolley voltage: relabelled pwm_trolley")
        else:
            rec.repairs.append(f"column {name}: values to {np.nanmax(np.abs(v)):.0f} cannot "
                               f"be volts (rail 13.3 V): dropped")


def read_xlsx(path: Path, sheet: str | None = None) -> list[Recording]:
    import openpyxl

    try:
        wb = openpyxl.load_workbook(path, read_only=True, data_only=True)
    except Exception as exc:  # openpyxl raises zipfile/KeyError/etc. for a file that is not xlsx
        raise UserError(f"{path}: not a readable .xlsx workbook ({type(exc).__name__})") from None
    names = wb.sheetnames if sheet is None else [sheet]
    if sheet is not None and sheet not in wb.sheetnames:
        raise UserError(f"{path}: no sheet '{sheet}'; sheets are {', '.join(wb.sheetnames)}")
    out = []
    for name in names:
        rows = wb[name].iter_rows(values_only=True)
        header = next(rows, None)
        if header is None:
            raise UserError(f"{path} sheet {name}: empty sheet, no header row")
        header = [str(h).strip() if h is not None else "" for h in header]
        if "timestamp" not in header:
            raise UserError(f"{path} sheet {name}: no 'timestamp' column")
        data = np.array([[np.nan if v is None or v == "" else v for v in r[:len(header)]]
                         for r in rows], dtype=float).reshape(-1, len(header))
        if len(data) < 2:
            raise UserError(f"{path} sheet {name}: no data rows")
        channels = {ch: data[:, header.index(col)] for col, ch in XLSX_COLUMNS.items() if col in header}
        for col in XLSX_COLUMNS:
            if col not in header and XLSX_COLUMNS[col] in REQUIRED:
                raise UserError(f"{path} sheet {name}: missing column '{col}'")
        out.append(_repair(Recording(path, name, data[:, header.index("timestamp")], channels)))
    return out


def read_plotjuggler_csv(path: Path) -> Recording:
    """Each topic is sampled on its own; all are put on the union time base by linear
    interpolation (which is reported), since the rows interleave topics."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header or header[0] != "__time":
            raise UserError(f"{path}: not a PlotJuggler CSV export (first column must be __time)")
        rows = [r for r in reader if r]
    try:
        raw = np.array([[float(v) if v.strip() else np.nan for v in r] for r in rows], dtype=float)
    except ValueError:
        raise UserError(f"{path}: a cell is not a number; PlotJuggler exports numbers only") from None
    repairs = []
    back = int(np.sum(np.diff(raw[:, 0]) < 0))
    if back:  # order first: interpolation below needs increasing times
        raw = raw[np.argsort(raw[:, 0], kind="stable")]
        repairs.append(f"{back} backward timestamp step(s): samples re-ordered by time")
    t = raw[:, 0]
    channels, filled = {}, 0
    for col, ch in CSV_COLUMNS.items():
        if col not in header:
            continue
        v = raw[:, header.index(col)]
        ok = np.isfinite(v)
        if ok.sum() >= 2:
            channels[ch] = np.interp(t, t[ok], v[ok])
            filled += int((~ok).sum())
        else:
            channels[ch] = np.full(len(t), np.nan)
    rec = Recording(path, "", t, channels, repairs)
    rec.repairs.append(f"interleaved topics resampled onto {len(t)} message times "
                       f"({filled} cells interpolated)")
    return _repair(rec)


def read_mcap(path: Path) -> Recording:
    from twin.mcap_log import read_log

    log = read_log(path, topics={"/crane/state", "/rig/pwm"})
    states = log.topic("/crane/state")
    if len(states) < 2:
        raise UserError(f"{path}: fewer than two /crane/state messages")
    t = np.array([s["t"] for s in states])
    channels = {"trolley_position": np.array([s["x"] for s in states]),
                "rope_length": np.array([s["l"] for s in states]),
                # our theta_x back into the rig's sign, the convention of every Recording
                "sway_angle": RIG_SWAY_SIGN * np.array([s["theta_x"] for s in states])}
    if log.run.get("task") == "recording":
        pwm = log.topic("/rig/pwm")
        if len(pwm) == len(states):
            for c in DRIVE_CHANNELS:
                if c in pwm[0]:
                    channels[c] = np.array([m[c] for m in pwm])
    rec = Recording(path, "", t, channels)
    if log.truncated:
        rec.repairs.append("log was cut short (killed run): read up to the last whole chunk")
    return _repair(rec)


def load_recordings(path: str | Path, sheet: str | None = None) -> list[Recording]:
    """Every trial in a file: one per sheet for .xlsx, one for .csv and .mcap."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such recording")
    suffix = path.suffix.lower()
    if suffix == ".xlsx":
        return read_xlsx(path, sheet)
    if sheet is not None:
        raise UserError(f"--sheet: {path.name} has no sheets")
    if suffix == ".csv":
        return [read_plotjuggler_csv(path)]
    if suffix == ".mcap":
        return [read_mcap(path)]
    raise UserError(f"{path}: unknown recording format '{suffix}'; use .xlsx, .csv or .mcap")


def sway_sign(rec: Recording) -> float:
    """+1 if the rig's sway angle follows our theta_x convention, else -1, from the data.

    Our theta_x > 0 puts the load ahead of the trolley in +x (Eqs. 1-3), so accelerating the
    trolley swings the load negative first. The recorded trolley motion drives a linearised
    pendulum (Eq. 11 with the recorded rope length, l theta'' + g theta = -x''); the sign that
    makes the recorded sway correlate positively with that response is the rig's convention.
    """
    grid = np.arange(rec.t[0], rec.t[-1], 0.002)
    k = np.ones(25) / 25
    x = np.convolve(np.pad(np.interp(grid, rec.t, rec.channels["trolley_position"]), 12,
                           mode="edge"), k, "valid")
    acc = np.gradient(np.gradient(x, grid), grid)
    length = np.interp(grid, rec.t, rec.channels["rope_length"])
    theta = omega = 0.0
    response = np.empty(len(grid))
    dt = 0.002
    for n in range(len(grid)):  # semi-implicit Euler: stable for the 1-2 s swing at 2 ms
        omega += dt * (-(9.81 * theta + acc[n]) / length[n])
        theta += dt * omega
        response[n] = theta
    recorded = np.interp(grid, rec.t, rec.channels["sway_angle"])
    recorded = recorded - np.median(recorded)
    return 1.0 if float(np.sum(response * recorded)) >= 0 else -1.0


def to_states(rec: Recording, sign: float) -> list[dict[str, float]]:
    """/crane/state messages (2-D rig: y = theta_y = 0), rates by central differences of the
    signals smoothed over 5 samples -- derived, as the metadata says, not measured."""
    t = rec.t
    x, l = rec.channels["trolley_position"], rec.channels["rope_length"]
    th = sign * rec.channels["sway_angle"]
    k = np.ones(5) / 5

    def rate(v):
        smooth = np.convolve(np.pad(v, 2, mode="edge"), k, "valid")
        return np.gradient(smooth, t)

    xd, ld, thd = rate(x), rate(l), rate(th)
    return [{"t": float(t[i]), "x": float(x[i]), "y": 0.0, "l": float(l[i]),
             "theta_x": float(th[i]), "theta_y": 0.0, "x_dot": float(xd[i]), "y_dot": 0.0,
             "l_dot": float(ld[i]), "theta_x_dot": float(thd[i]), "theta_y_dot": 0.0}
            for i in range(len(t))]


def write_mcap(rec: Recording, out: Path, overwrite: bool = False) -> int:
    """Our MCAP contract for a recording: /crane/state, /rig/pwm, metadata of the import."""
    from twin.mcap_log import METADATA_RUN, RunLog

    sign = RIG_SWAY_SIGN
    with RunLog(out, overwrite=overwrite) as log:
        drive = [c for c in DRIVE_CHANNELS if c in rec.channels]
        log.add_topic("/rig/pwm", {"title": "cranetwin.RigPwm", "type": "object", "properties": {
            "t": {"type": "number"}, **{c: {"type": "number"} for c in DRIVE_CHANNELS}}})
        log.metadata(METADATA_RUN, {
            "task": "recording", "controller": "rig", "source": str(rec.source),
            "sheet": rec.sheet, "repairs": rec.repairs, "sway_sign_applied": sign,
            "derived": ["x_dot", "l_dot", "theta_x_dot"], "drive_channels": drive,
            "schema_version": 1})
        for state in to_states(rec, sign):
            log.write("/crane/state", state["t"], state)
        if drive:
            for i, t in enumerate(rec.t):
                log.write("/rig/pwm", float(t), {"t": float(t), **{
                    c: float(rec.channels[c][i]) for c in drive}})
    return len(rec.t)
