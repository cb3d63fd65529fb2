"""`cranetwin compare`: tables, JSON, plots and logs; the same command twice, the same numbers."""

import json

from mcap.reader import make_reader

from twin.cli import main


def test_compare_writes_everything_and_repeats_exactly(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "-o", str(out), "--controller", "lqr", "--controller", "pid", "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert set(first["scenarios"]) == {"table4", "table5", "table6", "table7"}
    for sc in first["scenarios"]:
        assert (out / sc / "response.png").stat().st_size > 10_000
        for name in ("lqr", "pid"):
            with open(out / sc / f"{name}.mcap", "rb") as f:
                assert make_reader(f).get_summary().statistics.message_count > 10_000
    md = (out / "results.md").read_text()
    assert "paper: PID" in md and "Table 7" in md and "9.75" in md
    t4 = first["scenarios"]["table4"]
    assert t4["paper"]["NNP-PID"]["position_settling_time_s"] == 11.25
    lqr = t4["ours"]["lqr"]
    assert lqr["settling_time_s"] < lqr["time_optimal_s"] * 1.3

    capsys.readouterr()
    assert main(argv) == 2  # an earlier comparison is not silently replaced
    assert "--overwrite" in capsys.readouterr().err
    assert main(argv + ["--overwrite"]) == 0
    again = json.loads(capsys.readouterr().out)
    for sc in first["scenarios"]:
        for name in ("lqr", "pid"):
            a, b = first["scenarios"][sc]["ours"][name], again["scenarios"][sc]["ours"][name]
            a.pop("wall_s"), b.pop("wall_s")
            assert a == b


def test_compare_unknown_controller(tmp_path, capsys):
    assert main(["compare", "-o", str(tmp_path / "x"), "--controller", "mpc"]) == 2
    err = capsys.readouterr().err
    assert "mpc" in err and err.count("\n") == 1
