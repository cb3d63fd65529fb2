"""Yard moves flown in the physics: planned path tracked with no container-stack contact."""


import numpy as np
import pytest

import controllers
from twin import crane, runner
from twin.cli import main
from twin.mcap_log import read_log
from twin.model import MODELS_DIR

YARDS = MODELS_DIR / "yards"


def _fly(yard, src, dst, **kw):
    env = crane.load("yard_transfer", seed=0, yard=yard, source=src, destination=dst, **kw)
    ts = env.reset()
    ctrl = controllers.make("lqr")
    ctrl.reset(ts.observation, runner.plant_info(env.task.cfg))
    while not ts.last():
        ts = env.step(ctrl(ts.observation))
    return env, ts


@pytest.mark.parametrize("yard, src, dst", [
    ("paper-rig.toml", (0, 0), (3, 0)),
    ("paper-rig.toml", (2, 0), (3, 1)),
    ("paper-rig.toml", (1, 1), (0, 1)),
    ("block-40ft.toml", (10, 3), (12, 3)),
])
def test_example_transfers_touch_no_stack_under_wind(yard, src, dst):
    env, ts = _fly(YARDS / yard, src, dst)
    assert env.task.wind.p > 0
    assert env.task.contacts == 0
    err = ts.observation["position"] - env.task.target
    assert np.abs(err).max() < 0.005  # set down on the destination stack


def test_the_contact_count_sees_a_collision():
    env = crane.load("yard_transfer", seed=0, yard=YARDS / "paper-rig.toml", source=(0, 0),
                     destination=(3, 0))
    env.reset()
    m = env.task.cfg.container.mass * 9.8
    for _ in range(300):  # drive sideways at tier height, straight into the next stack
        env.step(np.array([30.0, 0.0, -m]))
    assert env.task.contacts > 0


def test_transfer_command_logs_plan_contacts_and_stacks(tmp_path, capsys):
    out = tmp_path / "move.mcap"
    assert main(["transfer", "--yard", str(YARDS / "paper-rig.toml"), "--from", "2,0",
                 "--to", "3,1", "-o", str(out)]) == 0
    assert "contacts: 0" in capsys.readouterr().out
    log = read_log(out)
    path = log.topic("/planner/path")[0]
    assert path["knots"][0] == [2.0, 0.13, 0.325] and len(path["reference"]) > 10
    assert log.topic("/yard/contacts")[-1]["count"] == 0
    assert log.metadata["cranetwin.yard"]["contacts"] == 0
    ids = {e["id"] for e in log.topic("/scene")[0]["entities"]}
    assert "stacks" in ids
    assert log.run["yard"]["name"] == "paper-rig"


@pytest.mark.parametrize("argv, needle", [
    (["--from", "0,1", "--to", "3,0"], "source slot 0,1: empty"),
    (["--from", "0,0", "--to", "2,0"], "destination slot 2,0: full"),
    (["--from", "0,0", "--to", "3,0", "--controller", "pid"], "cannot follow"),
])
def test_transfer_bad_input(tmp_path, capsys, argv, needle):
    out = tmp_path / "x.mcap"
    assert main(["transfer", "--yard", str(YARDS / "paper-rig.toml"), *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not out.exists()


def test_render_of_a_yard_log_draws_the_stacks(tmp_path):
    import imageio.v2 as imageio

    log, video = tmp_path / "m.mcap", tmp_path / "m.mp4"
    assert main(["transfer", "--yard", str(YARDS / "paper-rig.toml"), "--from", "2,0", "--to",
                 "3,1", "-o", str(log), "--no-wind"]) == 0
    assert main(["render", str(log), "-o", str(video), "--fps", "4", "--width", "320",
                 "--height", "240"]) == 0
    reader = imageio.get_reader(video)
    frames = [f for f in reader]  # not list(): the reader may report an infinite length
    reader.close()
    assert len(frames) > 10 and frames[0].shape == (240, 320, 3)
    # the stacks are drawn: the brick-red of the stack boxes is in the picture
    red = (frames[0][..., 0] > 150) & (frames[0][..., 1] < 110) & (frames[0][..., 2] < 90)
    assert red.sum() > 200
