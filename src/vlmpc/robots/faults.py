"""Fault injectors: wrappers that make a working robot or camera fail on purpose.

For the safety layer's tests, and for users rehearsing a real setup before the arm moves (e.g.
``SafeRobot(FrozenFramesInjector(robot, after=3), config)`` must stop with a frozen-frame
message). Each injector is itself a `Robot` (or `Camera`) and forwards everything it does not
break. None of them is meant for a real run.

- `DelayedFramesInjector`: frames arrive late (their capture timestamp lags by ``delay_s``).
- `FrozenFramesInjector`: the image stops changing (the last image repeats).
- `DroppedActionsInjector`: actions silently never reach the robot; ``act`` still answers.
- `HangingInjector`: ``observe`` or ``act`` hangs for a while, like a stalled USB camera or a
  move that never finishes.
- `FailingCameraInjector`: ``read`` raises after some frames, like an unplugged camera.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Literal

import numpy as np

from vlmpc.robots.base import (
    Camera,
    CameraFrame,
    Robot,
    RobotError,
    RobotObservation,
    RobotWrapper,
)

__all__ = [
    "DelayedFramesInjector",
    "DroppedActionsInjector",
    "FailingCameraInjector",
    "FaultInjector",
    "FrozenFramesInjector",
    "HangingInjector",
]


class FaultInjector(RobotWrapper):
    """Forwards the `Robot` contract to ``robot``; subclasses break one part of it.

    Args:
        robot: the robot to wrap.
        after: the fault starts after this many calls of the broken method went through.
    """

    fault = "none"

    def __init__(self, robot: Robot, after: int = 0) -> None:
        if after < 0:
            raise ValueError(f"after must be >= 0, got {after}")
        super().__init__(robot, f"{self.fault}:{robot.name}")
        self.after = after
        self.calls = 0  # calls of the broken method so far
        self.injected = 0  # how many of them were broken

    def _faulty(self) -> bool:
        """Counts one call of the broken method; True when this call is to be broken."""
        self.calls += 1
        broken = self.calls > self.after
        self.injected += int(broken)
        return broken


class DelayedFramesInjector(FaultInjector):
    """Frames whose capture timestamp lags ``delay_s`` behind the truth (a slow camera path)."""

    fault = "delayed_frames"

    def __init__(self, robot: Robot, delay_s: float, after: int = 0) -> None:
        super().__init__(robot, after)
        if delay_s < 0:
            raise ValueError(f"delay_s must be >= 0, got {delay_s}")
        self.delay_s = delay_s

    def observe(self) -> RobotObservation:
        obs = self.robot.observe()
        if self._faulty():
            return replace(obs, timestamp=obs.timestamp - self.delay_s)
        return obs


class FrozenFramesInjector(FaultInjector):
    """The image freezes: after ``after`` observations, the last good image repeats."""

    fault = "frozen_frames"

    def __init__(self, robot: Robot, after: int = 0) -> None:
        super().__init__(robot, after)
        self._frozen: RobotObservation | None = None  # the last good frames (copies)

    def observe(self) -> RobotObservation:
        obs = self.robot.observe()
        faulty = self._faulty()
        if not faulty or self._frozen is None:
            self._frozen = _frames_copy(obs)
        return _frames_copy(obs, self._frozen) if faulty else obs


def _frames_copy(obs: RobotObservation, frames: RobotObservation | None = None) -> RobotObservation:
    """``obs`` with copies of the frames (image, VLM image) of ``frames`` (default: its own)."""
    src = obs if frames is None else frames
    vlm = None if src.vlm_image is None else src.vlm_image.copy()
    return replace(obs, image=src.image.copy(), vlm_image=vlm)


class DroppedActionsInjector(FaultInjector):
    """Actions after the first ``after`` never reach the robot; ``act`` answers as if they had.

    Wrap it *around* a `SafeRobot` to model a controller whose commands stop arriving (the
    watchdog must stop the arm); wrap it *inside* to model a link that loses commands.
    """

    fault = "dropped_actions"

    def __init__(self, robot: Robot, after: int = 0) -> None:
        super().__init__(robot, after)
        self.dropped: list[np.ndarray] = []

    def act(self, action: np.ndarray) -> np.ndarray:
        if self._faulty():
            a = np.asarray(action, dtype=np.float64)
            self.dropped.append(a.copy())
            return a
        return self.robot.act(action)


class HangingInjector(FaultInjector):
    """``method`` ("observe" or "act") blocks for ``hang_s`` seconds before it goes through,
    on every call after the first ``after`` (a camera read that stalls, a move that hangs)."""

    fault = "hanging"

    def __init__(
        self,
        robot: Robot,
        hang_s: float,
        method: Literal["observe", "act"] = "observe",
        after: int = 0,
    ) -> None:
        super().__init__(robot, after)
        if hang_s < 0:
            raise ValueError(f"hang_s must be >= 0, got {hang_s}")
        self.hang_s = hang_s
        self.method = method

    def observe(self) -> RobotObservation:
        if self.method == "observe" and self._faulty():
            time.sleep(self.hang_s)
        return self.robot.observe()

    def act(self, action: np.ndarray) -> np.ndarray:
        if self.method == "act" and self._faulty():
            time.sleep(self.hang_s)
        return self.robot.act(action)


class FailingCameraInjector:
    """A `Camera` that raises `RobotError` on every ``read`` after the first ``after`` frames.

    Args:
        camera: a working camera to forward to until the failure.
        after: frames delivered before the failure.
        message: the error's message (default: an unplugged USB camera).
    """

    def __init__(
        self, camera: Camera, after: int = 0, message: str = "camera stopped delivering frames"
    ) -> None:
        self.camera = camera
        self.after = after
        self.message = message
        self.reads = 0

    @property
    def resolution(self) -> tuple[int, int]:
        return self.camera.resolution

    def connect(self) -> None:
        self.camera.connect()

    def read(self) -> CameraFrame:
        self.reads += 1
        if self.reads > self.after:
            raise RobotError(f"fault injected: {self.message} (after {self.after} frames)")
        return self.camera.read()

    def disconnect(self) -> None:
        self.camera.disconnect()
