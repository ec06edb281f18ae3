"""Robots and cameras by name: the registries the CLI's ``--robot`` and ``--camera`` read.

Camera specs: ``opencv:0`` (V4L2 device index), ``opencv:path/to/file.mp4`` (a video file),
``realsense`` or ``realsense:SERIAL``. Robots: ``ur`` (UR5 / UR5e through ur_rtde; needs a host
and a camera). A real arm always goes through `SafeRobot`, with `UR5_TABLETOP` limits unless a
`SafetyConfig` is given: tool box x 0.25-0.75 m, y ±0.35 m, z 0.03-0.40 m in the base frame,
5 cm per step, 0.25 m/s, a 30 s watchdog, frames older than 0.5 s or 5 identical ones refused.

``dry_run=True`` gives a robot that connects, observes and records the actions it would send
without sending any (the UR adapter then opens only its receive interface: no motion command).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vlmpc.robots.base import Camera, Robot, RobotError, RobotObservation
from vlmpc.robots.cameras import OpenCVCamera, RealSenseCamera
from vlmpc.robots.safety import UR5_TABLETOP, SafeRobot, SafetyConfig
from vlmpc.robots.ur import URRobot
from vlmpc.types import ActionSpace

__all__ = [
    "CAMERAS",
    "ROBOTS",
    "DryRunRobot",
    "RobotEntry",
    "make_camera",
    "make_robot",
    "register_robot",
]

Size = tuple[int, int] | None
CameraBuilder = Callable[[str | None, Size], Camera]
# (host, camera, dry_run, echo) -> robot
RobotBuilder = Callable[[str | None, Camera | None, bool, Callable[[str], None] | None], Robot]


@dataclass(frozen=True)
class RobotEntry:
    """A registered robot: its builder, whether it is real hardware (safety on by default), the
    safety limits it gets when none are given, and its simulated twin (the registered world whose
    defaults a run on it takes: action space, preset, predictor)."""

    build: RobotBuilder
    real: bool
    safety: SafetyConfig | None = None
    twin: str | None = None


def _opencv(arg: str | None, size: Size) -> Camera:
    if not arg:
        raise ValueError("camera 'opencv' needs a device index or a video file: opencv:0")
    return OpenCVCamera(int(arg) if arg.isdigit() else Path(arg), size)


def _realsense(arg: str | None, size: Size) -> Camera:
    return RealSenseCamera(arg or None, size)


CAMERAS: dict[str, CameraBuilder] = {"opencv": _opencv, "realsense": _realsense}


def _ur(
    host: str | None, camera: Camera | None, dry_run: bool, echo: Callable[[str], None] | None
) -> Robot:
    if not host:
        raise ValueError("robot 'ur' needs the robot's address: --robot-host HOST")
    if camera is None:
        raise ValueError(f"robot 'ur' needs a scene camera: --camera one of {_camera_forms()}")
    return URRobot(host, camera, dry_run=dry_run, echo=echo)


ROBOTS: dict[str, RobotEntry] = {
    "ur": RobotEntry(_ur, real=True, safety=UR5_TABLETOP, twin="ur5_table")
}


def register_robot(
    name: str,
    build: RobotBuilder,
    *,
    real: bool,
    safety: SafetyConfig | None = None,
    twin: str | None = None,
) -> None:
    """Adds a robot to `ROBOTS` (e.g. a simulated world wrapped as `SimulatedRobot`)."""
    if name in ROBOTS:
        raise ValueError(f"robot {name!r} is already registered")
    ROBOTS[name] = RobotEntry(build, real, safety, twin)


def _camera_forms() -> str:
    return ", ".join(f"{n}:..." if n == "opencv" else f"{n}[:serial]" for n in sorted(CAMERAS))


def make_camera(spec: str, size: Size = None) -> Camera:
    """A camera from a spec such as "opencv:0", "opencv:clip.mp4", "realsense:123456".

    Args:
        spec: "NAME" or "NAME:ARG".
        size: (height, width) of the frames; None keeps the camera's own size.
    """
    name, _, arg = spec.partition(":")
    if name not in CAMERAS:
        raise ValueError(f"unknown camera {name!r} in {spec!r}; valid: {_camera_forms()}")
    return CAMERAS[name](arg or None, size)


class DryRunRobot:
    """Connects and observes through ``robot``; ``act`` records (and echoes) what it would send.

    For robots without a dry-run mode of their own. ``stop`` is forwarded (it never moves).
    """

    def __init__(self, robot: Robot, echo: Callable[[str], None] | None = None) -> None:
        self.robot = robot
        self.name = f"dry-run:{robot.name}"
        self.action_space: ActionSpace = robot.action_space
        self.metres_per_unit = getattr(robot, "metres_per_unit", None)
        self.actions: list[np.ndarray] = []
        self._echo = echo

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
        applied, _ = self.action_space.clip(self.action_space.validate(action))
        self.actions.append(applied)
        if self._echo is not None:
            names = self.action_space.names
            values = ", ".join(f"{n}={v:+.2f}" for n, v in zip(names, applied, strict=True))
            self._echo(f"step {len(self.actions) - 1}: {values} (not sent)")
        return applied

    def stop(self) -> None:
        self.robot.stop()

    def disconnect(self) -> None:
        self.robot.disconnect()


def make_robot(
    robot: str,
    host: str | None = None,
    camera: str | None = None,
    safety: SafetyConfig | None = None,
    dry_run: bool = False,
    *,
    image_size: Size = None,
    echo: Callable[[str], None] | None = None,
) -> Robot:
    """The robot named ``robot``, with its camera, behind the safety layer (not yet connected).

    Args:
        robot: a name in `ROBOTS`.
        host: the robot's address (real arms).
        camera: a camera spec for `make_camera`, or None.
        safety: the safety limits; None uses the robot's defaults (always on for real arms).
        dry_run: observe, but record actions instead of sending them.
        image_size: (height, width) the camera's frames are resized to.
        echo: called with one line per dry-run action (e.g. ``print``).

    Raises:
        ValueError: unknown robot or camera (the message lists the valid ones), missing host.
    """
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; valid: {', '.join(sorted(ROBOTS))}")
    entry = ROBOTS[robot]
    cam = make_camera(camera, image_size) if camera is not None else None
    built = entry.build(host, cam, dry_run, echo)
    if dry_run and not getattr(built, "dry_run", False):
        built = DryRunRobot(built, echo)
    limits = safety if safety is not None else entry.safety
    if limits is None:
        if entry.real:
            raise RobotError(f"robot {robot!r} is real hardware and has no safety limits")
        return built
    return SafeRobot(built, limits)
