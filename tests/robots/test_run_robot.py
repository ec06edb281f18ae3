"""`vlmpc run --robot ur --dry-run`: the real-robot command, against the fake RTDE interface.

The arm is `FakeRTDE` (the one fake: no UR can be reached here), the camera a real video file,
the VLM a server that does not answer (every reply is the documented fallback: the loop goes on),
the predictor DMVFN-Act at the UR5 world's frame size. A dry run connects, observes, plans and
prints each action, and sends no motion.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fake_rtde import FakeRTDE

from vlmpc.cli import main


def _run(tmp_path: Path, video: Path, *extra: str) -> list[str]:
    return [
        "run", "--robot", "ur", "--robot-host", "192.0.2.10", "--camera", f"opencv:{video}",
        "--vlm", "vllm:test-model@http://127.0.0.1:9/v1?timeout=0.5",
        "--checkpoint", "untrained", "--samples", "4", "--horizon", "2", "--max-steps", "3",
        "--no-figures", "--out", str(tmp_path / "out"), *extra,
    ]  # fmt: skip


def test_dry_run_prints_planned_actions_and_sends_none(
    fake_rtde: FakeRTDE, video_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = _run(tmp_path, video_file, "--instruction", "put the banana in the bowl", "--dry-run")
    assert main(args) == 0
    printed = capsys.readouterr().out
    lines = [line for line in printed.splitlines() if "(not sent)" in line or "dry run" in line]
    assert len(lines) >= 3, printed  # the zero step and two planned steps
    assert not any(c[0] in ("moveL", "servoL", "speedL") for c in fake_rtde.commands)
    record = json.loads((tmp_path / "out" / "episode.json").read_text())
    assert record["env"] == "ur5_table" and record["steps"] == 3
    assert record["instruction"] == "put the banana in the bowl"
    assert any(r["fallbacks"] for r in record["records"][1:])  # the VLM never answered


def test_robot_errors_are_one_line(
    video_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = ["--out", str(tmp_path / "o")]
    cam = ["--robot-host", "h", "--camera", f"opencv:{video_file}", "--dry-run"]
    big, lamp = ["--vlm-image-size", "256"], ["--instruction", "turn on the lamp"]
    cases = [
        (["run", "--robot", "ur9", *out], "--robot must be one of"),
        (
            ["run", "--robot", "ur", *cam, "--instruction", "turn on the lamp", *out],
            "a robot has not",
        ),
        (
            [
                "run",
                "--robot",
                "ur",
                *cam,
                "--vlm",
                "oracle",
                "--instruction",
                "turn on the lamp",
                *out,
            ],
            "oracle reads",
        ),
        (["run", "--env", "toy", "--camera", "opencv:0", *out], "--camera needs --robot"),
        (
            ["run", "--robot", "ur", *cam, "--vlm", "openai:gpt-4o", *big, *lamp, *out],
            "on a robot the VLM is shown the camera's own frame",
        ),
    ]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err


def test_a_goal_image_of_another_size_is_resized_and_recorded(
    fake_rtde: FakeRTDE, video_file: Path, tmp_path: Path
) -> None:
    import imageio.v3 as iio
    import numpy as np

    goal = tmp_path / "goal.png"
    iio.imwrite(goal, np.full((48, 80, 3), 128, np.uint8))  # a non-square photo
    args = _run(tmp_path, video_file, "--goal-image", str(goal), "--dry-run")
    assert main(args) == 0
    record = json.loads((tmp_path / "out" / "episode.json").read_text())
    assert record["goal_resized_from"] == [48, 80]
    assert record["goal_resized_to"] == [64, 64]


def test_the_goal_file_is_kept_at_its_own_size_for_the_vlm(tmp_path: Path) -> None:
    import imageio.v3 as iio
    import numpy as np

    from vlmpc.evaluation.robot_run import read_goal_image
    from vlmpc.types import GOAL_STEP

    photo = np.zeros((240, 320, 3), np.uint8)
    photo[:, 160:162] = 255  # a line the 64 px goal image blurs away
    path = tmp_path / "goal.png"
    iio.imwrite(path, photo)
    view, note = read_goal_image(str(path), 64)
    assert view.image.shape == (64, 64, 3) and view.step == GOAL_STEP
    assert view.vlm_image is not None
    np.testing.assert_array_equal(view.vlm_image, photo)
    assert note["goal_resized_from"] == [240, 320]


def test_dry_run_view_records_each_planned_action(
    fake_rtde: FakeRTDE, video_file: Path, tmp_path: Path
) -> None:
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader

    rrd = tmp_path / "dry.rrd"
    args = _run(tmp_path, video_file, "--instruction", "put the banana in the bowl", "--dry-run")
    assert main([*args, "--view", str(rrd)]) == 0
    assert not any(c[0] in ("moveL", "servoL", "speedL") for c in fake_rtde.commands)
    steps: dict[str, list[int]] = {}
    for chunk in RrdReader(rrd).stream():
        if chunk.entity_path in ("/action/planned/dx", "/action/sent/dx", "/camera"):
            values = chunk.to_record_batch().column("step").to_pylist()
            steps.setdefault(chunk.entity_path, []).extend(values)
    assert sorted(steps["/action/planned/dx"]) == [1, 2]  # each plan, logged before it is sent
    assert sorted(steps["/action/sent/dx"]) == [0, 1, 2]
    assert sorted(steps["/camera"]) == [0, 1, 2, 3]
