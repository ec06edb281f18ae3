"""The composition root shared by `vlmpc run`, `vlmpc eval` and `vlmpc bench planner`.

``build_episode(EpisodeConfig, robot=None)`` turns one typed config into the objects of an
episode: the env, the VLM, the predictor, the planner, the task (goal image or instruction) and
the reset state; entered once per episode, in simulation and on a robot (``robot``: the
`RobotOptions` of ``vlmpc run --robot``, whose own parts come from `vlmpc.evaluation.robot_run`).
Nothing else in the package builds these parts for an entry point. What is particular to a world
comes from its registration (`vlmpc.worlds`): this module names no world.

The configs it builds from (`RunOptions`, `EpisodeConfig`, `RobotOptions`) are declared in
`vlmpc.evaluation.options`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from vlmpc.config import PlannerConfig, SamplingConfig, apply_overrides, preset
from vlmpc.evaluation.describe import describe_episode, instance_identity
from vlmpc.evaluation.goal_image import goal_in_look, goal_resize
from vlmpc.evaluation.metering import MeteredVLM, RecordingPredictor
from vlmpc.evaluation.options import (
    PIXEL_METHODS,
    EpisodeConfig,
    RobotOptions,
    RunOptions,
    options_of,
    resolve_options,
)
from vlmpc.planner import Planner, build_planner
from vlmpc.prediction.predictor import Predictor
from vlmpc.types import GOAL_STEP, Box, Observation, Task
from vlmpc.vlm.base import VLM
from vlmpc.worlds import World, WorldBuild
from vlmpc.worlds.env import Env, Simulator

__all__ = [
    "PIXEL_METHODS",
    "Episode",
    "EpisodeConfig",
    "RunOptions",
    "build_episode",
    "options_of",
    "planner_config",
    "resolve_options",
]


def planner_config(
    preset_name: str,
    method: str,
    num_samples: int | None = None,
    horizon: int | None = None,
    action_dim: int | None = None,
    world: World | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> PlannerConfig:
    """The planner config of a preset and method, with N, T and dotted overrides applied.

    "vlm-direction" is one sample at σ = 0, w_sub = 0 and w_VLM = 1 and no fixed candidate (the
    VLM's direction alone, a full sign step per step: at the presets' w_VLM = 0.5 it moves at
    half speed and flatters the planner, `docs/results/synthetic/`);
    "vlmpc-rs" samples around zero with λ = 0 (no μ_VLM, μ_sub or guide prior: the paper's
    random sampling). "vp2-mppi" takes N and T from the preset and VP²'s σ, β, γ and weights
    (`preset("vp2")`); its σ is per RoboDesk axis, so a world with another ``action_dim`` gets
    VP²'s translation σ = 0.5 on every axis. A world's own presets (`World.planner_presets`)
    come before the generic.
    """
    own = world.planner_presets if world is not None else {}
    base = own[preset_name] if preset_name in own else preset(preset_name)
    sampling: SamplingConfig = base.sampling
    if method == "vp2-mppi":
        vp2 = preset("vp2")
        sigma = vp2.sampling.sigma
        if action_dim is not None and len(sigma) != action_dim:
            sigma = (0.5,)
        sampling = replace(
            vp2.sampling,
            num_samples=sampling.num_samples,
            horizon=sampling.horizon,
            sigma=sigma,
        )
        base = replace(vp2, sampling=sampling)
    if num_samples is not None:
        sampling = replace(sampling, num_samples=num_samples)
    if horizon is not None:
        sampling = replace(sampling, horizon=horizon)
    if method == "vlm-direction":  # the direction alone: one sample, exactly w_VLM·μ_VLM
        sampling = replace(
            sampling, num_samples=1, sigma=(0.0,), w_sub=0.0, w_vlm=1.0, fixed_candidate=None
        )
    if method == "vlmpc-rs":  # random sampling: no μ_VLM, no μ_sub, no pull toward μ_t
        base = replace(base, rs_drop_mu_sub=True, cost=replace(base.cost, guide_weight=0.0))
    if world is not None and world.tracker is not None:
        base = replace(base, tracker=world.tracker)
    config = replace(base, sampling=sampling).with_method(method)  # type: ignore[arg-type]
    return apply_overrides(config, overrides or {})


@dataclass
class Episode:
    """The built objects of one episode.

    Attributes:
        config: what was built.
        env: the world's env, or the robot's (`vlmpc.robots.env.RobotEnv`).
        planner: the planner (its predictor is ``recorder``).
        vlm: the metered VLM (None for "vp2-mppi", which asks no VLM).
        recorder: the predictor, counting rollouts (and keeping videos for figures).
        task: the task handed to the planner.
        goal_image: the instance's goal image (also for language tasks, for the figures).
        reset_state: the start state ``run_episode`` resets to.
        description: what the report must state (VLM, predictor, checkpoint, preset, N, T).
        goal_state: the instance's goal state where the world stores one (privileged: grading
            only, `vlmpc bench ranking`), else None.
    """

    config: EpisodeConfig
    env: Env
    planner: Planner
    vlm: MeteredVLM | None
    recorder: RecordingPredictor
    task: Task
    goal_image: np.ndarray | None
    reset_state: np.ndarray
    description: dict[str, Any] = field(default_factory=dict)
    goal_state: np.ndarray | None = None

    def rng(self) -> np.random.Generator:
        """The planner's generator, a pure function of (seed, task, instance)."""
        index = self.config.world.task_index(str(self.config.task))
        return np.random.default_rng([self.config.seed, index, self.config.instance])

    def close(self) -> None:
        self.env.close()


def load_dmvfn(checkpoint: str | None, device: str | None, world: World) -> Predictor:
    """DMVFN-Act's predictor from ``checkpoint`` (None = the one shipped for ``world``).

    Args:
        checkpoint: a checkpoint directory; None or "default" for the world's shipped one;
            "untrained" for freshly initialised weights of the default architecture at the
            world's image size (latency benchmarks only: every block runs, so the cost equals a
            trained default model's).
        device: torch device spec; None = CUDA when present, else CPU.
        world: the world the predictor is for (its action space and shipped checkpoint).
    """
    from vlmpc.devices import resolve_device
    from vlmpc.prediction.rollout import DMVFNActPredictor

    dev = resolve_device(device or "auto")
    space = world.action_space
    if checkpoint == "untrained":
        from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
        from vlmpc.prediction.normalization import ActionNorm

        model = DMVFNAct(DMVFNActConfig(action_dim=space.dim, image_size=world.image_size))
        norm = ActionNorm.from_bounds(space.low, space.high, space.names)
        return DMVFNActPredictor(model, norm, dev)
    where = world.checkpoint if checkpoint in (None, "default") else checkpoint
    if where is None:
        raise ValueError(f"the {world.name} world ships no DMVFN-Act checkpoint: pass --checkpoint")
    predictor = DMVFNActPredictor.load(where, dev)
    if predictor.action_dim != space.dim:
        raise ValueError(
            f"checkpoint {where} predicts {predictor.action_dim} action axes; {world.name} has "
            f"{space.dim} ({', '.join(space.names)})"
        )
    return predictor


def _predictor(config: EpisodeConfig, spec: World) -> tuple[Predictor | None, int | None]:
    """DMVFN-Act (and its frame size) when asked for; the simulator is built after the env."""
    if config.predictor != "dmvfn" or spec.privileged_predictor is not None:
        return None, None
    dmvfn = load_dmvfn(config.checkpoint, config.device, spec)
    return dmvfn, int(getattr(dmvfn, "image_size", 0)) or None


def build_episode(
    config: EpisodeConfig,
    vlm_limiter: Callable[[], AbstractContextManager[Any]] | None = None,
    keep_videos: bool = False,
    robot: RobotOptions | None = None,
) -> Episode:
    """Builds the env, predictor, VLM, planner, task and reset state of ``config``: the one
    composition of an episode, in simulation and on a robot.

    Args:
        config: the episode.
        vlm_limiter: held around each VLM call (see `MeteredVLM`).
        keep_videos: keep each rollout's videos on the CPU (for figures).
        robot: run on this robot (`vlmpc.evaluation.robot_run`: behind the safety layer, not
            yet connected; DMVFN-Act predicts, φ_s's silence holds the arm) in place of the
            world's env; ``config.env`` is its simulated twin. None: simulate.
    """
    spec = config.world
    if robot is not None and robot.robot is not None:
        parts = _robot_parts(config, spec, robot)
    else:
        parts = _world_parts(config, spec)
    inner: VLM | None = None
    if config.method != "vp2-mppi":
        inner = parts.vlm if parts.vlm is not None else make_episode_vlm(config, spec)
    recorder = RecordingPredictor(parts.predictor, keep=keep_videos)
    vlm = MeteredVLM(inner, vlm_limiter) if inner is not None else None
    pconf = planner_config(
        str(config.preset),
        config.method,
        config.num_samples,
        config.horizon,
        parts.space.dim,
        spec,
        config.planner,
    )
    planner: Planner = build_planner(pconf, vlm, recorder, parts.space)
    if parts.wrap is not None:
        planner = parts.wrap(planner)
    description = describe_episode(config, spec, pconf, parts.own_predictor)
    description.update(parts.details)
    task = parts.task
    if pconf.cost.goal_box_weight > 0 or config.vlm_image_size is not None:
        task = with_goal_view(task, parts.env, parts.goal_state)
    return Episode(
        config,
        parts.env,
        planner,
        vlm,
        recorder,
        task,
        parts.goal_image,
        parts.start,
        description,
        parts.goal_state,
    )


def with_goal_view(task: Task, env: Env, goal_state: np.ndarray | None) -> Task:
    """The task with its goal image as an observation for φ_C on G (``Task.goal_view``): where
    the world stores the goal state, with the simulator's knowledge of it (its boxes, scaled to
    G), which only privileged parts and the synthetic VLM's detector read, and the VLM's larger
    frame of it where the env renders one. The env is reset to the goal state for that; the
    episode resets it to its start next."""
    if task.goal_image is None or goal_state is None:
        return task
    seen = env.reset(state=goal_state)
    (h, w), (h0, w0) = task.goal_image.shape[:2], seen.image.shape[:2]
    sx, sy = w / w0, h / h0
    privileged = replace(
        seen.privileged,
        boxes={
            n: b.scale(sx, sy) if isinstance(b, Box) else b
            for n, b in seen.privileged.boxes.items()
        },
    )
    view = Observation(
        image=task.goal_image, step=GOAL_STEP, privileged=privileged, vlm_image=seen.vlm_image
    )
    return replace(task, goal_view=view)


@dataclass
class _Parts:
    """What a world (or a robot) gives an episode, besides what every episode builds.

    Attributes:
        env: the env of the control loop.
        predictor: the predictor of the planner.
        space: the planner's action space.
        task: the task handed to the planner.
        goal_image: the goal image of the figures (also for language tasks), or None.
        start: the state ``run_episode`` resets to (None on a robot).
        details: what the record adds to `describe_episode`'s fields.
        vlm: a VLM of the world's own, or None.
        goal_state: the instance's goal state where the world stores one, else None.
        own_predictor: ``predictor`` is the world's own.
        wrap: what the planner is wrapped in (a robot holds still when φ_s is silent), or None.
    """

    env: Env
    predictor: Predictor
    space: Any
    task: Task
    goal_image: np.ndarray | None
    start: Any
    details: dict[str, Any]
    vlm: VLM | None = None
    goal_state: np.ndarray | None = None
    own_predictor: bool = False
    wrap: Callable[[Planner], Planner] | None = None


def _world_parts(config: EpisodeConfig, spec: World) -> _Parts:
    """The simulated world's env, predictor and task instance (goal image in the run's look)."""
    dmvfn, size = _predictor(config, spec)
    built = spec.build(config.request(predictor_size=size))
    predictor = _world_predictor(built, dmvfn, spec)
    identity = instance_identity(built.start, built.task)  # the goal file's instance, any look
    full, looks = goal_in_look(config, spec, built)
    task = (
        Task(full.name, full.instruction, None)
        if config.goal == "language"
        else Task(full.name, None, full.goal_image)
    )
    details = {
        **built.details,
        "goals_dir": config.goals_dir,
        "instance_sha256": identity,
        **looks,
        **goal_resize(task.goal_image, predictor, built.env, config),
    }
    return _Parts(
        built.env,
        predictor,
        built.env.action_space,
        task,
        full.goal_image,
        built.start,
        details,
        built.vlm,
        built.goal_state,
        built.predictor is not None,
    )


def _robot_parts(config: EpisodeConfig, spec: World, robot: RobotOptions) -> _Parts:
    """The robot's env (`vlmpc.evaluation.robot_run.robot_parts`), DMVFN-Act and the task."""
    from vlmpc.evaluation.robot_run import HoldWithoutAnswer, robot_parts

    parts = robot_parts(config, robot)
    env = parts.env
    predictor = load_dmvfn(config.checkpoint, config.device, spec)
    full = parts.task  # a robot's goal-image task keeps its instruction
    task = Task(full.name, full.instruction, None) if config.goal == "language" else full
    if task.goal_image is None and task.instruction is None:
        raise ValueError("--goal image needs --goal-image FILE")
    return _Parts(
        env,
        predictor,
        spec.action_space,
        task,
        parts.goal_image,
        None,
        parts.details,
        wrap=lambda planner: HoldWithoutAnswer(planner, env),
    )


def _world_predictor(built: WorldBuild, dmvfn: Predictor | None, spec: World) -> Predictor:
    """The world's own predictor, else DMVFN-Act, else the simulator copy of the built env."""
    if built.predictor is not None:
        return built.predictor
    if dmvfn is not None:
        return dmvfn
    if not spec.supports("copy") or not isinstance(built.env, Simulator):
        raise ValueError(f"the {spec.name} world has no simulator copy: use --predictor dmvfn")
    from vlmpc.prediction.simulator import SimulatorPredictor

    return SimulatorPredictor(built.env, spec.copy(built.env))


def make_episode_vlm(config: EpisodeConfig, spec: World) -> VLM:
    from vlmpc.vlm.factory import make_vlm

    return make_vlm(
        str(config.vlm),
        world=spec.name,
        knowledge={spec.name: spec.oracle} if spec.oracle is not None else {},
        axis_hints=dict(spec.axis_hints) if spec.axis_hints is not None else None,
        cache_dir=config.vlm_cache,
        log_path=config.vlm_log,
    )
