"""``cranetwin`` command line: run, render, metrics.

User errors end in one line on stderr and exit code 2; a diverged run also exits 2 and says
where its (closed, readable) log is.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click
from pydantic import ValidationError

import twin  # noqa: F401  (sets MUJOCO_GL before dm_control loads)
from controllers import WEIGHTS_DIR, ControllerConfigError
from controllers import make as make_controller
from controllers import names as controller_names
from twin import config as config_mod
from twin import crane, metrics
from twin.errors import DivergenceError, UserError
from twin.mcap_log import read_log
from twin.runner import run_episode, stderr_progress
from twin.video import DEFAULT_FPS, check_video_path, config_from_run, render_states
from twin.wind import Wind

EXIT_USER_ERROR = 2


def _load_gains(path: Path | None) -> dict:
    return {} if path is None else config_mod.read_toml(path, "gains")


def _video_progress(label: str):
    tty = sys.stderr.isatty()

    def show(done: int, total: int) -> None:
        if tty and (done % 10 == 0 or done == total):
            sys.stderr.write(f"\r{label} frame {done}/{total}")
            if done == total:
                sys.stderr.write("\n")
            sys.stderr.flush()

    return show


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def cli() -> None:
    """MuJoCo digital twin of an automated transfer crane (Suh et al.)."""


@cli.command()
@click.option("--task", default="transfer", show_default=True,
              help=f"one of: {', '.join(crane.task_names())}")
@click.option("--controller", "controller_name", default="pid", show_default=True,
              help=f"one of: {', '.join(controller_names())}")
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path), help="LOG.mcap")
@click.option("--video", type=click.Path(path_type=Path), help="also render an MP4 of the run")
@click.option("--preset", "preset_name", default="paper", show_default=True,
              help=f"one of: {', '.join(config_mod.PRESETS)}")
@click.option("--config", "config_path", type=click.Path(path_type=Path),
              help="TOML file overriding preset fields (see docs/model.md)")
@click.option("--gains", "gains_path", type=click.Path(path_type=Path),
              help="TOML file of controller gains")
@click.option("--point-mass", is_flag=True, help="Sec. 2 assumptions: point load, massless rope")
@click.option("--time-limit", type=float, help="episode length [s] (task default otherwise)")
@click.option("--metrics", "metrics_path", type=click.Path(path_type=Path),
              help="also write the metrics as JSON here")
@click.option("--wind-p", type=float, help="Eq. 21 wind magnitude p [N] (transfer_wind)")
@click.option("--wind-omega", type=float, help="Eq. 21 fundamental frequency [rad/s] (transfer_wind)")
@click.option("--overwrite", is_flag=True, help="replace existing output files")
def run(task, controller_name, seed, output, video, preset_name, config_path, gains_path,
        point_mass, time_limit, metrics_path, wind_p, wind_omega, overwrite) -> None:
    """Run one closed-loop episode, log it to MCAP, print its metrics."""
    if task not in crane.task_names():
        raise UserError(f"--task: unknown task '{task}'; choose one of: {', '.join(crane.task_names())}")
    task_kwargs = {}
    if wind_p is not None or wind_omega is not None:
        if task != "transfer_wind":
            raise UserError(f"--wind-p/--wind-omega: task '{task}' has no wind; use transfer_wind")
        try:
            task_kwargs["wind"] = Wind(**{k: v for k, v in (("p", wind_p), ("omega", wind_omega))
                                         if v is not None})
        except ValidationError as exc:
            err = exc.errors()[0]
            raise UserError(f"--wind-{err['loc'][0]}: {err['msg']} (got {err['input']})") from None
    cfg = config_mod.load(config_path, base=preset_name)
    if point_mass:
        cfg = cfg.with_overrides(point_mass=True)
    if time_limit is not None and not time_limit > 0:
        raise UserError(f"--time-limit: must be > 0 s, got {time_limit}")
    if video is not None:
        check_video_path(video, overwrite)
    if metrics_path is not None and metrics_path.exists() and not overwrite:
        raise UserError(f"{metrics_path}: exists; pass --overwrite or choose another --metrics")
    try:
        controller = make_controller(controller_name, _load_gains(gains_path))
    except ControllerConfigError as exc:
        where = f"{gains_path}: " if gains_path else ""
        raise UserError(f"{where}{exc}") from None
    result = run_episode(task, controller, cfg, seed, output, overwrite=overwrite,
                         time_limit=time_limit, progress=stderr_progress(f"{task}/{controller_name}"),
                         task_kwargs=task_kwargs)
    click.echo(f"log: {result.path} ({result.steps} control steps, {result.sim_time:.2f} s simulated "
               f"in {result.wall_time:.2f} s)")
    log = read_log(output)
    m = metrics.from_log(log)
    click.echo(metrics.markdown_table(m))
    if metrics_path is not None:
        metrics_path.parent.mkdir(parents=True, exist_ok=True)
        metrics_path.write_text(json.dumps(m, indent=2) + "\n")
    if video is not None:
        frames = render_states(config_from_run(log.run), log.topic("/crane/state"), video,
                               overwrite=overwrite, progress=_video_progress("video"),
                               yard=_carried_yard(log.run))
        click.echo(f"video: {video} ({frames} frames at {DEFAULT_FPS} fps)")


def _carried_yard(run: dict) -> dict | None:
    """The yard as it stood during the move (source stack one lower), from a log's metadata."""
    if "yard" not in run or "plan" not in run:
        return None
    yard = json.loads(json.dumps(run["yard"]))
    b, r, _ = run["plan"]["from"]
    yard["stacks"]["tiers"][b][r] -= 1
    return yard


@cli.command()
@click.argument("log_path", type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path), help="run.mp4")
@click.option("--fps", default=DEFAULT_FPS, show_default=True, type=click.IntRange(1, 120))
@click.option("--width", default=640, show_default=True, type=click.IntRange(16, 1280))
@click.option("--height", default=480, show_default=True, type=click.IntRange(16, 720))
@click.option("--camera", default="side", show_default=True,
              type=click.Choice(["side", "follow", "gantry_view"]))
@click.option("--overwrite", is_flag=True)
def render(log_path, output, fps, width, height, camera, overwrite) -> None:
    """Render an MP4 from an MCAP log by replaying its logged state into the model."""
    check_video_path(output, overwrite)
    log = read_log(log_path, topics={"/crane/state"})
    states = [s for s in log.topic("/crane/state") if all(v == v for v in s.values())]
    if not states:
        raise UserError(f"{log_path}: no finite /crane/state messages to render")
    frames = render_states(config_from_run(log.run), states, output, fps=fps,
                           size=(width, height), camera=camera, overwrite=overwrite,
                           progress=_video_progress("render"), yard=_carried_yard(log.run))
    note = " (log was cut short; rendered what it holds)" if log.truncated else ""
    click.echo(f"video: {output} ({frames} frames at {fps} fps){note}")


@cli.command("metrics")
@click.argument("log_path", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="print JSON instead of a table")
def metrics_cmd(log_path, as_json) -> None:
    """Table 4-7 measures of a logged run (definitions: docs/metrics.md)."""
    log = read_log(log_path, topics={"/crane/state", "/crane/reference"})
    m = metrics.from_log(log)
    click.echo(json.dumps(m, indent=2) if as_json else metrics.markdown_table(m))


@cli.command()
@click.option("-o", "--output", "out_dir", default="compare", show_default=True,
              type=click.Path(path_type=Path), help="folder for tables, plots and logs")
@click.option("--controller", "names", multiple=True,
              help="controllers to compare (repeatable; default: pid nnp-pid zv zvd lqr)")
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("--json", "as_json", is_flag=True, help="print the results as JSON")
@click.option("--overwrite", is_flag=True, help="replace an earlier comparison in the folder")
def compare(out_dir, names, seed, as_json, overwrite) -> None:
    """Every controller on the paper's Tables 4-7 scenarios, beside the paper's numbers."""
    from twin.compare import CONTROLLERS, markdown, run_all

    names = tuple(names) or CONTROLLERS
    results = run_all(out_dir, names, seed, overwrite,
                      log=lambda line: click.echo(line, err=True))
    click.echo(json.dumps(results, indent=2) if as_json else markdown(results, names))
    click.echo(f"wrote {out_dir}/results.md, results.json, <scenario>/<controller>.mcap and "
               f"<scenario>/response.png in {results['wall_s']} s", err=True)


@cli.command()
@click.option("-o", "--output", "out_dir", default=str(WEIGHTS_DIR), show_default=True,
              type=click.Path(path_type=Path), help="folder for predictor.pt and its report")
@click.option("--preset", "preset_name", default="paper", show_default=True)
@click.option("--config", "config_path", type=click.Path(path_type=Path))
@click.option("--samples", default=10_000, show_default=True, type=int)
@click.option("--epochs", default=50, show_default=True, type=int)
@click.option("--tuner-episodes", default=0, show_default=True, type=int,
              help="also pretrain the auto-tuner online for this many episodes (tuner.pt)")
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("--overwrite", is_flag=True)
def train(out_dir, preset_name, config_path, samples, epochs, tuner_episodes, seed, overwrite) -> None:
    """Train the NN predictor on twin data (Sec. 6.2) and report held-out test error."""
    from twin.training import train as run_training

    cfg = config_mod.load(config_path, base=preset_name)
    report = run_training(cfg, out_dir, samples=samples, epochs=epochs,
                          tuner_episodes=tuner_episodes, seed=seed, overwrite=overwrite,
                          log=lambda line: click.echo(line, err=True))
    for name, m in report["models"].items():
        click.echo(f"{name} model: test MSE {m['test_mse']:.3e} ({m['units']})^2 "
                   f"(zero-order hold {m['zoh_baseline_mse']:.3e}, {m['improvement_over_zoh']:.0f}x better) "
                   f"on {report['test_samples']} held-out samples")
    click.echo(f"weights: {out_dir}/predictor.pt, report: {out_dir}/train_report.json")


def _slot(text: str, option: str) -> tuple[int, ...]:
    try:
        parts = tuple(int(v) for v in text.split(","))
    except ValueError:
        parts = ()
    if len(parts) not in (2, 3) or min(parts) < 0:
        raise UserError(f"{option}: '{text}' is not BAY,ROW or BAY,ROW,TIER (whole numbers >= 0)")
    return parts


@cli.command()
@click.option("--yard", "yard_path", required=True, type=click.Path(path_type=Path),
              help="yard TOML (models/yards/)")
@click.option("--from", "source", required=True, help="BAY,ROW[,TIER] to lift from")
@click.option("--to", "destination", required=True, help="BAY,ROW[,TIER] to set down on")
@click.option("--algorithm", default="best-first", show_default=True,
              type=click.Choice(["best-first", "astar"]))
@click.option("--weights", help="best-first a1,a2,a3 of Eq. 13 (default 1.0,0.3,0.05)")
@click.option("--json", "as_json", is_flag=True, help="print the plan as JSON")
def plan(yard_path, source, destination, algorithm, weights, as_json) -> None:
    """Plan a collision-free container move in a yard (Sec. 3): knots, length, nodes expanded."""
    from planner.plan import plan_move
    from planner.search import DEFAULT_WEIGHTS
    from planner.yard import YardError, load_yard

    w = DEFAULT_WEIGHTS
    if weights:
        try:
            w = tuple(float(v) for v in weights.split(","))
        except ValueError:
            w = ()
        if len(w) != 3 or any(not (v >= 0) for v in w):
            raise UserError(f"--weights: '{weights}' is not three numbers a1,a2,a3 >= 0")
    try:
        result = plan_move(load_yard(yard_path), _slot(source, "--from"),
                           _slot(destination, "--to"), algorithm, w)
    except YardError as exc:
        raise UserError(str(exc)) from None
    data = result.as_json()
    if as_json:
        click.echo(json.dumps(data, indent=2))
        return
    click.echo(f"{algorithm}: {len(data['knots'])} knots, {data['length_m']:.3f} m, "
               f"{data['nodes_expanded']} nodes expanded; sections {' '.join(data['sections'])}")
    for knot in data["knots"]:
        click.echo("  " + ", ".join(f"{v:.3f}" for v in knot))


@cli.command()
@click.option("--yard", "yard_path", required=True, type=click.Path(path_type=Path))
@click.option("--from", "source", required=True, help="BAY,ROW[,TIER] to lift from")
@click.option("--to", "destination", required=True, help="BAY,ROW[,TIER] to set down on")
@click.option("--controller", "controller_name", default="lqr", show_default=True)
@click.option("--algorithm", default="best-first", show_default=True,
              type=click.Choice(["best-first", "astar"]))
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path), help="LOG.mcap")
@click.option("--video", type=click.Path(path_type=Path))
@click.option("--wind-p", type=float, help="Eq. 21 p [N]; default scales 0.005 N per 15 kg")
@click.option("--no-wind", is_flag=True)
@click.option("--overwrite", is_flag=True)
def transfer(yard_path, source, destination, controller_name, algorithm, seed, output, video,
             wind_p, no_wind, overwrite) -> None:
    """Plan a yard move, then fly it in the twin; logs the plan and container-stack contacts."""
    from planner.yard import YardError, load_yard
    from twin.yard_task import crane_for_yard

    try:
        yard = load_yard(yard_path)
    except YardError as exc:
        raise UserError(str(exc)) from None
    if video is not None:
        check_video_path(video, overwrite)
    controller = make_controller(controller_name)
    if not getattr(controller, "follows_reference", False):
        raise UserError(f"--controller: '{controller_name}' cannot follow a planned path; use lqr")
    wind = None if no_wind else ("default" if wind_p is None else Wind(p=wind_p))
    kwargs = {"yard": yard, "source": _slot(source, "--from"),
              "destination": _slot(destination, "--to"), "algorithm": algorithm, "wind": wind}
    cfg = crane_for_yard(yard)
    try:
        result = run_episode("yard_transfer", controller, cfg, seed, output, overwrite=overwrite,
                             task_kwargs=kwargs, progress=stderr_progress("yard transfer"))
    except YardError as exc:
        raise UserError(str(exc)) from None
    log = read_log(output)
    contacts = log.metadata.get("cranetwin.yard", {}).get("contacts")
    plan = log.run["plan"]
    click.echo(f"plan: {plan['algorithm']}, {len(plan['knots'])} knots, {plan['length_m']:.2f} m, "
               f"{plan['nodes_expanded']} nodes expanded; sections {' '.join(plan['sections'])}")
    click.echo(f"log: {result.path} ({result.sim_time:.1f} s simulated); container-stack "
               f"contacts: {contacts}")
    if video is not None:
        frames = render_states(config_from_run(log.run), log.topic("/crane/state"), video,
                               overwrite=overwrite, progress=_video_progress("video"),
                               yard=_carried_yard(log.run))
        click.echo(f"video: {video} ({frames} frames)")
    if contacts:
        raise click.exceptions.Exit(1)


# The rig-recording commands live in their own module; they join the same group.
from twin.cli_rig import calibrate, import_cmd, replay  # noqa: E402
from twin.cli_sweep import sweep  # noqa: E402

for _command in (import_cmd, replay, calibrate, sweep):
    cli.add_command(_command)


def main(argv: list[str] | None = None) -> int:
    """Entry point: turns user errors into one line and exit code 2."""
    try:
        # without standalone mode click returns (not raises) a command's Exit code
        code = cli.main(args=argv, prog_name="cranetwin", standalone_mode=False)
        if isinstance(code, int) and code:
            return code
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except click.ClickException as exc:
        click.echo(f"cranetwin: error: {exc.format_message()}", err=True)
        return EXIT_USER_ERROR
    except click.exceptions.Abort:
        click.echo("cranetwin: aborted", err=True)
        return 130
    except (UserError, ControllerConfigError) as exc:
        click.echo(f"cranetwin: error: {exc}", err=True)
        return EXIT_USER_ERROR
    except DivergenceError as exc:
        kept = f"; the log up to that step is kept in {exc.log_path}" if exc.log_path else ""
        click.echo(f"cranetwin: error: run diverged at t={exc.time:.3f} s: {exc}{kept}", err=True)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        click.echo("cranetwin: interrupted; the log so far is closed and readable", err=True)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
