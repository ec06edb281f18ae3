"""FakeRTDE: the one fake of the robot tests, standing in for ur_rtde's three interfaces.

It is its own backend (``receive`` / ``control`` / ``io`` return itself) and implements the few
methods `vlmpc.robots.ur.URRobot` calls on RTDEReceiveInterface, RTDEControlInterface and
RTDEIOInterface. Every call is recorded in ``commands`` as (method, args). It can refuse a
connection (``refuse={"receive"}`` or ``{"control"}``), time out (``time_out={"receive"}``,
``{"control"}`` or ``{"read"}``: a pose read), leave moves hanging (``hang=True``: the
async operation never finishes), and answer that a pose is outside the robot's safety limits.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class FakeRTDE:
    """A recording stand-in for ur_rtde (see the module docstring)."""

    def __init__(
        self,
        pose: tuple[float, ...] = (0.5, 0.0, 0.2, 0.0, 3.14, 0.0),
        *,
        refuse: frozenset[str] | set[str] = frozenset(),
        hang: bool = False,
        within_limits: bool = True,
        time_out: frozenset[str] | set[str] = frozenset(),
    ) -> None:
        self.pose = np.asarray(pose, dtype=np.float64)
        self.refuse = set(refuse)
        self.hang = hang
        self.within_limits = within_limits
        self.time_out = set(time_out)
        self.commands: list[tuple[str, tuple[Any, ...]]] = []

    def names(self) -> list[str]:
        """The recorded method names, in order."""
        return [name for name, _ in self.commands]

    def _connect(self, which: str, host: str) -> FakeRTDE:
        self.commands.append((f"connect:{which}", (host,)))
        if which in self.refuse:
            raise RuntimeError(f"connect: Connection refused [system:111] ({which})")
        if which in self.time_out:
            raise TimeoutError(f"timed out connecting the {which} interface")
        return self

    # backend
    def receive(self, host: str) -> FakeRTDE:
        return self._connect("receive", host)

    def control(self, host: str) -> FakeRTDE:
        return self._connect("control", host)

    def io(self, host: str) -> FakeRTDE:
        return self._connect("io", host)

    # RTDEReceiveInterface
    def getActualTCPPose(self) -> list[float]:
        if "read" in self.time_out:
            raise RuntimeError("RTDE receive: timeout waiting for a data package")
        return self.pose.tolist()

    # RTDEControlInterface
    def moveL(self, pose: list[float], speed: float, acceleration: float, asynchronous: bool):
        self.commands.append(("moveL", (list(pose), speed, acceleration, asynchronous)))
        if not self.hang:
            self.pose = np.asarray(pose, dtype=np.float64)
        return True

    def getAsyncOperationProgress(self) -> int:
        return 0 if self.hang else -1

    def isPoseWithinSafetyLimits(self, pose: list[float]) -> bool:
        self.commands.append(("isPoseWithinSafetyLimits", (list(pose),)))
        return self.within_limits

    def stopL(self, deceleration: float) -> None:
        self.commands.append(("stopL", (deceleration,)))

    def stopScript(self) -> None:
        self.commands.append(("stopScript", ()))

    def disconnect(self) -> None:
        self.commands.append(("disconnect", ()))

    # RTDEIOInterface
    def setToolDigitalOut(self, pin: int, level: bool) -> bool:
        self.commands.append(("setToolDigitalOut", (pin, level)))
        return True

    def setStandardDigitalOut(self, pin: int, level: bool) -> bool:
        self.commands.append(("setStandardDigitalOut", (pin, level)))
        return True
