"""The safety layer every real robot goes through.

`SafeRobot` wraps any `Robot` and is one itself. Whatever runs a robot gets all of it by calling
``connect`` (a ``with`` block is not needed):

- ``connect`` installs SIGINT / SIGTERM handlers (main thread only) that record the signal,
  stop the robot, disconnect it and raise `StopSigint` / `StopSigterm`; ``disconnect`` (which
  always stops first) restores the previous handlers.
- ``act``: clips the action into the action space, then clips the commanded translation so
  that the tool stays inside the workspace box (base frame, metres) and moves at most
  ``max_step_m`` in one step; waits, before sending, until the commanded distance over the
  time since the previous command is within ``max_speed_m_s`` (so that commands sent without an
  ``observe`` between them cannot exceed it); refuses a non-finite answer of the robot.
- ``observe``: refuses non-finite proprioception or timestamps, stale frames (capture older
  than ``stale_frame_s``; a camera without its own clock stamps a frame when its read began,
  so a stalled read is stale), frozen frames (``frozen_frames`` identical images in a row)
  and tool speeds above ``max_speed_m_s`` between observed frames.
- an error inside the robot's ``observe`` or ``act`` (a camera that raises, a refused move) is
  an intervention too: the layer itself sends the stop.
- a watchdog thread stops the robot when no action arrives within ``watchdog_s`` of the last,
  and while one ``observe`` or ``act`` has taken longer than that (it does not wait for the
  hanging call: ``stop`` is callable from any thread). It re-arms itself while the call goes
  on, and a call that outlived it ends in `SafetyStop` when it returns.

Each refusal stops the robot and raises `SafetyStop`; ``act`` then refuses to move until
``clear_stop()``. Every intervention is appended to ``SafeRobot.interventions`` as a typed
`Intervention`, for the episode record.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from types import TracebackType
from typing import Any, NoReturn, TypeVar

import numpy as np

from vlmpc.robots.base import Robot, RobotError, RobotObservation, RobotWrapper, SafetyStop
from vlmpc.robots.guards import SignalGuard, Watchdog
from vlmpc.robots.limits import UR5_TABLETOP, Intervention, InterventionKind, SafetyConfig
from vlmpc.robots.tool_space import METRES_PER_UNIT, TOOL_SPACE

__all__ = ["UR5_TABLETOP", "Intervention", "InterventionKind", "SafeRobot", "SafetyConfig"]

T = TypeVar("T")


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


class SafeRobot(RobotWrapper):
    """A `Robot` wrapped in the safety checks of `SafetyConfig` (see the module docstring).

    Args:
        robot: the robot to guard.
        config: the limits.
        metres_per_unit: tool metres per unit of a translation axis; defaults to the robot's
            ``metres_per_unit`` attribute, or `METRES_PER_UNIT` for the shared tool space.
            Translation axis i of the action space moves base-frame axis i (x, y, z).

    Attributes:
        interventions: every intervention so far, in order.
        tripped: the `SafetyStop` that latched, or None.
    """

    def __init__(
        self, robot: Robot, config: SafetyConfig, metres_per_unit: float | None = None
    ) -> None:
        super().__init__(robot, f"safe:{robot.name}")
        self.config = config
        self.metres_per_unit: float = _metres_per_unit(robot, metres_per_unit)
        if not self.metres_per_unit > 0:
            raise ValueError(f"metres_per_unit must be > 0, got {self.metres_per_unit}")
        if len(robot.action_space.translation) > 3:
            raise ValueError("SafeRobot: at most 3 translation axes (x, y, z)")
        self.interventions: list[Intervention] = []
        # two deadlines: the next action after the last one, and the end of a call in progress
        self._watchdog = Watchdog(config.watchdog_s, self._watchdog_fired)
        self._hang_watch = Watchdog(config.watchdog_s, self._hang_fired)
        self._signals = SignalGuard(self._on_signal)
        self._steps = 0
        self._position: np.ndarray | None = None  # last observed tool position, then + commanded
        self._last_seen: tuple[np.ndarray, float] | None = None  # (position, timestamp)
        self._last_image: np.ndarray | None = None
        self._same_frames = 1
        self._last_command: float | None = None  # time.monotonic() the last motion was sent
        self._busy: str | None = None  # the robot call in progress ("observe", "act")
        self._hung: str | None = None  # the call the watchdog fired during
        self.tripped: SafetyStop | None = None  # latched until clear_stop()

    # -- Robot contract (observation_features, is_connected forwarded) ------------------------
    def connect(self) -> None:
        """Connects the robot and installs the signal handlers (see the module docstring)."""
        self.robot.connect()
        self._signals.install()

    def observe(self) -> RobotObservation:
        obs = self._call("observe", self.robot.observe, "observe_error")
        now = time.monotonic()
        cfg = self.config
        bad = [k for k, v in obs.proprio.items() if not np.all(np.isfinite(np.asarray(v, float)))]
        if bad or not np.isfinite(obs.timestamp):
            values = {k: np.asarray(obs.proprio[k]).tolist() for k in bad}
            self._halt("non_finite", f"non-finite {values or {'timestamp': obs.timestamp}}")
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
        delta = self._delta_m(applied)
        self._rate_limit(requested, applied, float(np.linalg.norm(delta)))
        if np.any(delta != 0):
            self._last_command = time.monotonic()
        sent = np.asarray(
            self._call("act", lambda: self.robot.act(applied), "act_error"), dtype=np.float64
        )
        if sent.shape != applied.shape or not np.all(np.isfinite(sent)):
            self._halt("non_finite", f"the robot reports sending {sent.tolist()}")
        self._watchdog.arm()  # the next action is due within watchdog_s
        self._position = self._position + self._delta_m(sent)
        self._steps += 1
        return sent

    def stop(self) -> None:
        self._watchdog.cancel()
        self.robot.stop()

    def disconnect(self) -> None:
        """Stops, disconnects and restores the signal handlers (idempotent)."""
        self._watchdog.cancel()
        self._hang_watch.cancel()
        try:
            if self.robot.is_connected:
                self.robot.stop()
            self.robot.disconnect()
        finally:
            self._signals.restore()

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
        self.disconnect()

    def _on_signal(self, name: str) -> list[dict[str, Any]]:
        self._record("signal", f"{name} received: stop, then disconnect")
        self.tripped = SafetyStop("signal", f"{name} received")
        try:
            self.stop()
        finally:
            self.disconnect()
        return [self.interventions[-1].to_dict()]

    # -- calls into the robot ----------------------------------------------------------------
    def _call(self, what: str, call: Callable[[], T], error_kind: InterventionKind) -> T:
        """``call()`` watched by the watchdog; an error of the robot stops it (``error_kind``)."""
        self._busy, self._hung = what, None
        self._hang_watch.arm()
        try:
            result = call()
        except RobotError as err:
            self._halt(error_kind, f"{what} failed: {err}", cause=err)
        except Exception as err:
            self._halt(error_kind, f"{what} failed: {type(err).__name__}: {err}", cause=err)
        finally:
            self._busy = None
            self._hang_watch.cancel()
        if self._hung is not None:
            self._halt(
                "watchdog",
                f"{what} took longer than the {self.config.watchdog_s} s watchdog "
                "(the robot was stopped while it hung)",
                record=False,
            )
        return result

    def _rate_limit(self, requested: np.ndarray, applied: np.ndarray, dist: float) -> None:
        """Waits until ``dist`` metres since the last command fit within ``max_speed_m_s``."""
        limit = self.config.max_speed_m_s
        if limit is None or self._last_command is None or dist == 0:
            return
        elapsed = time.monotonic() - self._last_command
        wait = dist / limit - elapsed
        if wait <= 0:
            return
        self._record(
            "rate_limit",
            f"{dist:.4f} m {elapsed:.3f} s after the last command would exceed {limit} m/s: "
            f"sent {wait:.3f} s later",
            requested,
            applied,
        )
        time.sleep(wait)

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
        self._last_command = None

    def _halt(
        self,
        kind: InterventionKind,
        detail: str,
        *,
        cause: BaseException | None = None,
        record: bool = True,
    ) -> NoReturn:
        """Stops the robot, latches and raises `SafetyStop`; a failing stop is said, not lost."""
        try:
            self.stop()
        except Exception as err:
            detail += f"; the stop command failed too ({type(err).__name__}: {err})"
        if record:
            self._record(kind, detail)
        self.tripped = SafetyStop(kind, detail)
        raise self.tripped from cause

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
    # Both run on a timer's thread. The robot's stop() is callable from any thread, so a
    # hanging observe or act does not keep them from stopping the arm.
    def _watchdog_fired(self) -> None:
        self._record("watchdog", f"no action within {self.config.watchdog_s} s: stopped")
        self._stop_quietly()

    def _hang_fired(self) -> None:
        busy = self._busy
        if busy is None:
            return  # the call ended as the deadline passed
        if self._hung != busy:
            self._hung = busy
            self._record("watchdog", f"{busy} still running after {self.config.watchdog_s} s")
        self._stop_quietly()
        self._hang_watch.arm()  # re-armed while the call hangs: stop again if it goes on

    def _stop_quietly(self) -> None:
        try:
            self.robot.stop()
        except Exception as err:  # a thread has nobody to raise to: say it in the record
            self._record("watchdog", f"the stop command failed ({type(err).__name__}: {err})")
