"""make_robot / make_camera: name parsing, errors listing valid names, dry run, safety default."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fake_rtde import FakeRTDE
from robot_helpers import toy_robot

from vlmpc.robots import factory, ur
from vlmpc.robots.cameras import OpenCVCamera, RealSenseCamera
from vlmpc.robots.factory import DryRunRobot, make_camera, make_robot, register_robot
from vlmpc.robots.safety import UR5_TABLETOP, SafeRobot, SafetyConfig


def test_camera_specs() -> None:
    device = make_camera("opencv:0", (64, 64))
    assert isinstance(device, OpenCVCamera) and device.source == 0 and device.size == (64, 64)
    video = make_camera("opencv:clips/scene.mp4")
    assert isinstance(video, OpenCVCamera) and video.source == Path("clips/scene.mp4")
    assert isinstance(make_camera("realsense"), RealSenseCamera)
    camera = make_camera("realsense:0123")
    assert isinstance(camera, RealSenseCamera) and camera.serial == "0123"


def test_unknown_names_list_the_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown camera 'webcam'.*opencv:.*realsense\[:serial\]"):
        make_camera("webcam:0")
    with pytest.raises(ValueError, match="needs a device index"):
        make_camera("opencv")
    with pytest.raises(ValueError, match=r"unknown robot 'franka'; valid: .*ur"):
        make_robot("franka")


def test_ur_needs_host_and_camera() -> None:
    with pytest.raises(ValueError, match="--robot-host"):
        make_robot("ur", camera="opencv:0")
    with pytest.raises(ValueError, match="--camera"):
        make_robot("ur", host="10.0.0.2")


def test_ur_dry_run_is_safe_and_sends_nothing(video_file: Path, fake_rtde: FakeRTDE) -> None:
    fake = fake_rtde
    lines: list[str] = []
    robot = make_robot(
        "ur", "10.0.0.2", f"opencv:{video_file}", None, True, image_size=(32, 32), echo=lines.append
    )
    assert isinstance(robot, SafeRobot) and robot.config == UR5_TABLETOP
    assert isinstance(robot.robot, ur.URRobot) and robot.robot.dry_run
    with robot:
        robot.observe()
        robot.act(np.array([0.0, 0.0, 1.0, 1.0]))
    assert fake.names() == ["connect:receive", "disconnect"]
    assert len(lines) == 1 and "not sent" in lines[0]


def test_explicit_safety_replaces_the_default(fake_rtde: FakeRTDE) -> None:
    limits = SafetyConfig(max_step_m=0.01)
    robot = make_robot("ur", "10.0.0.2", "opencv:0", limits)
    assert isinstance(robot, SafeRobot) and robot.config is limits


def test_registered_simulated_robot_and_generic_dry_run(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(factory, "ROBOTS", dict(factory.ROBOTS))
    register_robot("toy", lambda host, camera, dry_run, echo: toy_robot(), real=False)
    with pytest.raises(ValueError, match="already registered"):
        register_robot("toy", lambda host, camera, dry_run, echo: toy_robot(), real=False)
    plain = make_robot("toy")
    assert not isinstance(plain, SafeRobot)  # a simulator gets safety only when asked
    lines: list[str] = []
    dry = make_robot("toy", dry_run=True, echo=lines.append)
    assert isinstance(dry, DryRunRobot)
    dry.connect()
    start = dry.observe().tool_position
    np.testing.assert_allclose(dry.act(np.array([3.0, 0.0])), [1.0, 0.0])
    np.testing.assert_allclose(dry.observe().tool_position, start)  # nothing was sent
    assert lines == ["step 0: dx=+1.00, dy=+0.00 (not sent)"]
