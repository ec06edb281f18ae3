"""What the synthetic VLM knows of a world: its camera and what a VLM reads from each task's words.

A world that the synthetic VLM (`vlmpc.vlm.synthetic`) can drive has a module
``vlmpc.worlds.<world>.sight`` with a module-level ``SIGHT`` (a `WorldSight`). It holds only what
a person looking at the camera image and reading the instruction would know:

- the camera mapping: which way each ground-plane action axis moves the effector in the image
  (``axes``, pixels per unit action at ``reference_size``), which of them runs along the camera's
  view (``view_axis``: answered from a weaker cue, with a larger error) and which axis is height
  (``height_axis``, answered from the stage's words: press down, lift, hold);
- the names of the entities a VLM could be asked to box (``entities``: never a solver's waypoint
  or any place the world draws for its oracle) and groups of look-alike entities (``similar``:
  candidates for confusion);
- ``read(task, instruction)``: the task's sub-goal stages, as a VLM would read them from the words
  ("put the banana in the bowl": reach the banana, grasp it, lift it, carry it over the bowl, let
  go), each advanced when the image shows it (`Stage.advance`).

Nothing here reads ``Observation.privileged`` beyond the segmentation boxes of the observation
camera; the synthetic VLM hands a stage's ``aim`` the boxes it perceived, never positions.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from vlmpc.types import Box

__all__ = [
    "ADVANCES",
    "GRIPS",
    "HEIGHTS",
    "Aim",
    "Shown",
    "SightError",
    "Stage",
    "TaskSight",
    "WorldSight",
    "load_sight",
]

HEIGHTS = ("hold", "down", "down_when_over", "up")
GRIPS = ("open", "closed", "close_on_contact", "open_when_over")
ADVANCES = ("never", "reached", "inside", "gripped", "gone", "steps", "shown", "lifted", "stopped")

# aim(perceived boxes, image side) -> the effector's aim point (x, y) in pixels, or None
Aim = Callable[[Mapping[str, Box], int], tuple[float, float] | None]
# shown(perceived boxes, image side) -> the image shows the stage done
Shown = Callable[[Mapping[str, Box], int], bool]


class SightError(ValueError):
    """A world has no sight table, or its table does not know a task."""


@dataclass(frozen=True)
class Stage:
    """One sub-goal as a VLM reads it from the instruction.

    Attributes:
        entity: the entity boxed as the sub-goal s_t.
        label: what the stage is, for logs ("reach the banana").
        offset: the effector's aim relative to the entity's box centre, in units of the box's
            (width, height) in the image: (-1, 0) aims one box width to its left.
        height: the height axis: "hold" (0), "down" (-1: press), "down_when_over" (-1 once the
            effector is over the aim in the image, else 0), "up" (+1).
        grip: "open", "closed", "close_on_contact" (close once the effector's and the entity's
            boxes overlap), "open_when_over" (open once over the aim).
        advance: when the image shows the stage done: "reached" (the effector's box centre
            within the dead zone of the aim), "inside" (the entity's box mostly inside the
            effector's), "gripped" (the VLM has closed the hand on the entity), "gone" (the
            entity not seen), "steps" (after ``steps`` observations: "lift it"), "shown" (the
            world's ``shown`` rule on the boxes), "lifted" (the entity's box overlaps the
            effector's and its centre has risen ``rise_px`` above where it lay when the stage
            began: it moves with the hand; the ground-plane axes answer 0 meanwhile, so the
            hand goes straight up), "stopped" (over the aim, the effector's box has not
            moved since the last observation: pressed against something), "never".
        steps: observations a "steps" stage lasts.
        rise_px: rise (reference pixels) of the entity's box that shows it "lifted".
        retry_after: > 0: once the stage has gone this many observations without the image
            showing it done, the VLM judges the step before it failed (the grasp did not hold:
            the object stayed on the table) and goes back to it, the hand reopened; 0: never.
        fixed: the sub-goal is a place (not tracked through the predicted frames).
        aim: a world's own aim rule (e.g. the board's "behind the block"); None uses
            ``offset``.
        shown: the world's own "done" rule for ``advance="shown"``.
    """

    entity: str
    label: str
    offset: tuple[float, float] = (0.0, 0.0)
    height: str = "hold"
    grip: str = "open"
    advance: str = "reached"
    steps: int = 1
    rise_px: float = 2.0
    retry_after: int = 0
    fixed: bool = False
    aim: Aim | None = None
    shown: Shown | None = None

    def __post_init__(self) -> None:
        if self.advance == "shown" and self.shown is None:
            raise ValueError("Stage.advance 'shown' needs a shown rule")
        for name, value, allowed in (
            ("height", self.height, HEIGHTS),
            ("grip", self.grip, GRIPS),
            ("advance", self.advance, ADVANCES),
        ):
            if value not in allowed:
                raise ValueError(f"Stage.{name} must be one of {allowed}, got {value!r}")
        if self.steps < 1:
            raise ValueError(f"Stage.steps must be >= 1, got {self.steps}")
        if not self.rise_px > 0:
            raise ValueError(f"Stage.rise_px must be > 0, got {self.rise_px}")
        if self.retry_after < 0:
            raise ValueError(f"Stage.retry_after must be >= 0, got {self.retry_after}")


@dataclass(frozen=True)
class TaskSight:
    """A task's stages and interference objects, read from its instruction.

    Attributes:
        stages: the sub-goals in order (at least one).
        interference: entities to avoid (I_t).
        multi_stage: the instruction names several sub-goals (φ_D answers 0.5 with a goal
            image, else 1: the paper's prompt).
    """

    stages: tuple[Stage, ...]
    interference: tuple[str, ...] = ()
    multi_stage: bool = False

    def __post_init__(self) -> None:
        if not self.stages:
            raise ValueError("TaskSight needs at least one stage")


@dataclass(frozen=True)
class WorldSight:
    """A world's camera mapping and instruction reader (see the module docstring).

    Attributes:
        world: the world's name.
        axes: ground-plane translation axis name -> (dx, dy) pixels the effector moves in the
            image per unit action, at an image side of ``reference_size``.
        reference_size: image side (pixels) the ``axes`` were measured at.
        read: (task name, instruction or None) -> `TaskSight`; raises `SightError` for a task
            it does not know.
        view_axis: the axis of ``axes`` along the camera's view (answered from the image's
            vertical position, with the larger depth error), or None (a top-down camera).
        height_axis: the axis answered from the stage's ``height``, or None.
        effector: the end effector's entity name.
        effector_anchor: the point of the effector's box that does the work (the fingertips),
            as fractions (x, y) of its width and height from its top-left corner.
        dead_zone: an axis answers 0 when the effector's image offset along it is under this
            fraction of the sub-goal box's mean side (>= 0).
        min_zone_px: the smallest dead zone (reference pixels): half the image motion of one
            sign answer at the world's preset step, so that a sign does not only overshoot.
        entities: every entity name the VLM may box.
        similar: groups of look-alike entities (a confusion swaps within a group).
        search: signs to answer while the stage's entity is not seen (e.g. lift the arm out of
            the camera's way), axis name -> -1 | 0 | +1; empty: answer 0 on every axis.
        hide: optional visibility rule: (boxes) -> the boxes a camera actually shows (for a
            world whose boxes are projections that ignore occlusion).
        servo_descent: a "down_when_over" stage keeps answering the view axis while it goes
            down (the camera looks along the descent, so the fingertips drift down the image
            as they sink and only the view axis can hold them on the aim); False: once over,
            every ground-plane axis answers 0.
    """

    world: str
    axes: Mapping[str, tuple[float, float]]
    reference_size: int
    read: Callable[[str, str | None], TaskSight]
    view_axis: str | None = None
    height_axis: str | None = None
    effector: str = "end_effector"
    effector_anchor: tuple[float, float] = (0.5, 0.5)
    dead_zone: float = 0.5
    min_zone_px: float = 1.0
    entities: tuple[str, ...] = ()
    similar: tuple[tuple[str, ...], ...] = ()
    search: Mapping[str, int] = field(default_factory=dict)
    hide: Callable[[dict[str, Box]], dict[str, Box]] | None = field(default=None)
    servo_descent: bool = False

    def __post_init__(self) -> None:
        if len(self.axes) not in (1, 2):
            raise ValueError(f"WorldSight.axes must map 1 or 2 axes, got {list(self.axes)}")
        if self.view_axis is not None and self.view_axis not in self.axes:
            raise ValueError(f"WorldSight.view_axis {self.view_axis!r} is not one of the axes")
        if self.reference_size <= 0:
            raise ValueError(f"WorldSight.reference_size must be > 0, got {self.reference_size}")


def load_sight(world: str) -> WorldSight:
    """The ``SIGHT`` of module ``vlmpc.worlds.<world>.sight`` (a plugin lookup by name)."""
    module_name = f"vlmpc.worlds.{world}.sight"
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        if err.name is not None and module_name.startswith(err.name):
            raise SightError(
                f"the synthetic VLM has no sight table for world {world!r} "
                f"(no module {module_name}); worlds with one: robodesk, board, ur5_table"
            ) from None
        raise
    sight = getattr(module, "SIGHT", None)
    if not isinstance(sight, WorldSight):
        raise SightError(f"{module_name} must define SIGHT, a WorldSight")
    return sight
