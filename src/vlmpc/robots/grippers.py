"""Gripper drivers for the UR adapter: the `GripperDriver` interface and a digital-output gripper.

A gripper with its own protocol (e.g. a Robotiq 2F over its URCap socket) is a small class with
``open``, ``close`` and ``position``, handed to `vlmpc.robots.ur.URRobot` as ``gripper=``.
"""

from __future__ import annotations

from typing import Any, Protocol

from vlmpc.robots.base import RobotError

__all__ = ["DigitalOutputGripper", "GripperDriver"]


class GripperDriver(Protocol):
    """A gripper: ``open`` and ``close`` command it; ``position`` is in [0, 1], 1 fully open."""

    def open(self) -> None: ...

    def close(self) -> None: ...

    def position(self) -> float: ...


class DigitalOutputGripper:
    """A gripper switched by one digital output (e.g. a Robotiq or pneumatic gripper wired to it).

    Args:
        io: an ``RTDEIOInterface``.
        pin: the output's index.
        tool: a tool-connector output (``setToolDigitalOut``) or a control-box one
            (``setStandardDigitalOut``).
        open_level: the output level that opens the gripper.
    """

    def __init__(self, io: Any, pin: int = 0, *, tool: bool = True, open_level: bool = True):
        self.io = io
        self.pin = pin
        self.tool = tool
        self.open_level = open_level
        self._open: bool | None = None  # the output's last commanded state; unknown at first

    def _set(self, level: bool) -> None:
        ok = (self.io.setToolDigitalOut if self.tool else self.io.setStandardDigitalOut)(
            self.pin, level
        )
        if ok is False:
            raise RobotError(f"gripper: setting digital output {self.pin} to {level} failed")

    def open(self) -> None:
        self._set(self.open_level)
        self._open = True

    def close(self) -> None:
        self._set(not self.open_level)
        self._open = False

    def position(self) -> float:
        """1.0 or 0.0 as last commanded (an output has no feedback); 0.5 before any command."""
        return 0.5 if self._open is None else float(self._open)
