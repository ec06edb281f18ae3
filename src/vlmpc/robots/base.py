"""The Robot and Camera contracts, their observation types and their errors.

A `Robot` is what the control loop needs from any arm, real or simulated: connect, observe one
RGB frame with proprioception and a capture timestamp, act (and say what was actually applied),
stop now, disconnect. The shape follows LeRobot's ``Robot`` (connect / get_observation /
send_action / observation_features / action_features), with vlmpc's named `ActionSpace` as the
action description. A simulator adds state save/restore and a success test on top; nothing here
needs them.

Shapes: images uint8 (H, W, 3) RGB; ``proprio["tool_position"]`` (3,) metres in the robot's base
frame; actions (A,) along ``action_space.names``. Timestamps are ``time.monotonic()`` seconds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from vlmpc.types import ActionSpace, check_image

__all__ = [
    "Camera",
    "CameraFrame",
    "ConnectionRefused",
    "Robot",
    "RobotError",
    "RobotObservation",
    "RobotWrapper",
    "SafetyStop",
    "StopSigint",
    "StopSignal",
    "StopSigterm",
]


class RobotError(RuntimeError):
    """A robot or camera could not do what was asked (not connected, timed out, device lost)."""


class ConnectionRefused(RobotError):
    """A robot or camera refused the connection.

    The message names the host and port that were tried and what to check, e.g.
    ``"UR (RTDE receive) at 192.168.1.10:30004 refused the connection: check that ..."``.
    """

    def __init__(self, host: str, port: int, what: str, check: str, reason: str = "") -> None:
        self.host = host
        self.port = port
        # one line, whatever the driver said
        why = f" ({' '.join(reason.split())})" if reason else ""
        super().__init__(f"{what} at {host}:{port} refused the connection{why}: check {check}")


class SafetyStop(RobotError):
    """The safety layer stopped the robot.

    Attributes:
        check: which check fired ("stale_frame", "frozen_frame", "speed", ...).
    """

    def __init__(self, check: str, detail: str) -> None:
        self.check = check
        super().__init__(f"safety stop ({check}): {detail}")


class StopSignal(BaseException):
    """SIGINT or SIGTERM reached a running robot, which the safety layer has already stopped and
    disconnected: the run must end now (its record written).

    A BaseException, so that no ``except Exception`` on the way (a VLM client's retry, a planner's
    fallback) swallows it; the concrete classes are also a KeyboardInterrupt (SIGINT) or a
    SystemExit (SIGTERM), so that anything that does not know them ends the program as the
    default handler would.

    Attributes:
        signal_name: "SIGINT" or "SIGTERM".
        exit_code: 128 + the signal's number (130, 143), the shell's convention.
        interventions: what the safety layer recorded on the signal (dicts of
            `vlmpc.robots.limits.Intervention.to_dict`), for the episode record.
    """

    signal_name = ""
    exit_code = 1
    interventions: Sequence[dict[str, object]] = ()  # set on the instance that is raised

    def __str__(self) -> str:
        return f"{self.signal_name} received: the robot was stopped and disconnected"


class StopSigint(StopSignal, KeyboardInterrupt):
    """SIGINT (Ctrl-C) during a robot run."""

    signal_name = "SIGINT"
    exit_code = 130


class StopSigterm(StopSignal, SystemExit):
    """SIGTERM during a robot run (``code`` 143, so an uncaught one exits as SIGTERM would)."""

    signal_name = "SIGTERM"
    exit_code = 143

    def __init__(self) -> None:
        super().__init__(self.exit_code)


@dataclass
class CameraFrame:
    """One camera frame.

    Attributes:
        image: uint8 (H, W, 3) RGB, at the size the planner asked for.
        timestamp: ``time.monotonic()`` seconds at capture, by the camera's own clock where it
            has one; otherwise the time the read began, so that a read that stalled counts as
            a stale frame.
        vlm_image: uint8 (h, w, 3) RGB: the same capture at the camera's own resolution
            (downsized to `vlmpc.robots.cameras.frames.VLM_MAX_SIDE`), for the VLM; None
            when it would be no larger than ``image``.
    """

    image: np.ndarray
    timestamp: float
    vlm_image: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_image(self.image, "CameraFrame.image")
        if self.vlm_image is not None:
            check_image(self.vlm_image, "CameraFrame.vlm_image")


@dataclass
class RobotObservation:
    """What one ``Robot.observe()`` returns.

    Attributes:
        image: uint8 (H, W, 3) RGB frame of the scene camera.
        proprio: named proprioception, always incl. "tool_position" (3,) metres in the base frame;
            e.g. "gripper" (1,) in [0, 1] (1 open), "tcp_pose" (6,) for a UR.
        timestamp: ``time.monotonic()`` seconds of the frame's capture.
        extras: what a simulated robot knows beyond a real one (e.g. "observation": the world's
            full `vlmpc.types.Observation` with its privileged data). Empty on real hardware.
        vlm_image: the same frame at the resolution a VLM is shown (`CameraFrame.vlm_image`),
            or None.
    """

    image: np.ndarray
    proprio: dict[str, np.ndarray]
    timestamp: float
    extras: dict[str, object] = field(default_factory=dict)
    vlm_image: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_image(self.image, "RobotObservation.image")
        if self.vlm_image is not None:
            check_image(self.vlm_image, "RobotObservation.vlm_image")
        pos = self.proprio.get("tool_position")
        if pos is None or np.shape(pos) != (3,):
            raise ValueError(
                "RobotObservation.proprio['tool_position'] must be a (3,) array of metres, got "
                f"{None if pos is None else np.shape(pos)}"
            )

    @property
    def tool_position(self) -> np.ndarray:
        """(3,) metres in the base frame."""
        return np.asarray(self.proprio["tool_position"], dtype=np.float64)


@runtime_checkable
class Camera(Protocol):
    """A source of RGB frames.

    An implementation opens its device in ``connect``, returns the newest frame in ``read`` (RGB,
    resized to ``resolution``), and raises `RobotError` with a clear message when the device fails
    or a video file ends.
    """

    @property
    def resolution(self) -> tuple[int, int]:
        """(height, width) of the frames ``read`` returns."""
        ...

    def connect(self) -> None: ...

    def read(self) -> CameraFrame: ...

    def disconnect(self) -> None: ...


@runtime_checkable
class Robot(Protocol):
    """An arm with a scene camera, as the control loop sees it.

    Attributes:
        name: short name for logs and records ("ur5e", "sim:toy").
        action_space: the named, bounded action ``act`` takes.
        observation_features: name -> shape of what ``observe`` returns, e.g.
            ``{"image": (H, W, 3), "tool_position": (3,), "gripper": (1,)}``.
        is_connected: whether ``connect`` succeeded and ``disconnect`` has not been called.
    """

    name: str
    action_space: ActionSpace

    @property
    def observation_features(self) -> dict[str, tuple[int, ...]]: ...

    @property
    def is_connected(self) -> bool: ...

    def connect(self) -> None:
        """Opens the robot and its camera; raises `ConnectionRefused` naming host and port."""
        ...

    def observe(self) -> RobotObservation:
        """The newest frame with proprioception and the frame's capture time."""
        ...

    def act(self, action: np.ndarray) -> np.ndarray:
        """Executes one action (A,); returns the action actually applied (after clipping)."""
        ...

    def stop(self) -> None:
        """Halts any motion now. Safe to call at any time, from a signal handler or a thread."""
        ...

    def disconnect(self) -> None:
        """Stops and releases the robot and camera. Idempotent."""
        ...


class RobotWrapper:
    """A `Robot` that forwards the whole contract to ``robot``; subclasses override what they
    change (the safety layer, the dry run, the fault injectors), as gymnasium's ``Wrapper`` does.

    Args:
        robot: the robot to wrap.
        name: this wrapper's name for logs and records, e.g. ``f"safe:{robot.name}"``.

    Attributes:
        metres_per_unit: the wrapped robot's tool metres per action unit, where it says.
    """

    def __init__(self, robot: Robot, name: str) -> None:
        self.robot = robot
        self.name = name
        self.action_space: ActionSpace = robot.action_space
        self.metres_per_unit: float | None = getattr(robot, "metres_per_unit", None)

    @property
    def observation_features(self) -> dict[str, tuple[int, ...]]:
        return self.robot.observation_features

    @property
    def is_connected(self) -> bool:
        return self.robot.is_connected

    def connect(self) -> None:
        self.robot.connect()

    def observe(self) -> RobotObservation:
        return self.robot.observe()

    def act(self, action: np.ndarray) -> np.ndarray:
        return self.robot.act(action)

    def stop(self) -> None:
        self.robot.stop()

    def disconnect(self) -> None:
        self.robot.disconnect()
