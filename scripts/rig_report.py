"""Replay every recording in kinematic and command mode, before and after calibration, and
print the NRMSE table of the issue-5 closing note (markdown), plus JSON with --json.

    python scripts/rig_report.py --params params.toml [--recordings ../shared/rig-recordings]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from twin.calibrate import load_params
from twin.config import preset
from twin.recording import load_recordings
from twin.replay import RigParams, replay_report

CHANNELS = ("trolley_position", "rope_length", "sway_angle")


def _f(v) -> str:
    return "-" if v is None else f"{v:.2f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", type=Path, required=True)
    ap.add_argument("--recordings", type=Path,
                    default=Path(__file__).resolve().parents[2] / "shared" / "rig-recordings")
    ap.add_argument("--json", type=Path, help="also write every report here")
    args = ap.parse_args(argv)
    cfg = preset("lab-gantry-2d")
    after = load_params(args.params, "lab-gantry-2d")
    files = sorted(p for p in args.recordings.iterdir() if p.suffix in (".xlsx", ".csv"))
    rows, reports = [], []
    print("| recording | mode | x NRMSE before -> after | l NRMSE | sway NRMSE | sway corr "
          "after | period error after | segment sway NRMSE after |")
    print("|---|---|---|---|---|---|---|---|")
    for path in files:
        for rec in load_recordings(path):
            for mode in ("kinematic", "command"):
                b = replay_report(rec, cfg, RigParams(), mode)
                a = replay_report(rec, cfg, after, mode)
                for r in (a, b):
                    r.pop("_series")
                reports.append({"label": rec.label, "mode": mode, "before": b, "after": a})
                cells = [f"{_f(b['channels'][c]['nrmse'])} -> {_f(a['channels'][c]['nrmse'])}"
                         for c in CHANNELS]
                sw = a["channels"]["sway_angle"]
                print(f"| {rec.label} | {mode} | {' | '.join(cells)} | {_f(sw['corr'])} | "
                      f"{sw['period_error']:+.1%} | {_f(sw['segment_nrmse'])} |", flush=True)
                rows.append(cells)
    if args.json:
        args.json.write_text(json.dumps(reports, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
