"""The hierarchical cost (paper Sec. III-C, eqs. 8, 12, 15); lower is better everywhere.

- ``pixel_cost`` (eq. 8): C_P^n = Σ_τ ||Ô^n_τ − G||_2, the L2 norm over all pixels and channels
  of each predicted frame against the goal image, both in [0, 1]; ``CostConfig.pixel_pool`` > 1
  compares the means of pool × pool blocks instead (ours; 1 = the paper's).
- ``knowledge_cost`` (eq. 12), on tracked boxes (order: end effector e, sub-goal s, interference
  I_1..I_m), with distances between box centres divided by the frame diagonal:
  C_VLM^n = Σ_τ [ ||c(e) − c(s)|| + w_I·(ρ − min(min_k ||c(e) − c(I_k)||, ρ)) + p·lost_e ];
  ``CostConfig.attraction_vertical_weight`` < 1 shrinks the attraction's image-vertical part.
  Several interference objects: only the NEAREST one repels at each step, so adding far objects
  changes nothing. The repulsion is bounded: it is zero beyond ρ and at most w_I·ρ per step; it
  equals eq. 12's "− ||c(e) − c(I)||" up to a constant inside ρ. Lost boxes keep their last
  confident position (the tracker holds them: an occluded sub-goal has not moved); each step
  in which the END EFFECTOR is lost adds ``lost_penalty`` p, since a prediction where the
  gripper dissolves is not one to trust.
- ``mix_costs`` (eq. 15): C = w_D·Ĉ_P + (1 − w_D)·Ĉ_VLM, where Ĉ is min-max normalised over the
  valid samples into [0, 1], so that the two sub-costs have the same scale and w_D = 0.5 means
  an even mix. Invalid samples (non-finite prediction or cost) get C = inf and are never chosen.
- the goal-box term (ours, off by default): C += κ·Ĉ_G, C_G = Σ_τ ||c(e_τ) − c(e_G)|| over the
  frame diagonal, e_G the effector's box φ_C finds in the goal image, plus the same for the
  sub-goal entity when φ_C names the same entity in both (``goal_box_cost``,
  ``CostConfig.goal_box_weight``).
- the guide prior (ours, off by default): C += λ·D̂, D = a sample's squared distance from μ_t in
  units of σ (``CostConfig.guide_weight``), so that cost differences an axis cannot produce
  (depth, for 2-D boxes) do not outvote φ_s's direction on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from vlmpc.config import CostConfig
from vlmpc.types import Box, TrackResult, check_image

__all__ = [
    "CostBreakdown",
    "HierarchicalCost",
    "KnowledgeTerms",
    "goal_box_cost",
    "goal_tensor",
    "knowledge_cost",
    "minmax_normalise",
    "mix_costs",
    "pixel_cost",
    "squared_pixel_cost",
]


def goal_tensor(
    goal_image: np.ndarray, height: int, width: int, like: torch.Tensor
) -> torch.Tensor:
    """Goal image uint8 (H0, W0, 3) -> float (3, height, width) in [0, 1] on ``like``'s device."""
    check_image(goal_image, "goal_image")
    g = torch.from_numpy(np.ascontiguousarray(goal_image)).to(like.device, torch.float32)
    g = g.permute(2, 0, 1)[None] / 255.0
    if g.shape[-2:] != (height, width):
        larger = g.shape[-2] >= height and g.shape[-1] >= width
        g = F.interpolate(g, size=(height, width), mode="area" if larger else "bilinear")
    return g[0]


def _check_videos(videos: torch.Tensor) -> None:
    if not isinstance(videos, torch.Tensor) or videos.ndim != 5 or videos.shape[2] != 3:
        shape = tuple(videos.shape) if isinstance(videos, torch.Tensor) else type(videos).__name__
        raise ValueError(f"videos must be a (N, T, 3, H, W) tensor, got {shape}")


def pixel_cost(videos: torch.Tensor, goal_image: np.ndarray, pool: int = 1) -> torch.Tensor:
    """Eq. 8: C_P^n = Σ_τ ||V[n, τ] − G||_2.

    Args:
        videos: V_t, (N, T, 3, H, W) float in [0, 1].
        goal_image: G, uint8 (H0, W0, 3), resized to (H, W) when the sizes differ.
        pool: compare means of pool × pool pixels (frames and goal average-pooled first); 1 is
            eq. 8 as written. A coarser distance is less swayed by where a blurred prediction
            spreads the arm and more by where its mass is.

    Returns:
        C_P, float32 (N,) (NaN/inf where the video is not finite).
    """
    _check_videos(videos)
    if pool < 1:
        raise ValueError(f"pool must be an integer >= 1, got {pool}")
    g = goal_tensor(goal_image, videos.shape[-2], videos.shape[-1], videos)
    v = videos.to(torch.float32)
    if pool > 1:
        n, t = v.shape[:2]
        v = F.avg_pool2d(v.flatten(0, 1), pool, ceil_mode=True).unflatten(0, (n, t))
        g = F.avg_pool2d(g[None], pool, ceil_mode=True)[0]
    diff = (v - g).flatten(2)  # (N, T, 3·H'·W')
    return diff.norm(dim=2).sum(dim=1)


def squared_pixel_cost(videos: torch.Tensor, goal_image: np.ndarray) -> torch.Tensor:
    """VP²'s cost: 0.5·Σ_{τ, pixels, channels} (V[n] − G)², (N,) in [0, 1] pixel units."""
    _check_videos(videos)
    g = goal_tensor(goal_image, videos.shape[-2], videos.shape[-1], videos)
    return 0.5 * ((videos.to(torch.float32) - g) ** 2).flatten(1).sum(dim=1)


@dataclass
class KnowledgeTerms:
    """Per-term breakdown of eq. 12, each (N,), summed over the horizon."""

    attraction: np.ndarray
    repulsion: np.ndarray
    lost: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.attraction + self.repulsion + self.lost


def knowledge_cost(tracked: TrackResult, config: CostConfig) -> KnowledgeTerms:
    """Eq. 12 on tracked boxes (see the module docstring for the rules).

    Args:
        tracked: boxes (N, T, K, 4) with K >= 2 in the order e, s, I_1..I_m, and ``lost``.
        config: ρ, w_I and the lost penalty.

    Returns:
        the three terms, each float64 (N,).
    """
    boxes = np.asarray(tracked.boxes, dtype=np.float64)
    if boxes.ndim != 4 or boxes.shape[2] < 2 or boxes.shape[3] != 4:
        raise ValueError(
            f"tracked.boxes must be (N, T, K>=2, 4) in order e, s, I..., got {boxes.shape}"
        )
    h, w = tracked.frame_size
    diag = float(np.hypot(h, w))
    centres = (boxes[..., :2] + boxes[..., 2:]) / (2.0 * diag)  # (N, T, K, 2) normalised
    e, s, obstacles = centres[:, :, 0], centres[:, :, 1], centres[:, :, 2:]
    gap = (e - s) * np.array([1.0, config.attraction_vertical_weight])  # image (u, v)
    attraction = np.linalg.norm(gap, axis=-1).sum(axis=1)  # (N,)
    if obstacles.shape[2] > 0:
        nearest = np.linalg.norm(e[:, :, None] - obstacles, axis=-1).min(axis=2)  # (N, T)
        rho = config.repulsion_radius
        repulsion = config.repulsion_weight * (rho - np.minimum(nearest, rho)).sum(axis=1)
    else:
        repulsion = np.zeros(boxes.shape[0])
    lost = config.lost_penalty * np.asarray(tracked.lost[:, :, 0], dtype=np.float64).sum(axis=1)
    return KnowledgeTerms(attraction, repulsion, lost)


def goal_box_cost(
    tracked: TrackResult, goal_boxes: tuple[Box | None, Box | None], goal_size: tuple[int, int]
) -> np.ndarray | None:
    """C_G: the tracked effector (and sub-goal) boxes against their boxes in the goal image.

    Args:
        tracked: boxes (N, T, K >= 2, 4) in the order e, s, I...
        goal_boxes: (e_G, s_G) in pixels of the goal image; s_G only when φ_C's sub-goal is
            the same entity in both images, else None.
        goal_size: (H, W) of the goal image.

    Returns:
        C_G, float64 (N,), Σ_τ of centre distances over the frame diagonal; None without e_G.
    """
    effector, subgoal = goal_boxes
    if effector is None:
        return None
    boxes = np.asarray(tracked.boxes, dtype=np.float64)
    h, w = tracked.frame_size
    scale = np.array([w / goal_size[1], h / goal_size[0]])
    diag = float(np.hypot(h, w))
    centres = (boxes[..., :2] + boxes[..., 2:]) / 2.0  # (N, T, K, 2)
    total = np.zeros(boxes.shape[0])
    for k, goal in ((0, effector), (1, subgoal)):
        if goal is not None:
            gap = centres[:, :, k] - np.asarray(goal.center) * scale
            total += np.linalg.norm(gap, axis=-1).sum(axis=1) / diag
    return total


def minmax_normalise(cost: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Maps the valid entries of (N,) into [0, 1] (all 0 when they are equal); others NaN."""
    out = np.full(cost.shape, np.nan)
    if not np.any(valid):
        return out
    v = cost[valid]
    lo, hi = float(v.min()), float(v.max())
    out[valid] = (v - lo) / (hi - lo) if hi > lo else 0.0
    return out


def mix_costs(
    pixel: np.ndarray | None, knowledge: np.ndarray | None, w_pixel: float, valid: np.ndarray
) -> np.ndarray:
    """Eq. 15 on normalised sub-costs: C = w_D·Ĉ_P + (1 − w_D)·Ĉ_VLM; inf where not valid.

    A sub-cost whose weight is 0 may be None; one with a positive weight must be given (when
    both are None the total is 0 for every valid sample).
    """
    total = np.zeros(valid.shape)
    for cost, weight, name in ((pixel, w_pixel, "pixel"), (knowledge, 1.0 - w_pixel, "knowledge")):
        if weight == 0 or (pixel is None and knowledge is None):
            continue
        if cost is None:
            raise ValueError(f"{name} cost is needed with weight {weight} but was not computed")
        total = total + weight * minmax_normalise(cost, valid)
    return np.where(valid, total, np.inf)


@dataclass
class CostBreakdown:
    """Every term of one step's cost, each (N,) (NaN where not computed).

    Attributes:
        pixel: C_P (eq. 8). knowledge: C_VLM (eq. 12). attraction / repulsion / lost: the
        terms of C_VLM. total: C (eq. 15, plus λ·D̂ with the guide prior), inf for invalid
        samples. valid: (N,) bool. w_pixel: w_D used. guide: D, the samples' distance from μ_t
        (None when λ = 0). goal_box: C_G (None when κ = 0 or not computed).
    """

    pixel: np.ndarray
    knowledge: np.ndarray
    attraction: np.ndarray
    repulsion: np.ndarray
    lost: np.ndarray
    total: np.ndarray
    valid: np.ndarray
    w_pixel: float
    guide: np.ndarray | None = None
    goal_box: np.ndarray | None = None


class HierarchicalCost:
    """The cost stage with its config: the sub-costs and their mix (eqs. 8, 12, 15)."""

    def __init__(self, config: CostConfig | None = None) -> None:
        self.config = config or CostConfig()

    def pixel(self, videos: torch.Tensor, goal_image: np.ndarray) -> np.ndarray:
        """Eq. 8, float64 (N,)."""
        with torch.no_grad():
            cost = pixel_cost(videos, goal_image, self.config.pixel_pool)
            return cost.cpu().numpy().astype(np.float64)

    def knowledge(self, tracked: TrackResult) -> KnowledgeTerms:
        """Eq. 12 with its terms."""
        return knowledge_cost(tracked, self.config)

    def combine(
        self,
        pixel: np.ndarray | None,
        terms: KnowledgeTerms | None,
        w_pixel: float,
        valid: np.ndarray,
        guide: np.ndarray | None = None,
        goal_box: np.ndarray | None = None,
    ) -> CostBreakdown:
        """Eq. 15. ``valid`` (N,) marks finite predictions; samples whose used sub-costs are not
        finite are invalidated too. ``guide`` (N,): D for the guide prior, added as λ·D̂ when
        λ > 0 and a sub-cost is used; ``goal_box`` (N,): C_G, added as κ·Ĉ_G when κ > 0.
        Returns the breakdown (NaN for terms not computed)."""
        n = valid.shape[0]
        nan = np.full(n, np.nan)
        valid = valid.copy()
        knowledge = terms.total if terms is not None else None
        for cost, weight in ((pixel, w_pixel), (knowledge, 1.0 - w_pixel)):
            if cost is not None and weight > 0:
                valid &= np.isfinite(cost)
        kappa = self.config.goal_box_weight
        if goal_box is not None and kappa > 0:
            valid &= np.isfinite(goal_box)
        total = mix_costs(pixel, knowledge, w_pixel, valid)
        if goal_box is not None and kappa > 0:
            total = np.where(valid, total + kappa * minmax_normalise(goal_box, valid), np.inf)
        weight, kept = self.config.guide_weight, None
        if guide is not None and weight > 0 and (pixel is not None or knowledge is not None):
            total = np.where(valid, total + weight * minmax_normalise(guide, valid), np.inf)
            kept = guide
        return CostBreakdown(
            pixel=pixel if pixel is not None else nan,
            knowledge=knowledge if knowledge is not None else nan.copy(),
            attraction=terms.attraction if terms is not None else nan.copy(),
            repulsion=terms.repulsion if terms is not None else nan.copy(),
            lost=terms.lost if terms is not None else nan.copy(),
            total=total,
            valid=valid,
            w_pixel=w_pixel,
            guide=kept,
            goal_box=goal_box if kappa > 0 else None,
        )
