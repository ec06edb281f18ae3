"""The safety layer every real robot goes through.

`SafeRobot` wraps any `Robot` and is one itself. Per call it:

- ``act``: clips the action into the action space, then clips the commanded translation so
  that the tool stays inside the workspace box (base frame, metres) and moves at most
  ``max_step_m`` in one step; arms the watchdog.
- ``observe``: refuses stale frames (capture older than ``stale_frame_s``), frozen frames
  (``frozen_frames`` identical images in a row) and tool speeds above ``max_speed_m_s``
  (measured from successive tool positions and frame timestamps): each stops the robot and
  raises `SafetyStop`.
- a watchdog thread stops the robot when no action arrives within ``watchdog_s`` of the last.
- used as a context manager, SIGINT / SIGTERM call ``stop()`` then ``disconnect()`` and re-raise
  as KeyboardInterrupt / SystemExit; the previous handlers are restored on exit.

Every intervention is appended to ``SafeRobot.interventions`` as a typed `Intervention`, for the
episode record.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from dataclasses import dataclass
from types import FrameType, TracebackType
from typing import Any, Literal

import numpy as np

from vlmpc.robots.base import Robot, RobotError, RobotObservation, SafetyStop
from vlmpc.robots.tool_space import METRES_PER_UNIT, TOOL_SPACE
from vlmpc.types import ActionSpace

__all__ = ["UR5_TABLETOP", "Intervention", "InterventionKind", "SafeRobot", "SafetyConfig"]

InterventionKind = Literal[
    "action_bounds", "workspace", "max_step", "watchdog", "stale_frame", "frozen_frame", "speed",
    "signal",
]  # fmt: skip


@dataclass(frozen=True)
class SafetyConfig:
    """Limits of the safety layer. A limit set to None is not checked.

    Attributes:
        workspace_min: (x, y, z) lower corner of the allowed tool box, metres, base frame.
        workspace_max: (x, y, z) upper corner, metres, base frame.
        max_step_m: largest tool translation one action may command, metres.
        max_speed_m_s: largest tool speed between two observed frames, m/s.
        watchdog_s: stop the robot when no action arrives within this many seconds of the last.
        stale_frame_s: refuse a frame captured more than this many seconds before ``observe``.
        frozen_frames: refuse when this many consecutive frames are identical (>= 2).
    """

    workspace_min: tuple[float, float, float] = (-1.0, -1.0, 0.0)
    workspace_max: tuple[float, float, float] = (1.0, 1.0, 1.0)
    max_step_m: float | None = 0.05
    max_speed_m_s: float | None = 0.25
    watchdog_s: float | None = 30.0
    stale_frame_s: float | None = 0.5
    frozen_frames: int | None = 5

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.workspace_min, float), np.asarray(self.workspace_max, float)
        if lo.shape != (3,) or hi.shape != (3,):
            raise ValueError(
                f"SafetyConfig.workspace_min/workspace_max must be (x, y, z) metres, got "
                f"{self.workspace_min} / {self.workspace_max}"
            )
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
            raise ValueError(
                "SafetyConfig.workspace_min must be finite and < workspace_max per axis, got "
                f"{self.workspace_min} / {self.workspace_max}"
            )
        for name in ("max_step_m", "max_speed_m_s", "watchdog_s", "stale_frame_s"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"SafetyConfig.{name} must be a finite number > 0, got {value}")
        if self.frozen_frames is not None and self.frozen_frames < 2:
            raise ValueError(
                f"SafetyConfig.frozen_frames must be an int >= 2, got {self.frozen_frames}"
            )

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """(3,) lower and (3,) upper corner in metres."""
        return np.asarray(self.workspace_min, float), np.asarray(self.workspace_max, float)


@dataclass(frozen=True)
class Intervention:
    """One thing the safety layer did.

    Attributes:
        step: index of the action (0-based count of ``act`` calls) it happened at or before.
        kind: which check fired.
        detail: one human-readable line with the values.
        requested: the action asked for (A,), or None when no action was involved.
        applied: the action sent instead (A,), or None (nothing sent / robot stopped).
        time: ``time.monotonic()`` seconds.
    """

    step: int
    kind: InterventionKind
    detail: str
    requested: np.ndarray | None = None
    applied: np.ndarray | None = None
    time: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form for the episode record."""
        return {
            "step": self.step,
            "kind": self.kind,
            "detail": self.detail,
            "requested": None if self.requested is None else self.requested.tolist(),
            "applied": None if self.applied is None else self.applied.tolist(),
            "time": self.time,
        }


# A UR5 / UR5e on a table, base on the table top, base frame x forward (away from the base), y
# left, z up: the tool stays 0.25-0.75 m in front of the base, within 0.35 m to either side and
# 3-40 cm above the table (set the TCP on the pendant so that z is the fingertips). One step moves
# at most 5 cm (the tool space's largest step is 5.2 cm), at most 0.25 m/s on average between
# frames; the arm is stopped after 30 s without an action (an API VLM step takes 5-20 s); frames
# older than 0.5 s, or 5 identical frames in a row (a live sensor always has noise), stop the run.
UR5_TABLETOP = SafetyConfig(
    workspace_min=(0.25, -0.35, 0.03),
    workspace_max=(0.75, 0.35, 0.40),
    max_step_m=0.05,
    max_speed_m_s=0.25,
    watchdog_s=30.0,
    stale_frame_s=0.5,
    frozen_frames=5,
)


def _metres_per_unit(robot: Robot, given: float | None) -> float:
    if given is not None:
        return given
    own = getattr(robot, "metres_per_unit", None)
    if own is not None:
        return float(own)
    if robot.action_space == TOOL_SPACE:
        return METRES_PER_UNIT
    raise ValueError(
        f"SafeRobot needs metres_per_unit for {robot.name!r}: its action space "
        f"{robot.action_space.names} is not the shared tool space"
    )


class SafeRobot:
    """A `Robot` wrapped in the safety checks of `SafetyConfig` (see the module docstring).

    Args:
        robot: the robot to guard.
        config: the limits.
        metres_per_unit: tool metres per unit of a translation axis; defaults to the robot's
            ``metres_per_unit`` attribute, or `METRES_PER_UNIT` for the shared tool space.
            Translation axis i of the action space moves base-frame axis i (x, y, z).
    """

    def __init__(
        self, robot: Robot, config: SafetyConfig, metres_per_unit: float | None = None
    ) -> None:
        self.robot = robot
        self.config = config
        self.metres_per_unit = _metres_per_unit(robot, metres_per_unit)
        if not self.metres_per_unit > 0:
            raise ValueError(f"metres_per_unit must be > 0, got {self.metres_per_unit}")
        if len(robot.action_space.translation) > 3:
            raise ValueError("SafeRobot: at most 3 translation axes (x, y, z)")
        self.name = f"safe:{robot.name}"
        self.action_space: ActionSpace = robot.action_space
        self.interventions: list[Intervention] = []
        self._lock = threading.RLock()  # serialises calls into the robot (watchdog vs. loop)
        self._timer: threading.Timer | None = None
        self._steps = 0
        self._position: np.ndarray | None = None  # last observed tool position, then + commanded
        self._last_seen: tuple[np.ndarray, float] | None = None  # (position, timestamp)
        self._last_image: np.ndarray | None = None
        self._same_frames = 1
        self._previous_handlers: dict[int, Any] = {}

    # -- Robot contract ----------------------------------------------------------------------
    @property
    def observation_features(self) -> dict[str, tuple[int, ...]]:
        return self.robot.observation_features

    @property
    def is_connected(self) -> bool:
        return self.robot.is_connected

    def connect(self) -> None:
        with self._lock:
            self.robot.connect()

    def observe(self) -> RobotObservation:
        with self._lock:
            obs = self.robot.observe()
        now = time.monotonic()
        cfg = self.config
        age = now - obs.timestamp
        if cfg.stale_frame_s is not None and age > cfg.stale_frame_s:
            self._halt("stale_frame", f"frame is {age:.3f} s old, limit {cfg.stale_frame_s} s")
        if self._last_image is not None and np.array_equal(self._last_image, obs.image):
            self._same_frames += 1
        else:
            self._same_frames = 1
        self._last_image = obs.image.copy()
        if cfg.frozen_frames is not None and self._same_frames >= cfg.frozen_frames:
            self._halt(
                "frozen_frame",
                f"{self._same_frames} identical frames in a row, limit {cfg.frozen_frames}",
            )
        position = obs.tool_position
        if self._last_seen is not None and cfg.max_speed_m_s is not None:
            last_pos, last_t = self._last_seen
            dt = obs.timestamp - last_t
            dist = float(np.linalg.norm(position - last_pos))
            if dt > 0 and dist / dt > cfg.max_speed_m_s:
                self._halt(
                    "speed",
                    f"tool moved {dist:.4f} m in {dt:.3f} s = {dist / dt:.3f} m/s, "
                    f"limit {cfg.max_speed_m_s} m/s",
                )
        self._last_seen = (position, obs.timestamp)
        self._position = position.copy()
        return obs

    def act(self, action: np.ndarray) -> np.ndarray:
        requested = self.action_space.validate(action)
        if self._position is None:
            raise RobotError("SafeRobot.act: call observe() first (the tool position is unknown)")
        applied = self._clip(requested)
        with self._lock:
            sent = np.asarray(self.robot.act(applied), dtype=np.float64)
            self._arm_watchdog()
        self._position = self._position + self._delta_m(sent)
        self._steps += 1
        return sent

    def stop(self) -> None:
        self._cancel_watchdog()
        with self._lock:
            self.robot.stop()

    def disconnect(self) -> None:
        self._cancel_watchdog()
        with self._lock:
            if self.robot.is_connected:
                self.robot.stop()
            self.robot.disconnect()

    # -- context manager and signals ---------------------------------------------------------
    def __enter__(self) -> SafeRobot:
        if not self.is_connected:
            self.connect()
        self._install_handlers()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self.disconnect()
        finally:
            self._restore_handlers()

    def _install_handlers(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return  # signal handlers can only be set from the main thread
        for signum in (signal.SIGINT, signal.SIGTERM):
            self._previous_handlers[signum] = signal.signal(signum, self._on_signal)

    def _restore_handlers(self) -> None:
        for signum, handler in self._previous_handlers.items():
            signal.signal(signum, handler)
        self._previous_handlers.clear()

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        self._record("signal", f"{name} received: stop, then disconnect")
        try:
            self.stop()
        finally:
            self.disconnect()
            self._restore_handlers()
        if signum == signal.SIGINT:
            raise KeyboardInterrupt(name)
        raise SystemExit(128 + signum)

    # -- checks ------------------------------------------------------------------------------
    def _delta_m(self, action: np.ndarray) -> np.ndarray:
        """(3,) base-frame metres commanded by the translation axes of (A,) ``action``."""
        delta = np.zeros(3)
        for axis, index in enumerate(self.action_space.translation):
            delta[axis] = action[index] * self.metres_per_unit
        return delta

    def _clip(self, requested: np.ndarray) -> np.ndarray:
        assert self._position is not None
        action, changed = self.action_space.clip(requested)
        if changed:
            self._record("action_bounds", "clipped into the action space", requested, action)
        delta = self._delta_m(action)
        lo, hi = self.config.box
        target = self._position + delta
        inside = np.clip(target, lo, hi)
        if np.any(inside != target):
            delta = inside - self._position
            self._record(
                "workspace",
                f"target {np.round(target, 4).tolist()} m leaves the box "
                f"{list(self.config.workspace_min)}..{list(self.config.workspace_max)}",
                requested,
                self._with_delta(action, delta),
            )
        step = float(np.linalg.norm(delta))
        limit = self.config.max_step_m
        if limit is not None and step > limit:
            delta = delta * (limit / step)
            self._record(
                "max_step",
                f"step {step:.4f} m > max_step_m {limit} m",
                requested,
                self._with_delta(action, delta),
            )
        return self._with_delta(action, delta)

    def _with_delta(self, action: np.ndarray, delta: np.ndarray) -> np.ndarray:
        out = action.copy()
        for axis, index in enumerate(self.action_space.translation):
            out[index] = delta[axis] / self.metres_per_unit
        return out

    def _halt(self, kind: InterventionKind, detail: str) -> None:
        self._record(kind, detail)
        self.stop()
        raise SafetyStop(kind, detail)

    def _record(
        self,
        kind: InterventionKind,
        detail: str,
        requested: np.ndarray | None = None,
        applied: np.ndarray | None = None,
    ) -> None:
        self.interventions.append(
            Intervention(self._steps, kind, detail, requested, applied, time.monotonic())
        )

    # -- watchdog ----------------------------------------------------------------------------
    def _arm_watchdog(self) -> None:
        self._cancel_watchdog()
        if self.config.watchdog_s is None:
            return
        timer = threading.Timer(self.config.watchdog_s, self._watchdog_fired)
        timer.daemon = True
        self._timer = timer
        timer.start()

    def _cancel_watchdog(self) -> None:
        timer, self._timer = self._timer, None
        if timer is not None:
            timer.cancel()

    def _watchdog_fired(self) -> None:
        # an act in progress holds the lock: an action did arrive, so the deadline is met
        if not self._lock.acquire(blocking=False):
            return
        try:
            self._record("watchdog", f"no action within {self.config.watchdog_s} s: stopped")
            self.robot.stop()
        finally:
            self._lock.release()
