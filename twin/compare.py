"""`cranetwin compare`: every controller on the paper's scenarios, beside the paper's numbers.

Scenarios (the paper's Tables 4-7). Tables 6-7 are the paper's rig experiments; the twin stands
in for the rig with what a rig adds to the simulation: three times the travel friction
(D_x = 15 N s/m) and sensor noise (0.5 mm on the encoders, 0.05 deg on the sway potentiometer).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

import controllers
from twin import metrics
from twin.config import CraneConfig, preset
from twin.errors import UserError
from twin.mcap_log import read_log
from twin.runner import run_episode

CONTROLLERS = ("pid", "nnp-pid", "zv", "zvd", "lqr")
RIG_NOISE = (0.0005, float(np.radians(0.05)))


@dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    task: str
    rig_like: bool = False
    paper: dict[str, dict[str, Any]] = field(default_factory=dict)

    def config(self) -> CraneConfig:
        cfg = preset("paper")
        return cfg.with_overrides(damping={"D_x": 15.0}) if self.rig_like else cfg

    def task_kwargs(self) -> dict[str, Any]:
        return {"sensor_noise": RIG_NOISE} if self.rig_like else {}


# The paper's numbers, keyed as our metrics (ranges [min, max]; None where it reports none).
SCENARIOS = (
    Scenario("table4", "Table 4: 10 kg, 1.5 m move (simulation)", "transfer", paper={
        "PID": {"position_settling_time_s": 9.75, "sway_range_deg": [-0.2745, 0.5244],
                "swing_settling_time_s": 14.25},
        "NNP-PID": {"position_settling_time_s": 11.25, "sway_range_deg": [-0.1455, 0.2677],
                    "swing_settling_time_s": 11.25}}),
    Scenario("table5", "Table 5: 15 kg + Eq. 21 wind (simulation)", "transfer_wind", paper={
        "PID": {"position_settling_time_s": 10.9, "position_error_range_m": [0.001936, 0.007801],
                "sway_range_deg": [-0.2675, 0.51804],
                "sway_amplitude_after_settling_deg": [-0.02856, 0.01988]},
        "NNP-PID": {"position_settling_time_s": 10.75,
                    "position_error_range_m": [-0.000638, 0.002043],
                    "sway_range_deg": [-0.1186, 0.31293],
                    "sway_amplitude_after_settling_deg": [-0.02817, 0.01163]}}),
    Scenario("table6", "Table 6: 10 kg, rig-like (friction, sensor noise)", "transfer", True, paper={
        "PID": {"position_settling_time_s": 9.4, "position_error_m": 0.0077,
                "sway_range_deg": [-1.0845, 1.1655],
                "sway_amplitude_after_settling_deg": [-0.0675, 0.4905]},
        "NNP-PID": {"position_settling_time_s": 9.4, "position_error_m": -0.0032,
                    "sway_range_deg": [-0.8464, 1.6284],
                    "sway_amplitude_after_settling_deg": [-0.046, 0.4142]}}),
    Scenario("table7", "Table 7: 15 kg + wind, rig-like", "transfer_wind", True, paper={
        "PID": {"position_settling_time_s": 14.95, "position_error_m": 0.005785,
                "sway_range_deg": [-1.6704, 1.7302],
                "sway_amplitude_after_settling_deg": [-0.3376, 0.2994]},
        "NNP-PID": {"position_settling_time_s": 14.20, "position_error_m": 0.004992,
                    "sway_range_deg": [-1.4896, 1.7248],
                    "sway_amplitude_after_settling_deg": [-0.3430, 0.2450]}}),
)

MEASURES = (
    ("Position settling time [s]", "position_settling_time_s"),
    ("Position error, final [m]", "position_error_m"),
    ("Position error after settling [m]", "position_error_range_m"),
    ("Swing angle [deg]", "sway_range_deg"),
    ("Amplitude of swing after settling [deg]", "sway_amplitude_after_settling_deg"),
    ("Swing settling time (0.1 deg) [s]", "swing_settling_time_s"),
    ("Settled, position and swing [s]", "settling_time_s"),
    ("Settled / time-optimal", "settling_over_time_optimal"),
)


def run_all(out_dir: Path, names: tuple[str, ...] = CONTROLLERS, seed: int = 0,
            overwrite: bool = False, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run every controller on every scenario; write MCAPs, JSON, Markdown and plots."""
    out_dir = Path(out_dir)
    for name in names:
        if name not in controllers.names():
            raise UserError(f"--controller: unknown controller '{name}'; choose from "
                            f"{', '.join(controllers.names())}")
    summary = out_dir / "results.json"
    if summary.exists() and not overwrite:
        raise UserError(f"{out_dir}: holds an earlier comparison; pass --overwrite or another -o")
    results: dict[str, Any] = {"seed": seed, "scenarios": {}}
    t0 = time.perf_counter()
    for sc in SCENARIOS:
        per: dict[str, Any] = {}
        for name in names:
            path = out_dir / sc.name / f"{name}.mcap"
            started = time.perf_counter()
            run_episode(sc.task, controllers.make(name), sc.config(), seed, path,
                        overwrite=True, task_kwargs=sc.task_kwargs())
            per[name] = metrics.from_log(read_log(path, topics={"/crane/state", "/crane/reference"}))
            per[name]["wall_s"] = round(time.perf_counter() - started, 2)
            log(f"{sc.name} {name}: settled {_fmt(per[name]['settling_time_s'])} s, "
                f"swing {_fmt(per[name]['sway_range_deg'])} deg")
        results["scenarios"][sc.name] = {"title": sc.title, "task": sc.task, "rig_like": sc.rig_like,
                                         "ours": per, "paper": sc.paper}
        plot_scenario(out_dir / sc.name, sc, names)
    results["wall_s"] = round(time.perf_counter() - t0, 1)
    (out_dir / "results.md").write_text(markdown(results, names))
    summary.write_text(json.dumps(results, indent=2) + "\n")
    return results


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, (list, tuple)):
        return "~".join(_fmt(x) for x in v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def markdown(results: dict[str, Any], names: tuple[str, ...]) -> str:
    """One table per scenario in the paper's layout, the paper's PID / NNP-PID beside ours."""
    lines = ["# Controller comparison", "",
             f"Seed {results['seed']}; settled = position within 0.5 % of the move and swing "
             "within 0.1 deg (docs/metrics.md). '-' = not reported / never settled.", ""]
    for sc in results["scenarios"].values():
        header = [f"ours: {n}" for n in names] + [f"paper: {k}" for k in sc["paper"]]
        lines += [f"## {sc['title']}", "", "| Measure | " + " | ".join(header) + " |",
                  "|---|" + "---|" * len(header)]
        for label, key in MEASURES:
            cells = [_fmt(sc["ours"][n].get(key)) for n in names]
            cells += [_fmt(p.get(key)) for p in sc["paper"].values()]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def plot_scenario(folder: Path, sc: Scenario, names: tuple[str, ...]) -> None:
    """Figs. 11/12 style: position and sway against time, every controller overlaid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_x, ax_t) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name in names:
        states = read_log(folder / f"{name}.mcap", topics={"/crane/state"}).topic("/crane/state")
        t = [s["t"] for s in states]
        ax_x.plot(t, [s["x"] for s in states], label=name, lw=1.2)
        ax_t.plot(t, np.degrees([s["theta_x"] for s in states]), label=name, lw=1.0)
    ax_x.set_ylabel("trolley position x [m]")
    ax_t.set_ylabel("sway theta_x [deg]")
    ax_t.set_xlabel("time [s]")
    ax_x.set_title(sc.title)
    for ax in (ax_x, ax_t):
        ax.grid(alpha=0.3)
    ax_x.legend(loc="lower right", ncol=len(names), fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "response.png", dpi=110)
    plt.close(fig)
