"""Fixtures of the robot tests: a video file written with OpenCV; FakeRTDE in place of ur_rtde."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from fake_rtde import FakeRTDE
from robot_helpers import VIDEO_FRAMES, VIDEO_SIZE, video_frame

from vlmpc.robots import ur


@pytest.fixture
def video_file(tmp_path: Path) -> Path:
    """A real 10-frame MJPG video written with OpenCV."""
    path = tmp_path / "scene.avi"
    h, w = VIDEO_SIZE
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 10.0, (w, h))
    assert writer.isOpened()
    for i in range(VIDEO_FRAMES):
        writer.write(np.ascontiguousarray(video_frame(i)[:, :, ::-1]))  # OpenCV writes BGR
    writer.release()
    return path


@pytest.fixture
def fake_rtde(monkeypatch: pytest.MonkeyPatch) -> FakeRTDE:
    """A FakeRTDE that every URRobot built without a backend (e.g. by make_robot) talks to."""
    fake = FakeRTDE()
    monkeypatch.setattr(ur, "default_backend", lambda: fake)
    return fake
