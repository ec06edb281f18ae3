"""World "ur5_table": the simulated UR5 tabletop of the paper's real-world tasks, registered once.

Four tasks (`ur5_table.tasks.TASKS`) with goal images and language instructions; instance j is row j
of ``goals/ur5_table/<task>.npz`` (its start state, goal image, tablecloth colour — a new one
every 10 instances — and instruction paraphrase). Actions are `TOOL_SPACE` (3 cm of tool motion
a unit); observations 64 px (the goal images'). An episode has at most ``EPISODE_STEPS`` = 60 env
steps: the scripted solvers need at most 48 (docs/results/ur5_table/physics.md). The env is
`vlmpc.worlds.ur5_table.env` (imported only when a world is built: this module loads no physics).

``--arm-model FILE`` (``WorldRequest.arm_model``) puts a user's UR5 / UR5e MJCF in place of the
built-in arm (`ur5_table.arm_model`: what the file must name, what the world keeps). A goal
instance's start, recorded with the built-in arm, then begins with the loaded arm re-posed by
the IK at the start's tool position (`UR5TableEnv.arm_start`); its goal image still shows the
built-in arm.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vlmpc.config import CostConfig, PlannerConfig, SamplingConfig
from vlmpc.robots.tool_space import TOOL_SPACE
from vlmpc.types import Observation, Task
from vlmpc.worlds import (
    CollectPolicy,
    GoalFileWorld,
    RecordedStates,
    WorldBuild,
    WorldRequest,
    register,
)
from vlmpc.worlds.policies import AR1Walk, RandomAR1Policy
from vlmpc.worlds.ur5_table.solvers import ORACLE_GUIDES
from vlmpc.worlds.ur5_table.tasks import TASKS, TEMPLATES, check_task, task_for_instruction

NAME = "ur5_table"
IMAGE_SIZE = 64
MAX_STEPS = 60  # = ur5_table.EPISODE_STEPS (not imported: that module loads MuJoCo)
INSTRUCTIONS: dict[str, str] = {t: TEMPLATES[t][0] for t in TASKS}
# The random explorer (`vlmpc.worlds.policies`): random tool motions (dx, dy, dz) kept over the
# table (tcp box in world metres, 3 cm outside = one unit); the jaws (axis 3, appended) flip now
# and then.
WALK = AR1Walk(
    axes=3,
    low=(0.30, -0.35, 0.03),
    high=(0.80, 0.35, 0.30),
    metres_per_unit=0.03,
    sigma=0.6,
    gripper=3,
)

# Preset "ur5": the cpu preset (N = 40, T = 4, AR(1) β = 0.5, σ = 0.5 on dx, dy, dz) with σ = 0.1
# on the gripper, so that the sampled gripper follows φ_s's answer. With σ = 0.5 there, where φ_s
# says "close" and μ_sub still says "open" the samples reopen the jaws right after a grasp: with
# the oracle and the simulator predictor, put_banana instance 0 failed within 60 steps at σ = 0.5
# (the jaws opened again one step after closing on the banana) and succeeded after 52 at 0.1.
# Guide prior λ = 1 (`CostConfig.guide_weight`): the camera looks along world x, so the 2-D box
# distance cannot see depth and pulled a held banana 4-14 cm off the bowl along x; language goals,
# instances 0-4 of put_banana and grasp_towel, oracle, DMVFN-Act: λ = 0 3/10, 0.5 7/10, 1 10/10
# (docs/results/ur5_table/tables.md).
# A candidate that stands still (`SamplingConfig.fixed_candidate` "still"): a held cloth swings
# while the hand moves and must hang at rest for 0.5 s, and none of the N noisy draws is still.
# Tuning instances 0-4 of the four tasks, oracle, DMVFN-Act: none 12/20 (grasp_towel 0/5),
# "mean" (μ_t itself) 16/20, "still" 16/20 (grasp_towel 5/5, wipe_water 5/5; put_banana 3/5
# against 5/5 without) (docs/results/ur5_table/physics.md, "A candidate that stands still").
PRESET = PlannerConfig(
    sampling=SamplingConfig(
        num_samples=40,
        horizon=4,
        sigma=(0.5, 0.5, 0.5, 0.1),
        ar_beta=0.5,
        fixed_candidate="still",
    ),
    cost=CostConfig(guide_weight=1.0),
)

# Camera in front of the platform facing the robot (paper Fig. 7): world +y is image right.
AXIS_HINTS: dict[str, str] = {
    "dx": "+1 moves the gripper away from the robot base, toward the camera (down in the "
    "image), -1 back toward the robot (up in the image)",
    "dy": "+1 moves the gripper to the right in the image, -1 to the left",
    "dz": "+1 moves the gripper up, away from the table, -1 down toward it",
    "grip": "> 0 opens the gripper, <= 0 closes it",
}


def _arm(request: WorldRequest) -> Any:
    """The request's checked arm model (`ur5_table.arm_model.ArmModel`), or None."""
    if request.arm_model is None:
        return None
    from vlmpc.worlds.ur5_table.arm_model import read_arm

    joints = None if request.arm_joints is None else tuple(request.arm_joints)
    return read_arm(request.arm_model, joints, request.arm_site)[0]


class _TableStates:
    """One env per task at one frame size: recorded states of the four tasks differ in length,
    so `restore` picks the env whose state has the recorded one's length."""

    def __init__(self, image_size: int) -> None:
        self.image_size = image_size
        self.envs: dict[int, Any] = {}
        self.active: Any = None

    def restore(self, state: np.ndarray) -> None:
        from vlmpc.worlds.ur5_table.env import UR5TableEnv

        state = np.asarray(state, dtype=np.float64)
        if not self.envs:
            for t in TASKS:
                made = UR5TableEnv(t, image_size=self.image_size, boxes=False)
                self.envs[made.get_state().shape[0]] = made
        env = self.envs.get(state.shape[0])
        if env is None:
            raise ValueError(
                f"a {NAME} state has one of the lengths {sorted(self.envs)}, got {state.shape[0]}"
            )
        env.set_state(state)
        self.active = env

    def effector_box(self, source: str) -> Any:
        del source  # segmentation only (visible pixels)
        return None if self.active is None else self.active.boxes().get("end_effector")

    def coverage(self, entity: str) -> np.ndarray:
        """(H, W) float32: 1 where ``entity`` shows in the restored state's frame."""
        if self.active is None:
            raise ValueError("restore a state before asking for coverage")
        return np.asarray(self.active.coverage(entity))

    def close(self) -> None:
        for env in self.envs.values():
            env.close()
        self.envs.clear()
        self.active = None


class UR5TableWorld(GoalFileWorld):
    """The simulated UR5 tabletop: goal instances from ``goals/ur5_table``."""

    name = NAME
    summary = "simulated UR5 tabletop: the paper's 4 real-world tasks (goal image / language)"
    action_space = TOOL_SPACE
    tasks = TASKS
    instructions = INSTRUCTIONS
    default_task = "put_banana"
    presets = ("ur5", "cpu", "paper")
    default_preset = "ur5"
    default_vlm = "synthetic:gpt4o"  # the calibrated synthetic VLM (docs/synthetic-vlm.md)
    planner_presets: ClassVar[Mapping[str, PlannerConfig]] = {"ur5": PRESET}
    # RoboDesk's DMVFN-Act adapted on 200 episodes of this world (docs/results/ur5_table/)
    checkpoint = Path(__file__).resolve().parents[2] / "assets" / "checkpoints" / NAME
    max_steps = MAX_STEPS
    image_size = IMAGE_SIZE
    goals_dir = "goals/ur5_table"
    oracle = ORACLE_GUIDES
    axis_hints = AXIS_HINTS
    goals_module = "vlmpc.worlds.ur5_table.goals"
    goal_demo_steps = MAX_STEPS
    arm_models = True
    vlm_views = True

    def task_for_instruction(self, instruction: str) -> str:
        return task_for_instruction(instruction)

    def validate(self, request: WorldRequest) -> None:
        from vlmpc.worlds.ur5_table.env import check_vlm_image_size

        check_task(request.task)
        _arm(request)
        check_vlm_image_size(request.vlm_image_size, IMAGE_SIZE)
        if request.image_size not in (None, IMAGE_SIZE):
            raise ValueError(
                f"--image-size must be {IMAGE_SIZE} for {NAME} (its goal images), "
                f"got {request.image_size}"
            )
        if request.predictor_size not in (None, IMAGE_SIZE):
            raise ValueError(
                f"the predictor's frames are {request.predictor_size} px; {NAME} needs {IMAGE_SIZE}"
            )
        if request.instruction is not None and task_for_instruction(request.instruction) != (
            request.task
        ):
            raise ValueError(
                f"--instruction {request.instruction!r} asks for another task than {request.task}"
            )

    def build(self, request: WorldRequest) -> WorldBuild:
        from vlmpc.worlds.ur5_table.env import UR5TableEnv

        self.validate(request)
        goals_dir = request.goals_dir or self.goals_dir or ""
        goals: Any = self.load_goals(directory=str(self.goal_folder(goals_dir)), task=request.task)
        j = request.instance
        if not 0 <= j < len(goals):
            raise ValueError(
                f"--instance must be in [0, {len(goals) - 1}] for {goals_dir}/{request.task}.npz, "
                f"got {j}"
            )
        instruction = request.instruction or str(goals.instructions[j])
        arm = _arm(request)
        env = UR5TableEnv(
            request.task,
            image_size=IMAGE_SIZE,
            tablecloth=str(goals.tablecloths[j]),
            instruction=instruction,
            boxes=request.oracle,
            arm=arm,
            vlm_image_size=request.vlm_image_size,
        )
        task = Task(request.task, instruction, goals.goal_images[j])
        details: dict[str, Any] = {
            "instruction": instruction,
            "tablecloth": str(goals.tablecloths[j]),
        }
        start = goals.start_states[j]
        if arm is not None:
            start = env.arm_start(start)
            details["arm_model"] = {
                "file": arm.path,
                "sha256": arm.sha256,
                "joints": list(arm.joints),
                "site": arm.site,
            }
        return WorldBuild(env, task, start, details=details, goal_state=goals.goal_states[j])

    def copy(self, live: Any) -> Any:
        from vlmpc.worlds.ur5_table.env import UR5TableEnv

        # only frames are read from the copy; its state (set by the predictor) carries the cloth
        return UR5TableEnv(
            live.task,
            image_size=live.image_size,
            tablecloth=live.tablecloth,
            boxes=False,
            arm=live.arm,
        )

    def make_env(self, *, task: str, image_size: int, quality: str = "fast") -> Any:
        from vlmpc.worlds.ur5_table.env import UR5TableEnv

        del quality  # one render setting: no shadows, no multisampling
        return UR5TableEnv(task, image_size=image_size, boxes=False)

    def collect_policy(
        self, *, task: str, scripted: bool, rng: np.random.Generator
    ) -> CollectPolicy:
        """scripted_noisy: the task's solver with action noise of std 0.1–0.4, then the random
        walker once the task is done (a solver at rest records frozen frames); random_ar1: the
        walker alone, σ ∈ [0.4, 0.9]."""
        walker = RandomAR1Policy(replace(WALK, sigma=float(rng.uniform(0.4, 0.9))), rng)
        if not scripted:
            return CollectPolicy("random_ar1", walker.act_on)
        solve = self.scripted_policy(task=task, noise=float(rng.uniform(0.1, 0.4)), rng=rng)

        def act(obs: Observation) -> np.ndarray:
            if obs.privileged.get("success"):
                return walker.act_on(obs)
            return solve(obs)

        return CollectPolicy("scripted_noisy", act)

    def scripted_policy(
        self, *, task: str, noise: float = 0.0, rng: np.random.Generator | None = None
    ) -> Callable[[Observation], np.ndarray]:
        from vlmpc.worlds.ur5_table.solvers import ScriptedSolver

        generator = rng if rng is not None else np.random.default_rng(0)
        return ScriptedSolver(task, noise=noise, rng=generator).act

    def recorded_states(self, *, image_size: int) -> RecordedStates:
        return _TableStates(image_size)

    def generate_goals(
        self,
        *,
        task: str,
        count: int,
        seed: int,
        noise: float,
        max_tries: int,
        on_instance: Callable[[], object] | None = None,
        demo_steps: int | None = None,
        look: Any = None,
    ) -> tuple[Any, int]:
        from vlmpc.worlds.ur5_table.goals import generate_goals

        del look  # one look: the instance's tablecloth
        return generate_goals(
            task,
            count,
            seed,
            noise,
            max_tries=max_tries,
            demo_steps=MAX_STEPS if demo_steps is None else demo_steps,
            on_instance=on_instance,
        )


WORLD = register(UR5TableWorld())
