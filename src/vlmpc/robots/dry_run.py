"""`DryRunRobot`: a robot that connects and observes, and records the actions it would send.

For robots without a dry-run mode of their own (`vlmpc.robots.registry.make_robot` wraps them
when ``dry_run`` is asked); the UR adapter has its own (it opens no control interface at all).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from vlmpc.robots.base import Robot, RobotWrapper

__all__ = ["DryRunRobot"]


class DryRunRobot(RobotWrapper):
    """Connects and observes through ``robot``; ``act`` records (and echoes) what it would send.

    For robots without a dry-run mode of their own. ``stop`` is forwarded (it never moves).
    """

    def __init__(self, robot: Robot, echo: Callable[[str], None] | None = None) -> None:
        super().__init__(robot, f"dry-run:{robot.name}")
        self.actions: list[np.ndarray] = []
        self._echo = echo

    def act(self, action: np.ndarray) -> np.ndarray:
        applied, _ = self.action_space.clip(self.action_space.validate(action))
        self.actions.append(applied)
        if self._echo is not None:
            names = self.action_space.names
            values = ", ".join(f"{n}={v:+.2f}" for n, v in zip(names, applied, strict=True))
            self._echo(f"step {len(self.actions) - 1}: {values} (not sent)")
        return applied
