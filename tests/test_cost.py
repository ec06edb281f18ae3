"""Eqs. 8, 12, 15 against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from vlmpc.config import CostConfig
from vlmpc.cost import (
    HierarchicalCost,
    KnowledgeTerms,
    knowledge_cost,
    minmax_normalise,
    mix_costs,
    pixel_cost,
    squared_pixel_cost,
)
from vlmpc.tracking import TrackResult


def test_pixel_cost_eq8_hand_values() -> None:
    videos = torch.zeros(2, 2, 3, 1, 1)
    videos[0] = 0.5  # both frames: ||(0.5, 0.5, 0.5)|| = sqrt(0.75)
    videos[1, 1] = 1.0  # one frame at distance sqrt(3), one at 0
    goal = np.zeros((1, 1, 3), np.uint8)
    np.testing.assert_allclose(
        pixel_cost(videos, goal).numpy(), [2 * np.sqrt(0.75), np.sqrt(3)], rtol=1e-6
    )
    np.testing.assert_allclose(
        squared_pixel_cost(videos, goal).numpy(), [0.5 * 6 * 0.25, 0.5 * 3], rtol=1e-6
    )


def test_pixel_cost_resizes_a_larger_goal() -> None:
    videos = torch.full((1, 1, 3, 4, 4), 0.2)
    goal = np.full((8, 8, 3), 255, np.uint8)
    np.testing.assert_allclose(pixel_cost(videos, goal).numpy(), [0.8 * np.sqrt(48)], rtol=1e-5)


def test_pooled_pixel_cost_compares_block_means() -> None:
    """pool 2 on a 2×2 frame: the frame's mean against the goal's, so a pattern whose mean is
    the goal's costs nothing pooled and sqrt(3)·0.5·2 at full resolution."""
    videos = torch.zeros(1, 1, 3, 2, 2)
    videos[0, 0, :, 0, 0] = videos[0, 0, :, 1, 1] = 1.0  # a checkerboard of mean 0.5
    goal = np.full((2, 2, 3), 127.5, np.float64).round().astype(np.uint8)  # ≈ 0.5 everywhere
    np.testing.assert_allclose(pixel_cost(videos, goal, pool=2).numpy(), [0.0], atol=5e-3)
    np.testing.assert_allclose(pixel_cost(videos, goal).numpy(), [np.sqrt(12) * 0.5], rtol=1e-2)
    cost = HierarchicalCost(CostConfig(pixel_pool=2))
    np.testing.assert_allclose(cost.pixel(videos, goal), [0.0], atol=5e-3)


@pytest.mark.parametrize("pool", [0, 33, 1.5])
def test_pixel_pool_out_of_range_is_refused(pool: object) -> None:
    with pytest.raises(ValueError, match="pixel_pool must be an integer in"):
        CostConfig(pixel_pool=pool)  # type: ignore[arg-type]


def _tracks(
    centres: list[list[tuple[float, float]]], lost_e: list[bool] | None = None
) -> TrackResult:
    """One sample; centres[t][k] in pixels of a 30×40 frame (diagonal 50); 2×2 boxes."""
    c = np.array(centres, dtype=np.float64)[None]  # (1, T, K, 2)
    boxes = np.concatenate([c - 1, c + 1], axis=-1)
    lost = np.zeros(c.shape[:3], dtype=bool)
    if lost_e is not None:
        lost[0, :, 0] = lost_e
    return TrackResult(boxes, np.ones(c.shape[:3]), lost, (30, 40))


def test_knowledge_cost_eq12_hand_values() -> None:
    cfg = CostConfig(repulsion_radius=0.15, repulsion_weight=1.0, lost_penalty=0.1)
    # step 1: e (0, 0), s (40, 30): ||e − s|| = 50 px = 1.0 diag; I at 5 px = 0.1 diag
    #   -> repulsion 0.15 − 0.1 = 0.05. Step 2: e on s (0), I far (0 repulsion), e lost (+0.1).
    tr = _tracks([[(0, 0), (40, 30), (3, 4)], [(40, 30), (40, 30), (0, 0)]], lost_e=[False, True])
    terms = knowledge_cost(tr, cfg)
    np.testing.assert_allclose(terms.attraction, [1.0])
    np.testing.assert_allclose(terms.repulsion, [0.05])
    np.testing.assert_allclose(terms.lost, [0.1])
    np.testing.assert_allclose(terms.total, [1.15])


def test_attraction_vertical_weight_shrinks_the_image_vertical_gap() -> None:
    # e (0, 0), s (40, 30): gap (0.8, 0.6) diag; with the vertical part halved, (0.8, 0.3)
    tr = _tracks([[(0, 0), (40, 30)]])
    half = knowledge_cost(tr, CostConfig(attraction_vertical_weight=0.5))
    np.testing.assert_allclose(half.attraction, [np.hypot(0.8, 0.3)])
    np.testing.assert_allclose(
        knowledge_cost(tr, CostConfig(attraction_vertical_weight=0.0)).attraction, [0.8]
    )
    np.testing.assert_allclose(knowledge_cost(tr, CostConfig()).attraction, [1.0])  # default
    with pytest.raises(ValueError, match="attraction_vertical_weight"):
        CostConfig(attraction_vertical_weight=1.5)


def test_nearest_interference_object_repels_and_repulsion_is_bounded() -> None:
    cfg = CostConfig(repulsion_radius=0.2, repulsion_weight=2.0)
    near = [(0, 0), (40, 30), (3, 4)]  # interference at 0.1 diag
    one = knowledge_cost(_tracks([near]), cfg)
    more = knowledge_cost(_tracks([[*near, (40, 0), (0, 30)]]), cfg)  # far ones change nothing
    np.testing.assert_allclose(one.repulsion, [2.0 * (0.2 - 0.1)])
    np.testing.assert_allclose(more.repulsion, one.repulsion)
    on_top = knowledge_cost(_tracks([[(0, 0), (40, 30), (0, 0), (0, 0)]] * 3), cfg)
    assert on_top.repulsion[0] == pytest.approx(3 * 2.0 * 0.2)  # the bound w_I·ρ per step
    none = knowledge_cost(_tracks([[(0, 0), (40, 30)]]), cfg)
    assert none.repulsion[0] == 0.0


def test_minmax_normalise_and_mix_eq15() -> None:
    valid = np.array([True, True, True, False])
    np.testing.assert_allclose(
        minmax_normalise(np.array([1.0, 3.0, 5.0, 99.0]), valid)[:3], [0, 0.5, 1]
    )
    assert np.isnan(minmax_normalise(np.array([1.0, 3.0, 5.0, 99.0]), valid)[3])
    np.testing.assert_array_equal(minmax_normalise(np.full(3, 7.0), np.ones(3, bool)), [0, 0, 0])
    pix, kno = np.array([0.0, 10.0, 5.0, 1.0]), np.array([4.0, 0.0, 2.0, 1.0])
    total = mix_costs(pix, kno, 0.5, valid)
    np.testing.assert_allclose(
        total[:3], [0.5 * 0 + 0.5 * 1, 0.5 * 1 + 0.5 * 0, 0.5 * 0.5 + 0.5 * 0.5]
    )
    assert total[3] == np.inf
    np.testing.assert_allclose(mix_costs(pix, None, 1.0, valid)[:3], [0, 1, 0.5])
    np.testing.assert_allclose(mix_costs(None, kno, 0.0, valid)[:3], [1, 0, 0.5])
    with pytest.raises(ValueError, match="knowledge cost is needed"):
        mix_costs(pix, None, 0.5, valid)


def test_normalisation_makes_the_mix_scale_free() -> None:
    valid = np.ones(3, bool)
    pix, kno = np.array([100.0, 300.0, 200.0]), np.array([0.3, 0.1, 0.2])
    np.testing.assert_allclose(
        mix_costs(pix, kno, 0.5, valid), mix_costs(pix / 1e4, kno * 1e3, 0.5, valid)
    )


def test_combine_discards_non_finite_costs_and_reports_terms() -> None:
    cost = HierarchicalCost()
    terms = KnowledgeTerms(np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.1, 0.0]), np.zeros(3))
    out = cost.combine(np.array([1.0, np.nan, 2.0]), terms, 0.5, np.ones(3, bool))
    assert out.valid.tolist() == [True, False, True] and out.total[1] == np.inf
    np.testing.assert_allclose(out.knowledge, [1.0, 2.1, 3.0])
    only_pixel = cost.combine(np.array([1.0, 2.0, 3.0]), None, 1.0, np.ones(3, bool))
    assert np.isnan(only_pixel.knowledge).all() and np.isnan(only_pixel.repulsion).all()


def test_guide_prior_is_added_only_with_a_positive_weight_and_a_used_cost() -> None:
    valid = np.array([True, True, True, False])
    pixel = np.array([1.0, 2.0, 3.0, np.nan])
    guide = np.array([4.0, 0.0, 2.0, 1.0])
    off = HierarchicalCost().combine(pixel, None, 1.0, valid, guide)
    assert off.guide is None
    np.testing.assert_allclose(off.total[:3], [0.0, 0.5, 1.0])
    on = HierarchicalCost(CostConfig(guide_weight=2.0)).combine(pixel, None, 1.0, valid, guide)
    np.testing.assert_allclose(on.total[:3], [0.0 + 2.0, 0.5 + 0.0, 1.0 + 1.0])
    assert on.total[3] == np.inf and on.guide is guide
    nothing = HierarchicalCost(CostConfig(guide_weight=2.0)).combine(None, None, 0.5, valid, guide)
    assert nothing.guide is None
