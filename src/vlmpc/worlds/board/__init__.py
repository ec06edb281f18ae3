"""World "board": the language-instructed block board (Language-Table geometry), registered once.

Its tasks are language instructions without goal images (w_D = 0: the knowledge cost alone),
instance j is the start of ``BoardEnv.reset(seed=j)`` with its sampled instruction (or a fixed
``--instruction``, parsed into its task kind; the episode record states the parse as
``parsed_goal``), the planner preset is "board" (below) and an episode has at most 200 env steps,
as in Language Table's evaluation. Observations are square, 96 px by default (the simulator
predictor) or the DMVFN-Act checkpoint's size. The env is `vlmpc.worlds.board.env` (imported only
when a world is built).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vlmpc.config import PlannerConfig, SamplingConfig
from vlmpc.types import Box, Observation
from vlmpc.vlm.knowledge import Guide
from vlmpc.worlds import CollectPolicy, RecordedStates, World, WorldBuild, WorldRequest, register
from vlmpc.worlds.board.scene import BOARD_X, BOARD_Y
from vlmpc.worlds.board.tasks import ACTION_SPACE, INSTRUCTIONS, NAME, TASK_KINDS
from vlmpc.worlds.policies import AR1Walk, RandomAR1Policy
from vlmpc.worlds.states import EnvStates

SIM_IMAGE_SIZE = 96  # blocks are ≈ 6 px across at 96 px, only ≈ 4 px at 64
EDGE_MARGIN = 0.05  # metres: the random walker turns back this far from the rim
_CHECKPOINT = Path(__file__).resolve().parents[2] / "assets" / "checkpoints" / NAME

# The board's actions are metres within ±0.1: w_m = 0.02 m, σ = 0.005 m, AR(1) β = 0.5, N = 24,
# T = 3. The oracle driving the board by its signs alone succeeded 3/3 per task kind at 0.02 m
# sign steps and 0/3 on three kinds at ±0.1 m (the pusher itself pushes 2.5 cm a step), so μ_VLM
# must be a 2 cm step. σ: with the simulator predictor and the oracle, block_to_area instance 0
# took 133 planned steps at σ = 0.01 m, 38 at σ = 0.005, 27 at σ = 0.003 (signs alone: 26): a
# wider σ lets the knowledge cost pull the effector off the pusher's path around the block, and
# μ_sub carries that pull to the next step; σ = 0.005 solved separate and block_to_block
# instance 0 in 26 and 15 steps. N·T = 72 board steps of ≈ 10 ms for the simulator predictor
# keep a planning step near a second on 2 cores.
PRESET = PlannerConfig(
    sampling=SamplingConfig(num_samples=24, horizon=3, sigma=(0.005,), w_move=0.02, ar_beta=0.5)
)


def _guide(label: str, multi_stage: bool) -> Guide:
    return Guide(label, multi_stage=multi_stage, dead_zone_m=0.005, object_key="subgoal_block")


ORACLE: dict[str, Guide] = {
    "block_to_area": _guide("push the block to the area", multi_stage=False),
    "block_to_block": _guide("push the block next to the other block", multi_stage=False),
    "separate": _guide("push the block away from the other block", multi_stage=False),
    "all_to_areas": _guide("push every block to a different area", multi_stage=True),
}


# The random explorer (`vlmpc.worlds.policies`) in the board's units: Δ(x, y) in metres within
# ±0.1, σ = 0.05 m, turned back (metre for metre) before the board's rim; no gripper.
WALK = AR1Walk(
    axes=2,
    low=(BOARD_X[0] + EDGE_MARGIN, BOARD_Y[0] + EDGE_MARGIN),
    high=(BOARD_X[1] - EDGE_MARGIN, BOARD_Y[1] - EDGE_MARGIN),
    metres_per_unit=1.0,
    sigma=0.05,
    bound=0.1,
)


class BoardRandomPolicy(RandomAR1Policy):
    """The board's random explorer (``WALK``) at σ = ``sigma`` m and β = ``beta``."""

    def __init__(self, rng: np.random.Generator, beta: float = 0.7, sigma: float = 0.05) -> None:
        super().__init__(replace(WALK, beta=beta, sigma=sigma), rng)


def _appearance(request: WorldRequest) -> Any:
    """The board's `Appearance` of a request's look: ``table_rgb`` colours the table around
    the board (the board itself keeps its colour), ``light_scale`` scales its lights."""
    from vlmpc.worlds.board.scene import Appearance

    base = Appearance()
    return Appearance(
        board_rgb=base.board_rgb,
        table_rgb=request.table_rgb if request.table_rgb is not None else base.table_rgb,
        light=base.light * request.light_scale,
        shadows=base.shadows,
    )


class _BoardStates(EnvStates):
    def effector_box(self, source: str) -> Box | None:
        box: Box | None = self.env.boxes(source=source).get("end_effector")
        return box


class BoardWorld(World):
    """The block board: language tasks, instances are reset seeds."""

    name = NAME
    summary = "language-instructed block board (Language-Table geometry, 4 task kinds)"
    action_space = ACTION_SPACE
    tasks = TASK_KINDS
    instructions = INSTRUCTIONS
    goals = ("language",)
    default_task = "block_to_area"
    default_goal = "language"
    presets = ("board",)
    default_preset = "board"
    default_vlm = "synthetic:gpt4o"  # the calibrated synthetic VLM (docs/synthetic-vlm.md)
    planner_presets: ClassVar[Mapping[str, PlannerConfig]] = {"board": PRESET}
    max_steps = 200
    image_size = SIM_IMAGE_SIZE
    checkpoint = _CHECKPOINT
    oracle = ORACLE
    appearance = True

    def task_for_instruction(self, instruction: str) -> str:
        from vlmpc.worlds.board.tasks import parse_instruction

        return parse_instruction(instruction).kind

    def validate(self, request: WorldRequest) -> None:
        if request.image_size is not None and not 32 <= request.image_size <= 512:
            raise ValueError(
                f"--image-size must be in [32, 512] on the {NAME}, got {request.image_size}"
            )
        if request.instruction is not None:
            kind = self.task_for_instruction(request.instruction)
            if kind != request.task:
                raise ValueError(
                    f"--instruction {request.instruction!r} is a {kind} task, not {request.task}"
                )

    def build(self, request: WorldRequest) -> WorldBuild:
        from vlmpc.worlds.board.env import BoardEnv

        self.validate(request)
        size = request.image_size
        if request.predictor_size is not None:
            if size is not None and size != request.predictor_size:
                raise ValueError(
                    f"--image-size {size} differs from the checkpoint's image size "
                    f"{request.predictor_size}"
                )
            size = request.predictor_size
        size = size or SIM_IMAGE_SIZE
        if not 32 <= size <= 512:
            raise ValueError(f"--image-size must be in [32, 512] on the {NAME}, got {size}")
        env = BoardEnv(
            request.task,
            instruction=request.instruction,
            image_size=size,
            boxes=request.oracle,
            appearance=_appearance(request),
        )
        env.reset(seed=request.instance)
        task = env.current_task()
        details: dict[str, Any] = {"instruction": task.instruction, "image_size": env.image_size}
        if request.instruction is not None:  # what the text was read as, to check the parse
            details["parsed_goal"] = asdict(env.goal)
        return WorldBuild(env, task, env.get_state(), details=details)

    def copy(self, live: Any) -> Any:
        from vlmpc.worlds.board.env import BoardEnv

        # boxes are not needed in the copy: only its frames are read
        sim = BoardEnv(
            live.task,
            image_size=live.image_size,
            blocks=live.blocks,
            appearance=live.appearance,
            boxes=False,
        )
        # the copy's observations still compute sub-goals: "all_to_areas" needs the live
        # episode's goal and block -> area assignment (only frames are read from the copy)
        sim.set_goal(live.goal, dict(live.assignment) or None)
        return sim

    def make_env(self, *, task: str, image_size: int, quality: str = "fast") -> Any:
        from vlmpc.worlds.board.env import BoardEnv

        del quality  # one render setting
        return BoardEnv(task, image_size=image_size, boxes=False)

    def collect_policy(
        self, *, task: str, scripted: bool, rng: np.random.Generator
    ) -> CollectPolicy:
        """scripted_noisy: `PushSolver` with action noise of std 0.1–0.4 × 0.1 m, then the
        random walker once the task is done (a solver at rest records frozen frames: 65–83 % of
        the steps of scripted ``separate`` episodes were still in a first 60-episode store, and
        copy-last scored 61 dB on held-out windows); random_ar1: the walker alone,
        σ ∈ [0.03, 0.08] m."""
        walker = BoardRandomPolicy(rng, sigma=float(rng.uniform(0.03, 0.08)))
        if not scripted:
            return CollectPolicy("random_ar1", walker.act_on)
        from vlmpc.worlds.board.solvers import PushSolver, PushSolverConfig

        solver = PushSolver(PushSolverConfig(noise=float(rng.uniform(0.1, 0.4))), rng=rng)

        def act(obs: Observation) -> np.ndarray:
            action = solver.act(obs)
            return walker.act_on(obs) if solver.done else action

        return CollectPolicy("scripted_noisy", act)

    def scripted_policy(
        self, *, task: str, noise: float = 0.0, rng: np.random.Generator | None = None
    ) -> Callable[[Observation], np.ndarray]:
        from vlmpc.worlds.board.solvers import PushSolver, PushSolverConfig

        del task  # the solver reads the sub-goals the observation carries
        generator = rng if rng is not None else np.random.default_rng(0)
        return PushSolver(PushSolverConfig(noise=noise), rng=generator).act

    def recorded_states(self, *, image_size: int) -> RecordedStates:
        from vlmpc.worlds.board.env import BoardEnv

        return _BoardStates(BoardEnv(image_size=image_size, boxes=False))


WORLD = register(BoardWorld())
