"""The safety layer every real robot goes through.

`SafeRobot` wraps any `Robot` and is one itself. Per call it:

- ``act``: clips the action into the action space, then clips the commanded translation so
  that the tool stays inside the workspace box (base frame, metres) and moves at most
  ``max_step_m`` in one step; arms the watchdog.
- ``observe``: refuses stale frames (capture older than ``stale_frame_s``), frozen frames
  (``frozen_frames`` identical images in a row) and tool speeds above ``max_speed_m_s``
  (measured from successive tool positions and frame timestamps): each stops the robot and
  raises `SafetyStop`, and ``act`` refuses to move until ``clear_stop()``.
- a watchdog thread stops the robot when no action arrives within ``watchdog_s`` of the last.
- used as a context manager, SIGINT / SIGTERM call ``stop()`` then ``disconnect()`` and re-raise
  as KeyboardInterrupt / SystemExit; the previous handlers are restored on exit.

Every intervention is appended to ``SafeRobot.interventions`` as a typed `Intervention`, for the
episode record.
"""

from __future__ import annotations

import threading
import time
from types import TracebackType

import numpy as np

from vlmpc.robots.base import Robot, RobotError, RobotObservation, SafetyStop
from vlmpc.robots.guards import SignalGuard, Watchdog
from vlmpc.robots.limits import UR5_TABLETOP, Intervention, InterventionKind, SafetyConfig
from vlmpc.robots.tool_space import METRES_PER_UNIT, TOOL_SPACE
from vlmpc.types import ActionSpace

__all__ = ["UR5_TABLETOP", "Intervention", "InterventionKind", "SafeRobot", "SafetyConfig"]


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
        self._watchdog = Watchdog(config.watchdog_s, self._watchdog_fired)
        self._signals = SignalGuard(self._on_signal)
        self._steps = 0
        self._position: np.ndarray | None = None  # last observed tool position, then + commanded
        self._last_seen: tuple[np.ndarray, float] | None = None  # (position, timestamp)
        self._last_image: np.ndarray | None = None
        self._same_frames = 1
        self.tripped: SafetyStop | None = None  # latched until clear_stop()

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
        last, self._last_seen = self._last_seen, (position, obs.timestamp)
        self._position = position.copy()  # even when halting: the next check starts from here
        if last is not None and cfg.max_speed_m_s is not None:
            dt = obs.timestamp - last[1]
            dist = float(np.linalg.norm(position - last[0]))
            if dt > 0 and dist / dt > cfg.max_speed_m_s:
                self._halt(
                    "speed",
                    f"tool moved {dist:.4f} m in {dt:.3f} s = {dist / dt:.3f} m/s, "
                    f"limit {cfg.max_speed_m_s} m/s",
                )
        return obs

    def act(self, action: np.ndarray) -> np.ndarray:
        requested = self.action_space.validate(action)
        if self.tripped is not None:
            raise SafetyStop("latched", f"no action after '{self.tripped}'; call clear_stop()")
        if self._position is None:
            raise RobotError("SafeRobot.act: call observe() first (the tool position is unknown)")
        applied = self._clip(requested)
        with self._lock:
            sent = np.asarray(self.robot.act(applied), dtype=np.float64)
            self._watchdog.arm()
        self._position = self._position + self._delta_m(sent)
        self._steps += 1
        return sent

    def stop(self) -> None:
        self._watchdog.cancel()
        with self._lock:
            self.robot.stop()

    def disconnect(self) -> None:
        self._watchdog.cancel()
        with self._lock:
            if self.robot.is_connected:
                self.robot.stop()
            self.robot.disconnect()

    # -- context manager and signals ---------------------------------------------------------
    def __enter__(self) -> SafeRobot:
        if not self.is_connected:
            self.connect()
        self._signals.install()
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
            self._signals.restore()

    def _on_signal(self, name: str) -> None:
        self._record("signal", f"{name} received: stop, then disconnect")
        try:
            self.stop()
        finally:
            self.disconnect()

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
        moved = np.arange(3) < len(self.action_space.translation)
        inside[~moved] = target[~moved]  # an axis the robot cannot move is not its to correct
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

    def clear_stop(self) -> None:
        """Allows actions again after a `SafetyStop` (once the cause has been looked at)."""
        self.tripped = None
        self._last_seen = None  # the pause must not count as slow motion, nor a frozen frame
        self._last_image = None

    def _halt(self, kind: InterventionKind, detail: str) -> None:
        self._record(kind, detail)
        self.stop()
        self.tripped = SafetyStop(kind, detail)
        raise self.tripped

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
    def _watchdog_fired(self) -> None:
        # an act in progress holds the lock: an action did arrive, so the deadline is met
        if not self._lock.acquire(blocking=False):
            return
        try:
            self._record("watchdog", f"no action within {self.config.watchdog_s} s: stopped")
            self.robot.stop()
        finally:
            self._lock.release()
