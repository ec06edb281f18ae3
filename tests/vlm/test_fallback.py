"""The failure policy of FallbackVLM, with stub backends."""

from __future__ import annotations

from typing import Any

import pytest
from vlm_helpers import ROBODESK_SPACE, goal_task, lang_task, make_obs

from vlmpc.types import GOAL_STEP, ActionSpace, Box, Observation, Task
from vlmpc.vlm import (
    CostWeight,
    DirectionProposal,
    FallbackVLM,
    Localization,
    ReplayMiss,
    VLMInvalidReply,
    VLMTimeout,
)
from vlmpc.vlm.cache import CallLog

GOOD = DirectionProposal(signs={"dx": 1, "dy": 0, "dz": -1, "wrist": 0}, gripper=1, target="b")
BOXES = Localization(end_effector=Box(0, 0, 4, 4), subgoal=Box(8, 8, 12, 12))


class Scripted:
    """Returns or raises the next scripted item for each question."""

    def __init__(self, *items: object):
        self.items = list(items)

    def _next(self) -> Any:
        item = self.items.pop(0)
        if isinstance(item, BaseException):
            raise item
        return item

    def propose_direction(
        self, obs: Observation, task: Task, space: ActionSpace
    ) -> DirectionProposal:
        return self._next()

    def localize(self, obs: Observation, task: Task) -> Localization:
        return self._next()

    def choose_weight(self, obs: Observation, task: Task) -> CostWeight:
        return self._next()


def test_direction_previous_then_zero_mean(tmp_path) -> None:
    log = CallLog(tmp_path / "log.jsonl")
    vlm = FallbackVLM(
        Scripted(GOOD, VLMTimeout("t"), VLMInvalidReply("i"), RuntimeError("boom")),
        log=log,
        max_stale=2,
    )
    assert vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE) == GOOD
    first = vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert first.signs == GOOD.signs and first.fallback == "previous direction (timeout)"
    second = vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert second.fallback == "previous direction (invalid)"
    third = vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert third.fallback == "zero mean (RuntimeError)" and set(third.signs.values()) == {0}
    assert third.gripper is None
    assert vlm.stats.fallbacks == 3 and vlm.stats.calls == 4
    assert dict(vlm.counts) == {
        "direction:timeout": 1,
        "direction:invalid": 1,
        "direction:RuntimeError": 1,
    }
    assert [r["fallback"] for r in log.read()] == [first.fallback, second.fallback, third.fallback]


def test_wrong_axes_fall_back() -> None:
    bad = DirectionProposal(signs={"dx": 1})
    reply = FallbackVLM(Scripted(bad)).propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert reply.fallback == "zero mean (error)" and set(reply.signs) == {"dx", "dy", "dz", "wrist"}


def test_localize_keeps_last_known_boxes_and_resets_at_step_zero() -> None:
    vlm = FallbackVLM(Scripted(BOXES, VLMTimeout("t"), VLMTimeout("t")))
    assert vlm.localize(make_obs(step=3), lang_task()) == BOXES
    kept = vlm.localize(make_obs(step=4), lang_task())
    assert kept.subgoal == BOXES.subgoal and kept.fallback == "last known boxes (timeout)"
    fresh = vlm.localize(make_obs(step=0), lang_task())  # new episode: nothing is known
    assert fresh.end_effector is None and fresh.fallback == "no boxes (timeout)"


def test_the_goal_images_boxes_are_not_the_last_known_boxes_of_the_stream() -> None:
    goal_boxes = Localization(end_effector=Box(20, 20, 24, 24), subgoal=None)
    vlm = FallbackVLM(Scripted(BOXES, goal_boxes, VLMTimeout("t"), VLMTimeout("t")))
    goal = make_obs(step=GOAL_STEP)
    assert vlm.localize(make_obs(step=3), lang_task()) == BOXES
    assert vlm.localize(goal, lang_task()) == goal_boxes
    kept = vlm.localize(make_obs(step=4), lang_task())  # O_t's last boxes, not the goal's
    assert kept.end_effector == BOXES.end_effector and kept.fallback is not None
    failed = vlm.localize(goal, lang_task())  # no stale stream boxes for the goal image
    assert failed.end_effector is None and failed.fallback == "no boxes (timeout)"


def test_weight_fallback_depends_on_the_goal_image() -> None:
    vlm = FallbackVLM(Scripted(VLMTimeout("t"), VLMTimeout("t")))
    assert vlm.choose_weight(make_obs(), goal_task()).w_pixel == 1.0
    assert vlm.choose_weight(make_obs(), lang_task()).w_pixel == 0.0


def test_replay_miss_is_not_swallowed() -> None:
    with pytest.raises(ReplayMiss):
        FallbackVLM(Scripted(ReplayMiss("x"))).localize(make_obs(), lang_task())


def test_max_stale_is_validated() -> None:
    with pytest.raises(ValueError, match="max_stale"):
        FallbackVLM(Scripted(), max_stale=-1)
