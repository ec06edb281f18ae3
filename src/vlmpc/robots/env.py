"""A `Robot` seen through the episode loop's env interface (reset / step / observe / close).

The control loop needs only an action space, observations and steps; `RobotEnv` gives it those
from any robot, real or simulated, usually a `SafeRobot`. Each step's ``info`` carries the action
actually applied (``"applied"``) and the safety interventions since the previous step (as
dicts, for the episode record: those that happened while the planner thought, e.g. a watchdog
stop, are reported with the next step). A `SafetyStop` inside a step ends the episode:
``info["done"]`` and ``info["safety_stop"]`` (the one-line reason), with the last good frame as
the observation.

The episode loop's first step is a zero action (VP²'s two context frames). On an arm a zero
``grip`` is a command too (the UR adapter closes on ``grip <= 0``), so a first step that is all
zeros holds instead: `hold_action`, no motion and the gripper as it is. There is no state
save/restore: a planner that needs a simulator copy cannot run on it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from vlmpc.robots.base import Robot, RobotObservation, SafetyStop
from vlmpc.robots.safety import Intervention
from vlmpc.types import ActionSpace, Observation, Privileged
from vlmpc.worlds.env import StepOutcome

__all__ = ["RobotEnv", "to_observation"]


def to_observation(obs: RobotObservation, step: int) -> Observation:
    """The loop's `Observation`: the frame, state = tool position (3,), the simulator's
    privileged data when the robot is a simulated world (empty on hardware), and the camera's
    larger frame for the VLM where it has one."""
    inner = obs.extras.get("observation")
    privileged = inner.privileged if isinstance(inner, Observation) else Privileged()
    return Observation(
        obs.image, obs.tool_position.copy(), step, privileged, vlm_image=obs.vlm_image
    )


class RobotEnv:
    """Adapts ``robot`` to the env interface of `vlmpc.control.run_episode`.

    Args:
        robot: the robot (connected on the first ``reset`` if it is not).
        task: the task's name, for records.
        success: RobotObservation -> bool; None means no success test (a real robot: the
            episode ends on the step limit or the VLM's "done").
    """

    def __init__(
        self,
        robot: Robot,
        task: str = "real",
        success: Callable[[RobotObservation], bool] | None = None,
    ) -> None:
        self.robot = robot
        self.task = task
        self.action_space: ActionSpace = robot.action_space
        self._success = success
        self._step = 0
        self._last: RobotObservation | None = None
        self._reported = 0  # interventions already put in a step's info
        self._held: list[Intervention] = []  # this env's own: the first step's hold

    @property
    def image_size(self) -> int:
        """The frame's height (the planner's frames are square)."""
        return int(self.robot.observation_features["image"][0])

    def reset(self, seed: int | None = None, state: np.ndarray | None = None) -> Observation:
        """Connects when needed and observes; a real robot has no seed or state to reset to."""
        if state is not None:
            raise ValueError("RobotEnv.reset: a robot cannot be reset to a saved state")
        if not self.robot.is_connected:
            self.robot.connect()
        self._step = 0
        self._reported = len(getattr(self.robot, "interventions", []))
        return self.observe()

    def hold_action(self) -> np.ndarray:
        """(A,) the action that keeps the robot as it is: zero on every axis, the gripper at
        its state in the last observation (``proprio["gripper"]`` in [0, 1], 1 open: above 0.5
        the space's open value, below it the closed one; unknown, 0.5 or absent, stays 0)."""
        space = self.action_space
        hold = space.zeros()
        grip = self._last.proprio.get("gripper") if self._last is not None else None
        if space.gripper is not None and grip is not None:
            level = float(np.asarray(grip).reshape(-1)[0])
            if level != 0.5:
                hold[space.gripper] = space.gripper_open if level > 0.5 else space.gripper_closed
        return hold

    def hold(self, reason: str, requested: np.ndarray) -> np.ndarray:
        """`hold_action` in place of ``requested`` (A,), recorded as a "hold" intervention of
        the next step with ``reason``."""
        held = self.hold_action()
        self._held.append(Intervention(self._step, "hold", reason, requested, held))
        return held

    def step(self, action: np.ndarray) -> StepOutcome:
        requested = np.asarray(action, dtype=np.float64)
        sent = requested
        if self._step == 0 and not np.any(requested):
            sent = self.hold_action()
            if np.any(sent != requested):
                why = "first step: the gripper kept as it is"
                self._held.append(Intervention(0, "hold", why, requested, sent))
        applied: np.ndarray | None = None
        try:
            applied = self.robot.act(sent)
            self._step += 1
            obs = self.observe()
        except SafetyStop as stop:
            assert self._last is not None  # reset observed
            info = {"done": True, "safety_stop": str(stop), "applied": applied}
            info["interventions"] = self._new_interventions()
            return StepOutcome(to_observation(self._last, self._step), False, info)
        info = {
            "applied": applied,
            "clipped": bool(np.any(applied != requested)),
            "interventions": self._new_interventions(),
        }
        return StepOutcome(obs, self.is_success(), info)

    def observe(self) -> Observation:
        self._last = self.robot.observe()
        return to_observation(self._last, self._step)

    def is_success(self) -> bool:
        if self._success is None or self._last is None:
            return False
        return bool(self._success(self._last))

    def close(self) -> None:
        self.robot.disconnect()

    def _new_interventions(self) -> list[dict[str, object]]:
        """The interventions since the last call, as dicts (the hold first)."""
        held, self._held = self._held, []
        robot: list[Intervention] = list(getattr(self.robot, "interventions", []))
        new, self._reported = robot[self._reported :], len(robot)
        return [i.to_dict() for i in held + new]
