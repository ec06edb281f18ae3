"""One step of VLMPC (Algorithm 1) from injected parts, its ablations, and the VP² baseline.

``VLMPCPlanner.plan`` reads like Algorithm 1: φ_s → μ_VLM (eq. 2) → μ_t (eq. 3) → S_t → V_t
(eqs. 5–7) → φ_D → φ_C + tracking (eq. 11) → C_P (eq. 8), C_VLM (eq. 12) → C (eq. 15; with
``CostConfig.guide_weight`` λ > 0 plus λ·D̂, the samples' distance from μ_t) → n* →
execute S_t[n*, 0], μ_sub ← mean of S_t[n*, 1:] (the BEST sequence; with ``PlannerConfig.elite``
k > 1, ours, the mean sequence of the k best takes its place). It is pure: it receives the
observation, the previous frame, the two executed actions, the task, μ_sub and a generator, and
returns a ``PlanResult`` and the next μ_sub; it builds nothing and does no I/O. Its one memory
besides μ_sub is the optional box fusion (``PlannerConfig.fusion``, `vlmpc.fusion`): φ_C's reply
blended with last step's boxes carried onto O_t, used only while ``prev_image`` is the frame
those boxes were measured on.

Ablations (``PlannerConfig.method``), each changing exactly one thing:

- "vlmpc-rs": μ_VLM = 0 (φ_s is still asked, for ``done``); with ``rs_drop_mu_sub`` also μ_sub = 0.
- "vlmpc-pd": w_D = 1 (pixel cost only; φ_D and φ_C are not asked; needs a goal image).
- "vlmpc-vs": w_D = 0 (VLM-assisted cost only; φ_D is not asked).
- "vlm-direction": not an ablation but the baseline the planner must beat: the composition root
  gives it N = 1, σ = 0, w_sub = 0 and w_VLM = 1, so it executes μ_VLM, the VLM's direction alone.

With ``CostConfig.goal_box_weight`` κ > 0 and a goal image, φ_C is asked on O_t at every step
(also where w_D = 1) and on the goal image (once per sub-goal: the same question on the same
image), and C += κ·Ĉ_G (the tracked effector and sub-goal
boxes against theirs in G; `vlmpc.cost`); not in PD and VS, which keep their one cost. With
``PlannerConfig.place_pixel_weight`` set, w_D is capped at that value while φ_C's sub-goal is a
fixed place (an intermediate waypoint the goal image does not show); with
``PlannerConfig.pixel_weight_cap`` at every step (so φ_C is asked and C_VLM kept even where φ_D
answers w_D = 1). A sub-cost is computed only when its weight is positive. Fallbacks: no goal
image → w_D = 0; no end-effector or sub-goal box while w_D < 1 → w_D = 1 if a goal image
exists; with no usable cost at all the sample nearest μ_t is executed (never the still
candidate: nothing says to stand). Each is recorded in ``PlanResult.notes``.

Faults: a sample whose predicted video or used cost is not finite is discarded (inf cost, logged,
never chosen); when every sample is invalid ``AllSamplesInvalidError`` is raised.

``MPPIPlanner`` is the VP² baseline (REFERENCE.md §1): one MPPI round, cost 0.5·Σ(pred − G)²,
weights ∝ exp(−γ·(C − min C)), AR(1) noise, warm start = the previous mean shifted by one; it
executes the first action of the weighted mean and asks no VLM. Its μ_sub is that (T, A) mean.
"""

from __future__ import annotations

import zlib
from typing import Protocol, runtime_checkable

import numpy as np
import torch

from vlmpc.config import PlannerConfig
from vlmpc.cost import (
    CostBreakdown,
    HierarchicalCost,
    KnowledgeTerms,
    goal_box_cost,
    squared_pixel_cost,
)
from vlmpc.fusion import BoxFusion
from vlmpc.planner_parts import AllSamplesInvalidError, Clock, report_invalid, rollout
from vlmpc.prediction.predictor import Predictor
from vlmpc.sampling import GaussianSampler, elite_mean, mean_pool_remaining
from vlmpc.tracking import (
    Tracker,
    TrackResult,
    build_tracker,
    insert_fixed_box,
    localization_boxes,
)
from vlmpc.types import (
    ActionSpace,
    Box,
    CostWeight,
    Localization,
    Observation,
    PlanResult,
    Task,
    goal_observation,
)
from vlmpc.vlm.base import VLM

__all__ = [
    "AllSamplesInvalidError",
    "MPPIPlanner",
    "Planner",
    "VLMPCPlanner",
    "build_planner",
    "goal_box_pair",
]


@runtime_checkable
class Planner(Protocol):
    """One MPC step. ``mu_sub`` is the planner's carried state: (A,) for VLMPC, (T, A) for MPPI.

    Attributes:
        queries_direction: whether ``plan`` asks φ_s itself (so ``PlanResult.done`` is meaningful).
    """

    queries_direction: bool

    def initial_mu_sub(self) -> np.ndarray:
        """The carried state before the first step."""
        ...

    def plan(
        self,
        obs: Observation,
        prev_image: np.ndarray,
        past_actions: np.ndarray,
        task: Task,
        mu_sub: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[PlanResult, np.ndarray]:
        """Plans from O_t, O_{t-1} (uint8 (H, W, 3)) and a_{t-1}, a_t ((2, A)).

        Returns:
            the PlanResult and the next carried state.
        """
        ...


def goal_box_pair(loc: Localization, goal: Localization) -> tuple[Box | None, Box | None]:
    """(e_G, s_G) of the goal-box term from φ_C's replies on O_t and on G: s_G only when both
    name the same entity (a fixed place is none the goal image shows)."""
    same = (
        not loc.subgoal_fixed
        and not goal.subgoal_fixed
        and loc.subgoal is not None
        and goal.subgoal_name == loc.subgoal_name
    )
    return goal.end_effector, goal.subgoal if same else None


class VLMPCPlanner:
    """VLMPC and its ablations (see the module docstring).

    Args:
        config: method and stage configs (the sampler, tracker and cost carry their own).
        vlm: answers φ_s, φ_C, φ_D.
        sampler: eqs. 2–3 and S_t.
        predictor: V_t from the context and S_t.
        tracker: boxes through V_t.
        cost: eqs. 8, 12, 15.
        fusion: φ_C's boxes fused across steps (`vlmpc.fusion`); None: each reply as it is.
    """

    queries_direction = True

    def __init__(
        self,
        config: PlannerConfig,
        vlm: VLM,
        sampler: GaussianSampler,
        predictor: Predictor,
        tracker: Tracker,
        cost: HierarchicalCost,
        fusion: BoxFusion | None = None,
    ) -> None:
        if config.method == "vp2-mppi":
            raise ValueError("VLMPCPlanner does not run method 'vp2-mppi'; use MPPIPlanner")
        self.config = config
        self.vlm = vlm
        self.sampler = sampler
        self.predictor = predictor
        self.tracker = tracker
        self.cost = cost
        self.fusion = fusion
        self.action_space = sampler.action_space
        self._goal_replies: dict[tuple[object, ...], Localization] = {}  # φ_C on G, by question

    def initial_mu_sub(self) -> np.ndarray:
        return self.sampler.initial_mu_sub()

    def _weight(
        self, obs: Observation, task: Task, notes: list[str], fallbacks: list[str]
    ) -> tuple[float, CostWeight | None]:
        """w_D: fixed by the ablation, else φ_D; 0 without a goal image. Returns w_D and φ_D's
        reply (None when φ_D was not asked)."""
        method = self.config.method
        if method == "vlmpc-pd":
            if task.goal_image is None:
                raise ValueError(
                    "method 'vlmpc-pd' (pixel cost only) needs a task with a goal_image"
                )
            return 1.0, None
        if method == "vlmpc-vs":
            return 0.0, None
        if task.goal_image is None:
            notes.append("no goal image: w_D = 0 (VLM-assisted cost only)")
            return 0.0, None
        reply = self.vlm.choose_weight(obs, task)
        if reply.fallback:
            fallbacks.append(f"weight: {reply.fallback}")
        cap = self.config.pixel_weight_cap
        if cap is not None and reply.w_pixel > cap:
            notes.append(f"w_D {reply.w_pixel:g} capped at {cap:g}")
            return cap, reply
        return float(reply.w_pixel), reply

    def _goal_boxes(
        self, task: Task, loc: Localization, fallbacks: list[str]
    ) -> tuple[Localization, tuple[Box | None, Box | None]]:
        """φ_C on the goal image: e_G, and s_G when it names O_t's sub-goal entity (a fixed
        place is no entity the goal image shows)."""
        goal_obs = goal_observation(task)
        assert goal_obs is not None
        # the same question on the same image has the same answer: asked once per sub-goal
        key = (
            zlib.crc32(np.ascontiguousarray(goal_obs.image).tobytes()),
            goal_obs.image.shape,
            task.name,
            task.instruction,
            loc.subgoal_name,
            loc.subgoal_fixed,
        )
        known = self._goal_replies.get(key)
        if known is not None:
            return known, goal_box_pair(loc, known)
        try:
            reply = self.vlm.localize(goal_obs, task)
        except Exception as err:  # a privileged VLM with no knowledge of G: no goal term
            text = f"no boxes ({type(err).__name__}: {err})"
            fallbacks.append(f"localize goal: {text}")
            return Localization(end_effector=None, subgoal=None, fallback=text), (None, None)
        if reply.fallback:
            fallbacks.append(f"localize goal: {reply.fallback}")
        else:
            self._goal_replies[key] = reply
        return reply, goal_box_pair(loc, reply)

    def score(
        self,
        obs: Observation,
        task: Task,
        samples: np.ndarray,
        mu: np.ndarray,
        videos: torch.Tensor,
        valid: np.ndarray,
        boxes: list[Box] | None,
        subgoal_fixed: bool,
        w_pixel: float,
        notes: list[str],
        clock: Clock | None = None,
        goal_boxes: tuple[Box | None, Box | None] | None = None,
    ) -> tuple[CostBreakdown, np.ndarray, TrackResult | None, float]:
        """Scores the N candidates S_t (N, T, A) by their videos V_t (N, T, 3, H, W): tracks
        φ_C's ``boxes`` through them (eq. 11) and mixes C_P (eq. 8) and C_VLM (eq. 12) into C
        (eq. 15); with ``goal_boxes`` (e_G, s_G on the goal image) adds κ·Ĉ_G. Returns the
        breakdown, C (N,), the tracks and the w_D used (1 when only the pixel cost exists).
        `vlmpc bench ranking` scores the same candidates with other videos.
        """
        clock = clock if clock is not None else Clock()
        clock.start()
        tracked: TrackResult | None = None
        if boxes is not None:
            if subgoal_fixed:
                moving = [boxes[0], *boxes[2:]]
                tracked = self.tracker.track(obs.image, moving, videos, samples)
                tracked = insert_fixed_box(tracked, 1, boxes[1], obs.image)
            else:
                tracked = self.tracker.track(obs.image, boxes, videos, samples)
        clock.stop("tracking")

        clock.start()
        goal = task.goal_image
        pixel = self.cost.pixel(videos, goal) if w_pixel > 0 and goal is not None else None
        terms: KnowledgeTerms | None = self.cost.knowledge(tracked) if tracked is not None else None
        if pixel is None and terms is None:
            breakdown = self.cost.combine(None, None, 0.5, valid)  # terms all NaN
            total = np.where(valid, ((samples - mu) ** 2).sum(axis=(1, 2)), np.inf)
            if self.sampler.config.fixed_candidate == "still":
                total[0] = np.inf  # no cost says to stand: the guide's nearest draw moves
            notes.append("no cost available: executing the sample nearest μ_t")
        else:
            if terms is None:
                w_pixel = 1.0
            guide = None
            if self.cost.config.guide_weight > 0:
                guide = self.sampler.distance_from_mean(samples, mu)
            goal_box = None
            if tracked is not None and goal_boxes is not None and goal is not None:
                goal_box = goal_box_cost(tracked, goal_boxes, goal.shape[:2])
                if goal_box is None:
                    notes.append("no effector box on the goal image: no goal-box term")
            breakdown = self.cost.combine(pixel, terms, w_pixel, valid, guide, goal_box)
            total = breakdown.total
        clock.stop("cost")
        return breakdown, total, tracked, w_pixel

    def plan(
        self,
        obs: Observation,
        prev_image: np.ndarray,
        past_actions: np.ndarray,
        task: Task,
        mu_sub: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[PlanResult, np.ndarray]:
        clock = Clock()
        notes: list[str] = []
        fallbacks: list[str] = []
        space = self.action_space
        mu_sub = np.asarray(mu_sub, dtype=np.float64)
        if mu_sub.shape != (space.dim,):
            raise ValueError(f"mu_sub must have shape ({space.dim},), got {mu_sub.shape}")

        # φ_s: direction signs -> μ_VLM (eq. 2); the ablation rs zeroes it.
        clock.start()
        proposal = self.vlm.propose_direction(obs, task, space)
        if proposal.fallback:
            fallbacks.append(f"direction: {proposal.fallback}")
        mu_vlm = self.sampler.vlm_mean(proposal)
        if self.config.method == "vlmpc-rs":
            mu_vlm = np.zeros(space.dim)
            if self.config.rs_drop_mu_sub:
                mu_sub = np.zeros(space.dim)
        # φ_D: the switcher's weight w_D (eq. 14), asked before φ_C so unused costs are skipped.
        w_pixel, weight = self._weight(obs, task, notes, fallbacks)
        boxes: list[Box] | None = None
        names: tuple[str, ...] = ()
        subgoal_fixed = False
        loc: Localization | None = None
        goal_term = (  # PD and VS keep one cost each, as in the paper
            self.cost.config.goal_box_weight > 0
            and task.goal_image is not None
            and self.config.method in ("vlmpc", "vlmpc-rs")
        )
        if w_pixel < 1.0 or goal_term:
            loc = self.vlm.localize(obs, task)
            if loc.fallback:
                fallbacks.append(f"localize: {loc.fallback}")
            if self.fusion is not None:  # b_t = α·b̂_t + (1 − α)·b_{t-1} carried onto O_t
                loc, kept = self.fusion.fuse(loc, obs.image, prev_image, past_actions[-1])
                notes.extend(kept)
            try:
                boxes, names = localization_boxes(loc)
                subgoal_fixed = loc.subgoal_fixed
                cap = self.config.place_pixel_weight
                if subgoal_fixed and cap is not None and cap < w_pixel < 1.0:
                    w_pixel = cap
                    notes.append(f"sub-goal is a place: w_D capped at {cap}")
            except ValueError as err:
                if task.goal_image is not None:
                    w_pixel = 1.0
                    notes.append(f"{err}: w_D = 1 (pixel cost only)")
                else:
                    notes.append(f"{err}: no usable cost")
        goal_loc, goal_boxes = None, None
        if goal_term and boxes is not None and loc is not None:
            goal_loc, goal_boxes = self._goal_boxes(task, loc, fallbacks)
        clock.stop("vlm")

        # μ_t = w_VLM·μ_VLM + w_sub·μ_sub (eq. 3); S_t ~ N(μ_t, diag σ²).
        clock.start()
        mu = self.sampler.mean(mu_vlm, mu_sub)
        samples = self.sampler.sample(mu, rng)  # (N, T, A)
        clock.stop("sampling")

        # V_t: one batched rollout of all N sequences (eqs. 5–7).
        clock.start()
        videos, valid = rollout(self.predictor, obs, prev_image, past_actions, samples, space)
        clock.stop("prediction")
        report_invalid(valid, notes)

        # Track e, s, I through every predicted video (eq. 11); C_P (eq. 8), C_VLM (eq. 12),
        # C = w_D·Ĉ_P + (1 − w_D)·Ĉ_VLM (eq. 15).
        scored = self.score(
            obs,
            task,
            samples,
            mu,
            videos,
            valid,
            boxes,
            subgoal_fixed,
            w_pixel,
            notes,
            clock,
            goal_boxes,
        )
        breakdown, total, tracked, w_pixel = scored
        report_invalid(breakdown.valid, notes)

        # n* = argmin C; execute S_t[n*, 0]; μ_sub ← mean of S_t[n*, 1:] (the best sequence).
        # With PlannerConfig.elite k > 1 (ours): the mean sequence of the k best instead.
        chosen = int(np.argmin(total))
        best = samples[chosen]
        if self.config.elite > 1:
            best = elite_mean(samples, total, self.config.elite, space)
        next_mu_sub = mean_pool_remaining(best)
        result = PlanResult(
            action=best[0].copy(),
            chosen=chosen,
            mu_vlm=mu_vlm,
            mu_sub=mu_sub,
            mu=mu,
            samples=samples,
            pixel_cost=breakdown.pixel,
            knowledge_cost=breakdown.knowledge,
            total_cost=total,
            w_pixel=w_pixel,
            valid=breakdown.valid,
            tracked_boxes=tracked.boxes if tracked is not None else None,
            box_names=names,
            timings=clock.timings,
            notes=notes + [f"VLM fallback {f}" for f in fallbacks],
            done=bool(proposal.done),
            localization=loc,
            goal_localization=goal_loc,
            direction=proposal,
            weight=weight,
            cost_terms={
                "attraction": breakdown.attraction,
                "repulsion": breakdown.repulsion,
                "lost": breakdown.lost,
                **({"guide": breakdown.guide} if breakdown.guide is not None else {}),
                **({"goal_box": breakdown.goal_box} if breakdown.goal_box is not None else {}),
                **({"track_confidence": tracked.confidence} if tracked is not None else {}),
            },
            fallbacks=fallbacks,
        )
        return result, next_mu_sub


class MPPIPlanner:
    """The VP² MPPI baseline with the squared pixel cost (see the module docstring).

    Args:
        config: γ and the sampling config (N, T, σ per axis, β).
        sampler: draws the noise around the (T, A) mean; the gripper stays continuous.
        predictor: V_t.
    """

    queries_direction = False

    def __init__(
        self, config: PlannerConfig, sampler: GaussianSampler, predictor: Predictor
    ) -> None:
        self.config = config
        self.sampler = sampler
        self.predictor = predictor
        self.action_space = sampler.action_space

    def initial_mu_sub(self) -> np.ndarray:
        """The first mean sequence: zeros (T, A)."""
        return np.zeros((self.sampler.config.horizon, self.action_space.dim))

    def plan(
        self,
        obs: Observation,
        prev_image: np.ndarray,
        past_actions: np.ndarray,
        task: Task,
        mu_sub: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[PlanResult, np.ndarray]:
        if task.goal_image is None:
            raise ValueError("method 'vp2-mppi' needs a task with a goal_image")
        clock = Clock()
        notes: list[str] = []
        space, horizon = self.action_space, self.sampler.config.horizon
        mean = np.asarray(mu_sub, dtype=np.float64)
        if mean.shape != (horizon, space.dim):
            raise ValueError(
                f"mu_sub must be the ({horizon}, {space.dim}) mean sequence, got {mean.shape}"
            )
        clock.start()
        samples = self.sampler.sample(mean, rng, binarise=False)  # (N, T, A)
        clock.stop("sampling")
        clock.start()
        videos, valid = rollout(self.predictor, obs, prev_image, past_actions, samples, space)
        clock.stop("prediction")
        report_invalid(valid, notes)
        clock.start()
        with torch.no_grad():
            cost = squared_pixel_cost(videos, task.goal_image).cpu().numpy().astype(np.float64)
        valid = valid & np.isfinite(cost)
        report_invalid(valid, notes)
        total = np.where(valid, cost, np.inf)
        weights = np.where(
            valid, np.exp(-self.config.mppi_gamma * (total - total[valid].min())), 0.0
        )
        weights = weights / weights.sum()
        new_mean = np.einsum("n,nta->ta", weights, samples)  # (T, A)
        clock.stop("cost")
        action, _ = space.clip(new_mean[0])
        next_mean = np.concatenate([new_mean[1:], new_mean[-1:]], axis=0)  # shift by one
        nan = np.full(samples.shape[0], np.nan)
        result = PlanResult(
            action=action,
            chosen=int(np.argmin(total)),
            mu_vlm=np.zeros(space.dim),
            mu_sub=mean[0].copy(),
            mu=mean[0].copy(),
            samples=samples,
            pixel_cost=cost,
            knowledge_cost=nan,
            total_cost=total,
            w_pixel=1.0,
            valid=valid,
            timings={"vlm": 0.0, "tracking": 0.0, **clock.timings},
            notes=notes,
            cost_terms={"mppi_weight": weights},
        )
        return result, next_mean


def build_planner(
    config: PlannerConfig,
    vlm: VLM | None,
    predictor: Predictor,
    action_space: ActionSpace,
    tracker: Tracker | None = None,
    cost: HierarchicalCost | None = None,
) -> Planner:
    """The composition root for one planner: turns configs into parts and wires them.

    Args:
        config: method and stage configs.
        vlm: the VLM (None allowed only for "vp2-mppi").
        predictor: the video predictor.
        action_space: the world's axes (σ is checked against it).
        tracker, cost: override the parts the config would build.
    """
    sampler = GaussianSampler(config.sampling, action_space)
    if config.method == "vp2-mppi":
        return MPPIPlanner(config, sampler, predictor)
    if vlm is None:
        raise ValueError(f"method {config.method!r} needs a VLM; only 'vp2-mppi' runs without one")
    tracker = tracker or build_tracker(config.tracker)
    fusion = BoxFusion(config.fusion, tracker)
    return VLMPCPlanner(
        config,
        vlm,
        sampler,
        predictor,
        tracker,
        cost or HierarchicalCost(config.cost),
        fusion if fusion.active else None,
    )
