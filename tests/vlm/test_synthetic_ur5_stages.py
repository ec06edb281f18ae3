"""The UR5 tabletop's stage cues in the synthetic VLM, on hand-made box sequences.

Each test feeds the real UR5 sight table (`vlmpc.worlds.ur5_table.sight`) boxes a camera could
show, one observation at a time, and checks what the VLM answers: a grasp is confirmed only when
the object's box rises with the hand's, a grasp that leaves the object lying is retried with the
hand reopened, the descent keeps servoing the view axis, the lamp's press ends when the hand
stops, and the hold stage does not chase the held towel.
"""

from __future__ import annotations

import numpy as np

from vlmpc.robots.tool_space import TOOL_SPACE
from vlmpc.types import Box, Observation, Privileged, Task
from vlmpc.vlm.base import DirectionProposal
from vlmpc.vlm.synthetic import SyntheticVLM
from vlmpc.worlds.ur5_table.sight import LIFT_RETRY

IMAGE = np.zeros((64, 64, 3), dtype=np.uint8)
BANANA = Task("put_banana", instruction="put the banana in the bowl")
TOWEL = Task("grasp_towel", instruction="grasp the towel")
LAMP = Task("turn_on_lamp", instruction="turn on the lamp")


def _hand(tip_x: float, tip_y: float) -> Box:
    """The hand's box with its fingertips (the box's bottom centre) at (tip_x, tip_y)."""
    return Box(tip_x - 4.0, tip_y - 8.0, tip_x + 4.0, tip_y)


def _box(cx: float, cy: float, half: float = 3.0) -> Box:
    return Box(cx - half, cy - half, cx + half, cy + half)


class _Feed:
    """Shows one VLM a sequence of observations of the UR5 tabletop."""

    def __init__(self, task: Task) -> None:
        self.vlm = SyntheticVLM("ur5_table", "perfect")
        self.task = task
        self.step = 0

    def show(self, boxes: dict[str, Box]) -> DirectionProposal:
        obs = Observation(
            image=IMAGE,
            step=self.step,
            privileged=Privileged(world="ur5_table", task=self.task.name, boxes=dict(boxes)),
        )
        self.step += 1
        return self.vlm.propose_direction(obs, self.task, TOOL_SPACE)

    def grasp(self, name: str, at: tuple[float, float]) -> DirectionProposal:
        """The hand held still on the object until the VLM closes it and moves on."""
        reply = self.show({"end_effector": _hand(*at), name: _box(*at)})
        for _ in range(4):
            reply = self.show({"end_effector": _hand(*at), name: _box(*at)})
        return reply


def test_a_grasp_is_confirmed_only_when_the_object_rises_with_the_hand() -> None:
    feed = _Feed(BANANA)
    bowl = _box(12.0, 30.0, 4.0)
    reply = feed.grasp("banana", (40.0, 40.0))
    assert reply.gripper == 1 and reply.target == "banana"
    assert reply.signs["dz"] == 1 and reply.signs["dx"] == 0 and reply.signs["dy"] == 0
    for k in range(1, 5):  # hand and banana rise together, 1.3 px an observation
        y = 40.0 - 1.3 * k
        reply = feed.show({"end_effector": _hand(40.0, y), "banana": _box(40.0, y), "bowl": bowl})
    assert reply.target == "bowl", "the banana rose >= 3 px with the hand twice: lifted"
    assert reply.gripper == 1 and reply.signs["dy"] == -1  # carried left, toward the bowl


def test_a_grasp_that_leaves_the_object_lying_is_retried_with_the_hand_open() -> None:
    feed = _Feed(BANANA)
    feed.grasp("banana", (40.0, 40.0))
    reply = None
    for k in range(1, LIFT_RETRY + 1):  # the hand rises, the banana stays where it lay
        reply = feed.show({"end_effector": _hand(40.0, 40.0 - 1.3 * k), "banana": _box(40, 40)})
        if k < LIFT_RETRY - 1:
            assert reply.target == "banana" and reply.gripper == 1 and reply.signs["dz"] == 1
    assert reply is not None
    assert reply.target == "banana" and reply.gripper == 0, "reopened to grasp again"
    assert reply.signs["dz"] == 0 or reply.signs["dz"] == -1  # back over it: no more lifting


def test_the_descent_keeps_servoing_the_view_axis() -> None:
    feed = _Feed(BANANA)
    # fingertips 2 px below the banana in the image (toward the camera): near enough to go
    # down, and dx (the view axis) keeps answering -1 to hold the tips on it as they sink
    reply = feed.show({"end_effector": _hand(40.0, 42.0), "banana": _box(40.0, 40.0)})
    assert reply.signs["dz"] == -1
    assert reply.signs["dx"] == -1 and reply.signs["dy"] == 0
    far = feed.show({"end_effector": _hand(40.0, 48.0), "banana": _box(40.0, 40.0)})
    assert far.signs["dz"] == 0 and far.signs["dx"] == -1, "too far off: move first"


def test_the_lamp_press_ends_when_the_hand_stops_then_the_hand_rises() -> None:
    feed = _Feed(LAMP)
    switch = _box(30.0, 30.0, 1.5)
    lamp = Box(24.0, 10.0, 34.0, 32.0)
    for y in (29.0, 30.0, 31.0):  # going down over the switch: the hand still moves
        reply = feed.show({"end_effector": _hand(30.0, y), "switch": switch, "lamp": lamp})
        assert reply.signs["dz"] == -1 and reply.gripper == 1
    for _ in range(2):  # stopped on it two observations in a row: pressed
        reply = feed.show({"end_effector": _hand(30.0, 31.0), "switch": switch, "lamp": lamp})
    reply = feed.show({"end_effector": _hand(30.0, 31.0), "switch": switch, "lamp": lamp})
    assert reply.signs["dz"] == 1, "pressed: rise from the switch"
    for _ in range(4):
        reply = feed.show({"end_effector": _hand(30.0, 29.0), "switch": switch, "lamp": lamp})
    assert reply.signs["dx"] == -1, "clear the bulb's view: back toward the robot (up the image)"
    assert not reply.done


def test_holding_the_towel_up_does_not_chase_its_box() -> None:
    feed = _Feed(TOWEL)
    feed.grasp("towel", (30.0, 40.0))
    reply = None
    for k in range(1, 6):
        y = 40.0 - 1.3 * k
        reply = feed.show({"end_effector": _hand(30.0, y), "towel": _box(30.0, y + 1.0, 4.0)})
    assert reply is not None and reply.signs["dz"] == 0, "lifted: hold it up"
    hanging = _box(36.0, 40.0, 4.0)  # the towel swings to one side below the hand
    reply = feed.show({"end_effector": _hand(30.0, 33.0), "towel": hanging})
    assert reply.signs == {"dx": 0, "dy": 0, "dz": 0} and reply.gripper == 1
    assert not reply.done
