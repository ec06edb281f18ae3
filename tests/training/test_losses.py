import pytest
import torch

from vlmpc.prediction.dmvfn_act import DMVFNOutput
from vlmpc.prediction.metrics import box_masks
from vlmpc.training.losses import (
    LossConfig,
    box_l1,
    laplacian_l1,
    masked_l1,
    motion_weighted_l1,
    prediction_loss,
)
from vlmpc.training.schedule import WarmupCosine


def test_laplacian_l1_zero_iff_equal_and_grows_with_error() -> None:
    gen = torch.Generator().manual_seed(0)
    a = torch.rand(2, 3, 32, 32, generator=gen)
    assert float(laplacian_l1(a, a)) == 0.0
    small = laplacian_l1(a + 0.01 * torch.randn(a.shape, generator=gen), a)
    large = laplacian_l1(a + 0.1 * torch.randn(a.shape, generator=gen), a)
    assert 0 < float(small) < float(large)


def test_motion_weighted_l1_ignores_static_pixels() -> None:
    cur = torch.zeros(1, 3, 8, 8)
    target = cur.clone()
    target[..., 2:4, 2:4] = 1.0  # the only moving pixels
    pred = cur.clone()
    pred[..., 6:, 6:] = 0.5  # error only on static pixels
    assert float(motion_weighted_l1(pred, target, cur)) == pytest.approx(1.0)
    assert float(motion_weighted_l1(target, target, cur)) == 0.0


def test_schedule_warmup_then_cosine() -> None:
    sched = WarmupCosine(peak=1e-3, floor=1e-5, warmup_steps=10)
    assert sched(0, 0.0) == pytest.approx(1e-5)
    assert sched(10, 0.0) == pytest.approx(1e-3)
    assert sched(10, 0.5) == pytest.approx((1e-3 + 1e-5) / 2)
    assert sched(100, 1.0) == pytest.approx(1e-5)
    assert sched(5, 0.0) < sched(10, 0.0)
    with pytest.raises(ValueError, match="floor"):
        WarmupCosine(peak=1e-3, floor=1e-2)


def test_loss_config_validation() -> None:
    with pytest.raises(ValueError, match="levels"):
        LossConfig(levels=0)


def test_box_l1_counts_only_pixels_inside_each_box() -> None:
    target = torch.zeros(2, 3, 8, 8)
    pred = target.clone()
    pred[0, :, 1:3, 1:3] = 0.6  # inside sample 0's box
    pred[1, :, 6:, 6:] = 1.0  # outside sample 1's box
    boxes = torch.tensor([[1.0, 1.0, 3.0, 5.0], [0.0, 0.0, 4.0, 4.0]])
    assert box_masks(boxes, 8, 8).sum(dim=(1, 2)).tolist() == [8, 16]
    # 4 wrong pixels of 0.6 among the 8 + 16 selected ones
    assert float(box_l1(pred, target, boxes)) == pytest.approx(0.6 * 4 / 24)
    nan = torch.full((2, 4), float("nan"))
    assert float(box_l1(pred, target, nan)) == 0.0  # no box: nothing selected


def test_effector_term_needs_boxes() -> None:
    out = DMVFNOutput(torch.zeros(1, 3, 8, 8), [torch.zeros(1, 3, 8, 8)], None)
    cfg = LossConfig(effector_weight=2.0)
    target = torch.ones(1, 3, 8, 8)
    with pytest.raises(ValueError, match="effector_box"):
        prediction_loss(out, target, target, cfg)
    box = torch.tensor([[0.0, 0.0, 2.0, 2.0]])
    total, terms = prediction_loss(out, target, target, cfg, box)
    assert terms["effector_l1"] == pytest.approx(1.0)
    base, _ = prediction_loss(out, target, target, LossConfig())
    assert float(total) == pytest.approx(float(base) + 2.0)


def test_event_term_averages_over_the_event_pixels_only() -> None:
    pred = torch.zeros(2, 3, 8, 8)
    target = torch.zeros(2, 3, 8, 8)
    target[0, :, 1, 1] = 0.5  # wrong where the event is
    target[1, :, 5:, 5:] = 1.0  # wrong elsewhere, outside any event
    events = torch.zeros(2, 8, 8, dtype=torch.bool)
    events[0, 1, 1] = events[0, 2, 2] = True
    assert float(masked_l1(pred, target, events)) == pytest.approx(0.25)  # (0.5 + 0) / 2 pixels
    assert float(masked_l1(pred, target, torch.zeros_like(events))) == 0.0
    out = DMVFNOutput(pred, [pred], None)
    cfg = LossConfig(event_weight=4.0)
    with pytest.raises(ValueError, match="event masks"):
        prediction_loss(out, target, target, cfg)
    total, terms = prediction_loss(out, target, target, cfg, events=events)
    base, _ = prediction_loss(out, target, target, LossConfig())
    assert terms["event_l1"] == pytest.approx(0.25)
    assert float(total) == pytest.approx(float(base) + 1.0)
    with pytest.raises(ValueError, match="event_weight must be >= 0"):
        LossConfig(event_weight=-1.0)
