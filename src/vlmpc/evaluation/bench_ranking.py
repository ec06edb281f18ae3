"""Does the cost rank the candidates the way the task does? (`vlmpc bench ranking`)

At recorded planning steps of real episodes, the same N candidates S_t are scored three ways:

- by the planner itself, on DMVFN-Act's predicted futures (what VLMPC acts on);
- by the same cost (`VLMPCPlanner.score`: the same φ_C boxes, tracker and weights) on the
  simulator's true futures of the candidates (what a perfect predictor would give);
- by the task's true progress after the candidate: the distance of the state reached after its
  T actions to the instance's goal state (privileged, used only to grade), the sum over the
  scene's entities of the distance between their positions (`Privileged.positions`, metres; the
  solver's waypoints and the effector's parts left out, the effector itself kept).

Besides the planner's own terms, other image distances are ranked on both futures
(`IMAGE_DISTANCES`: eq. 8 on pooled blocks, on the last frame only), so that a better C_P can be
chosen on the tuning set before it becomes a `CostConfig` field.

A privileged probe of an object-level cost (grading aid, never a planner input): "goal_effector",
the end effector's box as the planner's tracker follows it from O_t through each future, against
the effector's true box in the goal state's frame (Σ_τ of the centres' distance over the frame
diagonal; both boxes from the world's segmentation). It says whether a goal-image term on the
effector's box would rank candidates better than the pixel distance before a VLM is asked for it.

Reported per planning state and on average: Spearman's rank correlation of each cost term
(pixel C_P, knowledge C_VLM, the mix C) with the true progress, on predicted and on true futures,
and between the predicted and the true pixel cost (the predictor's fidelity); the regret of the
planner's pick (its true distance, as a fraction of the candidates' range, above the best's) next
to the pick a cost would make on true futures, and a random pick's (the mean over candidates).
A cost that ranks candidates the wrong way shows as a negative correlation on true futures: the
predictor is then not what fails.

Who drives the episode (``drive``): "planner" executes the benched planner's pick, so the states
after step 1 depend on its predictor and cost; "direction" executes the VLM's direction alone
(μ_VLM, the `vlm-direction` baseline's action) and carries it as μ_sub, while the planner still
plans and is ranked at every listed step. Nothing the episode does then depends on the predictor,
the cost or the pick: two checkpoints or two cost settings are ranked on the same states, the same
VLM replies and the same candidates. It needs a method that samples around φ_s: "vlmpc-rs"
records μ_VLM = 0 and is refused.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import torch

from vlmpc.control import run_episode
from vlmpc.cost import goal_box_cost, pixel_cost
from vlmpc.evaluation.compose import Episode, build_episode
from vlmpc.evaluation.options import EpisodeConfig
from vlmpc.planner import VLMPCPlanner, goal_box_pair
from vlmpc.sampling import binarise_gripper
from vlmpc.tracking import localization_boxes
from vlmpc.types import Box, Observation, PlanResult, Task
from vlmpc.worlds.env import Simulator

__all__ = [
    "DRIVERS",
    "IMAGE_DISTANCES",
    "RankedState",
    "rank_correlation",
    "rank_states",
    "summarise",
    "task_distance",
]

EFFECTOR = "end_effector"  # the segmentation boxes' name of the effector in every world
# Privileged positions that are not scene entities: the solver's waypoints, the effector's parts.
_NOT_ENTITIES = ("subgoal", "tool_target", "finger", "hand_base")
DRIVERS = ("planner", "direction")  # who chooses the executed action (module docstring)


def _last_frame(videos: torch.Tensor, goal: np.ndarray, pool: int) -> torch.Tensor:
    return pixel_cost(videos[:, -1:], goal, pool)


# name -> (videos (N, T, 3, H, W), goal image) -> (N,): the alternative C_P's the bench ranks.
IMAGE_DISTANCES: dict[str, Callable[[torch.Tensor, np.ndarray], torch.Tensor]] = {
    "pixel_pool2": lambda v, g: pixel_cost(v, g, 2),
    "pixel_pool4": lambda v, g: pixel_cost(v, g, 4),
    "pixel_pool8": lambda v, g: pixel_cost(v, g, 8),
    "pixel_last": lambda v, g: _last_frame(v, g, 1),
    "pixel_last_pool4": lambda v, g: _last_frame(v, g, 4),
}


def image_distances(videos: torch.Tensor | None, goal: np.ndarray | None) -> dict[str, np.ndarray]:
    """Every `IMAGE_DISTANCES` entry on ``videos`` (none without videos or a goal image)."""
    if videos is None or goal is None:
        return {}
    with torch.no_grad():
        return {
            name: f(videos, goal).cpu().numpy().astype(np.float64)
            for name, f in IMAGE_DISTANCES.items()
        }


def rank_correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's ρ of two (N,) arrays (average ranks for ties); NaN where either is constant
    or fewer than 3 finite pairs remain."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    keep = np.isfinite(a) & np.isfinite(b)
    if keep.sum() < 3:
        return float("nan")
    ra, rb = _ranks(a[keep]), _ranks(b[keep])
    if ra.std() == 0 or rb.std() == 0:
        return float("nan")
    return float(np.corrcoef(ra, rb)[0, 1])


def _ranks(x: np.ndarray) -> np.ndarray:
    order = np.argsort(x, kind="stable")
    ranks = np.empty(len(x))
    ranks[order] = np.arange(len(x), dtype=np.float64)
    for value in np.unique(x):  # ties share their mean rank
        tied = x == value
        ranks[tied] = ranks[tied].mean()
    return ranks


def task_distance(positions: dict[str, Any], goal: dict[str, Any]) -> float:
    """Σ over the scene's entities of ‖p − p_goal‖ (metres), see the module docstring."""
    shared = [k for k in positions if k in goal and not any(k.startswith(p) for p in _NOT_ENTITIES)]
    return float(
        sum(np.linalg.norm(np.asarray(positions[k]) - np.asarray(goal[k])) for k in shared)
    )


@dataclass
class RankedState:
    """One planning state: its candidates' costs three ways and the true progress.

    Attributes:
        task, instance, step: where the state comes from (``step`` = planned step, from 1).
        true_distance: (N,) the task distance after each candidate (lower is better).
        predicted: cost terms on DMVFN-Act's futures, name -> (N,) ("pixel", "knowledge", "total").
        simulated: the same terms on the simulator's futures.
        chosen: the planner's pick n*.
        w_pixel: w_D of the step.
        metrics: derived from the above: ρ per term and source, the regrets (`summarise`).
    """

    task: str
    instance: int
    step: int
    true_distance: np.ndarray
    predicted: dict[str, np.ndarray]
    simulated: dict[str, np.ndarray]
    chosen: int
    w_pixel: float
    metrics: dict[str, float] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        truth = self.true_distance
        m: dict[str, float] = {}
        for source, terms in (("predicted", self.predicted), ("simulated", self.simulated)):
            for name, cost in terms.items():
                m[f"rho_{name}_{source}"] = rank_correlation(cost, truth)
        m["rho_pixel_predicted_vs_simulated"] = rank_correlation(
            self.predicted["pixel"], self.simulated["pixel"]
        )
        span = float(truth.max() - truth.min())
        regret = (lambda n: (truth[n] - truth.min()) / span) if span > 0 else (lambda n: 0.0)
        m["regret_planner"] = float(regret(self.chosen))
        sim_total = np.where(np.isfinite(self.simulated["total"]), self.simulated["total"], np.inf)
        m["regret_true_futures"] = float(regret(int(np.argmin(sim_total))))
        m["regret_random"] = float((truth - truth.min()).mean() / span) if span > 0 else 0.0
        self.metrics = m


def summarise(states: Sequence[RankedState]) -> dict[str, float]:
    """The mean of each metric over the states where it is defined (NaN where none is)."""
    keys = sorted({k for s in states for k in s.metrics})
    out = {}
    for k in keys:
        values = [s.metrics[k] for s in states if np.isfinite(s.metrics.get(k, np.nan))]
        out[k] = float(np.mean(values)) if values else float("nan")
    return out


class _Probe:
    """Wraps the planner of one episode: at the chosen planned steps, after the planner has
    chosen, it scores the same candidates on their true futures (the episode goes on as it
    would without the probe)."""

    def __init__(
        self,
        episode: Episode,
        sim: Any,
        goal_positions: dict[str, Any],
        steps: set[int],
        on_state: Callable[[RankedState], None],
        drive: str = "planner",
    ) -> None:
        planner = episode.planner
        if not isinstance(planner, VLMPCPlanner):
            raise ValueError("bench ranking needs a VLMPC method (its cost is what is ranked)")
        self.inner: VLMPCPlanner = planner
        self.queries_direction = planner.queries_direction
        self.episode, self.sim, self.goal = episode, sim, goal_positions
        self.steps, self.on_state, self.step = steps, on_state, 0
        self.drive = drive
        self.goal_effector: Box | None = None  # the effector's box in the goal frame
        episode.recorder.keep = True  # the predicted videos, for the other image distances

    def initial_mu_sub(self) -> np.ndarray:
        return self.inner.initial_mu_sub()

    def plan(
        self,
        obs: Observation,
        prev_image: np.ndarray,
        past_actions: np.ndarray,
        task: Task,
        mu_sub: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[PlanResult, np.ndarray]:
        result, next_mu_sub = self.inner.plan(obs, prev_image, past_actions, task, mu_sub, rng)
        self.step += 1
        if self.step in self.steps:
            self.on_state(self._rank(obs, task, result))
        if self.drive == "direction":  # μ_VLM as `vlm-direction` executes it, whatever was picked
            space = self.inner.action_space
            direction = binarise_gripper(space.clip(result.mu_vlm)[0], space)
            return replace(result, action=direction), direction.copy()
        return result, next_mu_sub

    def _goal_effector(
        self, obs: Observation, effector: Box, videos: torch.Tensor, result: PlanResult
    ) -> np.ndarray:
        """The privileged probe (module docstring): (N,), lower = nearer the goal's effector."""
        tracked = self.inner.tracker.track(obs.image, [effector], videos, result.samples)
        # the goal frame is the env's render, the size of O_t
        cost = goal_box_cost(tracked, (self.goal_effector, None), obs.image.shape[:2])
        assert cost is not None  # the probe runs only with the goal's effector box
        return cost

    def _rank(self, obs: Observation, task: Task, result: PlanResult) -> RankedState:
        env = self.episode.env
        if not isinstance(env, Simulator):
            raise TypeError(f"{type(env).__name__} is no simulator: it has no state")
        state = env.get_state()
        frames, distance = [], []
        for sequence in result.samples:  # (T, A) each
            self.sim.set_state(state)
            future = [self.sim.step(a).observation for a in sequence]
            frames.append(np.stack([o.image for o in future]))
            distance.append(task_distance(future[-1].privileged["positions"], self.goal))
        videos = torch.from_numpy(np.stack(frames)).permute(0, 1, 4, 2, 3).float().div_(255.0)
        boxes, fixed = None, False
        if result.localization is not None:
            try:
                boxes = localization_boxes(result.localization)[0]
                fixed = result.localization.subgoal_fixed
            except ValueError:
                boxes = None
        valid = np.ones(len(result.samples), dtype=bool)
        goal_boxes = None
        if result.localization is not None and result.goal_localization is not None:
            goal_boxes = goal_box_pair(result.localization, result.goal_localization)
        breakdown, total, _, _ = self.inner.score(
            obs,
            task,
            result.samples,
            result.mu,
            videos,
            valid,
            boxes,
            fixed,
            result.w_pixel,
            [],
            goal_boxes=goal_boxes,
        )

        extra: dict[str, dict[str, np.ndarray]] = {"predicted": {}, "simulated": {}}

        def terms(
            pixel: np.ndarray, knowledge: np.ndarray, mix: np.ndarray, v: torch.Tensor | None
        ) -> dict[str, Any]:
            return {
                "pixel": pixel,
                "knowledge": knowledge,
                "total": mix,
                **image_distances(v, task.goal_image),
            }

        predicted_videos = self.episode.recorder.last_videos
        if breakdown.goal_box is not None and "goal_box" in result.cost_terms:
            extra["predicted"]["goal_box"] = result.cost_terms["goal_box"]
            extra["simulated"]["goal_box"] = breakdown.goal_box
        effector = obs.privileged.boxes.get(EFFECTOR)
        if isinstance(effector, Box) and self.goal_effector is not None:
            for source, v in (("predicted", predicted_videos), ("simulated", videos)):
                if v is not None:
                    extra[source]["goal_effector"] = self._goal_effector(obs, effector, v, result)
        return RankedState(
            task=task.name,
            instance=self.episode.config.instance,
            step=self.step,
            true_distance=np.asarray(distance),
            predicted={
                **terms(
                    result.pixel_cost, result.knowledge_cost, result.total_cost, predicted_videos
                ),
                **extra["predicted"],
            },
            simulated={
                **terms(breakdown.pixel, breakdown.knowledge, total, videos),
                **extra["simulated"],
            },
            chosen=result.chosen,
            w_pixel=result.w_pixel,
        )


def rank_states(
    config: EpisodeConfig,
    steps: Sequence[int],
    on_state: Callable[[RankedState], None] | None = None,
    drive: str = "planner",
) -> list[RankedState]:
    """Runs the episode of ``config`` and ranks its candidates at the planned ``steps``
    (1 = the first planned step); stops after the last of them. ``drive``: one of `DRIVERS`
    (the module docstring)."""
    if drive not in DRIVERS:
        raise ValueError(f"--drive must be one of {DRIVERS}, got {drive!r}")
    if drive == "direction" and config.method == "vlmpc-rs":
        # rs records μ_VLM = 0, so the arm would stand still: nothing would be ranked
        raise ValueError(
            "--drive direction needs a method that samples around φ_s (vlmpc, vlmpc-pd, "
            "vlmpc-vs); vlmpc-rs drops it"
        )
    world = config.world
    if not world.supports("copy"):
        raise ValueError(f"bench ranking needs a simulator copy; the {world.name} has none")
    if not steps or min(steps) < 1:
        raise ValueError(f"--steps must be planned steps >= 1, got {list(steps)}")
    episode = build_episode(config)
    try:
        if episode.goal_state is None:
            raise ValueError(f"bench ranking needs goal states; the {world.name} stores none")
        sim = world.copy(episode.env)
        sim.reset(state=episode.goal_state)
        goal_positions = dict(sim.observe().privileged["positions"])
        out: list[RankedState] = []

        def keep(state: RankedState) -> None:
            out.append(state)
            if on_state is not None:
                on_state(state)

        probe = _Probe(episode, sim, goal_positions, set(steps), keep, drive)
        # the episode's own env renders the boxes its VLM sees (a copy may not); run_episode
        # resets it to the start state next
        goal_effector = episode.env.reset(state=episode.goal_state).privileged.boxes.get(EFFECTOR)
        probe.goal_effector = goal_effector if isinstance(goal_effector, Box) else None
        run_episode(
            episode.env,
            probe,
            episode.task,
            episode.vlm,
            max_steps=min(config.max_steps or world.max_steps, max(steps) + 1),
            rng=episode.rng(),
            state=episode.reset_state,
        )
        sim.close()
        return out
    finally:
        episode.close()
