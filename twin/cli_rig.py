"""`cranetwin import | replay | calibrate`: the rig-recording commands (see docs/recordings.md)."""

from __future__ import annotations

import json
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
@click.option("--mode", default="kinematic", show_default=True, type=click.Choice(["kinematic"]),
              help="kinematic: servo trolley and hoist along the recording, compare the sway")
@click.option("--sheet", help="only this sheet of an .xlsx (default: every sheet)")
@click.option("--json", "as_json", is_flag=True)
@click.option("--plot", "plot_path", type=click.Path(path_type=Path),
              help="PNG overlaying recorded and simulated signals")
@click.option("--params", "params_path", type=click.Path(path_type=Path),
              help="params.toml from `cranetwin calibrate`")
@click.option("--overwrite", is_flag=True)
def replay(recording, rig, mode, sheet, as_json, plot_path, params_path, overwrite) -> None:
    """Replay a rig recording in the twin and measure the fit (NRMSE, correlation, period)."""
    from twin.calibrate import load_params
    from twin.recording import load_recordings
    from twin.replay import plot_replay, replay_report

    if plot_path is not None and plot_path.exists() and not overwrite:
        raise UserError(f"{plot_path}: exists; pass --overwrite or choose another --plot")
    cfg = config_mod.preset(rig)
    params = load_params(params_path, rig)
    reports = [replay_report(rec, cfg, params) for rec in load_recordings(recording, sheet)]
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


@click.command()
@click.argument("recordings", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--rig", default="lab-gantry-2d", show_default=True)
@click.option("--sheet", help="only this sheet of each .xlsx")
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path), help="params.toml")
@click.option("--overwrite", is_flag=True)
def calibrate(recordings, rig, sheet, output, overwrite) -> None:
    """Fit sway damping and rope-length offset to recordings by least squares (kinematic replay)."""
    from twin.calibrate import calibrate as run_calibration
    from twin.calibrate import save_params
    from twin.recording import load_recordings

    if output.exists() and not overwrite:
        raise UserError(f"{output}: exists; pass --overwrite or choose another -o")
    cfg = config_mod.preset(rig)
    recs = [rec for path in recordings for rec in load_recordings(path, sheet)]
    result = run_calibration(recs, cfg, progress=lambda p: click.echo(
        f"  damping {p.sway_damping:.4f} N m s/rad, offset {p.length_offset:+.4f} m", err=True))
    save_params(result, output, rig, overwrite)
    click.echo(f"sway damping {result['sway_damping']:.4f} +- {result['sway_damping_sd']:.4f} "
               f"N m s/rad, length offset {result['length_offset']:+.4f} +- "
               f"{result['length_offset_sd']:.4f} m; sway RMS {result['rms_before_rad']:.4f} -> "
               f"{result['rms_after_rad']:.4f} rad on {len(recs)} recording(s); wrote {output}")
