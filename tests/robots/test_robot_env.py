"""RobotEnv: a (safe) robot through the episode loop's env interface."""

from __future__ import annotations

import numpy as np
import pytest
from robot_helpers import toy_robot

from vlmpc.control import run_episode
from vlmpc.robots.env import RobotEnv
from vlmpc.robots.safety import SafeRobot, SafetyConfig
from vlmpc.types import PlanResult, Task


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
    assert obs.privileged  # a simulated world's privileged data travels along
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


class _Push:
    """A planner stub that always pushes +x (into the workspace wall)."""

    queries_direction = True

    def initial_mu_sub(self) -> np.ndarray:
        return np.zeros(2)

    def plan(self, *args: object, **kwargs: object) -> tuple[PlanResult, np.ndarray]:
        mu_sub = np.zeros(2)
        a = np.array([1.0, 0.0])
        z = np.zeros(1)
        res = PlanResult(a, 0, z, mu_sub, mu_sub, a[None, None], z, z, z, 1.0, np.ones(1, bool))
        return res, mu_sub


def test_the_episode_loop_runs_a_safe_robot() -> None:
    limits = SafetyConfig(
        workspace_min=(0.0, 0.0, -1.0),
        workspace_max=(0.6, 1.0, 1.0),
        max_speed_m_s=None,
        stale_frame_s=None,
        frozen_frames=None,
    )
    safe = SafeRobot(toy_robot(), limits)
    with safe:
        env = RobotEnv(safe)
        task = Task("push", "push right")
        result = run_episode(env, _Push(), task, None, 8, seed=0)  # type: ignore[arg-type,unused-ignore]
    assert result.steps == 8 and result.stop_reason == "max_steps"
    assert result.final_observation.state[0] == pytest.approx(0.6)  # held at the wall
    assert any(i.kind == "workspace" for i in safe.interventions)
