"""World "robodesk": RoboDesk under the VP² protocol, registered once (`vlmpc.worlds`).

Everything the entry points need to know of RoboDesk lives here: its tasks and instructions, its
defaults (goal images from ``goals/robodesk``, preset "cpu", 15 env steps, 64×64 frames, the
shipped checkpoint), how to build an episode from a goal instance, its simulator copy, its
collection policies, where its end effector is in a recorded 76-D VP² state, the oracle's table,
the tracker's action Jacobian and the wording of its axes for VLM prompts. The env itself is
`vlmpc.worlds.robodesk.env` (imported only when a world is built).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from vlmpc.appearance import Look
from vlmpc.config import TrackerConfig
from vlmpc.types import Observation, Task
from vlmpc.vlm.knowledge import Guide
from vlmpc.worlds import (
    CollectPolicy,
    GoalFileWorld,
    RecordedStates,
    WorldBuild,
    WorldRequest,
    register,
)
from vlmpc.worlds.robodesk.tasks import ACTION_SPACE, INSTRUCTIONS, NAME, TASKS
from vlmpc.worlds.states import EnvStates

# The tracker: the VP² camera is fixed, so the end effector's image motion per env step is close
# to linear in (dx, dy, dz). J fitted by `vlmpc bench tracking --action-prior` on 14 calibration
# episodes (seed 1000; per-step residual 1.34 px of 4.54 px motion); on 14 other episodes it cut
# the end effector's error on predicted videos from 4.9/7.6/8.9/10.5 px to 2.0/2.9/3.4/4.2 px at
# steps 1-4 (docs/results/planner.md).
TRACKER = TrackerConfig(
    search_radius=3,
    motion_weight=0.5,
    action_jacobian=((3.989, -0.135, -0.301), (0.168, -5.194, -1.594)),
    jacobian_size=64,
)

# VP² camera: azimuth 90, elevation -60, looking from the robot's side toward the desk (+y).
AXIS_HINTS: dict[str, str] = {
    "dx": "+1 moves the end effector to the right in the image, -1 to the left",
    "dy": "+1 moves the end effector away from the camera (toward the back of the desk, up in "
    "the image), -1 toward the camera (toward the front edge of the desk)",
    "dz": "+1 moves the end effector up (away from the desk surface), -1 down toward it",
    "wrist": "+1 rotates the gripper counter-clockwise as seen from above, -1 clockwise",
}

# The oracle follows the env's published solver waypoint. w_m = 1 moves the fingertip ≈ 8 cm a
# step: dead zone 3 cm in x, y (measured against 4 cm, half a step); 1.5 cm in z, so that pushes
# whose target lies below the reachable height (pressing on the desk top) keep pressing.
_DEAD_ZONE = (0.03, 0.03, 0.015)
ORACLE: dict[str, Guide] = {
    **{
        f"push_{c}": Guide(f"press the {c} button", multi_stage=False, dead_zone_m=_DEAD_ZONE)
        for c in ("red", "green", "blue")
    },
    "open_drawer": Guide("hook the drawer handle and pull", dead_zone_m=_DEAD_ZONE),
    "open_slide": Guide("push the slide handle to the right", dead_zone_m=_DEAD_ZONE),
    "upright_block_off_table": Guide(
        "topple the upright block and push it off the right edge", dead_zone_m=_DEAD_ZONE
    ),
    "flat_block_off_table": Guide("push the flat block off the right edge", dead_zone_m=_DEAD_ZONE),
}

STATE_DIM = 76  # VP²: qpos_robot 9 | qvel_robot 9 | qpos_objects 29 | qvel_objects 26 | ee 3
_CHECKPOINT = Path(__file__).resolve().parents[2] / "assets" / "checkpoints" / NAME


class _DeskStates(EnvStates):
    """Recorded 76-D VP² states shown in a RoboDesk env (physics only, no stepping)."""

    def restore(self, state: np.ndarray) -> None:
        # qpos (38,) of a VP² state: robot qpos 9, then object qpos 29 after the robot's qvel
        self.env.physics.data.qpos[:] = np.concatenate([state[:9], state[18:47]])
        self.env.physics.forward()


class RoboDeskWorld(GoalFileWorld):
    """RoboDesk under the VP² protocol: goal instances from ``goals/robodesk``."""

    name = NAME
    summary = "RoboDesk under the VP² protocol (7 tasks, goal images, 64×64)"
    action_space = ACTION_SPACE
    tasks = TASKS
    instructions = INSTRUCTIONS
    default_task = "push_red"
    presets = ("cpu", "paper", "vp2")
    max_steps = 15
    image_size = 64
    goals_dir = "goals/robodesk"
    checkpoint = _CHECKPOINT
    tracker = TRACKER
    oracle = ORACLE
    axis_hints = AXIS_HINTS
    render_quality = True
    quality_presets = ("robodesk", "fast", "draft")  # `vlmpc.worlds.robodesk.render`
    appearance = True
    state_dim = STATE_DIM
    goals_module = "vlmpc.worlds.robodesk.goals"
    goal_demo_steps = 15
    is_default = True  # the VP² benchmark: what --env means when not given
    default_vlm = "synthetic:gpt4o"  # the calibrated synthetic VLM (docs/synthetic-vlm.md)

    def task_for_instruction(self, instruction: str) -> str:
        from vlmpc.worlds.robodesk.instructions import task_for_instruction

        return task_for_instruction(instruction)

    def build(self, request: WorldRequest) -> WorldBuild:
        from vlmpc.worlds.robodesk.env import RoboDeskEnv

        goals_dir = request.goals_dir or self.goals_dir or ""
        goals = self.load_goals(directory=str(self.goal_folder(goals_dir)), task=request.task)
        if request.instance >= len(goals):
            raise ValueError(
                f"--instance must be in [0, {len(goals) - 1}] for {goals_dir}/{request.task}.npz, "
                f"got {request.instance}"
            )
        if request.image_size not in (None, self.image_size):
            raise ValueError(
                f"--image-size must be {self.image_size} for {NAME} (the VP² frames), "
                f"got {request.image_size}"
            )
        env = RoboDeskEnv(
            request.task,
            image_size=self.image_size,
            quality=request.quality,
            boxes=request.oracle,
            table_rgb=request.table_rgb,
            light_scale=request.light_scale,
        )
        instruction = request.instruction or INSTRUCTIONS[request.task]
        task = Task(request.task, instruction, goals.goal_images[request.instance])
        j = request.instance
        look = Look.from_dict(getattr(goals, "appearance", None))  # the goal images' look
        return WorldBuild(
            env, task, goals.start_states[j], goal_state=goals.goal_states[j], goal_look=look
        )

    def copy(self, live: Any) -> Any:
        from vlmpc.worlds.robodesk.env import RoboDeskEnv

        return RoboDeskEnv(
            live.task,
            image_size=live.image_size,
            quality=live.quality,
            table_rgb=live.table_rgb,
            light_scale=live.light_scale,
        )

    def render_state(self, *, env: Any, state: np.ndarray) -> np.ndarray:
        env.set_state(state)  # the episode resets to its start state afterwards
        return np.asarray(env.render_image())

    def make_env(self, *, task: str, image_size: int, quality: str = "fast") -> Any:
        from vlmpc.worlds.robodesk.env import RoboDeskEnv

        return RoboDeskEnv(task, image_size=image_size, quality=quality)

    def collect_policy(
        self, *, task: str, scripted: bool, rng: np.random.Generator
    ) -> CollectPolicy:
        from vlmpc.worlds.robodesk.collect import standard_policy

        return standard_policy(task, scripted, rng)

    def policy_mixes(self) -> Mapping[str, Callable[..., CollectPolicy]]:
        from vlmpc.worlds.robodesk.collect import MIXES

        return MIXES

    def scripted_policy(
        self, *, task: str, noise: float = 0.0, rng: np.random.Generator | None = None
    ) -> Callable[[Observation], np.ndarray]:
        from vlmpc.worlds.robodesk.solvers import ScriptedSolver

        generator = rng if rng is not None else np.random.default_rng(0)
        return ScriptedSolver(task, noise=noise, rng=generator).act

    def recorded_states(self, *, image_size: int) -> RecordedStates:
        return _DeskStates(self.make_env(task=self.first_task, image_size=image_size))

    def project_effector(self, *, view: RecordedStates, states: np.ndarray) -> np.ndarray:
        assert isinstance(view, EnvStates)
        return np.asarray(view.env.project(states[:, -3:]))  # the IK site: the last 3 entries

    def event_states(self, *, states: np.ndarray) -> np.ndarray:
        from vlmpc.worlds.robodesk.collect import light_states

        return light_states(states)

    def event_regions(self, *, image_size: int) -> np.ndarray:
        from vlmpc.worlds.robodesk.collect import light_ring_masks

        return light_ring_masks(image_size)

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
        from vlmpc.worlds.robodesk.goals import generate_goals

        shown: dict[str, Any] = {}
        if look is not None:
            shown = {"table_rgb": look.table_rgb, "light_scale": look.light_scale}
        return generate_goals(
            task,
            count,
            seed,
            noise,
            max_tries=max_tries,
            on_instance=on_instance,
            demo_steps=demo_steps,
            **shown,
        )


WORLD = register(RoboDeskWorld())
