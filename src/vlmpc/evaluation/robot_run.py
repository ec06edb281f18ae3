"""An episode on a robot (`vlmpc run --robot ...`): the same planner, VLM and predictor as in
simulation, the world's defaults, and the robot behind the safety layer.

A robot runs with the defaults of its simulated twin (``--env``, e.g. the UR5 tabletop world):
action space, planner preset, episode length, tracker and shipped predictor, so that the command
that runs the world is the command that runs the arm. There is no simulator: no privileged
oracle (use a real VLM), no simulator predictor, no success test (the episode ends on the step
limit or when φ_s says the task is done), no reset state. The task is ``--instruction`` (language)
or ``--goal-image FILE`` (a goal image taken by the same camera). The VLM is shown the camera's
own frames and the goal file at their resolution (up to
`vlmpc.robots.cameras.frames.VLM_MAX_SIDE` px), the predictor and the cost the world's small
frames (``Observation.vlm_image``).

This module holds what only a robot needs; the episode is composed where a simulated one is,
`vlmpc.evaluation.compose.build_episode` (given `RobotOptions`), which calls `robot_parts` in
place of the world's ``build``.

On an arm, no answer from the VLM means hold still, not explore: a step whose φ_s reply is a
fallback (the VLM did not say where to move, e.g. it timed out; the planner would sample
around zero or the previous direction) sends `vlmpc.robots.env.RobotEnv.hold_action` instead
of the planned action (no motion, the gripper as it is), with a note and a "hold" intervention
in the step's record; μ_sub is carried unchanged.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from vlmpc.evaluation.options import EpisodeConfig, RobotOptions
from vlmpc.robots.cameras.frames import VLM_MAX_SIDE, vlm_frame
from vlmpc.robots.env import RobotEnv
from vlmpc.types import GOAL_STEP, Observation, PlanResult, Task

if TYPE_CHECKING:
    from vlmpc.planner import Planner

__all__ = [
    "HoldWithoutAnswer",
    "RobotParts",
    "check_robot_options",
    "read_goal_image",
    "robot_parts",
]

log = logging.getLogger(__name__)


def read_goal_image(path: str, size: int) -> tuple[Observation, dict[str, Any]]:
    """The goal image in ``path`` as an observation, and what was done to it: uint8 (size,
    size, 3) for the planner, and as its ``vlm_image`` the file's own frame for the VLM, as the
    camera's frames are (`vlmpc.robots.cameras.frames.vlm_frame`).

    The note is ``{"goal_resized_from": [h, w], "goal_resized_to": [size, size]}`` (logged in one
    line) when the file has another size — a non-square photo is squeezed, which the user
    should know — else empty. Errors name ``--goal-image``.
    """
    import imageio.v3 as iio
    from PIL import Image

    try:
        image = np.asarray(iio.imread(path))
    except (OSError, ValueError) as err:
        raise ValueError(f"--goal-image {path}: cannot read it as an image ({err})") from None
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=2)
    image = np.ascontiguousarray(image[..., :3].astype(np.uint8))
    note: dict[str, Any] = {}
    full = vlm_frame(image, (size, size))
    if image.shape[:2] != (size, size):
        h, w = (int(x) for x in image.shape[:2])
        log.warning("--goal-image %s is %dx%d: resized to %dx%d", path, h, w, size, size)
        note = {"goal_resized_from": [h, w], "goal_resized_to": [size, size]}
        image = np.array(Image.fromarray(image).resize((size, size), Image.Resampling.LANCZOS))
    return Observation(image, step=GOAL_STEP, vlm_image=full), note


class HoldWithoutAnswer:
    """A robot's planner: ``planner``, except that a step whose φ_s reply is a fallback holds
    the robot still (see the module docstring).

    Args:
        planner: the planner.
        env: the robot's env, which gives the hold action and records the hold.
    """

    def __init__(self, planner: Planner, env: RobotEnv) -> None:
        self.planner = planner
        self.env = env
        self.queries_direction = planner.queries_direction

    def initial_mu_sub(self) -> np.ndarray:
        return self.planner.initial_mu_sub()

    def plan(
        self,
        obs: Observation,
        prev_image: np.ndarray,
        past_actions: np.ndarray,
        task: Task,
        mu_sub: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[PlanResult, np.ndarray]:
        plan, next_mu_sub = self.planner.plan(obs, prev_image, past_actions, task, mu_sub, rng)
        silent = [f for f in plan.fallbacks if f.startswith("direction:")]
        if not silent:
            return plan, next_mu_sub
        reason = f"held still: the VLM gave no direction ({silent[0]})"
        held = self.env.hold(reason, plan.action)
        return dataclasses.replace(plan, action=held, notes=[*plan.notes, reason]), mu_sub


def check_robot_options(config: EpisodeConfig, has_goal_image: bool) -> None:
    """Refuses what a robot cannot run (before anything is connected or loaded)."""
    provider = str(config.vlm).strip().partition("?")[0].partition(":")[0].strip().lower()
    if provider == "oracle":
        raise ValueError(
            "--vlm oracle reads a simulator's privileged state, which a robot has not: "
            "use a VLM (e.g. --vlm openai:gpt-4o or vllm:MODEL@URL)"
        )
    if provider == "synthetic":
        raise ValueError(
            f"--vlm {config.vlm} (the simulated worlds' default) sees a simulator's "
            "segmentation render, which a robot has not: give a VLM (e.g. --vlm openai:gpt-4o "
            "or vllm:MODEL@URL)"
        )
    if config.vlm_image_size is not None:
        raise ValueError(
            "--vlm-image-size renders a simulated camera: on a robot the VLM is shown the "
            f"camera's own frame (up to {VLM_MAX_SIDE} px on its longer side)"
        )
    if config.predictor != "dmvfn":
        raise ValueError("--predictor simulator needs a simulator: a robot runs --predictor dmvfn")
    if not has_goal_image and config.instruction is None:
        raise ValueError("a robot needs a task: give --instruction TEXT or --goal-image FILE")


@dataclass
class RobotParts:
    """What a robot puts into an episode in place of a world's build.

    Attributes:
        env: the robot behind the safety layer, as the loop's env (not yet connected).
        task: the full task: the instruction and, with ``--goal-image``, the goal image.
        goal_image: uint8 (H, W, 3) at the world's image size, or None.
        details: what the record says of the robot (its name, a resized goal image).
    """

    env: RobotEnv
    task: Task
    goal_image: np.ndarray | None
    details: dict[str, Any]


def robot_parts(config: EpisodeConfig, options: RobotOptions) -> RobotParts:
    """The robot of ``options`` (behind the safety layer, not yet connected) and its task.

    Args:
        config: the episode's options; its ``env`` names the robot's simulated twin.
        options: the robot, its config, camera, dry run and goal image.
    """
    from vlmpc.robots.registry import make_robot

    assert options.robot is not None
    check_robot_options(config, options.goal_image is not None)
    spec = config.world
    size = spec.image_size
    view, note = read_goal_image(options.goal_image, size) if options.goal_image else (None, {})
    goal = None if view is None else view.image
    robot = make_robot(
        options.robot,
        options.robot_config,
        options.camera,
        dry_run=options.dry_run,
        image_size=(size, size),
        echo=print if options.dry_run else None,
    )
    if robot.action_space.names != spec.action_space.names:
        raise ValueError(
            f"the robot's actions {robot.action_space.names} are not the {spec.name} world's "
            f"{spec.action_space.names}: choose its twin with --env"
        )
    name = str(config.task)
    instruction = config.instruction or spec.instructions.get(name)
    details = {"robot": getattr(robot, "name", type(robot).__name__), **note}
    task = Task(name, instruction, goal, goal_view=view)
    return RobotParts(RobotEnv(robot, name), task, goal, details)
