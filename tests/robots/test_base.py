"""`RobotWrapper`: a Robot that forwards the whole contract, as the safety layer relies on."""

from __future__ import annotations

import numpy as np
from point_arm import PointArm, PointArmConfig

from vlmpc.robots.base import Robot, RobotWrapper


def test_a_wrapper_forwards_every_call_to_the_robot_it_wraps() -> None:
    arm = PointArm(PointArmConfig(start_x=0.3, start_y=0.5, step=0.1))
    wrapped = RobotWrapper(arm, f"w:{arm.name}")
    assert isinstance(wrapped, Robot)
    assert wrapped.name == "w:point" and wrapped.action_space is arm.action_space
    assert wrapped.observation_features == arm.observation_features
    assert not wrapped.is_connected
    wrapped.connect()
    assert wrapped.is_connected and arm.is_connected
    before = wrapped.observe().tool_position
    applied = wrapped.act(np.array([1.0, 0.0]))
    after = arm.observe().tool_position
    np.testing.assert_allclose(applied, [1.0, 0.0])
    assert after[0] > before[0]  # the wrapped arm moved
    wrapped.stop()
    wrapped.disconnect()
    assert not arm.is_connected


def test_a_wrapper_takes_the_robots_scale_where_it_says_one() -> None:
    arm = PointArm(PointArmConfig(step=0.08))
    assert RobotWrapper(arm, "w").metres_per_unit == 0.08
    del arm.metres_per_unit
    assert RobotWrapper(arm, "w").metres_per_unit is None
