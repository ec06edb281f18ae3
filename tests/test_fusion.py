"""Box fusion across steps: less jitter than the replies, no lag on a moving box, misses and
far replies carried for a while, the paper's rule at α = 1, a break in the frames starts afresh."""

from __future__ import annotations

import numpy as np
import pytest

from vlmpc.config import FusionConfig, PlannerConfig, TrackerConfig, apply_overrides
from vlmpc.fusion import BoxFusion
from vlmpc.tracking import NCCTracker
from vlmpc.types import Box
from vlmpc.vlm.base import Localization

SIZE = 64
SIDE = 8  # the boxes' side, pixels


def _frame(hand: tuple[float, float], rng_seed: int = 0) -> np.ndarray:
    """A textured desk with a static textured block at (40, 40) and a bright hand at ``hand``."""
    rng = np.random.default_rng(rng_seed)
    image = rng.integers(60, 120, (SIZE, SIZE, 3)).astype(np.uint8)
    block = np.random.default_rng(1).integers(0, 255, (SIDE, SIDE, 3)).astype(np.uint8)
    image[36:44, 36:44] = block
    x, y = (round(v) for v in hand)
    image[y - 4 : y + 4, x - 4 : x + 4] = (250, 250, 40)
    image[y - 1 : y + 1, x - 4 : x + 4] = (20, 20, 200)
    return image


def _box(center: tuple[float, float]) -> Box:
    cx, cy = center
    return Box(cx - SIDE / 2, cy - SIDE / 2, cx + SIDE / 2, cy + SIDE / 2)


def _reply(hand: Box | None, block: Box | None, fixed: bool = False) -> Localization:
    return Localization(end_effector=hand, subgoal=block, subgoal_name="block", subgoal_fixed=fixed)


def _fusion(alpha: float, **kw: object) -> BoxFusion:
    # the hand moves 1 px right per unit of the first action axis
    tracker = NCCTracker(TrackerConfig(action_jacobian=((1.0, 0.0), (0.0, 0.0))))
    return BoxFusion(FusionConfig(reply_weight=alpha, **kw), tracker)  # type: ignore[arg-type]


def _error(box: Box | None, center: tuple[float, float]) -> float:
    assert box is not None
    return float(np.hypot(*np.subtract(box.center, center)))


def test_the_paper_rule_at_alpha_one_returns_the_reply() -> None:
    fusion = _fusion(1.0)
    image = _frame((20, 20))
    reply = _reply(_box((21.3, 19.0)), _box((40, 40)))
    for _ in range(3):
        out, notes = fusion.fuse(reply, image, image, np.zeros(2))
        assert out is reply and notes == []


def test_fusion_shrinks_the_jitter_of_a_still_object() -> None:
    fusion, rng = _fusion(0.3), np.random.default_rng(5)
    image = _frame((20, 20))
    prev = image
    raw, fused = [], []
    for _ in range(40):
        jitter = rng.normal(0.0, 0.2 * SIDE, 2)
        block = _box((40 + jitter[0], 40 + jitter[1]))
        out, _ = fusion.fuse(_reply(_box((20, 20)), block), image, prev, np.zeros(2))
        prev = image
        raw.append(_error(block, (40, 40)))
        fused.append(_error(out.subgoal, (40, 40)))
    # from step 10 on the memory is warm: α = 0.3 leaves about (α / (2 − α))^½ ≈ 0.42 of it
    assert np.mean(fused[10:]) < 0.6 * np.mean(raw[10:])


def test_a_moving_hand_is_carried_by_the_action_without_lag() -> None:
    fusion = _fusion(0.3)
    prev = _frame((14, 20))
    fusion.fuse(_reply(_box((14, 20)), _box((40, 40))), prev, prev, np.zeros(2))
    for step in range(1, 11):
        x = 14 + 2 * step  # 2 px a step: the action's first axis is 2
        image = _frame((x, 20))
        out, _ = fusion.fuse(_reply(_box((x, 20)), _box((40, 40))), image, prev, np.array([2.0, 0]))
        prev = image
        assert _error(out.end_effector, (x, 20)) < 0.75
    # without fusion's carrying (a plain average with the last box) the lag would be 2·0.7/0.3 px


def test_a_missed_entity_is_carried_for_max_age_steps_then_dropped() -> None:
    fusion = _fusion(0.5, max_age=2)
    image = _frame((20, 20))
    fusion.fuse(_reply(_box((20, 20)), _box((40, 40))), image, image, np.zeros(2))
    for _ in range(2):
        out, notes = fusion.fuse(_reply(_box((20, 20)), None), image, image, np.zeros(2))
        assert _error(out.subgoal, (40, 40)) < 0.5
        assert any("block missing from the reply" in n for n in notes)
    out, _ = fusion.fuse(_reply(_box((20, 20)), None), image, image, np.zeros(2))
    assert out.subgoal is None


def test_a_far_reply_is_held_off_until_it_insists() -> None:
    fusion = _fusion(0.5, max_age=2, gate=1.0)
    image = _frame((20, 20))
    fusion.fuse(_reply(_box((20, 20)), _box((40, 40))), image, image, np.zeros(2))
    look_alike = _box((12, 50))  # 3.5 box sizes away: another object
    for _ in range(2):
        out, notes = fusion.fuse(_reply(_box((20, 20)), look_alike), image, image, np.zeros(2))
        assert _error(out.subgoal, (40, 40)) < 0.5
        assert any("far from its carried box" in n for n in notes)
    out, _ = fusion.fuse(_reply(_box((20, 20)), look_alike), image, image, np.zeros(2))
    assert out.subgoal == look_alike


def test_a_break_in_the_frames_starts_afresh() -> None:
    fusion = _fusion(0.3)
    image = _frame((20, 20))
    fusion.fuse(_reply(_box((20, 20)), _box((40, 40))), image, image, np.zeros(2))
    other = _frame((20, 20), rng_seed=9)  # not the frame the memory was measured on
    reply = _reply(_box((23, 20)), _box((42, 40)))
    out, _ = fusion.fuse(reply, other, other, np.zeros(2))
    assert out.end_effector == reply.end_effector and out.subgoal == reply.subgoal


def test_a_place_is_not_fused() -> None:
    fusion = _fusion(0.3)
    image = _frame((20, 20))
    fusion.fuse(_reply(_box((20, 20)), _box((40, 40)), fixed=True), image, image, np.zeros(2))
    place = _box((30, 30))
    out, _ = fusion.fuse(_reply(_box((20, 20)), place, fixed=True), image, image, np.zeros(2))
    assert out.subgoal == place


def test_a_missed_interference_keeps_its_role_and_a_former_subgoal_does_not_become_one() -> None:
    fusion = _fusion(0.5)
    image = _frame((20, 20))
    first = Localization(
        end_effector=_box((20, 20)),
        subgoal=_box((40, 40)),
        subgoal_name="block",
        interference=(_box((10, 50)),),
        interference_names=("lamp",),
    )
    fusion.fuse(first, image, image, np.zeros(2))
    nxt = Localization(end_effector=_box((20, 20)), subgoal=_box((50, 12)), subgoal_name="bowl")
    out, _ = fusion.fuse(nxt, image, image, np.zeros(2))
    assert out.interference_names == ("lamp",)
    assert out.subgoal is not None and _error(out.subgoal, (50, 12)) < 1e-9


@pytest.mark.parametrize(
    ("field", "value"),
    [("reply_weight", 0.0), ("reply_weight", 1.5), ("gate", 0.0), ("max_age", -1)],
)
def test_bad_fusion_settings_name_the_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=f"FusionConfig.{field}"):
        FusionConfig(**{field: value})  # type: ignore[arg-type]


def test_fusion_is_a_dotted_planner_override() -> None:
    config = apply_overrides(PlannerConfig(), {"fusion.reply_weight": "0.4"})
    assert config.fusion.reply_weight == 0.4
