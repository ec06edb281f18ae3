"""The composition root shared by `vlmpc run`, `vlmpc eval` and `vlmpc bench planner`.

``build_episode(EpisodeConfig)`` turns one typed config into the objects of an episode: the env,
the VLM, the predictor, the planner, the task (goal image or instruction) and the reset state.
Nothing else in the package builds these parts for an entry point.

Two small decorators make an episode observable without touching the planner:

- ``RecordingPredictor`` keeps the videos of the last rollout (the planner returns none), so the
  per-step figure can show the best and worst predicted videos;
- ``MeteredVLM`` counts the calls and measures the latency of each question, keeps the last
  localisation (boxes drawn on the episode video) and, optionally, holds a slot of a
  cross-process limiter around each call (the cap on concurrent VLM calls of `vlmpc eval`).

Worlds: "robodesk" (the VP² tasks, goal instances from ``goals_dir``), "board" (the
language-instructed block board of `vlmpc.envs.board`: instance j is the start of
``BoardEnv.reset(seed=j)`` with its sampled instruction, or a fixed ``instruction``; no goal image,
so w_D = 0 and only the knowledge cost scores; planner preset "board", 200 env steps as Language
Table's evaluation) and "toy" (the 2-D point world of `vlmpc.envs.toy`, exact predictor and
privileged VLM, for tests and smoke runs).

Fields left None take the world's defaults (`WORLD_DEFAULTS`): task, goal, preset, max_steps.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import torch

from vlmpc.config import METHODS, ROBODESK_TRACKER, PlannerConfig, SamplingConfig, preset
from vlmpc.envs.base import Env, StepOutcome
from vlmpc.planner import Planner, build_planner
from vlmpc.prediction.predictor import Predictor
from vlmpc.types import ActionSpace, Observation, Task
from vlmpc.vlm.base import VLM, CostWeight, DirectionProposal, Localization

__all__ = [
    "BOARD_PRESETS",
    "INSTRUCTIONS",
    "TOY_TASKS",
    "WORLDS",
    "WORLD_DEFAULTS",
    "Episode",
    "EpisodeConfig",
    "MeteredVLM",
    "RecordingEnv",
    "RecordingPredictor",
    "build_episode",
    "planner_config",
]

TOY_TASKS: tuple[str, ...] = ("reach", "avoid")
WORLDS: tuple[str, ...] = ("robodesk", "board", "toy")
# world -> (task, goal, preset, max_steps) used for fields left None
WORLD_DEFAULTS: dict[str, tuple[str, str, str, int]] = {
    "robodesk": ("open_drawer", "image", "cpu", 15),
    "board": ("block_to_area", "language", "board", 200),
    "toy": ("reach", "image", "cpu", 15),
}
# The board's actions are metres within ±0.1: RoboDesk's presets (normalised units) saturate.
BOARD_PRESETS: tuple[str, ...] = ("board",)
DESK_PRESETS: tuple[str, ...] = ("cpu", "paper")
PIXEL_METHODS: tuple[str, ...] = ("vlmpc-pd", "vp2-mppi")

# One language instruction L per task (--goal language).
INSTRUCTIONS: dict[str, str] = {
    "push_red": "press the red button",
    "push_green": "press the green button",
    "push_blue": "press the blue button",
    "open_slide": "slide the sliding door on the shelf to the right",
    "open_drawer": "pull the drawer open",
    "upright_block_off_table": "push the upright block off the table",
    "flat_block_off_table": "push the flat block off the table",
    "reach": "move the red square onto the green square",
    "avoid": "move the red square onto the green square without touching the blue square",
}


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything that defines one episode.

    Attributes:
        env: "robodesk", "board" or "toy".
        task: a RoboDesk task (`vlmpc.envs.robodesk.TASKS`), a board task kind
            (`vlmpc.envs.board_tasks.TASK_KINDS`) or a toy task (`TOY_TASKS`); None = the
            instruction's kind on the board, else the world's default.
        goal: "image" (the instance's goal image G) or "language" (the instruction L); the board
            has language only. None = the world's default.
        vlm: a `vlmpc.vlm.make_vlm` spec ("oracle", "openai:gpt-4o", "replay:DIR", ...).
        predictor: "dmvfn" (DMVFN-Act) or "simulator" (the world itself: perfect, privileged).
        checkpoint: DMVFN-Act checkpoint directory; None = the packaged default; "untrained"
            = random weights (latency benchmarks only).
        preset: planner preset (`vlmpc.config.preset`): "cpu" or "paper" for RoboDesk and the
            toy, "board" for the board; None = the world's default.
        method: one of `vlmpc.config.METHODS`.
        instance: goal instance j (RoboDesk: row of the goal file; board and toy: reset seed).
        goals_dir: directory of the RoboDesk goal files.
        seed: the planner's random seed S.
        max_steps: env steps including the zero-action step (VP²: 15; Language Table: 200);
            None = the world's default.
        num_samples, horizon: override the preset's N and T (None keeps them).
        quality: RoboDesk render quality preset.
        vlm_cache: reply cache directory for network VLMs (shared by parallel episodes).
        vlm_log: JSONL call log for network VLMs.
        device: torch device of the predictor; None = CUDA when present, else CPU.
        instruction: board only: a fixed instruction (parsed by
            `vlmpc.envs.board_tasks.parse_instruction`) instead of the instance's sampled one.
        image_size: board only: side of the observation in pixels, in [32, 512]; None = the
            DMVFN-Act checkpoint's size, or 96 with the simulator predictor.
    """

    env: Literal["robodesk", "board", "toy"] = "robodesk"
    task: str | None = None
    goal: Literal["image", "language"] | None = None
    vlm: str = "oracle"
    predictor: Literal["dmvfn", "simulator"] = "dmvfn"
    checkpoint: str | None = None
    preset: str | None = None
    method: str = "vlmpc"
    instance: int = 0
    goals_dir: str = "goals/robodesk"
    seed: int = 0
    max_steps: int | None = None
    num_samples: int | None = None
    horizon: int | None = None
    quality: str = "fast"
    vlm_cache: str | None = None
    vlm_log: str | None = None
    device: str | None = None
    instruction: str | None = None
    image_size: int | None = None

    def __post_init__(self) -> None:
        if self.env not in WORLDS:
            raise ValueError(f"EpisodeConfig.env must be one of {WORLDS}, got {self.env!r}")
        self._resolve_defaults()
        if self.env == "toy" and self.task not in TOY_TASKS:
            raise ValueError(f"EpisodeConfig.task must be one of {TOY_TASKS}, got {self.task!r}")
        if self.env == "board":
            self._check_board()
        elif self.instruction is not None or self.image_size is not None:
            raise ValueError("EpisodeConfig.instruction and image_size apply to env 'board' only")
        if self.goal not in ("image", "language"):
            raise ValueError(f"EpisodeConfig.goal must be 'image' or 'language', got {self.goal!r}")
        if self.predictor not in ("dmvfn", "simulator"):
            raise ValueError(
                f"EpisodeConfig.predictor must be 'dmvfn' or 'simulator', got {self.predictor!r}"
            )
        if self.method not in METHODS:
            raise ValueError(f"EpisodeConfig.method must be one of {METHODS}, got {self.method!r}")
        presets = BOARD_PRESETS if self.env == "board" else DESK_PRESETS
        if self.preset not in presets:
            raise ValueError(
                f"EpisodeConfig.preset must be one of {presets} for env {self.env!r}, "
                f"got {self.preset!r}"
            )
        if self.instance < 0:
            raise ValueError(f"EpisodeConfig.instance must be >= 0, got {self.instance}")
        if self.max_steps is None or self.max_steps < 1:
            raise ValueError(f"EpisodeConfig.max_steps must be >= 1, got {self.max_steps}")
        for name in ("num_samples", "horizon"):
            value = getattr(self, name)
            if value is not None and value < 1:
                raise ValueError(f"EpisodeConfig.{name} must be >= 1 or None, got {value}")
        if self.goal == "language" and self.method in PIXEL_METHODS:
            if self.env == "board":
                raise ValueError(
                    f"method {self.method!r} scores pixels against a goal image; the board's "
                    "tasks are language instructions without goal images (use vlmpc, vlmpc-rs "
                    "or vlmpc-vs)"
                )
            raise ValueError(f"method {self.method!r} uses the pixel cost and needs --goal image")

    def _resolve_defaults(self) -> None:
        task, goal, preset_name, max_steps = WORLD_DEFAULTS[self.env]
        if self.task is None and self.env == "board" and self.instruction is not None:
            from vlmpc.envs.board_tasks import parse_instruction

            task = parse_instruction(self.instruction).kind
        for name, default in (
            ("task", task),
            ("goal", goal),
            ("preset", preset_name),
            ("max_steps", max_steps),
        ):
            if getattr(self, name) is None:
                object.__setattr__(self, name, default)

    def _check_board(self) -> None:
        from vlmpc.envs.board_tasks import TASK_KINDS, parse_instruction

        if self.task not in TASK_KINDS:
            raise ValueError(
                f"EpisodeConfig.task must be a board task kind {TASK_KINDS}, got {self.task!r}"
            )
        if self.goal != "language":
            raise ValueError(
                "EpisodeConfig.goal must be 'language' on the board: its tasks are instructions "
                "without goal images"
            )
        if self.instruction is not None:
            kind = parse_instruction(self.instruction).kind
            if kind != self.task:
                raise ValueError(
                    f"EpisodeConfig.instruction {self.instruction!r} is a {kind} task, "
                    f"not {self.task}"
                )
        if self.image_size is not None and not 32 <= self.image_size <= 512:
            raise ValueError(
                f"EpisodeConfig.image_size must be in [32, 512] or None, got {self.image_size}"
            )


def planner_config(
    preset_name: str,
    method: str,
    num_samples: int | None = None,
    horizon: int | None = None,
    action_dim: int | None = None,
) -> PlannerConfig:
    """The planner config of a preset and method.

    "vp2-mppi" takes N and T from the preset and VP²'s σ, β, γ and weights (`preset("vp2")`); its
    σ is per RoboDesk axis, so a world with another ``action_dim`` gets VP²'s translation σ = 0.5
    on every axis.
    """
    base = preset(preset_name)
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
    return replace(base, sampling=sampling).with_method(method)  # type: ignore[arg-type]


class RecordingPredictor:
    """A `Predictor` that forwards to ``inner`` and keeps the last rollout's videos.

    Attributes:
        last_videos: (N, T, 3, H, W) float32 on the CPU, or None before the first rollout.
        calls: number of rollouts.
    """

    def __init__(self, inner: Predictor) -> None:
        self.inner = inner
        self.last_videos: torch.Tensor | None = None
        self.calls = 0

    def rollout(
        self, context: np.ndarray, past_actions: np.ndarray, candidates: np.ndarray
    ) -> torch.Tensor:
        videos = self.inner.rollout(context, past_actions, candidates)
        self.calls += 1
        self.last_videos = videos.detach().to("cpu") if isinstance(videos, torch.Tensor) else None
        return videos


class RecordingEnv:
    """An `Env` that forwards to ``inner`` and keeps every observation of the episode.

    Attributes:
        observations: the reset observation, then one per step.
    """

    def __init__(self, inner: Env) -> None:
        self.inner = inner
        self.action_space = inner.action_space
        self.task = inner.task
        self.image_size = inner.image_size
        self.observations: list[Observation] = []

    def reset(self, seed: int | None = None, state: np.ndarray | None = None) -> Observation:
        obs = self.inner.reset(seed=seed, state=state)
        self.observations = [obs]
        return obs

    def step(self, action: np.ndarray) -> StepOutcome:
        outcome = self.inner.step(action)
        self.observations.append(outcome.observation)
        return outcome

    def get_state(self) -> np.ndarray:
        return self.inner.get_state()

    def set_state(self, state: np.ndarray) -> None:
        self.inner.set_state(state)

    def is_success(self) -> bool:
        return self.inner.is_success()

    def observe(self) -> Observation:
        return self.inner.observe()

    def close(self) -> None:
        self.inner.close()


@dataclass
class QuestionStats:
    """Calls and seconds of one VLM question."""

    calls: int = 0
    seconds: float = 0.0


class MeteredVLM:
    """A `VLM` that forwards to ``inner``, timing each question (see the module docstring).

    Args:
        inner: the VLM.
        limiter: a callable returning a context manager held around each call (a cross-process
            slot), or None for no cap.
    """

    def __init__(
        self,
        inner: VLM,
        limiter: Callable[[], AbstractContextManager[Any]] | None = None,
    ) -> None:
        self.inner = inner
        self.limiter = limiter
        self.questions: dict[str, QuestionStats] = {}
        self.last_localization: Localization | None = None

    def reset(self) -> None:
        """Resets the inner VLM's episode state (the counters are kept)."""
        reset = getattr(self.inner, "reset", None)
        if callable(reset):
            reset()

    @property
    def calls(self) -> int:
        return sum(q.calls for q in self.questions.values())

    @property
    def seconds(self) -> float:
        return sum(q.seconds for q in self.questions.values())

    def snapshot(self) -> tuple[int, float]:
        """(calls, seconds) so far, to difference per step."""
        return self.calls, self.seconds

    def _timed(self, question: str, call: Callable[[], Any]) -> Any:
        guard = self.limiter() if self.limiter is not None else nullcontext()
        with guard:
            start = time.perf_counter()
            reply = call()
            elapsed = time.perf_counter() - start
        stats = self.questions.setdefault(question, QuestionStats())
        stats.calls += 1
        stats.seconds += elapsed
        return reply

    def propose_direction(
        self, obs: Observation, task: Task, action_space: ActionSpace
    ) -> DirectionProposal:
        reply: DirectionProposal = self._timed(
            "direction", lambda: self.inner.propose_direction(obs, task, action_space)
        )
        return reply

    def localize(self, obs: Observation, task: Task) -> Localization:
        reply: Localization = self._timed("localize", lambda: self.inner.localize(obs, task))
        self.last_localization = reply
        return reply

    def choose_weight(self, obs: Observation, task: Task) -> CostWeight:
        reply: CostWeight = self._timed("weight", lambda: self.inner.choose_weight(obs, task))
        return reply


@dataclass
class Episode:
    """The built objects of one episode.

    Attributes:
        config: what was built.
        env: the world, recording its observations.
        planner: the planner (its predictor is ``recorder``).
        vlm: the metered VLM (None for "vp2-mppi", which asks no VLM).
        recorder: the predictor, recording its last rollout.
        task: the task handed to the planner.
        goal_image: the instance's goal image (also for language tasks, for the figures).
        reset_state: the start state ``run_episode`` resets to.
        description: what the report must state (VLM, predictor, checkpoint, preset, N, T).
    """

    config: EpisodeConfig
    env: RecordingEnv
    planner: Planner
    vlm: MeteredVLM | None
    recorder: RecordingPredictor
    task: Task
    goal_image: np.ndarray | None
    reset_state: np.ndarray
    description: dict[str, Any] = field(default_factory=dict)

    def rng(self) -> np.random.Generator:
        """The planner's generator, a pure function of (seed, task, instance)."""
        return np.random.default_rng(
            [self.config.seed, _task_index(self.config), self.config.instance]
        )

    def close(self) -> None:
        self.env.close()


def _task_index(config: EpisodeConfig) -> int:
    task = str(config.task)
    if config.env == "toy":
        return TOY_TASKS.index(task)
    if config.env == "board":
        from vlmpc.envs.board_tasks import TASK_KINDS

        return TASK_KINDS.index(task)
    from vlmpc.envs.robodesk import TASKS

    return TASKS.index(task)


def describe_vlm(spec: str) -> str:
    """A human label: privileged oracle, or the named model."""
    if spec.strip() == "oracle":
        return "privileged oracle (simulator segmentation + task knowledge; not a VLM result)"
    if spec.startswith("replay:"):
        return f"recorded VLM replies ({spec})"
    return f"model {spec}"


def load_dmvfn(
    checkpoint: str | None, device: str | None = None, world: str = "robodesk"
) -> Predictor:
    """DMVFN-Act's predictor from ``checkpoint`` (None = the one shipped for ``world``).

    Args:
        checkpoint: a checkpoint directory; None or "default" for the shipped one; "untrained" for
            freshly initialised weights of the default architecture (latency benchmarks only:
            every block runs, so the cost equals a trained default model's).
        device: torch device; None = CUDA when present, else CPU.
    """
    from vlmpc.prediction.rollout import DMVFNActPredictor

    dev = device or ("cuda" if torch.cuda.is_available() else "cpu")
    if checkpoint == "untrained":
        from vlmpc.envs.robodesk import ACTION_SPACE
        from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
        from vlmpc.prediction.normalization import ActionNorm

        dim = ACTION_SPACE.dim
        model = DMVFNAct(DMVFNActConfig(action_dim=dim))
        return DMVFNActPredictor(model, ActionNorm((0.0,) * dim, (1.0,) * dim), dev)
    if checkpoint in (None, "default"):
        return DMVFNActPredictor.load_default(dev, world=world)
    return DMVFNActPredictor.load(checkpoint, dev)


def _build_toy(config: EpisodeConfig) -> tuple[Env, Predictor, VLM, Task, np.ndarray]:
    from vlmpc.envs.toy import ToyOracleVLM, ToyPointEnv, ToyPredictor

    if config.vlm.strip() != "oracle":
        raise ValueError("the toy world only has its privileged oracle VLM (--vlm oracle)")
    name = str(config.task)
    env = ToyPointEnv(with_obstacle=name == "avoid", task=name)
    env.reset(seed=config.instance)
    start = env.get_state()
    goal_task = env.goal_task()
    task = Task(name, INSTRUCTIONS[name], goal_task.goal_image)
    return env, ToyPredictor(env), ToyOracleVLM(), task, start


def _build_robodesk(
    config: EpisodeConfig,
) -> tuple[Env, Predictor, VLM | None, Task, np.ndarray]:
    from vlmpc.envs.robodesk import RoboDeskEnv
    from vlmpc.envs.robodesk_goals import load_goals
    from vlmpc.vlm.factory import make_vlm

    name = str(config.task)
    goals = load_goals(config.goals_dir, name)
    if config.instance >= len(goals):
        raise ValueError(
            f"--instance must be in [0, {len(goals) - 1}] for {config.goals_dir}/{config.task}.npz,"
            f" got {config.instance}"
        )
    oracle = config.vlm.strip() == "oracle"
    env = RoboDeskEnv(name, image_size=64, quality=config.quality, boxes=oracle)
    predictor: Predictor
    if config.predictor == "simulator":
        from vlmpc.prediction.simulator import make_simulator_predictor

        predictor = make_simulator_predictor(env)
    else:
        predictor = load_dmvfn(config.checkpoint, config.device)
    vlm: VLM | None = None
    if config.method != "vp2-mppi":
        vlm = make_vlm(
            config.vlm, world="robodesk", cache_dir=config.vlm_cache, log_path=config.vlm_log
        )
    task = Task(name, INSTRUCTIONS[name], goals.goal_images[config.instance])
    return env, predictor, vlm, task, goals.start_states[config.instance]


def _build_board(config: EpisodeConfig) -> tuple[Env, Predictor, VLM | None, Task, np.ndarray]:
    from vlmpc.envs.board import ACTION_SPACE, BoardEnv
    from vlmpc.vlm.factory import make_vlm

    predictor: Predictor | None = None
    size = config.image_size
    if config.predictor == "dmvfn":
        if config.checkpoint == "untrained":
            from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
            from vlmpc.prediction.normalization import ActionNorm
            from vlmpc.prediction.rollout import DMVFNActPredictor

            model = DMVFNAct(DMVFNActConfig(action_dim=ACTION_SPACE.dim, image_size=size or 96))
            dev = config.device or ("cuda" if torch.cuda.is_available() else "cpu")
            norm = ActionNorm.from_bounds(ACTION_SPACE.low, ACTION_SPACE.high, ACTION_SPACE.names)
            dmvfn = DMVFNActPredictor(model, norm, dev)
        else:
            loaded = load_dmvfn(config.checkpoint, config.device, world="board")
            from vlmpc.prediction.rollout import DMVFNActPredictor

            assert isinstance(loaded, DMVFNActPredictor)
            dmvfn = loaded
        if dmvfn.action_dim != ACTION_SPACE.dim:
            raise ValueError(
                f"checkpoint {config.checkpoint} predicts {dmvfn.action_dim} action axes; the "
                f"board has {ACTION_SPACE.dim} (dx, dy)"
            )
        if size is not None and size != dmvfn.image_size:
            raise ValueError(
                f"--image-size {size} differs from the checkpoint's image size {dmvfn.image_size}"
            )
        size = dmvfn.image_size
        predictor = dmvfn
    oracle = config.vlm.strip() == "oracle"
    env = BoardEnv(
        str(config.task), instruction=config.instruction, image_size=size or 96, boxes=oracle
    )
    env.reset(seed=config.instance)
    start = env.get_state()
    if predictor is None:
        from vlmpc.prediction.simulator import make_simulator_predictor

        predictor = make_simulator_predictor(env)
    vlm: VLM | None = None
    if config.method != "vp2-mppi":
        vlm = make_vlm(
            config.vlm, world="board", cache_dir=config.vlm_cache, log_path=config.vlm_log
        )
    return env, predictor, vlm, env.current_task(), start


def build_episode(
    config: EpisodeConfig,
    vlm_limiter: Callable[[], AbstractContextManager[Any]] | None = None,
) -> Episode:
    """Builds the env, predictor, VLM, planner, task and reset state of ``config``.

    Args:
        config: the episode.
        vlm_limiter: held around each VLM call (see `MeteredVLM`).
    """
    if config.env == "toy":
        env, predictor, inner_vlm, full_task, start = _build_toy(config)
        inner: VLM | None = None if config.method == "vp2-mppi" else inner_vlm
    elif config.env == "board":
        env, predictor, inner, full_task, start = _build_board(config)
    else:
        env, predictor, inner, full_task, start = _build_robodesk(config)
    goal_image = full_task.goal_image
    if config.goal == "language":
        task = Task(full_task.name, full_task.instruction, None)
    else:
        task = Task(full_task.name, None, goal_image)
    recorder = RecordingPredictor(predictor)
    vlm = MeteredVLM(inner, vlm_limiter) if inner is not None else None
    pconf = planner_config(
        str(config.preset), config.method, config.num_samples, config.horizon, env.action_space.dim
    )
    if config.env == "robodesk":
        pconf = replace(pconf, tracker=ROBODESK_TRACKER)
    planner = build_planner(pconf, vlm, recorder, env.action_space)
    checkpoint = config.checkpoint or ("default" if config.predictor == "dmvfn" else None)
    if config.env == "toy":
        kind, checkpoint = "toy world's exact predictor (privileged)", None
    elif config.predictor == "simulator":
        kind = "simulator (perfect predictor, privileged)"
    else:
        kind = "DMVFN-Act" + (" (UNTRAINED weights)" if config.checkpoint == "untrained" else "")
    description: dict[str, Any] = {
        "vlm": config.vlm,
        "vlm_kind": describe_vlm(config.vlm) if vlm is not None else "none (vp2-mppi asks no VLM)",
        "predictor": "toy" if config.env == "toy" else config.predictor,
        "predictor_kind": kind,
        "checkpoint": checkpoint,
        "preset": config.preset,
        "num_samples": pconf.sampling.num_samples,
        "horizon": pconf.sampling.horizon,
    }
    if kind.startswith("DMVFN-Act") and config.checkpoint != "untrained":
        from vlmpc.prediction.checkpoint import checkpoint_identity
        from vlmpc.prediction.rollout import checkpoint_dir

        where = checkpoint_dir(checkpoint, "board" if config.env == "board" else "robodesk")
        description["checkpoint_id"] = checkpoint_identity(where)
    if config.env == "board":
        description["instruction"] = full_task.instruction
        description["image_size"] = env.image_size
    return Episode(
        config,
        RecordingEnv(env),
        planner,
        vlm,
        recorder,
        task,
        goal_image,
        start,
        description,
    )
