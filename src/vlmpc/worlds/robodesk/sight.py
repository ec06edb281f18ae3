"""What a VLM sees of RoboDesk and reads from its instructions (`vlmpc.vlm.synthetic_sight`).

Camera (VP²: azimuth 90, elevation -60, looking from the robot's side toward the back of the
desk): the effector's image motion per unit action at 64 px is the tracker's action Jacobian,
fitted by ``vlmpc bench tracking --action-prior`` on 14 calibration episodes (the robodesk world's
``TrackerConfig.action_jacobian``): dx moves it (3.99, 0.17) px (right), dy (-0.14, -5.19) px (up
the image: away from the camera, along the view), dz (-0.30, -1.59) px (also up). dx and dy are
the ground-plane axes read from the image; dy, along the view, is answered with the larger depth
error; dz, the height, from the words of each stage ("press": down once over the button).

The boxes read are the env's segmentation boxes of `ENTITIES` (visible pixels only: an entity
hidden entirely is missing) — never "subgoal_next", the solver's waypoint square that the env
adds for the oracle. The effector's working point is near its box's bottom (the fingertips: the
camera looks down on the hand, link 7 above them).

Stages, as a reader of the instruction would plan them (offsets in units of the entity's box):

- "press the red button": over the button, press down; done never (the light is not read).
- "slide the sliding door on the shelf to the right": beside the handle's left, then push right.
- "pull the drawer open": over the handle's far side, lower, pull toward the camera.
- "push the upright / flat block off the table": beside the block's left, lower, push right.
"""

from __future__ import annotations

from vlmpc.vlm.synthetic_sight import SightError, Stage, TaskSight, WorldSight

__all__ = ["SIGHT", "read"]

ENTITIES = (
    "end_effector",
    "red_button",
    "green_button",
    "blue_button",
    "slide_handle",
    "drawer_handle",
    "upright_block",
    "flat_block",
    "ball",
)
_MOVABLE = ("upright_block", "flat_block", "ball")


def _push_button(color: str) -> TaskSight:
    return TaskSight(
        stages=(
            Stage(
                f"{color}_button",
                f"press the {color} button",
                height="down_when_over",
                grip="closed",
                advance="never",
                fixed=True,
            ),
        ),
        interference=_MOVABLE,
    )


def _push_off(block: str) -> TaskSight:
    return TaskSight(
        stages=(
            Stage(block, f"down beside the {block}'s left", (-1.5, 0.0), "down", "closed"),
            Stage(
                block,
                f"push the {block} right, off the table",
                (3.0, 0.0),
                "down",
                "closed",
                advance="never",
            ),
        ),
        interference=tuple(o for o in _MOVABLE if o != block),
        multi_stage=True,
    )


def read(task: str, instruction: str | None) -> TaskSight:
    """The stages a VLM reads from RoboDesk ``task``'s instruction."""
    words = (instruction or "").lower()
    if task.startswith("push_"):
        color = task.removeprefix("push_")
        for c in ("red", "green", "blue"):
            if f"{c} button" in words:
                color = c  # the words name the button
        return _push_button(color)
    if task == "open_slide":
        return TaskSight(
            stages=(
                Stage("slide_handle", "beside the handle's left", (-1.5, 0.0), grip="closed"),
                Stage("slide_handle", "push it right", (3.0, 0.0), grip="closed", advance="never"),
            ),
            interference=_MOVABLE,
            multi_stage=True,
        )
    if task == "open_drawer":
        return TaskSight(
            stages=(
                Stage("drawer_handle", "over the handle's far side", (0.0, -1.0), grip="closed"),
                Stage(
                    "drawer_handle",
                    "lower behind the handle",
                    (0.0, -1.0),
                    "down",
                    "closed",
                    advance="steps",
                    steps=2,
                ),
                Stage(
                    "drawer_handle",
                    "pull toward the camera",
                    (0.0, 3.0),
                    grip="closed",
                    advance="never",
                ),
            ),
            interference=_MOVABLE,
            multi_stage=True,
        )
    if task in ("upright_block_off_table", "flat_block_off_table"):
        return _push_off(task.removesuffix("_off_table"))
    raise SightError(f"the robodesk sight table does not know task {task!r}")


SIGHT = WorldSight(
    world="robodesk",
    axes={"dx": (3.989, 0.168), "dy": (-0.135, -5.194)},
    reference_size=64,
    read=read,
    view_axis="dy",
    height_axis="dz",
    effector_anchor=(0.5, 0.85),
    search={"dy": -1, "dz": 1},  # the arm hides the desk: lift it and draw it back
    min_zone_px=2.5,  # half of one w_m = 1 sign step: 4.0 px along dx, 5.2 px along dy
    entities=ENTITIES,
    similar=(("red_button", "green_button", "blue_button"), ("upright_block", "flat_block")),
)
