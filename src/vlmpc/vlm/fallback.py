"""The failure policy: a wrapper that turns any backend failure into a documented fallback.

`FallbackVLM` keeps the last genuine reply of each question and answers, when the wrapped backend
raises (timeout, HTTP failure after retries, invalid reply after the re-ask, or any other error):

- φ_s: the previous direction (``fallback="previous direction (<reason>)"``, ``done`` False) for
  at most ``max_stale`` consecutive failures, else zero signs on every axis with ``gripper=None``
  (meaning "no opinion, keep the gripper as it is") — a zero VLM mean in eq. 2;
- φ_C: the last known boxes, else no boxes (``end_effector=None``, ``subgoal=None``);
- φ_D: w_D = 1 when the task has a goal image (the pixel cost needs no VLM), else 0.

Every fallback is counted (``counts``, ``stats.fallbacks``) and logged to the call log when one is
given. A reply whose signs do not cover the action space's axes also falls back. `ReplayMiss` is
re-raised: a replay that lacks a request is a usage error, not a VLM failure. State is cleared by
`reset` and whenever an observation with ``step == 0`` arrives.
"""

from __future__ import annotations

import dataclasses
import logging
from collections import Counter
from typing import Any

from vlmpc.types import GOAL_STEP, ActionSpace, Observation, Task
from vlmpc.vlm.base import VLM, CostWeight, DirectionProposal, Localization, VLMStats
from vlmpc.vlm.cache import CallLog
from vlmpc.vlm.errors import ReplayMiss, VLMError
from vlmpc.vlm.prompts import direction_axes

__all__ = ["FallbackVLM"]

_log = logging.getLogger(__name__)


def _reason(err: BaseException) -> str:
    return err.reason if isinstance(err, VLMError) else type(err).__name__


class FallbackVLM:
    """A `VLM` that never raises on a bad or late reply.

    Args:
        inner: the backend; any object with the three question methods.
        log: call log for fallback records, or None.
        max_stale: consecutive φ_s failures answered with the previous direction before
            switching to the zero mean (>= 0).
    """

    def __init__(self, inner: VLM, log: CallLog | None = None, max_stale: int = 3):
        if max_stale < 0:
            raise ValueError(f"FallbackVLM.max_stale must be >= 0, got {max_stale}")
        self.inner = inner
        self.log = log
        self.max_stale = max_stale
        self.counts: Counter[str] = Counter()
        self._own = VLMStats()
        self.reset()

    def reset(self) -> None:
        """Forgets the previous replies (call at the start of an episode)."""
        self._direction: DirectionProposal | None = None
        self._localization: Localization | None = None
        self._stale = 0
        reset = getattr(self.inner, "reset", None)
        if callable(reset):
            reset()

    @property
    def stats(self) -> VLMStats:
        """Calls and fallbacks of this wrapper, cache hits and latencies of the backend."""
        inner: VLMStats | None = getattr(self.inner, "stats", None)
        return VLMStats(
            calls=self._own.calls,
            cache_hits=inner.cache_hits if inner else 0,
            fallbacks=self._own.fallbacks,
            latency_s=list(inner.latency_s) if inner else [],
        )

    def _begin(self, obs: Observation) -> None:
        if obs.step == 0 and (self._direction is not None or self._localization is not None):
            self.reset()
        self._own.calls += 1

    def _record(self, question: str, err: BaseException, fallback: str) -> None:
        reason = _reason(err)
        self.counts[f"{question}:{reason}"] += 1
        self._own.fallbacks += 1
        _log.warning("VLM %s failed (%s: %s); using %s", question, reason, err, fallback)
        if self.log is not None:
            record: dict[str, Any] = {
                "question": question,
                "event": "fallback",
                "error": reason,
                "message": str(err)[:300],
                "fallback": fallback,
            }
            self.log.write(record)

    def propose_direction(
        self, obs: Observation, task: Task, action_space: ActionSpace
    ) -> DirectionProposal:
        self._begin(obs)
        try:
            reply = self.inner.propose_direction(obs, task, action_space)
            axes = direction_axes(action_space)
            if set(reply.signs) != set(axes):
                raise VLMError(f"signs for {sorted(reply.signs)}, expected axes {list(axes)}")
        except ReplayMiss:
            raise
        except Exception as err:
            return self._direction_fallback(err, action_space)
        self._direction, self._stale = reply, 0
        return reply

    def _direction_fallback(
        self, err: BaseException, action_space: ActionSpace
    ) -> DirectionProposal:
        reason = _reason(err)
        self._stale += 1
        if self._direction is not None and self._stale <= self.max_stale:
            text = f"previous direction ({reason})"
            self._record("direction", err, text)
            return dataclasses.replace(self._direction, done=False, fallback=text)
        text = f"zero mean ({reason})"
        self._record("direction", err, text)
        signs = dict.fromkeys(direction_axes(action_space), 0)
        return DirectionProposal(signs=signs, gripper=None, fallback=text)

    def localize(self, obs: Observation, task: Task) -> Localization:
        self._begin(obs)
        try:
            reply = self.inner.localize(obs, task)
        except ReplayMiss:
            raise
        except Exception as err:
            if self._localization is not None and obs.step != GOAL_STEP:
                text = f"last known boxes ({_reason(err)})"
                self._record("localize", err, text)
                return dataclasses.replace(self._localization, fallback=text)
            text = f"no boxes ({_reason(err)})"
            self._record("localize", err, text)
            return Localization(end_effector=None, subgoal=None, fallback=text)
        if obs.step != GOAL_STEP:  # the goal image's boxes are no last known boxes of O_t
            self._localization = reply
        return reply

    def choose_weight(self, obs: Observation, task: Task) -> CostWeight:
        self._begin(obs)
        try:
            return self.inner.choose_weight(obs, task)
        except ReplayMiss:
            raise
        except Exception as err:
            w = 1.0 if task.goal_image is not None else 0.0
            text = f"w_D = {w:g} ({_reason(err)})"
            self._record("weight", err, text)
            return CostWeight(w_pixel=w, fallback=text)
