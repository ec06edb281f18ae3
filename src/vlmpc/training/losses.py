"""DMVFN-Act training losses: Laplacian-pyramid L1 on every block, plus a motion-weighted term.

Total for one predicted step (K blocks, block k's merged output P_k, target G, current O_t)::

    L = Σ_k decay^(K-1-k) · LapL1(P_k, G)                  DMVFN's loss (0.8^(8-k) for 9 blocks)
      + final_weight · LapL1(P_final, G)                   only with the RGB head (P_final ≠ P_K)
      + motion_weight · L1 on P_final weighted to pixels where G differs from O_t
      + effector_weight · L1 on P_final averaged inside the end-effector box of O_t ∪ O_{t+1}
      + event_weight · L1 on P_final averaged over the pixels where an event shows in G

The motion term exists because most pixels of a robot scene are static: plain L1 is dominated by
the background, so the arm, the only thing the actions move, gets little gradient. It counts every
changed pixel, and in RoboDesk's renders the arm's shadows change ≈ 2/3 of the frame between two
steps; the effector term puts the weight where the hand is (boxes from `vlmpc.data.effector`).
The event term does the same for what no motion explains: a light ring that turns on is ≈ 40 of
4,096 pixels in one step of ten, invisible in a mean over the frame (`vlmpc.training.batches`).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from vlmpc.prediction.dmvfn_act import DMVFNOutput, block_loss_weights
from vlmpc.prediction.metrics import box_masks

__all__ = [
    "LossConfig",
    "box_l1",
    "box_masks",
    "laplacian_l1",
    "masked_l1",
    "motion_weighted_l1",
    "prediction_loss",
]

_KERNEL_1D = torch.tensor([1.0, 4.0, 6.0, 4.0, 1.0]) / 16.0


@dataclass(frozen=True)
class LossConfig:
    """Weights of the loss terms.

    Attributes:
        levels: Laplacian pyramid levels (DMVFN: 5).
        block_decay: per-block weight decay^(K-1-k) (DMVFN: 0.8).
        final_weight: weight of the RGB head's output (ignored without the head).
        motion_weight: weight of the motion-weighted L1 term (0 disables it).
        motion_scale: pixel change (in [0, 1]) at which a pixel counts as fully moving.
        effector_weight: weight of the L1 term inside the end-effector box (0 disables it;
            > 0 needs boxes with every batch).
        event_weight: weight of the L1 term on the event pixels of the target (0 disables it;
            > 0 needs event masks with every batch).
    """

    levels: int = 5
    block_decay: float = 0.8
    final_weight: float = 1.0
    motion_weight: float = 1.0
    motion_scale: float = 0.05
    effector_weight: float = 0.0
    event_weight: float = 0.0

    def __post_init__(self) -> None:
        if not 1 <= self.levels <= 8:
            raise ValueError(f"levels must be in [1, 8], got {self.levels}")
        if not 0.0 < self.block_decay <= 1.0:
            raise ValueError(f"block_decay must be in (0, 1], got {self.block_decay}")
        weights = (self.final_weight, self.motion_weight, self.effector_weight, self.event_weight)
        if min(weights) < 0:
            raise ValueError(
                "final_weight, motion_weight, effector_weight and event_weight must be >= 0"
            )
        if not 0.0 < self.motion_scale <= 1.0:
            raise ValueError(f"motion_scale must be in (0, 1], got {self.motion_scale}")


def _blur(x: torch.Tensor) -> torch.Tensor:
    k1 = _KERNEL_1D.to(device=x.device, dtype=x.dtype)
    kernel = (k1[:, None] * k1[None, :]).expand(x.shape[1], 1, 5, 5)
    return F.conv2d(F.pad(x, (2, 2, 2, 2), mode="replicate"), kernel, groups=x.shape[1])


def laplacian_l1(pred: torch.Tensor, target: torch.Tensor, levels: int = 5) -> torch.Tensor:
    """Σ over pyramid levels of mean |Lap(pred) − Lap(target)|; (B, C, H, W) inputs, scalar out.

    Computed on the difference (the pyramid is linear), one pyramid instead of two.
    """
    diff = pred - target
    total = diff.new_zeros(())
    for _ in range(levels - 1):
        if min(diff.shape[-2:]) < 2:
            break
        low = _blur(diff)
        down = low[:, :, ::2, ::2]
        up = F.interpolate(down, size=diff.shape[-2:], mode="bilinear", align_corners=False)
        total = total + (diff - up).abs().mean()
        diff = down
    return total + diff.abs().mean()


def motion_weighted_l1(
    pred: torch.Tensor, target: torch.Tensor, current: torch.Tensor, scale: float = 0.05
) -> torch.Tensor:
    """L1 averaged over pixels weighted by how much the true frame changed from O_t."""
    change = (target - current).abs().amax(dim=1, keepdim=True)  # (B, 1, H, W)
    weight = (change / scale).clamp(0.0, 1.0)
    err = (pred - target).abs().mean(dim=1, keepdim=True)
    return (err * weight).sum() / weight.sum().clamp_min(1.0)


def masked_l1(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """L1 averaged over the masked pixels of the batch (0 when none); (B, 3, H, W) images,
    (B, H, W) mask."""
    weight = mask[:, None].to(pred.dtype)
    err = (pred - target).abs().mean(dim=1, keepdim=True)
    return (err * weight).sum() / weight.sum().clamp_min(1.0)


def box_l1(pred: torch.Tensor, target: torch.Tensor, boxes: torch.Tensor) -> torch.Tensor:
    """L1 averaged over the pixels inside each sample's box; (B, 3, H, W) images, (B, 4) boxes."""
    return masked_l1(pred, target, box_masks(boxes, pred.shape[-2], pred.shape[-1]))


def prediction_loss(
    output: DMVFNOutput,
    target: torch.Tensor,
    current: torch.Tensor,
    cfg: LossConfig,
    effector_box: torch.Tensor | None = None,
    events: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict[str, float]]:
    """The loss of one predicted step and its terms (floats, for logging).

    Args:
        output: the network output, with ``blocks`` populated.
        target: O_{t+1}, (B, 3, H, W).
        current: O_t, (B, 3, H, W).
        cfg: weights.
        effector_box: (B, 4) end-effector box of O_t ∪ O_{t+1}; needed when
            ``cfg.effector_weight > 0``.
        events: (B, H, W) bool event pixels of the target; needed when ``cfg.event_weight > 0``.
    """
    if not output.blocks:
        raise ValueError("prediction_loss needs every block's output (call with return_blocks)")
    weights = block_loss_weights(len(output.blocks), cfg.block_decay)
    block_term = sum(
        (
            w * laplacian_l1(p, target, cfg.levels)
            for w, p in zip(weights, output.blocks, strict=True)
        ),
        target.new_zeros(()),
    )
    total = block_term
    terms = {"lap_blocks": float(block_term.detach())}
    if output.final is not output.blocks[-1] and cfg.final_weight > 0:
        final_term = laplacian_l1(output.final, target, cfg.levels)
        total = total + cfg.final_weight * final_term
        terms["lap_final"] = float(final_term.detach())
    if cfg.motion_weight > 0:
        motion = motion_weighted_l1(output.final, target, current, cfg.motion_scale)
        total = total + cfg.motion_weight * motion
        terms["motion_l1"] = float(motion.detach())
    # the terms averaged over a region of the frame: (name, weight, region, what it needs, term)
    regional = (
        ("effector", cfg.effector_weight, effector_box, "an effector_box", box_l1),
        ("event", cfg.event_weight, events, "event masks", masked_l1),
    )
    for name, weight, region, needs, term in regional:
        if weight <= 0:
            continue
        if region is None:
            raise ValueError(f"{name}_weight > 0 needs {needs} for every sample")
        value = term(output.final, target, region)
        total = total + weight * value
        terms[f"{name}_l1"] = float(value.detach())
    return total, terms
