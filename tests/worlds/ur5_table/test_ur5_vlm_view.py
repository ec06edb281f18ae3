"""The UR5 world's larger frame for the VLM (``--vlm-image-size``): a second render of the same
camera, the boxes from its segmentation, the goal image's view, and the refusals."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from vlmpc.cli import main
from vlmpc.evaluation.compose import with_goal_view
from vlmpc.types import GOAL_STEP, Task
from vlmpc.worlds.ur5_table.env import UR5TableEnv


def test_the_vlm_frame_is_the_same_camera_at_its_size() -> None:
    with UR5TableEnv("put_banana", vlm_image_size=256) as env:
        obs = env.reset(seed=3)
        assert obs.image.shape == (64, 64, 3)
        assert obs.vlm_image is not None and obs.vlm_image.shape == (256, 256, 3)
        # the same picture: the larger frame, averaged 4 x 4, is the observation give or take
        # the renderer's sampling at the two sizes
        small = obs.vlm_image.reshape(64, 4, 64, 4, 3).mean(axis=(1, 3))
        assert np.abs(small - obs.image.astype(float)).mean() < 12
        assert env.step(np.array([1.0, 0.0, 0.0, 1.0])).observation.vlm_image is not None


def test_boxes_come_from_the_larger_segmentation_in_observation_pixels() -> None:
    with UR5TableEnv("put_banana") as plain, UR5TableEnv("put_banana", vlm_image_size=256) as fine:
        coarse = plain.reset(seed=5).privileged.boxes
        sharp = fine.reset(seed=5).privileged.boxes
    assert set(coarse) == set(sharp) >= {"banana", "bowl", "end_effector"}
    for name, box in sharp.items():
        # within a pixel of the 64 px boxes, and on a quarter-pixel grid
        np.testing.assert_allclose(box.as_array(), coarse[name].as_array(), atol=1.0)
        np.testing.assert_allclose(box.as_array() * 4, np.round(box.as_array() * 4))
    assert any(not float(v).is_integer() for b in sharp.values() for v in b.as_array())


def test_without_the_option_there_is_no_vlm_frame() -> None:
    with UR5TableEnv("grasp_towel") as env:
        assert env.reset(seed=0).vlm_image is None


def test_the_goal_view_carries_the_goal_states_vlm_frame() -> None:
    with UR5TableEnv("put_banana", vlm_image_size=128) as env:
        env.reset(seed=1)
        goal_state = env.get_state()
        goal = env.render()
        task = with_goal_view(Task("put_banana", goal_image=goal), env, goal_state)
    assert task.goal_view is not None and task.goal_view.step == GOAL_STEP
    assert task.goal_view.vlm_image is not None and task.goal_view.vlm_image.shape == (128, 128, 3)


@pytest.mark.parametrize("size", [64, 32, 641])
def test_a_size_outside_the_range_is_refused(size: int) -> None:
    with pytest.raises(ValueError, match=r"--vlm-image-size must be in \(64, 640\]"):
        UR5TableEnv("put_banana", vlm_image_size=size)


def test_the_cli_refuses_in_one_line(tmp_path: object, capsys: pytest.CaptureFixture[str]) -> None:
    out = ["--out", str(tmp_path) + "/run"]
    cases = [
        (["--env", "toy", "--vlm-image-size", "256"], "--vlm-image-size: the toy world shows"),
        (["--env", "ur5_table", "--vlm-image-size", "48"], "--vlm-image-size must be in (64, 640]"),
    ]
    for argv, message in cases:
        assert main(["run", *argv, *out]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
