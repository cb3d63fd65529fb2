"""Offscreen MP4 from a run and from an existing log (MUJOCO_GL=egl)."""

import imageio.v2 as imageio
import numpy as np
import pytest

from twin.cli import main


@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("video") / "run.mcap"
    assert main(["run", "--task", "hold", "-o", str(out), "--time-limit", "1.0"]) == 0
    return out


def _frames(path):
    reader = imageio.get_reader(path)
    frames = [f for f in reader]
    reader.close()
    return frames


def test_render_from_log_has_frames_of_the_right_size(short_log, tmp_path):
    out = tmp_path / "replay.mp4"
    assert main(["render", str(short_log), "-o", str(out), "--width", "320", "--height", "240",
                 "--fps", "20"]) == 0
    frames = _frames(out)
    assert len(frames) == 21  # 0 .. 1 s at 20 fps
    assert frames[0].shape == (240, 320, 3)
    assert frames[0].std() > 5  # a real picture, not a blank
    # the swinging container moves between the first and the last frame
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 0.05


def test_run_with_video_and_refusal_to_overwrite(tmp_path, capsys):
    log, video = tmp_path / "r.mcap", tmp_path / "r.mp4"
    assert main(["run", "--task", "transfer", "-o", str(log), "--video", str(video),
                 "--time-limit", "0.4"]) == 0
    frames = _frames(video)
    assert len(frames) == 11 and frames[0].shape == (480, 640, 3)
    size = video.stat().st_size
    capsys.readouterr()
    assert main(["render", str(log), "-o", str(video)]) == 2
    assert "exists" in capsys.readouterr().err and video.stat().st_size == size
    assert not list(tmp_path.glob(".*partial*"))
