"""What a sweep leaves besides its table: MCAP logs of the worst episodes, summary plots and
summary.json (per controller: failures, settling and sway percentiles)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

import controllers
from twin.errors import DivergenceError
from twin.runner import run_episode
from twin.scenarios import sample
from twin.sweep import NominalController

WORST_PER_CONTROLLER = 3


def _num(v: str) -> float:
    return float(v) if v not in ("", None) else math.nan


def worst_rows(rows: list[dict], k: int = WORST_PER_CONTROLLER) -> list[dict]:
    """Per controller, the k worst episodes: failed first, then never settled (largest peak
    sway), then the longest settling."""
    out = []
    for name in sorted({r["controller"] for r in rows}):
        mine = [r for r in rows if r["controller"] == name]

        def badness(r):
            if r["status"] != "ok":
                return (2, 0.0)
            t = _num(r["settling_time_s"])
            return (1, _num(r["peak_sway_deg"])) if math.isnan(t) else (0, t)

        out += sorted(mine, key=badness, reverse=True)[:k]
    return out


def log_worst(rows: list[dict], out: Path, duration: float) -> list[Path]:
    """Re-run the worst episodes with full logging (deterministic, so they are the rows'
    episodes) into out/worst/<controller>-<index>.mcap."""
    paths = []
    for r in worst_rows(rows):
        sc = sample(int(r["seed"]), int(r["index"]))
        path = out / "worst" / f"{r['controller']}-{sc.index:05d}.mcap"
        controller = NominalController(controllers.make(r["controller"]))
        try:
            run_episode("scenario_transfer", controller, sc.config(), sc.episode_seed, path,
                        overwrite=True, task_kwargs={**sc.task_kwargs(), "time_limit": duration})
        except DivergenceError:  # the worst case that diverged keeps its log, marked diverged
            pass
        paths.append(path)
    return paths


def summary(rows: list[dict]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in sorted({r["controller"] for r in rows}):
        mine = [r for r in rows if r["controller"] == name]
        ok = [r for r in mine if r["status"] == "ok"]
        settle = np.array([_num(r["settling_time_s"]) for r in ok])
        peak = np.array([_num(r["peak_sway_deg"]) for r in ok])
        settled = settle[np.isfinite(settle)]

        def pct(a, q):
            return None if len(a) == 0 else round(float(np.percentile(a, q)), 3)

        out[name] = {"episodes": len(mine), "failed": len(mine) - len(ok),
                     "never_settled": int(np.sum(~np.isfinite(settle))),
                     "settling_time_s": {"p50": pct(settled, 50), "p95": pct(settled, 95)},
                     "peak_sway_deg": {"p50": pct(peak, 50), "p95": pct(peak, 95)}}
    return out


def plot(rows: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = sorted({r["controller"] for r in rows})
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for name in names:
        ok = [r for r in rows if r["controller"] == name and r["status"] == "ok"]
        for ax, key in zip(axes, ("settling_time_s", "peak_sway_deg", "residual_sway_deg")):
            v = np.array([_num(r[key]) for r in ok])
            v = v[np.isfinite(v)]
            if len(v):
                ax.hist(v, bins=30, histtype="step", lw=1.5, label=f"{name} (n={len(v)})")
    for ax, label in zip(axes, ("settled (position and swing) [s]", "peak sway [deg]",
                                "sway after settling [deg]")):
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("episodes")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    dist = out / "distributions.png"
    fig.savefig(dist, dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(names), figsize=(4.5 * len(names), 4), squeeze=False)
    for ax, name in zip(axes[0], names):
        mine = [r for r in rows if r["controller"] == name]
        for label, colour, pick in (
                ("settled", "tab:green", lambda r: r["status"] == "ok" and r["settling_time_s"]),
                ("never settled", "tab:orange",
                 lambda r: r["status"] == "ok" and not r["settling_time_s"]),
                ("failed", "tab:red", lambda r: r["status"] != "ok")):
            sel = [r for r in mine if pick(r)]
            ax.scatter([_num(r["mass_kg"]) for r in sel], [_num(r["wind_p_n"]) for r in sel],
                       s=12, c=colour, label=f"{label} ({len(sel)})")
        ax.set_yscale("log")
        ax.set_xlabel("container mass [kg]")
        ax.set_ylabel("wind p (Eq. 21) [N]")
        ax.set_title(name)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fmap = out / "failure_map.png"
    fig.savefig(fmap, dpi=100)
    plt.close(fig)
    return [dist, fmap]


def write_report(rows: list[dict], out: Path, duration: float) -> dict[str, Any]:
    s = summary(rows)
    (out / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
    plot(rows, out)
    log_worst(rows, out, duration)
    return s
