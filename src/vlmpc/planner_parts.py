"""Parts shared by the planners: the stage clock, the batched rollout and its validity checks."""

from __future__ import annotations

import logging
import time

import numpy as np
import torch

from vlmpc.prediction.predictor import Predictor
from vlmpc.types import ActionSpace, Observation, check_image

__all__ = ["AllSamplesInvalidError", "Clock", "report_invalid", "rollout"]

log = logging.getLogger("vlmpc.planner")


class AllSamplesInvalidError(RuntimeError):
    """Every candidate of a step had a non-finite prediction or cost."""


class Clock:
    """Accumulates seconds per stage."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}
        self._start = 0.0

    def start(self) -> None:
        self._start = time.perf_counter()

    def stop(self, stage: str) -> None:
        self.timings[stage] = self.timings.get(stage, 0.0) + time.perf_counter() - self._start


def rollout(
    predictor: Predictor,
    obs: Observation,
    prev_image: np.ndarray,
    past_actions: np.ndarray,
    samples: np.ndarray,
    action_space: ActionSpace,
) -> tuple[torch.Tensor, np.ndarray]:
    """V_t (N, T, 3, H, W) and its per-sample validity (N,) bool (all frames finite)."""
    check_image(prev_image, "prev_image")
    past = np.asarray(past_actions, dtype=np.float64)
    if past.shape != (2, action_space.dim):
        raise ValueError(f"past_actions must have shape (2, {action_space.dim}), got {past.shape}")
    context = np.stack([prev_image, obs.image])  # (2, H, W, 3)
    videos = predictor.rollout(context, past, samples)
    n, t = samples.shape[:2]
    if (
        not isinstance(videos, torch.Tensor)
        or videos.ndim != 5
        or tuple(videos.shape[:3]) != (n, t, 3)
    ):
        shape = tuple(videos.shape) if isinstance(videos, torch.Tensor) else type(videos).__name__
        raise ValueError(f"predictor.rollout must return ({n}, {t}, 3, H, W) videos, got {shape}")
    valid = torch.isfinite(videos).flatten(1).all(dim=1).cpu().numpy()
    return videos, valid


def report_invalid(valid: np.ndarray, notes: list[str]) -> None:
    bad = np.flatnonzero(~valid)
    if bad.size == 0:
        return
    msg = (
        f"discarded {bad.size}/{valid.size} samples with non-finite predictions or costs: "
        f"{bad[:10].tolist()}"
    )
    log.warning(msg)
    notes.append(msg)
    if bad.size == valid.size:
        raise AllSamplesInvalidError(
            f"all {valid.size} samples are invalid (non-finite predicted videos or costs); "
            "check the predictor's output"
        )
