"""What one training batch is drawn from: the recorded windows, windows with events, still windows.

Two blind spots of a predictor trained on windows drawn uniformly (issue 19): rare events (a
light ring toggles in ≈ 1 of 10 steps of press-rich data, on ≈ 40 of 4,096 pixels) barely reach
the loss, and collectors that never pause never show a scene at rest. `BatchMix` draws a share of
every batch from the windows whose targets hold an event (`WindowSet.event_windows`) and turns a
share into *still windows*: the window's current frame O_t held as both context frames and as
every target, with hold actions (zero, except the gripper axis, which repeats a_t's value,
because a gripper command is an absolute opening: repeating it holds the fingers where they
are). Measured in RoboDesk before this was built: after two zero-motion actions the next frame
differs from the last by 0.01–0.03/255 on average (154 held-grip and 144 zero-grip pause steps of
the presses store), so a still window is what the physics does, not an invented target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlmpc.data.windows import ClipBatch, WindowSet

__all__ = ["BatchMix", "concat", "draw", "rows", "still_windows"]


@dataclass(frozen=True)
class BatchMix:
    """Shares of a training batch.

    Attributes:
        still_fraction: share of windows replaced by still windows (in [0, 1)).
        event_fraction: share drawn from the windows with an event in their targets (in
            [0, 1); needs a set built with events that has some).
        hold_axis: the action axis a still window holds at a_t's value (the gripper), or None
            (every axis zero).
    """

    still_fraction: float = 0.0
    event_fraction: float = 0.0
    hold_axis: int | None = None

    def __post_init__(self) -> None:
        for name in ("still_fraction", "event_fraction"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {value}")
        if self.still_fraction + self.event_fraction >= 1.0:
            raise ValueError(
                "still_fraction + event_fraction must stay below 1 (some windows are drawn "
                f"uniformly), got {self.still_fraction} + {self.event_fraction}"
            )

    @property
    def active(self) -> bool:
        return self.still_fraction > 0 or self.event_fraction > 0


def still_windows(batch: ClipBatch, hold_axis: int | None = None) -> ClipBatch:
    """The still windows of ``batch``'s current frames (see the module docstring).

    Context (O_t, O_t); past and future actions zero but ``hold_axis`` = a_t's value; targets
    O_t, K times; boxes and coverage of O_t repeated; no events.
    """
    cur = batch.context[:, 1]  # (B, H, W, 3)
    k = batch.actions.shape[1]
    hold = np.zeros_like(batch.past_actions[:, 1])  # (B, A)
    if hold_axis is not None:
        hold[:, hold_axis] = batch.past_actions[:, 1, hold_axis]
    boxes = None if batch.boxes is None else np.repeat(batch.boxes[:, :1], k + 1, axis=1)
    coverage = None if batch.coverage is None else np.repeat(batch.coverage[:, :1], k + 1, axis=1)
    events = None if batch.events is None else np.zeros_like(batch.events)
    return ClipBatch(
        context=np.stack((cur, cur), axis=1),
        past_actions=np.repeat(hold[:, None], 2, axis=1),
        actions=np.repeat(hold[:, None], k, axis=1),
        targets=np.repeat(cur[:, None], k, axis=1),
        boxes=boxes,
        coverage=coverage,
        events=events,
    )


def draw(windows: WindowSet, size: int, rng: np.random.Generator, mix: BatchMix) -> ClipBatch:
    """A batch of ``size`` windows: ``round(event_fraction · size)`` event windows, then
    uniform ones, of which the last ``round(still_fraction · size)`` are made still.

    Without an active mix this is ``windows.sample(size, rng)`` (the same draws).

    Raises:
        ValueError: an event share for a set without event windows.
    """
    if not mix.active:
        return windows.sample(size, rng)
    n_event = round(mix.event_fraction * size)
    n_uniform = size - n_event
    n_still = min(round(mix.still_fraction * size), n_uniform)
    index = rng.integers(0, len(windows), size=n_uniform)
    if n_event:
        events = windows.event_windows()
        if events.size == 0:
            raise ValueError(
                "event_fraction > 0 needs windows with events (a world whose spec has `events` "
                "and episodes in which one happens)"
            )
        index = np.concatenate([events[rng.integers(0, events.size, size=n_event)], index])
    batch = windows.gather(index)
    if n_still == 0:
        return batch
    keep = slice(0, size - n_still)
    still = still_windows(rows(batch, slice(size - n_still, size)), mix.hold_axis)
    return concat([rows(batch, keep), still])


def rows(batch: ClipBatch, which: slice) -> ClipBatch:
    """Windows ``which`` of a batch (e.g. one rank's part of the global batch)."""
    if which == slice(0, len(batch)):
        return batch

    def part(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else a[which]

    return ClipBatch(
        batch.context[which],
        batch.past_actions[which],
        batch.actions[which],
        batch.targets[which],
        part(batch.boxes),
        part(batch.coverage),
        part(batch.events),
    )


def concat(batches: list[ClipBatch]) -> ClipBatch:
    """One batch of several (all with or all without each optional field)."""

    def join(name: str) -> np.ndarray | None:
        parts = [getattr(b, name) for b in batches]
        if all(p is None for p in parts):
            return None
        if any(p is None for p in parts):
            raise ValueError(f"concat: {name} is present in some batches only")
        return np.concatenate(parts)

    fields = ("context", "past_actions", "actions", "targets", "boxes", "coverage", "events")
    joined = {name: join(name) for name in fields}
    return ClipBatch(**joined)  # type: ignore[arg-type]
