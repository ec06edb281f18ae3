"""The episode loop: env (or robot) ↔ planner, shared by simulated and real worlds.

Protocol (VP², REFERENCE.md §1): reset; with ``first_zero_action`` one zero-action step whose
frame is used twice as the two context frames O_{t-1}, O_t (and a_{t-1} = a_t = 0); then planned
steps, each executing the first action of the plan and carrying μ_sub to the next step.
``max_steps`` counts env steps INCLUDING the zero-action step (VP²: 15 = 1 zero + 14 planned).

Success: an episode succeeds if ANY recorded state succeeds (after the zero step and after each
step). The loop stops on success (unless ``stop_on_success=False``, as VP² runs to the limit), on
the step limit, when the VLM's φ_s reply says ``done`` (the plan of that step is then not
executed), or when the world ends the episode itself (``info["done"]``, e.g. a simulation that
went unstable: ``info["unstable"]``, recorded in the step's notes, and the episode a failure).
On a robot (`vlmpc.robots.env.RobotEnv`) a step's ``info`` also carries the action actually
sent (``"applied"``) and the safety layer's interventions, kept in the step's record; a safety
stop (``info["safety_stop"]``) ends the episode with stop reason "safety_stop", and a SIGINT /
SIGTERM that the safety layer turned into `vlmpc.robots.base.StopSignal` (the robot already
stopped and disconnected) with "interrupted", so that the record of the steps so far is kept.
The planner's errors (e.g. every sample invalid) propagate.

Observers (`StepObserver`, e.g. the live viewer `vlmpc.view`) see the episode as it happens:
``on_reset`` with the first observation, ``on_plan`` with each plan BEFORE its action is sent
(on a robot, the person at the emergency stop sees the plan before the arm moves), and
``on_step`` with each record and the observation after it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

from vlmpc.planner import Planner
from vlmpc.robots.base import StopSignal
from vlmpc.types import Observation, PlanResult, Task
from vlmpc.vlm.base import VLM
from vlmpc.worlds.env import Env

__all__ = ["EpisodeResult", "StepObserver", "StepRecord", "run_episode"]

StopReason = Literal["success", "max_steps", "vlm_done", "world_done", "safety_stop", "interrupted"]


@dataclass
class StepRecord:
    """One env step of an episode.

    Attributes:
        step: env step index (0 is the zero-action step when there is one).
        action: the executed action (A,).
        chosen_cost: C of the executed sequence (NaN for the zero step).
        success: the task's success test after the step.
        timings: seconds per planning stage plus "env".
        notes: the planner's notes (fallbacks, discarded samples).
        fallbacks: the VLM replies that were fallbacks.
        w_pixel: w_D used (NaN for the zero step).
        plan: the full PlanResult when ``keep_plans`` was set.
        applied: the action the robot actually sent (A,), when the env says (robots), else None.
        interventions: the robot's safety interventions reported with this step (dicts of
            `vlmpc.robots.limits.Intervention.to_dict`).
        observation: the observation the action was taken from (O_t; the reset observation
            for the zero step), or None.
        next_observation: the observation after the step, or None.
    """

    step: int
    action: np.ndarray
    chosen_cost: float
    success: bool
    timings: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    fallbacks: list[str] = field(default_factory=list)
    w_pixel: float = float("nan")
    plan: PlanResult | None = None
    applied: np.ndarray | None = None
    interventions: list[dict[str, Any]] = field(default_factory=list)
    observation: Observation | None = None
    next_observation: Observation | None = None


class StepObserver(Protocol):
    """What the episode loop tells an observer (a viewer, a logger), in this order per step.

    Observers only look: they must not change the observation, the plan or the record.
    """

    def on_reset(self, obs: Observation, task: Task) -> None:
        """The observation after ``env.reset`` (before the zero-action step)."""
        ...

    def on_plan(self, step: int, obs: Observation, plan: PlanResult) -> None:
        """The plan of env step ``step`` from ``obs``, before its action is sent."""
        ...

    def on_step(self, record: StepRecord, obs: Observation) -> None:
        """The record of a finished env step and the observation it led to."""
        ...


@dataclass
class EpisodeResult:
    """What one episode produced.

    Attributes:
        success: any recorded state succeeded.
        steps: env steps taken (zero step included).
        records: one StepRecord per env step.
        stop_reason: "success", "max_steps", "vlm_done", "world_done", "safety_stop" or
            "interrupted".
        first_success_step: the first step whose state succeeded, or None.
        final_observation: the last observation.
        stop_detail: the one-line reason of a "safety_stop" or "interrupted", else None.
        late_interventions: interventions after the last record (the signal that ended an
            "interrupted" episode).
    """

    success: bool
    steps: int
    records: list[StepRecord]
    stop_reason: StopReason
    first_success_step: int | None
    final_observation: Observation
    stop_detail: str | None = None
    late_interventions: list[dict[str, Any]] = field(default_factory=list)


def run_episode(
    env: Env,
    planner: Planner,
    task: Task,
    vlm: VLM | None = None,
    max_steps: int = 15,
    *,
    rng: np.random.Generator | None = None,
    seed: int | None = None,
    state: np.ndarray | None = None,
    on_step: Callable[[StepRecord], None] | None = None,
    first_zero_action: bool = True,
    stop_on_success: bool = True,
    stop_on_done: bool = True,
    keep_plans: bool = False,
    observers: Sequence[StepObserver] = (),
) -> EpisodeResult:
    """Runs one episode.

    Args:
        env: the world (``vlmpc.worlds.env.Env``).
        planner: plans each step; its carried μ_sub starts at ``planner.initial_mu_sub()``.
        task: goal image and/or instruction.
        vlm: asked φ_s only for ``done`` when the planner does not ask φ_s itself (the
            vp2-mppi baseline); None = no VLM stopping for such planners.
        max_steps: env steps in all, the zero-action step included; >= 1.
        rng: the planner's randomness (a fresh unseeded generator when None).
        seed, state: passed to ``env.reset``.
        on_step: called with each StepRecord as soon as it exists (logging, recording).
        first_zero_action: start with one zero-action step (VP² protocol).
        stop_on_success: stop at the first successful state (False runs to the limit).
        stop_on_done: stop when φ_s says the task is done.
        keep_plans: keep every PlanResult in the records (memory: N·T·A floats per step).
        observers: told of the reset, each plan before it is executed, and each step.
    """
    if max_steps < 1:
        raise ValueError(f"max_steps must be >= 1, got {max_steps}")
    rng = rng if rng is not None else np.random.default_rng()
    space = env.action_space
    obs = env.reset(seed=seed, state=state)
    for observer in observers:
        observer.on_reset(obs, task)
    records: list[StepRecord] = []
    first_success: int | None = None
    past = np.zeros((2, space.dim))  # a_{t-1}, a_t

    def record(rec: StepRecord, after: Observation) -> None:
        nonlocal first_success
        records.append(rec)
        if rec.success and first_success is None:
            first_success = rec.step
        if on_step is not None:
            on_step(rec)
        for observer in observers:
            observer.on_step(rec, after)

    reason: StopReason = "max_steps"
    detail: str | None = None
    late: list[dict[str, Any]] = []
    try:
        if first_zero_action:
            start = time.perf_counter()
            outcome = env.step(space.zeros())
            record(
                StepRecord(
                    0,
                    space.zeros(),
                    float("nan"),
                    outcome.success,
                    {"env": time.perf_counter() - start},
                    **_robot_fields(outcome.info),
                    observation=obs,
                    next_observation=outcome.observation,
                ),
                outcome.observation,
            )
            obs = outcome.observation
            detail = outcome.info.get("safety_stop")
        prev_image = obs.image
        mu_sub = planner.initial_mu_sub()
        while len(records) < max_steps and detail is None:
            if first_success is not None and stop_on_success:
                reason = "success"
                break
            plan, next_mu_sub = planner.plan(obs, prev_image, past, task, mu_sub, rng)
            done = plan.done
            if not planner.queries_direction and vlm is not None and stop_on_done:
                done = vlm.propose_direction(obs, task, space).done
            if done and stop_on_done:
                reason = "vlm_done"
                break
            for observer in observers:
                observer.on_plan(len(records), obs, plan)
            start = time.perf_counter()
            outcome = env.step(plan.action)
            env_s = time.perf_counter() - start
            past = np.stack([past[1], plan.action])
            shown = obs
            prev_image, obs, mu_sub = obs.image, outcome.observation, next_mu_sub
            world_notes = ["the world went unstable"] if outcome.info.get("unstable") else []
            record(
                StepRecord(
                    step=len(records),
                    action=plan.action,
                    chosen_cost=float(plan.total_cost[plan.chosen]),
                    success=outcome.success,
                    timings={**plan.timings, "env": env_s},
                    notes=list(plan.notes) + world_notes,
                    fallbacks=list(plan.fallbacks),
                    w_pixel=plan.w_pixel,
                    plan=plan if keep_plans else None,
                    **_robot_fields(outcome.info),
                    observation=shown,
                    next_observation=obs,
                ),
                obs,
            )
            detail = outcome.info.get("safety_stop")
            if outcome.info.get("done") and first_success is None and detail is None:
                reason = "world_done"
                break
        else:
            if first_success is not None and stop_on_success:
                reason = "success"
        if detail is not None:
            reason = "safety_stop"
    except StopSignal as signal:  # the robot is already stopped and disconnected
        reason, detail = "interrupted", str(signal)
        late = list(signal.interventions)
    return EpisodeResult(
        first_success is not None, len(records), records, reason, first_success, obs, detail, late
    )


def _robot_fields(info: dict[str, Any]) -> dict[str, Any]:
    """The StepRecord fields a robot's step info fills: the action sent, the interventions."""
    applied = info.get("applied")
    return {
        "applied": None if applied is None else np.asarray(applied, dtype=np.float64),
        "interventions": list(info.get("interventions", [])),
    }
