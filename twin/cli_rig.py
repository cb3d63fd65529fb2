"""`cranetwin import | replay | calibrate`: the rig-recording commands (see docs/recordings.md)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import click

from twin import config as config_mod
from twin.errors import UserError


@click.command("import")
@click.argument("recording", type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="OUT.mcap; a multi-sheet workbook gives OUT_<sheet>.mcap per sheet")
@click.option("--sheet", help="only this sheet of an .xlsx")
@click.option("--overwrite", is_flag=True)
def import_cmd(recording, output, sheet, overwrite) -> None:
    """Convert a rig recording (.xlsx, PlotJuggler .csv, .mcap) into cranetwin's MCAP contract."""
    from twin.recording import load_recordings, write_mcap

    recs = load_recordings(recording, sheet)
    outs = [output] if len(recs) == 1 else [
        output.with_name(f"{output.stem}_{r.sheet}{output.suffix}") for r in recs]
    for out in outs:  # refuse before writing anything
        if out.exists() and not overwrite:
            raise UserError(f"{out}: exists; pass --overwrite or choose another -o")
    for rec, out in zip(recs, outs):
        n = write_mcap(rec, out, overwrite)
        click.echo(f"{rec.label}: {n} samples, {rec.duration:.2f} s -> {out}")
        for repair in rec.repairs:
            click.echo(f"  repaired: {repair}")


@click.command()
@click.argument("recording", type=click.Path(path_type=Path))
@click.option("--rig", default="lab-gantry-2d", show_default=True, help="crane preset of the rig")
@click.option("--mode", default="kinematic", show_default=True,
              type=click.Choice(["kinematic", "command"]),
              help="kinematic: servo trolley and hoist along the recording, compare the sway; "
                   "command: drive the twin by the recorded PWM through the drive model")
@click.option("--sheet", help="only this sheet of an .xlsx (default: every sheet)")
@click.option("--json", "as_json", is_flag=True)
@click.option("--plot", "plot_path", type=click.Path(path_type=Path),
              help="PNG overlaying recorded and simulated signals")
@click.option("--params", "params_path", type=click.Path(path_type=Path),
              help="params.toml from `cranetwin calibrate`")
@click.option("-o", "--output", type=click.Path(path_type=Path),
              help="replay.mcap (twin and recording); several sheets give OUT_<sheet>.mcap")
@click.option("--overwrite", is_flag=True)
def replay(recording, rig, mode, sheet, as_json, plot_path, params_path, output,
           overwrite) -> None:
    """Replay a rig recording in the twin and measure the fit (NRMSE, correlation, period)."""
    from twin.calibrate import load_params
    from twin.mcap_log import check_log_path
    from twin.recording import load_recordings
    from twin.replay import plot_replay, replay_report, write_replay_mcap

    if plot_path is not None and plot_path.exists() and not overwrite:
        raise UserError(f"{plot_path}: exists; pass --overwrite or choose another --plot")
    cfg = config_mod.preset(rig)
    params = load_params(params_path, rig)
    recs = load_recordings(recording, sheet)
    outs = [] if output is None else [output] if len(recs) == 1 else [
        output.with_name(f"{output.stem}_{r.sheet}{output.suffix}") for r in recs]
    for out in outs:  # refuse before any work
        check_log_path(out, overwrite)
    reports = [replay_report(rec, cfg, params, mode) for rec in recs]
    for report, out in zip(reports, outs):
        write_replay_mcap(report, out, overwrite)
    if plot_path is not None:
        plot_replay(reports, plot_path)
    for r in reports:
        r.pop("_series")
    if as_json:
        click.echo(json.dumps(reports[0] if len(reports) == 1 else reports, indent=2))
        return
    for r in reports:
        label = f"{Path(r['file']).name}[{r['sheet']}]" if r["sheet"] else Path(r["file"]).name
        for name, m in r["channels"].items():
            extra = f", period error {m['period_error']:+.1%}" if "period_error" in m else ""
            click.echo(f"{label} {name}: NRMSE {m['nrmse']}, corr {m['corr']}, "
                       f"segment NRMSE {m['segment_nrmse']}{extra}")


def _recordings_of(path: Path, sheet: str | None):
    """FILE, or FILE[SHEET] (the label replay prints) for one sheet of a workbook."""
    from twin.recording import load_recordings

    match = re.fullmatch(r"(.+)\[([^\]]+)\]", str(path))
    if match and not path.exists():
        if sheet is not None:
            raise UserError(f"{path}: give the sheet either as FILE[SHEET] or with --sheet")
        return load_recordings(match.group(1), match.group(2))
    return load_recordings(path, sheet)


@click.command()
@click.argument("recordings", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--rig", default="lab-gantry-2d", show_default=True)
@click.option("--sheet", help="only this sheet of each .xlsx (or name one as FILE[SHEET])")
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path), help="params.toml")
@click.option("--overwrite", is_flag=True)
@click.option("--max-evaluations", default=100, show_default=True, type=click.IntRange(4, 10000),
              help="cap on replays the trolley drive fit may run")
@click.option("--stage", default="all", show_default=True,
              type=click.Choice(["all", "kinematic", "drive"]),
              help="kinematic: sway damping, rope offset, sway-sensor lag; drive: the motors")
def calibrate(recordings, rig, sheet, output, overwrite, max_evaluations, stage) -> None:
    """Fit the twin to recordings by least squares: sway damping, rope-length offset and the
    sway sensor's lag (kinematic replay), then the drive constants (command replay)."""
    from twin.calibrate import KINEMATIC_FIT, calibrate_drive, moves_trolley, save_params
    from twin.calibrate import calibrate as run_calibration
    from twin.replay import RigParams

    if output.exists() and not overwrite:
        raise UserError(f"{output}: exists; pass --overwrite or choose another -o")
    cfg = config_mod.preset(rig)
    recs = [rec for path in recordings for rec in _recordings_of(path, sheet)]
    swinging = [r for r in recs if moves_trolley(r)]
    if stage == "drive" or (stage == "all" and not swinging):
        if stage == "all":
            click.echo("no recording moves the trolley: kinematic stage skipped, sway "
                       "parameters left at 0", err=True)
        result = {"rms_before_rad": math.nan, "rms_after_rad": math.nan,
                  "recordings": [r.label for r in recs],
                  **{k: 0.0 for k in KINEMATIC_FIT}, **{f"{k}_sd": math.nan for k in KINEMATIC_FIT}}
    else:
        result = run_calibration(recs, cfg, progress=lambda p: click.echo(
            f"  damping {p.sway_damping:.4f} N m s/rad, offset {p.length_offset:+.4f} m, "
            f"sensor lag {p.sway_sensor_lag:.3f} s",
            err=True))
        click.echo(f"sway damping {result['sway_damping']:.4f} +- "
                   f"{result['sway_damping_sd']:.4f} N m s/rad, length offset "
                   f"{result['length_offset']:+.4f} +- {result['length_offset_sd']:.4f} m, sway "
                   f"sensor lag {result['sway_sensor_lag']:.3f} +- "
                   f"{result['sway_sensor_lag_sd']:.3f} s; sway "
                   f"RMS {result['rms_before_rad']:.4f} -> {result['rms_after_rad']:.4f} rad")
    if stage != "kinematic":
        steps = iter(range(1, 10**6))
        kinematic = RigParams(**{k: result[k] for k in KINEMATIC_FIT})
        fit = calibrate_drive(recs, cfg, kinematic, max_evaluations,
                              progress=lambda axis, d: click.echo(
                                  f"  drive fit {axis} evaluation {next(steps)}", err=True))
        result["drive"], result["drive_fit"] = fit.pop("drive"), fit
        for key, unit in (("trolley_rms", "trolley position"), ("rope_rms", "rope length")):
            if f"{key}_before_m" in fit:
                click.echo(f"{unit} RMS {fit[f'{key}_before_m']:.4f} -> "
                           f"{fit[f'{key}_after_m']:.4f} m (rig authors' drive -> fitted)")
        for name in ("force_per_volt", "drive_damping", "coulomb", "drive_mass",
                     "rope_speed_per_volt", "hoist_dead_band", "hoist_lag"):
            if name in fit:
                click.echo(f"  {name} = {fit[name]:.4g} +- {fit[name + '_sd']:.2g}")
    save_params(result, output, rig, overwrite)
    click.echo(f"{len(recs)} recording(s); wrote {output}")
