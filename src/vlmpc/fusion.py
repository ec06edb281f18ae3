"""Temporal fusion of φ_C's boxes across control steps (ours; the paper takes each reply as is).

A VLM asked for boxes at every step answers each frame afresh: its boxes jitter from step to
step, it misses an object on one frame and finds it on the next, now and then it boxes a
look-alike. The knowledge cost (eq. 12) and the goal-box term measure the tracked effector
against those boxes, so a box that jumps by a fifth of its size moves every candidate's cost the
same way and turns the choice with it. `BoxFusion` keeps what the planner saw: each entity's
fused box of the last step is carried onto the new frame by the planner's own tracker (from
O_{t-1} to O_t, with the executed action a_t as the end effector's motion prior, the same step
as eq. 11 over one real frame), and blended with the new reply:

    b_t = α·b̂_t + (1 − α)·track(b_{t-1}: O_{t-1} → O_t)

α (``FusionConfig.reply_weight``) is the reply's share; α = 1 is the paper's rule. A reply whose
centre lies more than ``gate`` box sizes from the carried box is taken for a wrong object and
the carried box is kept instead, until the reply insists for ``max_age`` steps in a row; an
entity the reply misses keeps its carried box for up to ``max_age`` steps. A place (a fixed
sub-goal) is not fused: nothing about it is measured.

The memory is the planner's only state besides μ_sub. It is used only when ``prev_image`` is
the very frame it was measured on, so a new episode (or any break in the frames) starts afresh.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import torch

from vlmpc.config import FusionConfig
from vlmpc.tracking import Tracker, localization_names
from vlmpc.types import Box, Localization

__all__ = ["BoxFusion", "FusionConfig"]

ROLES = ("effector", "subgoal")  # of the first two names; the rest are "interference"


@dataclass
class _Carried:
    """An entity's fused box, its role in the last reply ("effector", "subgoal",
    "interference") and how many steps in a row the reply has not confirmed it."""

    box: Box
    role: str
    unconfirmed: int = 0


@dataclass
class _Memory:
    image: np.ndarray  # the frame the boxes were measured on
    boxes: dict[str, _Carried] = field(default_factory=dict)


class BoxFusion:
    """Fuses each step's φ_C reply with the boxes carried from the last step (module doc).

    Args:
        config: α, the gate and the age limit.
        tracker: carries the boxes from O_{t-1} to O_t (the planner's tracker).
    """

    def __init__(self, config: FusionConfig, tracker: Tracker) -> None:
        self.config = config
        self.tracker = tracker
        self._memory: _Memory | None = None

    @property
    def active(self) -> bool:
        return self.config.reply_weight < 1.0

    def fuse(
        self,
        loc: Localization,
        image: np.ndarray,
        prev_image: np.ndarray,
        last_action: np.ndarray,
    ) -> tuple[Localization, list[str]]:
        """φ_C's reply on O_t (``image``, uint8 (H, W, 3)) fused with the carried boxes.

        Args:
            loc: φ_C's reply on ``image``.
            prev_image: O_{t-1}, uint8 (H, W, 3).
            last_action: a_t (A,), the action executed between them.

        Returns:
            the fused reply (the same entities in the same roles, a missed one carried) and
            notes on where the carried box was kept instead of the reply's.
        """
        if not self.active:
            return loc, []
        memory = self._memory
        if memory is not None and not _same_frame(memory.image, prev_image):
            memory = None
        carried = self._carry(memory, image, last_action) if memory is not None else {}
        roles = _roles(loc)
        subgoal = localization_names(loc)[1]
        for name, old in memory.boxes.items() if memory is not None else ():
            # a missed entity keeps its role, unless the reply gave that role to another one
            if name not in roles and old.role == "interference" and name != subgoal:
                roles[name] = (None, old.role)
        fused: dict[str, _Carried] = {}
        notes: list[str] = []
        for name, (now, role) in roles.items():
            before = carried.get(name)
            waited = memory.boxes[name].unconfirmed + 1 if before is not None and memory else 0
            if role == "subgoal" and loc.subgoal_fixed:
                before = None  # a place: nothing measured to fuse
            if before is None:
                if now is not None:
                    fused[name] = _Carried(now, role)
            elif now is None:
                if waited <= self.config.max_age:
                    fused[name] = _Carried(before, role, waited)
                    notes.append(f"box fusion: {name} missing from the reply, carried")
            elif _far(now, before, self.config.gate):
                if waited <= self.config.max_age:
                    fused[name] = _Carried(before, role, waited)
                    notes.append(f"box fusion: {name} far from its carried box, carried")
                else:
                    fused[name] = _Carried(now, role)  # the reply insisted: a new track
            else:
                a = self.config.reply_weight
                blend = a * now.as_array() + (1.0 - a) * before.as_array()
                fused[name] = _Carried(Box.from_array(blend), role)
        self._memory = _Memory(np.array(image, copy=True), fused)
        return _with_boxes(loc, fused), notes

    def _carry(self, memory: _Memory, image: np.ndarray, last_action: np.ndarray) -> dict[str, Box]:
        """The carried boxes tracked from ``memory.image`` onto ``image``."""
        names = sorted(memory.boxes, key=lambda n: memory.boxes[n].role != "effector")
        if not names:
            return {}
        frame = torch.from_numpy(np.array(image, copy=True)).permute(2, 0, 1).float() / 255.0
        actions: np.ndarray | None = np.asarray(last_action, dtype=np.float64).reshape(1, 1, -1)
        if memory.boxes[names[0]].role != "effector":
            actions = None  # the action prior moves the tracker's first box: the effector's
        boxes = [memory.boxes[n].box for n in names]
        result = self.tracker.track(memory.image, boxes, frame[None, None], actions)
        return {n: Box.from_array(result.boxes[0, 0, k]) for k, n in enumerate(names)}


def _same_frame(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a, b))


def _far(now: Box, before: Box, gate: float) -> bool:
    size = max(before.width, before.height, 1.0)
    return float(np.hypot(*np.subtract(now.center, before.center))) > gate * size


def _roles(loc: Localization) -> dict[str, tuple[Box | None, str]]:
    """Each entity the reply names: its box (None when missed) and its role."""
    boxes = (loc.end_effector, loc.subgoal, *loc.interference)
    out: dict[str, tuple[Box | None, str]] = {}
    for k, (name, box) in enumerate(zip(localization_names(loc), boxes, strict=True)):
        out.setdefault(name, (box, ROLES[k] if k < len(ROLES) else "interference"))
    return out


def _with_boxes(loc: Localization, fused: dict[str, _Carried]) -> Localization:
    """``loc`` with the fused boxes: the reply's entities in its order, then carried ones."""
    effector, subgoal = localization_names(loc)[:2]
    others = [(n, c.box) for n, c in fused.items() if c.role == "interference"]
    return replace(
        loc,
        end_effector=fused[effector].box if effector in fused else None,
        subgoal=fused[subgoal].box if subgoal in fused else None,
        interference=tuple(b for _, b in others),
        interference_names=tuple(n for n, _ in others),
    )
