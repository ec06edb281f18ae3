"""The UR adapter against FakeRTDE (the one fake): commands, gripper, timeouts, refusal, dry run."""

from __future__ import annotations

import importlib.util
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fake_rtde import FakeRTDE

from vlmpc.robots.base import ConnectionRefused, Robot, RobotError, SafetyStop
from vlmpc.robots.cameras.opencv import OpenCVCamera
from vlmpc.robots.env import to_observation
from vlmpc.robots.faults import FailingCameraInjector, FrozenFramesInjector
from vlmpc.robots.safety import UR5_TABLETOP, SafeRobot
from vlmpc.robots.ur.robot import RTDE_PORT, URRobot, UrRtdeBackend

HOST = "192.168.1.10"


def ur(video_file: Path, fake: FakeRTDE, **kwargs: object) -> URRobot:
    camera = OpenCVCamera(video_file, size=(32, 32))
    return URRobot(HOST, camera, backend=fake, **kwargs)  # type: ignore[arg-type,unused-ignore]


def moves(fake: FakeRTDE) -> list[tuple[Any, ...]]:
    return [args for name, args in fake.commands if name == "moveL"]


def test_observe_reads_pose_and_frame(video_file: Path) -> None:
    fake = FakeRTDE()
    robot = ur(video_file, fake)
    assert isinstance(robot, Robot)
    robot.connect()
    obs = robot.observe()
    assert obs.image.shape == (32, 32, 3)
    # the VLM's frame is the camera's own capture (the test video is 48 x 64), all the way
    # to the loop's observation
    assert obs.vlm_image is not None and obs.vlm_image.shape == (48, 64, 3)
    assert to_observation(obs, 0).vlm_view.shape == (48, 64, 3)
    np.testing.assert_allclose(obs.tool_position, [0.5, 0.0, 0.2])
    assert obs.proprio["tcp_pose"].shape == (6,) and obs.proprio["gripper"].shape == (1,)
    assert fake.names()[:3] == ["connect:receive", "connect:control", "connect:io"]
    assert robot.observation_features["image"] == (32, 32, 3)


def test_tool_space_move_keeps_orientation(video_file: Path) -> None:
    fake = FakeRTDE()
    robot = ur(video_file, fake, speed=0.05)
    robot.connect()
    applied = robot.act(np.array([1.0, -0.5, 0.0, 1.0]))
    np.testing.assert_allclose(applied, [1.0, -0.5, 0.0, 1.0])
    ((pose, speed, _, asynchronous),) = moves(fake)
    np.testing.assert_allclose(pose, [0.53, -0.015, 0.2, 0.0, 3.14, 0.0])  # 3 cm per unit
    assert speed == 0.05 and asynchronous is True


def test_gripper_is_sent_on_change_only(video_file: Path) -> None:
    fake = FakeRTDE()
    robot = ur(video_file, fake)
    robot.connect()
    for grip in (1.0, 0.5, -1.0, -0.2):
        robot.act(np.array([0.0, 0.0, 0.0, grip]))
    outs = [args for name, args in fake.commands if name == "setToolDigitalOut"]
    assert outs == [(0, True), (0, False)]
    assert moves(fake) == []  # no translation, no moveL
    assert robot.observe().proprio["gripper"][0] == 0.0


def test_a_hanging_move_times_out_and_stops(video_file: Path) -> None:
    fake = FakeRTDE(hang=True)
    robot = ur(video_file, fake, move_timeout_s=0.3)
    robot.connect()
    with pytest.raises(RobotError, match=r"did not finish within 0\.3 s"):
        robot.act(np.array([1.0, 0.0, 0.0, 1.0]))
    assert fake.names()[-1] == "stopL"


def test_pose_outside_the_robots_limits_is_not_sent(video_file: Path) -> None:
    fake = FakeRTDE(within_limits=False)
    robot = ur(video_file, fake)
    robot.connect()
    with pytest.raises(SafetyStop, match="ur_safety_limits"):
        robot.act(np.array([1.0, 0.0, 0.0, 1.0]))
    assert moves(fake) == []


@pytest.mark.parametrize(("which", "hint"), [("receive", "powered on"), ("control", "Remote")])
def test_refusal_names_host_port_and_what_to_check(video_file: Path, which: str, hint: str) -> None:
    fake = FakeRTDE(refuse={which})
    robot = ur(video_file, fake)
    with pytest.raises(ConnectionRefused) as caught:
        robot.connect()
    message = str(caught.value)
    assert f"{HOST}:{RTDE_PORT}" in message and hint in message and "\n" not in message
    assert caught.value.host == HOST and caught.value.port == RTDE_PORT
    assert not robot.is_connected
    if which == "control":
        assert fake.names()[-1] == "disconnect"  # the receive interface was closed again


def test_timeouts_connecting_and_reading(video_file: Path) -> None:
    with pytest.raises(ConnectionRefused, match=r"\(timed out connecting the receive interface\)"):
        ur(video_file, FakeRTDE(time_out={"receive"})).connect()
    fake = FakeRTDE()
    robot = ur(video_file, fake)
    robot.connect()
    fake.time_out.add("read")
    with pytest.raises(RobotError, match=r"reading the TCP pose over RTDE \(port 30004\) failed"):
        robot.observe()


def test_dry_run_reads_only_and_records_moves(video_file: Path) -> None:
    fake = FakeRTDE()
    lines: list[str] = []
    robot = ur(video_file, fake, dry_run=True, echo=lines.append)
    robot.connect()
    robot.observe()
    robot.act(np.array([0.0, 1.0, 0.0, -1.0]))
    robot.stop()
    robot.disconnect()
    assert fake.names() == ["connect:receive", "disconnect"]  # no control, no IO, no motion
    (move,) = robot.dry_run_moves
    np.testing.assert_allclose(move.target_pose[:3], [0.5, 0.03, 0.2])
    assert lines == [str(move)] and "not sent" in lines[0] and "gripper close" in lines[0]


def test_disconnect_stops_then_releases(video_file: Path) -> None:
    fake = FakeRTDE()
    robot = ur(video_file, fake)
    robot.connect()
    robot.disconnect()
    robot.disconnect()
    assert fake.names()[-4:] == ["stopL", "stopScript", "disconnect", "disconnect"]
    with pytest.raises(RobotError, match="not connected"):
        robot.observe()


def test_behind_the_safety_layer_the_box_holds(video_file: Path) -> None:
    fake = FakeRTDE(pose=(0.74, 0.0, 0.2, 0.0, 3.14, 0.0))
    with SafeRobot(ur(video_file, fake), UR5_TABLETOP) as robot:
        robot.observe()
        robot.act(np.array([1.0, 0.0, 0.0, 1.0]))
    ((pose, *_),) = moves(fake)
    assert pose[0] == pytest.approx(0.75)
    assert [i.kind for i in robot.interventions] == ["workspace"]
    assert "stopL" in fake.names()


def test_bad_settings_are_refused(video_file: Path) -> None:
    with pytest.raises(ValueError, match="speed"):
        ur(video_file, FakeRTDE(), speed=2.0)


@pytest.mark.skipif(importlib.util.find_spec("rtde_receive") is not None, reason="ur_rtde here")
def test_import_guard_names_the_extra() -> None:
    with pytest.raises(ImportError, match=r"pip install 'vlmpc\[ur\]'"):
        UrRtdeBackend().receive(HOST)


def test_the_watchdog_stops_a_hanging_move_before_its_own_timeout(video_file: Path) -> None:
    fake = FakeRTDE(hang=True)  # the move never finishes until a stopL
    limits = replace(UR5_TABLETOP, watchdog_s=0.3, stale_frame_s=None)
    with SafeRobot(ur(video_file, fake, move_timeout_s=30.0), limits) as robot:
        robot.observe()
        start = time.monotonic()
        with pytest.raises(SafetyStop, match=r"act took longer than the 0\.3 s watchdog"):
            robot.act(np.array([1.0, 0.0, 0.0, -1.0]))
        assert time.monotonic() - start < 5.0  # not the adapter's 30 s
    names = fake.names()
    assert names.index("stopL") > names.index("moveL")


def test_a_camera_that_raises_behind_the_safety_layer_sends_a_stop(video_file: Path) -> None:
    fake = FakeRTDE()
    camera = FailingCameraInjector(OpenCVCamera(video_file, size=(32, 32)), after=1)
    with SafeRobot(URRobot(HOST, camera, backend=fake), UR5_TABLETOP) as robot:
        robot.observe()
        with pytest.raises(SafetyStop, match=r"observe_error.*fault injected"):
            robot.observe()
        assert fake.names()[-1] == "stopL"  # sent by the safety layer, before any disconnect
    assert robot.interventions[-1].kind == "observe_error"


def test_a_non_finite_pose_is_an_error_not_a_target(video_file: Path) -> None:
    fake = FakeRTDE(nan_after=0)
    robot = ur(video_file, fake)
    robot.connect()
    with pytest.raises(RobotError, match="non-finite TCP pose"):
        robot.act(np.array([1.0, 0.0, 0.0, -1.0]))
    assert "moveL" not in fake.names()


def test_the_gripper_state_is_read_at_connect(video_file: Path) -> None:
    fake = FakeRTDE()
    fake.outputs[16] = True  # tool output 0 high: open
    robot = ur(video_file, fake)
    robot.connect()
    assert robot.observe().proprio["gripper"][0] == 1.0
    robot.act(np.array([0.0, 0.0, 0.0, 1.0]))  # asks for what it already is
    assert "setToolDigitalOut" not in fake.names()


def test_a_frozen_camera_freezes_the_vlm_frame_too(video_file: Path) -> None:
    robot = FrozenFramesInjector(ur(video_file, FakeRTDE()), after=1)
    robot.connect()
    good, frozen = robot.observe(), robot.observe()
    assert good.vlm_image is not None and frozen.vlm_image is not None
    np.testing.assert_array_equal(frozen.image, good.image)
    np.testing.assert_array_equal(frozen.vlm_image, good.vlm_image)
