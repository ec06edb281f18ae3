"""What a VLM sees of the UR5 tabletop and reads from its instructions (`synthetic_sight`).

Camera ("front", `vlmpc.worlds.ur5_table.camera`): it stands in front of the platform facing the
robot and looks down at the table. Its image axes in the world (`camera_axes`) give the image
motion of each tool axis (3 cm of tool motion a unit, `TOOL_SPACE`): dy moves the gripper right
in the image; dx (away from the robot, toward the camera) moves it down the image — the axis
along the camera's view, answered with the larger depth error; dz moves it up the image and is
answered from the words ("grasp": down once over it; "lift": up). A lifted gripper looks higher
in the image than the table point below it, so the dx answer carries that bias, as it would for a
VLM judging depth from one frame.

The boxes read are the env's segmentation boxes (visible pixels only): "end_effector" (hand and
fingers), the task's objects and the lamp's "switch". The working point of the hand is the
bottom of its box (the fingertips).

Stages, as a reader of the instruction would plan them:

- "grasp the towel": over the towel, down, close on it; lift (4 steps of 3 cm: 12 cm).
- "put the banana in the bowl": over the banana, down, close on it; lift; over the bowl; let go.
- "turn on the lamp": over the switch, press down.
- "wipe the water with the towel": grasp the towel; carry it over the water; wipe right, left.
  The bottle is to be avoided.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from vlmpc.types import Box
from vlmpc.vlm.synthetic_sight import SightError, Stage, TaskSight, WorldSight
from vlmpc.worlds.ur5_table.camera import CAMERA_FOVY, CAMERA_POS, CAMERA_TARGET, camera_axes
from vlmpc.worlds.ur5_table.tasks import task_for_instruction

__all__ = ["SIGHT", "image_direction", "read"]

IMAGE_SIZE = 64
TOOL_STEP_M = 0.03  # tool motion of one action unit (`vlmpc.robots.tool_space`)
BACK_OFF_PX = 8.0  # how far above the switch (pixels at IMAGE_SIZE) the hand backs off: ~17 cm
ANCHOR = (
    0.5,
    1.0,
)  # the fingertips: the bottom of the hand's box (at a solver's grasp: the object's centre)
WIPE_PASSES = 3  # right-left sweeps over the water patch
ENTITIES = ("end_effector", "towel", "banana", "bowl", "lamp", "switch", "water", "bottle")


def image_direction(world_axis: tuple[float, float, float]) -> tuple[float, float]:
    """Image motion (x right, y down; pixels at `IMAGE_SIZE`) of one action unit along
    ``world_axis``, for the table's centre (the camera's target)."""
    right, up = camera_axes()
    axis = np.asarray(world_axis, dtype=np.float64) * TOOL_STEP_M
    depth = float(np.linalg.norm(np.subtract(CAMERA_TARGET, CAMERA_POS)))
    focal = 0.5 * IMAGE_SIZE / np.tan(np.deg2rad(CAMERA_FOVY) / 2.0)
    return float(axis @ right * focal / depth), float(-(axis @ up) * focal / depth)


LIFT_RETRY = 6  # observations of lifting after which an object still lying where it was is a
# failed grasp (a good lift shows its box rising within 2-3 observations)


def _grasp(entity: str, rise_px: float) -> tuple[Stage, ...]:
    """Reach, close on and lift ``entity``: the lift is seen when its box rises with the hand's;
    an object that stays where it lay while the hand rises was not held: reopen and redo."""
    return (
        Stage(
            entity,
            f"over the {entity}, down, close on it",
            height="down_when_over",
            grip="close_on_contact",
            advance="gripped",
        ),
        Stage(
            entity,
            f"lift the {entity}",
            height="up",
            grip="closed",
            advance="lifted",
            rise_px=rise_px,
            retry_after=LIFT_RETRY,
        ),
    )


def _stay(boxes: Mapping[str, Box], side: int) -> tuple[float, float] | None:
    """Aim where the fingertips are: hold the hand still (what it holds moves with it)."""
    hand = boxes.get("end_effector")
    if hand is None:
        return None
    return hand.x1 + ANCHOR[0] * hand.width, hand.y1 + ANCHOR[1] * hand.height


def _back_off(boxes: Mapping[str, Box], side: int) -> tuple[float, float] | None:
    """Aim above the switch in the image (toward the robot): the hand leaves the camera's line
    to the bulb, which the success of "turn on the lamp" is seen by."""
    switch = boxes.get("switch")
    if switch is None:
        return None
    cx, cy = switch.center
    return cx, cy - BACK_OFF_PX * side / IMAGE_SIZE


def read(task: str, instruction: str | None) -> TaskSight:
    """The stages a VLM reads from UR5 ``task``'s instruction (its paraphrase, when known)."""
    if instruction is not None:
        with contextlib.suppress(ValueError):  # a wording of its own keeps the task's name
            task = task_for_instruction(instruction)  # the words decide what is asked
    if task == "grasp_towel":
        return TaskSight(
            stages=(
                *_grasp("towel", 3.0),
                Stage("towel", "hold the towel up", grip="closed", advance="never", aim=_stay),
            ),
            multi_stage=False,
        )
    if task == "put_banana":
        return TaskSight(
            stages=(
                *_grasp("banana", 3.0),
                Stage("bowl", "carry it over the bowl", grip="closed", fixed=True),
                Stage(
                    "bowl",
                    "lower it into the bowl",
                    height="down_when_over",
                    grip="closed",
                    advance="stopped",
                    fixed=True,
                ),
                Stage("bowl", "let go", grip="open", advance="steps", steps=2, fixed=True),
                Stage(
                    "bowl",
                    "rise from the bowl",
                    height="up",
                    grip="open",
                    advance="never",
                    fixed=True,
                ),
            ),
            multi_stage=True,
        )
    if task == "turn_on_lamp":
        return TaskSight(
            stages=(
                Stage(
                    "switch",
                    "press the lamp's switch",
                    height="down_when_over",
                    grip="closed",
                    advance="stopped",
                    fixed=True,
                ),
                Stage(
                    "switch",
                    "rise from the switch",
                    height="up",
                    grip="closed",
                    advance="steps",
                    steps=3,
                    fixed=True,
                ),
                Stage(
                    "switch",
                    "clear the camera's view of the bulb",
                    grip="closed",
                    advance="never",
                    fixed=True,
                    aim=_back_off,
                ),
            ),
        )
    if task == "wipe_water":
        wipes = tuple(
            Stage("water", f"wipe {side}", (0.7 * sign, 0.0), "down", "closed", fixed=True)
            for side, sign in (("right", 1.0), ("left", -1.0)) * WIPE_PASSES
        )
        return TaskSight(
            stages=(
                *_grasp("towel", 2.0),
                Stage(
                    "water",
                    "carry the towel over the water's left end",
                    (-0.5, 0.0),
                    grip="closed",
                    fixed=True,
                ),
                Stage(
                    "water",
                    "lower the towel onto the water",
                    (-0.5, 0.0),
                    height="down_when_over",
                    grip="closed",
                    advance="stopped",
                    fixed=True,
                ),
                *wipes[:-1],
                replace(wipes[-1], advance="never"),
            ),
            interference=("bottle",),
            multi_stage=True,
        )
    raise SightError(f"the ur5_table sight table does not know task {task!r}")


SIGHT = WorldSight(
    world="ur5_table",
    axes={"dy": image_direction((0.0, 1.0, 0.0)), "dx": image_direction((1.0, 0.0, 0.0))},
    reference_size=IMAGE_SIZE,
    read=read,
    view_axis="dx",
    height_axis="dz",
    effector_anchor=ANCHOR,
    dead_zone=0.1,
    min_zone_px=1.0,
    entities=ENTITIES,
    servo_descent=True,
)
