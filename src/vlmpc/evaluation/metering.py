"""Decorators that make an episode observable without touching the planner or the world.

- `RecordingPredictor` keeps the videos of the last rollout, only when asked to (the per-step
  figure shows the best and worst predicted videos); otherwise it only counts rollouts, so no
  rollout is copied off the predictor's device for nothing;
- `MeteredVLM` counts the calls and measures the latency of each question and, optionally, holds
  a slot of a cross-process limiter around each call (the cap on concurrent VLM calls of
  `vlmpc eval`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from vlmpc.prediction.predictor import Predictor
from vlmpc.types import ActionSpace, CostWeight, DirectionProposal, Localization, Observation, Task
from vlmpc.vlm.base import VLM

__all__ = ["MeteredVLM", "QuestionStats", "RecordingPredictor"]


class RecordingPredictor:
    """A `Predictor` that forwards to ``inner``, counts rollouts and, with ``keep``, keeps the
    last rollout's videos.

    Attributes:
        keep: keep the videos (a figure or video will be drawn from them).
        last_videos: (N, T, 3, H, W) float32 on the CPU, or None (before the first rollout, or
            when not keeping).
        calls: number of rollouts.
    """

    def __init__(self, inner: Predictor, keep: bool = False) -> None:
        self.inner = inner
        self.keep = keep
        self.last_videos: torch.Tensor | None = None
        self.calls = 0

    def rollout(
        self, context: np.ndarray, past_actions: np.ndarray, candidates: np.ndarray
    ) -> torch.Tensor:
        videos = self.inner.rollout(context, past_actions, candidates)
        self.calls += 1
        if self.keep and isinstance(videos, torch.Tensor):
            self.last_videos = videos.detach().to("cpu")
        return videos


@dataclass
class QuestionStats:
    """Calls and seconds of one VLM question."""

    calls: int = 0
    seconds: float = 0.0


class MeteredVLM:
    """A `VLM` that forwards to ``inner``, timing each question (see the module docstring).

    Args:
        inner: the VLM.
        limiter: a callable returning a context manager held around each call (a cross-process
            slot), or None for no cap.
    """

    def __init__(
        self,
        inner: VLM,
        limiter: Callable[[], AbstractContextManager[Any]] | None = None,
    ) -> None:
        self.inner = inner
        self.limiter = limiter
        self.questions: dict[str, QuestionStats] = {}

    def reset(self) -> None:
        """Resets the inner VLM's episode state (the counters are kept)."""
        reset = getattr(self.inner, "reset", None)
        if callable(reset):
            reset()

    @property
    def calls(self) -> int:
        return sum(q.calls for q in self.questions.values())

    @property
    def seconds(self) -> float:
        return sum(q.seconds for q in self.questions.values())

    def snapshot(self) -> tuple[int, float]:
        """(calls, seconds) so far, to difference per step."""
        return self.calls, self.seconds

    def _timed(self, question: str, call: Callable[[], Any]) -> Any:
        guard = self.limiter() if self.limiter is not None else nullcontext()
        with guard:
            start = time.perf_counter()
            reply = call()
            elapsed = time.perf_counter() - start
        stats = self.questions.setdefault(question, QuestionStats())
        stats.calls += 1
        stats.seconds += elapsed
        return reply

    def propose_direction(
        self, obs: Observation, task: Task, action_space: ActionSpace
    ) -> DirectionProposal:
        reply: DirectionProposal = self._timed(
            "direction", lambda: self.inner.propose_direction(obs, task, action_space)
        )
        return reply

    def localize(self, obs: Observation, task: Task) -> Localization:
        reply: Localization = self._timed("localize", lambda: self.inner.localize(obs, task))
        return reply

    def choose_weight(self, obs: Observation, task: Task) -> CostWeight:
        reply: CostWeight = self._timed("weight", lambda: self.inner.choose_weight(obs, task))
        return reply
