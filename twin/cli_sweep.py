"""`cranetwin sweep`: Monte-Carlo robustness sweeps (twin/scenarios.py, twin/sweep.py)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from twin.errors import UserError


@click.command()
@click.option("--controller", "names", multiple=True, required=True,
              help="controller to sweep; repeat for several")
@click.option("--samples", required=True, type=click.IntRange(1, 10**7),
              help="scenarios per controller")
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("--backend", default="local", show_default=True,
              type=click.Choice(["local", "ray", "serial"]),
              help="local: process pool on this machine; ray: Ray tasks; serial: this process")
@click.option("--workers", type=click.IntRange(1, 4096),
              help="processes (local) or CPUs of the local Ray; default: all cores")
@click.option("--address", help="Ray cluster to join (HOST:6379, ray://HOST:10001 or auto)")
@click.option("--duration", default=20.0, show_default=True, type=click.FloatRange(1.0, 600.0),
              help="episode length [s]")
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="folder: episodes.csv, sweep.json, summary.json, plots, worst/*.mcap")
@click.option("--resume", is_flag=True, help="finish an interrupted sweep in -o")
@click.option("--overwrite", is_flag=True)
@click.option("--no-report", is_flag=True, help="only the table (no plots or worst-case logs)")
def sweep(names, samples, seed, backend, workers, address, duration, output, resume, overwrite,
          no_report) -> None:
    """Run each controller on N sampled scenarios (mass, rope, Eq. 21 wind, move, initial
    sway, sensor noise; distribution in twin/scenarios.py) and tabulate the Table 4-7 metrics."""
    from twin.sweep import SweepSpec, run_sweep
    from twin.sweep_backends import BACKENDS
    from twin.sweep_report import write_report

    if address is not None and backend != "ray":
        raise UserError("--address: only with --backend ray")
    spec = SweepSpec(tuple(dict.fromkeys(names)), samples, seed, duration)
    try:
        rows = run_sweep(output, spec, BACKENDS[backend], resume=resume, overwrite=overwrite,
                         workers=workers, address=address)
    except KeyboardInterrupt:
        click.echo(f"cranetwin: interrupted: finished rows are kept in {output / 'episodes.csv'}; "
                   "rerun with --resume to finish", err=True)
        raise click.exceptions.Exit(130) from None
    failed = sum(r["status"] != "ok" for r in rows)
    click.echo(f"{len(rows)} episodes ({failed} failed) -> {output / 'episodes.csv'}")
    if not no_report:
        click.echo(json.dumps(write_report(rows, output, duration), indent=2))
