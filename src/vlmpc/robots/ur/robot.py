"""A Universal Robots UR5 / UR5e through ``ur_rtde``, moved in the shared tool space.

One action (dx, dy, dz, grip) in [-1, 1] moves the tool centre point (TCP) by
(dx, dy, dz) · `METRES_PER_UNIT` in the robot's base frame, orientation kept, with a linear
``moveL`` at ``speed`` m/s; ``grip`` > 0 opens the gripper, <= 0 closes it (only a change of state
is sent). Moves are issued asynchronously and awaited in Python: a synchronous ``moveL`` blocks in
C++ until done, so neither a signal handler nor ``stopL`` could interrupt it.

Interfaces (ur_rtde): ``RTDEReceiveInterface`` (reads over RTDE, port 30004),
``RTDEControlInterface`` (RTDE 30004 plus the control script it uploads through the controller's
script port 30002; the robot must be in Remote Control mode on e-Series), ``RTDEIOInterface``
(digital outputs, for a gripper on the tool connector). A dry run opens the receive interface
only: it reads poses and frames and records the moves it would send, and never commands motion.

Install: ``pip install 'vlmpc[ur]'`` (the ``ur-rtde`` package).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from vlmpc.robots.base import Camera, ConnectionRefused, RobotError, RobotObservation, SafetyStop
from vlmpc.robots.extras import import_extra
from vlmpc.robots.tool_space import METRES_PER_UNIT, TOOL_SPACE
from vlmpc.robots.ur.config import URConfig
from vlmpc.robots.ur.gripper import DigitalOutputGripper, GripperDriver

__all__ = [
    "RTDE_PORT",
    "SCRIPT_PORT",
    "DigitalOutputGripper",
    "DryRunMove",
    "GripperDriver",
    "RTDEBackend",
    "URRobot",
    "UrRtdeBackend",
    "default_backend",
]

RTDE_PORT = 30004  # RTDE data exchange: receive, control and IO interfaces
SCRIPT_PORT = 30002  # where RTDEControlInterface uploads its control script

_CHECK = (
    "that the robot is powered on and booted, that {host} is its address and reachable from "
    "this computer (same subnet, ping {host}), that no other program holds its RTDE connection"
)
_CHECK_CONTROL = (
    _CHECK + ", that the robot is in Remote Control mode (e-Series pendant, top right) and that "
    f"ports {RTDE_PORT} and {SCRIPT_PORT} are not firewalled"
)


class RTDEBackend(Protocol):
    """Makes the three ur_rtde interfaces for a host (the tests hand in a fake)."""

    def receive(self, host: str) -> Any: ...

    def control(self, host: str) -> Any: ...

    def io(self, host: str) -> Any: ...


class UrRtdeBackend:
    """The real ``ur_rtde`` interfaces (import guarded: ``pip install 'vlmpc[ur]'``).

    Raises:
        MissingExtra: when built without ur_rtde installed, so that a missing driver is said
            before anything else of a run is loaded.
    """

    def __init__(self) -> None:
        for module in ("rtde_receive", "rtde_control", "rtde_io"):
            import_extra(module, "ur", "the UR adapter")

    def receive(self, host: str) -> Any:
        return import_extra("rtde_receive", "ur", "the UR adapter").RTDEReceiveInterface(host)

    def control(self, host: str) -> Any:
        return import_extra("rtde_control", "ur", "the UR adapter").RTDEControlInterface(host)

    def io(self, host: str) -> Any:
        return import_extra("rtde_io", "ur", "the UR adapter").RTDEIOInterface(host)


def default_backend() -> RTDEBackend:
    """The backend `URRobot` uses when none is given (monkeypatched in CLI tests)."""
    return UrRtdeBackend()


@dataclass(frozen=True)
class DryRunMove:
    """A move a dry run would have sent: step, applied action (4,), TCP target pose (6,)."""

    step: int
    action: np.ndarray
    target_pose: np.ndarray

    def __str__(self) -> str:
        a = ", ".join(f"{v:+.2f}" for v in self.action)
        p = ", ".join(f"{v:.4f}" for v in self.target_pose[:3])
        grip = "open" if self.action[TOOL_SPACE.gripper or 0] > 0 else "close"
        return f"step {self.step}: action [{a}] -> moveL to xyz [{p}] m, gripper {grip} (not sent)"


class URRobot:
    """A UR5 / UR5e arm with a scene camera, in the shared tool space (see the module docstring).

    Args:
        host: the robot's IP address or host name.
        camera: the scene camera (`vlmpc.robots.cameras`).
        gripper: the gripper driver; None uses a `DigitalOutputGripper` wired as the next three
            say (its state read over RTDE at connect).
        gripper_pin, gripper_tool, gripper_open_level: that gripper's digital output, whether
            it is on the tool connector (else the control box), and the level that opens it.
        speed: TCP speed of each ``moveL``, m/s.
        acceleration: TCP acceleration, m/s².
        move_timeout_s: a move not finished after this long is stopped and raises `RobotError`.
        dry_run: read poses and frames only; record the moves in ``dry_run_moves``, send none.
        backend: makes the ur_rtde interfaces; default `default_backend()`.
        echo: called with each dry-run move as one line (e.g. ``print``); None is silent.
    """

    action_space = TOOL_SPACE
    metres_per_unit = METRES_PER_UNIT

    def __init__(
        self,
        host: str,
        camera: Camera,
        *,
        gripper: GripperDriver | None = None,
        gripper_pin: int = 0,
        gripper_tool: bool = True,
        gripper_open_level: bool = True,
        speed: float = 0.1,
        acceleration: float = 0.5,
        move_timeout_s: float = 10.0,
        dry_run: bool = False,
        backend: RTDEBackend | None = None,
        echo: Callable[[str], None] | None = None,
    ) -> None:
        if not 0 < speed <= 1.0:
            raise ValueError(f"speed must be in (0, 1] m/s, got {speed}")
        if not 0 < acceleration <= 3.0:
            raise ValueError(f"acceleration must be in (0, 3] m/s², got {acceleration}")
        self.host = host
        self.camera = camera
        self.name = "ur-dry-run" if dry_run else "ur"
        self.speed = speed
        self.acceleration = acceleration
        self.move_timeout_s = move_timeout_s
        self.dry_run = dry_run
        self.dry_run_moves: list[DryRunMove] = []
        self._echo = echo
        self._backend = backend if backend is not None else default_backend()
        self._gripper = gripper
        self._wiring = (gripper_pin, gripper_tool, gripper_open_level)
        self._receive: Any = None
        self._control: Any = None
        self._gripper_open: bool | None = None
        self._steps = 0

    @classmethod
    def from_config(
        cls,
        config: URConfig,
        camera: Camera,
        *,
        dry_run: bool = False,
        backend: RTDEBackend | None = None,
        echo: Callable[[str], None] | None = None,
    ) -> URRobot:
        """The arm a `URConfig` describes (its gripper on the configured digital output)."""
        return cls(
            config.host,
            camera,
            gripper_pin=config.gripper_pin,
            gripper_tool=config.gripper_output == "tool",
            gripper_open_level=config.gripper_open_level == "high",
            speed=config.speed,
            acceleration=config.acceleration,
            move_timeout_s=config.move_timeout_s,
            dry_run=dry_run,
            backend=backend,
            echo=echo,
        )

    @property
    def is_connected(self) -> bool:
        return self._receive is not None

    @property
    def observation_features(self) -> dict[str, tuple[int, ...]]:
        h, w = self.camera.resolution
        return {"image": (h, w, 3), "tool_position": (3,), "tcp_pose": (6,), "gripper": (1,)}

    def connect(self) -> None:
        try:
            self._receive = self._backend.receive(self.host)
        except (RuntimeError, OSError) as err:
            raise ConnectionRefused(
                self.host, RTDE_PORT, "UR (RTDE receive)", _CHECK.format(host=self.host), str(err)
            ) from err
        if not self.dry_run:
            try:
                self._control = self._backend.control(self.host)
                if self._gripper is None:
                    self._gripper = DigitalOutputGripper(
                        self._backend.io(self.host),
                        self._wiring[0],
                        tool=self._wiring[1],
                        open_level=self._wiring[2],
                        receive=self._receive,
                    )
            except (RuntimeError, OSError) as err:
                self._close_interfaces()
                check = _CHECK_CONTROL.format(host=self.host)
                raise ConnectionRefused(
                    self.host, RTDE_PORT, "UR (RTDE control)", check, str(err)
                ) from err
        try:
            self.camera.connect()
            # the state the gripper is in, so that holding it sends nothing
            known = self._gripper.position() if self._gripper is not None else 0.5
        except Exception:
            self._close_interfaces()
            raise
        self._gripper_open = {0.0: False, 1.0: True}.get(known)
        self._steps = 0

    def tcp_pose(self) -> np.ndarray:
        """(6,) actual TCP pose: x, y, z metres and an axis-angle rotation, base frame."""
        self._require()
        try:
            pose = np.asarray(self._receive.getActualTCPPose(), dtype=np.float64)
        except (RuntimeError, OSError) as err:
            raise RobotError(
                f"UR at {self.host}: reading the TCP pose over RTDE (port {RTDE_PORT}) failed "
                f"({err}): check the network cable and that the robot is still on"
            ) from err
        if pose.shape != (6,):
            raise RobotError(f"UR at {self.host}: getActualTCPPose returned {pose.shape}, not (6,)")
        if not np.all(np.isfinite(pose)):
            raise RobotError(f"UR at {self.host}: non-finite TCP pose {pose.tolist()} over RTDE")
        return pose

    def observe(self) -> RobotObservation:
        self._require()
        frame = self.camera.read()
        pose = self.tcp_pose()
        grip = self._gripper.position() if self._gripper is not None else 0.5
        proprio = {
            "tool_position": pose[:3].copy(),
            "tcp_pose": pose,
            "gripper": np.array([grip], dtype=np.float64),
        }
        return RobotObservation(frame.image, proprio, frame.timestamp, vlm_image=frame.vlm_image)

    def act(self, action: np.ndarray) -> np.ndarray:
        self._require()
        applied, _ = TOOL_SPACE.clip(TOOL_SPACE.validate(action))
        target = self.tcp_pose()
        target[:3] += applied[list(TOOL_SPACE.translation)] * METRES_PER_UNIT  # orientation kept
        step, self._steps = self._steps, self._steps + 1
        if self.dry_run:
            move = DryRunMove(step, applied.copy(), target)
            self.dry_run_moves.append(move)
            if self._echo is not None:
                self._echo(str(move))
            return applied
        check = getattr(self._control, "isPoseWithinSafetyLimits", None)
        if check is not None and not check(target.tolist()):
            raise SafetyStop(
                "ur_safety_limits",
                f"target pose {np.round(target, 4).tolist()} is outside the robot's own safety "
                "limits (pendant: Safety > Robot Limits / Boundaries)",
            )
        if np.any(applied[list(TOOL_SPACE.translation)] != 0):
            if not self._control.moveL(target.tolist(), self.speed, self.acceleration, True):
                raise RobotError(f"UR at {self.host}: moveL to {target.tolist()} was refused")
            self._wait_for_move(target)
        self._set_gripper(bool(applied[TOOL_SPACE.gripper or 0] > 0))
        return applied

    def _wait_for_move(self, target: np.ndarray) -> None:
        start = time.monotonic()
        running_seen = False
        while True:
            progress = self._control.getAsyncOperationProgress()
            running_seen |= progress >= 0
            elapsed = time.monotonic() - start
            # the controller may report "no async operation" before the move has begun
            if progress < 0 and (running_seen or elapsed > 0.2):
                return
            if np.linalg.norm(self.tcp_pose()[:3] - target[:3]) < 5e-4:
                return
            if elapsed > self.move_timeout_s:
                self._control.stopL(2.0)
                raise RobotError(
                    f"UR at {self.host}: move did not finish within {self.move_timeout_s} s "
                    "(stopped): check for a protective stop or an obstacle"
                )
            time.sleep(0.005)

    def _set_gripper(self, open_: bool) -> None:
        if self._gripper is None or open_ == self._gripper_open:
            return
        if open_:
            self._gripper.open()
        else:
            self._gripper.close()
        self._gripper_open = open_

    def stop(self) -> None:
        if self._control is not None:
            self._control.stopL(2.0)  # 2 m/s² deceleration: a prompt, not a jerking, stop

    def disconnect(self) -> None:
        if self._receive is None:
            return
        try:
            self.stop()
            if self._control is not None:
                self._control.stopScript()
        finally:
            self._close_interfaces()
            self.camera.disconnect()

    def _close_interfaces(self) -> None:
        for interface in (self._control, self._receive):
            if interface is not None:
                interface.disconnect()
        self._control = None
        self._receive = None

    def _require(self) -> None:
        if self._receive is None:
            raise RobotError(f"UR at {self.host}: not connected; call connect() first")
