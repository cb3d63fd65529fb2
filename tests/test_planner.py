"""Yard planner: file validation, C-space, best-first vs A*, and properties on random yards."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import plan as plan_mod
from planner.cspace import build
from planner.plan import TimedPath, clearance_along, plan_move
from planner.search import reachable
from planner.yard import YardError, load_yard, parse_yard
from twin.cli import main
from twin.model import MODELS_DIR

YARDS = MODELS_DIR / "yards"


def _yard_dict(tiers, max_tiers=3, clearance=0.03, z_max=1.0, bay_pitch=0.7, row_pitch=0.3):
    bays, rows = len(tiers), len(tiers[0])
    return {
        "name": "t", "container": {"size": [0.6, 0.24, 0.13]},
        "layout": {"bays": bays, "rows": rows, "bay_pitch": bay_pitch, "row_pitch": row_pitch,
                   "origin": [0.5, 0.2], "max_tiers": max_tiers, "clearance": clearance},
        "reach": {"x": [0.3, 0.5 + (bays - 1) * bay_pitch + 0.3],
                  "y": [0.1, 0.2 + (rows - 1) * row_pitch + 0.1], "z_max": z_max},
        "stacks": {"tiers": tiers},
    }


def test_example_yards_load():
    rig = load_yard(YARDS / "paper-rig.toml")
    block = load_yard(YARDS / "block-40ft.toml")
    assert rig.container == (0.60, 0.24, 0.13) and block.max_tiers == 5 and block.lanes == (6,)
    assert block.bays == 30 and block.rows == 7 and not block.tiers[:, 6].any()


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d["container"].update(size=[0.6, -1, 0.1]), "container.size"),
    (lambda d: d["layout"].pop("bays"), "layout.bays"),
    (lambda d: d["layout"].update(bay_pitch=0.5), "layout.bay_pitch"),
    (lambda d: d["stacks"].update(tiers=[[1, 2]]), "stacks.tiers"),
    (lambda d: d["stacks"].update(tiers=[[1, 9], [0, 0]]), "stacks.tiers"),
    (lambda d: d["reach"].update(x=[1.0, 1.2]), "reach"),
    (lambda d: d["reach"].update(z_max=0.2), "reach.z_max"),
    (lambda d: d["layout"].update(lanes=[5]), "layout.lanes"),
])
def test_malformed_yards_name_the_field(mutate, field):
    data = _yard_dict([[1, 0], [2, 1]])
    mutate(data)
    with pytest.raises(YardError, match=field.replace(".", r"\.")):
        parse_yard(data, "y.toml")


def test_bad_slots_name_the_slot():
    yard = parse_yard(_yard_dict([[1, 0], [3, 1]]))
    with pytest.raises(YardError, match="source slot 5,0: outside"):
        plan_move(yard, (5, 0), (0, 1))
    with pytest.raises(YardError, match="source slot 0,1: empty"):
        plan_move(yard, (0, 1), (1, 1))
    with pytest.raises(YardError, match="destination slot 1,0: full"):
        plan_move(yard, (0, 0), (1, 0))
    tight = parse_yard(_yard_dict([[1, 2], [0, 0]], clearance=0.07, row_pitch=0.3))
    with pytest.raises(YardError, match="does not fit"):
        plan_move(tight, (0, 0), (1, 0))  # 0.06 m gap to the 2-tier neighbour < 0.07 clearance


def test_hoist_just_high_enough_to_clear_a_full_stack():
    yard = parse_yard(_yard_dict([[1], [3], [0]], z_max=0.52))
    p = plan_move(yard, (0, 0), (2, 0))
    assert max(k[2] for k in p.knots) <= 0.52 + 1e-12
    with pytest.raises(YardError, match="reach.z_max"):
        parse_yard(_yard_dict([[1], [3], [0]], z_max=0.45))


@pytest.mark.parametrize("yard_file, moves", [
    ("paper-rig.toml", [((0, 0), (3, 0)), ((2, 0), (3, 1)), ((1, 1), (0, 1))]),
    ("block-40ft.toml", [((2, 0), (29, 5)), ((10, 3), (12, 3))]),
])
def test_best_first_against_astar_on_the_example_yards(yard_file, moves):
    yard = load_yard(YARDS / yard_file)
    for src, dst in moves:
        bf = plan_move(yard, src, dst, "best-first")
        opt = plan_move(yard, src, dst, "astar")
        assert opt.length_m <= bf.length_m + 1e-9  # A* is the optimum on the lattice
        assert bf.length_m <= 1.25 * opt.length_m  # measured worst: 19 % longer
        assert bf.nodes_expanded <= opt.nodes_expanded
        for p in (bf, opt):
            path = TimedPath(p.knots, 0.5, 0.5, 0.2, 0.3)
            assert clearance_along(path, p.yard, p.source, p.destination, dt=0.05) >= yard.clearance - 1e-6
            assert p.sections[0] == "AB" and p.sections[-1] == "EF"


def test_plan_command_json(capsys):
    code = main(["plan", "--yard", str(YARDS / "paper-rig.toml"), "--from", "0,0", "--to", "3,0",
                 "--algorithm", "astar", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert set(out) >= {"knots", "length_m", "nodes_expanded", "algorithm", "container",
                        "clearance_m", "obstacles"}
    assert out["algorithm"] == "astar" and out["container"] == [0.6, 0.24, 0.13]
    assert out["knots"][0] == [0.6, 0.13, 0.065] and all(len(b) == 6 for b in out["obstacles"])


@pytest.mark.parametrize("argv, needle", [
    (["--from", "0,0", "--to", "9,9"], "destination slot 9,9"),
    (["--from", "a,b", "--to", "1,0"], "--from"),
    (["--from", "0,0", "--to", "3,0", "--weights", "1,x"], "--weights"),
])
def test_plan_command_bad_input(capsys, argv, needle):
    assert main(["plan", "--yard", str(YARDS / "paper-rig.toml"), *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1


@st.composite
def random_yards(draw):
    bays = draw(st.integers(2, 4))
    rows = draw(st.integers(1, 2))
    tiers = [[draw(st.integers(0, 3)) for _ in range(rows)] for _ in range(bays)]
    z_max = draw(st.sampled_from([0.45, 0.52, 0.6, 1.0]))
    data = _yard_dict(tiers, z_max=max(z_max, 3.5 * 0.13 + 0.03))
    data["reach"]["z_max"] = z_max
    try:
        yard = parse_yard(data)
    except YardError:
        yard = parse_yard(_yard_dict(tiers))
    slots = [(b, r) for b in range(bays) for r in range(rows)]
    src = draw(st.sampled_from(slots))
    dst = draw(st.sampled_from([s for s in slots if s != src]))
    return yard, src, dst


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_yards(), st.sampled_from(["best-first", "astar"]))
def test_paths_avoid_grown_obstacles_and_exist_exactly_when_bfs_says(case, algorithm):
    yard, src, dst = case
    if yard.tiers[src] == 0 or yard.tiers[dst] + (0 if dst != src else 1) >= yard.max_tiers:
        return  # not a legal move: the slot checks above cover those
    try:
        p = plan_move(yard, src, dst, algorithm)
    except YardError as exc:
        p, reason = None, str(exc)
    # independent answer: BFS between the same column entries
    tiers = yard.tiers.copy()
    tiers[src] -= 1
    carried = yard.with_tiers(tiers)
    space = build(carried)
    start = np.array(carried.slot_centre(*src, int(tiers[src])))
    goal = np.array(carried.slot_centre(*dst, int(tiers[dst])))
    try:
        s = plan_mod._column_entry(space, start, plan_mod._others(space, carried, src), "s")
        g = plan_mod._column_entry(space, goal, plan_mod._others(space, carried, dst), "g")
        exists = reachable(space, s, g)
    except YardError:
        exists = False
    assert (p is not None) == exists, (reason if p is None else p.knots)
    if p is not None:
        path = TimedPath(p.knots, 0.5, 0.5, 0.2, 0.3)
        assert clearance_along(path, p.yard, p.source, p.destination, dt=0.02) >= yard.clearance - 1e-6


def test_string_pulled_best_first_is_within_ten_percent_of_astar_on_the_block():
    from pathlib import Path

    yard = load_yard(Path(__file__).parents[1] / "models" / "yards" / "block-40ft.toml")
    greedy = plan_move(yard, (0, 1), (27, 4), "best-first")
    optimal = plan_move(yard, (0, 1), (27, 4), "astar")
    assert greedy.length_m <= 1.10 * optimal.length_m  # measured 1.063 (1.132 unpulled)
    k = np.asarray(greedy.knots)
    space = build(greedy.yard)
    assert space.segments_clear(k[1:-2], k[2:-1]).all()  # every pulled segment is clear
