"""A simulated world as a Robot: the contract's shapes, timestamps and errors."""

from __future__ import annotations

import time

import numpy as np
import pytest
from robot_helpers import toy_robot

from vlmpc.robots.base import Robot, RobotError
from vlmpc.robots.sim import end_effector_position
from vlmpc.types import Observation


def test_is_a_robot_with_the_worlds_features() -> None:
    robot = toy_robot()
    assert isinstance(robot, Robot)
    assert robot.observation_features["image"] == (32, 32, 3)
    robot.connect()
    assert robot.observation_features == {"image": (32, 32, 3), "tool_position": (3,)}


def test_observe_renders_with_a_monotonic_timestamp() -> None:
    robot = toy_robot()
    robot.connect()
    before = time.monotonic()
    obs = robot.observe()
    assert before <= obs.timestamp <= time.monotonic()
    assert obs.image.dtype == np.uint8 and obs.image.shape == (32, 32, 3)
    assert obs.tool_position.shape == (3,) and obs.tool_position[2] == 0.0
    assert isinstance(obs.extras["observation"], Observation)


def test_act_steps_and_returns_the_clipped_action() -> None:
    robot = toy_robot()
    robot.connect()
    start = robot.observe().tool_position
    applied = robot.act(np.array([2.0, 0.0]))
    np.testing.assert_allclose(applied, [1.0, 0.0])
    assert robot.observe().tool_position[0] != start[0]
    with pytest.raises(ValueError, match="shape"):
        robot.act(np.zeros(3))


def test_not_connected_and_disconnect_is_idempotent() -> None:
    robot = toy_robot()
    with pytest.raises(RobotError, match="not connected"):
        robot.observe()
    robot.connect()
    robot.disconnect()
    robot.disconnect()
    assert not robot.is_connected


def test_default_tool_position_reads_privileged_positions() -> None:
    image = np.zeros((4, 4, 3), np.uint8)
    obs = Observation(image, privileged={"positions": {"end_effector": np.array([0.1, 0.2])}})
    np.testing.assert_allclose(end_effector_position(obs), [0.1, 0.2, 0.0])
    with pytest.raises(RobotError, match="tool_position="):
        end_effector_position(Observation(image))


def test_simulator_part_is_forwarded_to_the_world() -> None:
    robot = toy_robot()
    robot.connect()
    state = robot.get_state()
    robot.act(np.array([1.0, 0.0]))
    robot.set_state(state)
    np.testing.assert_allclose(robot.get_state(), state)
    assert robot.is_success() is False
