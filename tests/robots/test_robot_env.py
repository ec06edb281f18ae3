"""RobotEnv: a (safe) robot through the episode loop's env interface."""

from __future__ import annotations

import numpy as np
import pytest
from robot_helpers import toy_robot

from vlmpc.robots.env import RobotEnv
from vlmpc.robots.safety import SafeRobot, SafetyConfig


def test_steps_carry_the_applied_action_and_interventions() -> None:
    limits = SafetyConfig(
        workspace_min=(0.0, 0.0, -1.0),
        workspace_max=(1.0, 1.0, 1.0),
        max_step_m=0.03,
        max_speed_m_s=None,
        watchdog_s=None,
        stale_frame_s=None,
        frozen_frames=None,
    )
    safe = SafeRobot(toy_robot(), limits)
    env = RobotEnv(safe, task="reach", success=lambda obs: bool(obs.tool_position[0] > 2))
    obs = env.reset()
    assert obs.image.shape == (32, 32, 3) and obs.state.shape == (3,) and env.image_size == 32
    assert "agent" in obs.privileged  # a simulated world's privileged data travels along
    outcome = env.step(np.array([1.0, 0.0]))
    assert outcome.info["clipped"] and not outcome.success
    assert outcome.info["applied"][0] == pytest.approx(0.5)
    assert [i["kind"] for i in outcome.info["interventions"]] == ["max_step"]
    assert env.step(np.array([0.1, 0.0])).info["interventions"] == []
    assert outcome.observation.step == 1
    with pytest.raises(ValueError, match="saved state"):
        env.reset(state=np.zeros(6))
    env.close()
    assert not safe.is_connected
