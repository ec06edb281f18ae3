"""The four tasks of the UR5 tabletop world (paper Sec. V-C): names, wording, thresholds, starts.

- ``grasp_towel``: the towel is held clear of the table by the jaws pressing on it, its fold at
  least ``LIFT_HEIGHT`` above the table.
- ``put_banana``: sub-goals banana, then bowl; success = the banana rests inside the upright
  bowl, released (no gripper geom touches it).
- ``turn_on_lamp``: the push switch has been pressed by the gripper (the lamp latches on) and the
  lit bulb shows in the camera frame (at least ``BULB_MIN_PIXELS`` pixels of it in a
  segmentation render).
- ``wipe_water``: sub-goals towel, then water; the bottle is the interference object; success =
  at least ``WIPE_FRACTION`` of the patch's cells wiped and the bottle upright (its axis within
  ``BOTTLE_MAX_TILT_DEG`` of vertical) and at rest.

Each goal must hold, with its objects at rest, for 0.5 s of simulated time (`success`).

Starts: objects uniform on ``SPAWN_X`` × ``SPAWN_Y`` with minimum distances between them (a
draw that breaks one is re-drawn and counted as "overlap"); the env then checks that the IK
reaches every pose the task needs (a draw that fails is re-drawn and counted as "unreachable").
The tablecloth colour of trial j (of 30) is ``tablecloth_for_trial(j)``: it changes every 10.
"""

from __future__ import annotations

import numpy as np

from vlmpc.worlds.ur5_table.instructions import task_for_instruction as read_instruction
from vlmpc.worlds.ur5_table.scene import OBJECTS, SWITCH_POS, TABLECLOTHS, WATER_CELL, WATER_GRID

__all__ = [
    "BOTTLE_MAX_TILT_DEG",
    "BULB_MIN_PIXELS",
    "LIFT_HEIGHT",
    "TASKS",
    "TEMPLATES",
    "WIPE_FRACTION",
    "check_tablecloth",
    "check_task",
    "default_instruction",
    "instructions",
    "needed_tool_points",
    "sample_layout",
    "tablecloth_for_trial",
    "task_for_instruction",
]

TASKS: tuple[str, ...] = ("grasp_towel", "put_banana", "turn_on_lamp", "wipe_water")

LIFT_HEIGHT = 0.10  # m, the towel's fold above the table
WIPE_FRACTION = 0.9
BOTTLE_MAX_TILT_DEG = 10.0
BULB_MIN_PIXELS = 2
SWITCH_PRESSED = -0.008  # switch joint (m) at or below which the lamp latches on

SPAWN_X = (0.33, 0.80)
SPAWN_Y = (-0.33, 0.33)
# minimum centre distances (m) between objects of one start
MIN_GAP: dict[frozenset[str], float] = {
    frozenset(("banana", "bowl")): 0.20,
    frozenset(("towel", "water")): 0.22,
    frozenset(("towel", "bottle")): 0.16,
    frozenset(("water", "bottle")): 0.17,
}

TEMPLATES: dict[str, tuple[str, ...]] = {
    "grasp_towel": (
        "grasp the towel",
        "pick up the towel",
        "grab the towel and lift it",
        "lift the towel off the table",
    ),
    "put_banana": (
        "put the banana in the bowl",
        "place the banana into the bowl",
        "pick up the banana and drop it in the bowl",
        "move the banana into the bowl",
    ),
    "turn_on_lamp": (
        "turn on the lamp",
        "switch the lamp on",
        "press the lamp's switch to turn it on",
        "light up the lamp",
    ),
    "wipe_water": (
        "wipe the water with the towel",
        "use the towel to wipe up the water, avoiding the bottle",
        "clean the spilled water with the towel",
        "take the towel and wipe the water off the table",
    ),
}


def check_task(task: str) -> str:
    """``task`` if it is one of `TASKS`, else a one-line ValueError listing them."""
    if task not in TASKS:
        raise ValueError(f"unknown ur5_table task {task!r}; choose one of {', '.join(TASKS)}")
    return task


def check_tablecloth(name: str) -> tuple[float, float, float]:
    """RGB of a named tablecloth colour; a one-line ValueError lists the valid names."""
    if name not in TABLECLOTHS:
        raise ValueError(
            f"unknown tablecloth colour {name!r}; choose one of {', '.join(TABLECLOTHS)}"
        )
    return TABLECLOTHS[name]


def tablecloth_for_trial(j: int) -> str:
    """Tablecloth colour of trial ``j`` (0-based): a new colour every 10 trials, cycling."""
    if j < 0:
        raise ValueError(f"trial index must be >= 0, got {j}")
    names = tuple(TABLECLOTHS)
    return names[(j // 10) % len(names)]


def default_instruction(task: str) -> str:
    """The first template of ``task``."""
    return TEMPLATES[check_task(task)][0]


def instructions(task: str, rng: np.random.Generator | None = None) -> str:
    """A paraphrase of ``task``'s instruction drawn by ``rng`` (None: the default one)."""
    options = TEMPLATES[check_task(task)]
    return options[0] if rng is None else options[int(rng.integers(len(options)))]


def sample_layout(task: str, rng: np.random.Generator) -> tuple[dict[str, np.ndarray], int]:
    """Object poses (x, y, yaw) of one start; returns them and the draws rejected for overlap.

    Yaws: the towel uniform in ±0.4 rad; the banana within ±0.5 rad of lying along x, either
    way round (the jaws close along y and span 85 mm: a banana lying along y is longer than
    that); the lamp faces the camera (±0.3 rad); bowl, bottle and water patch 0.
    """
    objects = OBJECTS[check_task(task)]
    rejected = 0
    while True:
        poses: dict[str, np.ndarray] = {}
        for name in objects:
            x = rng.uniform(*SPAWN_X)
            y = rng.uniform(*SPAWN_Y)
            yaw = {"towel": 0.4, "banana": 0.5, "lamp": 0.3}.get(name, 0.0)
            turn = rng.uniform(-yaw, yaw) if yaw else 0.0
            if name == "banana":
                turn += np.pi * float(rng.integers(2))
            poses[name] = np.array([x, y, turn])
        ok = all(
            np.linalg.norm(poses[a][:2] - poses[b][:2]) >= gap
            for pair, gap in MIN_GAP.items()
            for a, b in [tuple(pair)]
            if a in poses and b in poses
        )
        if ok:
            return poses, rejected
        rejected += 1


def task_for_instruction(text: str) -> str:
    """The task ``text`` asks for, read by `vlmpc.worlds.ur5_table.instructions` (paraphrases,
    synonyms, any word order; every template above parses to its task).

    Raises:
        ValueError: one line naming the word or what was not understood.
    """
    return read_instruction(text)


def needed_tool_points(poses: dict[str, np.ndarray]) -> list[np.ndarray]:
    """Tool points (3,) a layout's task needs (a start is kept only if the arm reaches them all).

    Graspables: at the table and 15 cm up; the bowl: 12 cm up; the lamp's switch: 3 and 15 cm
    up; the water patch: its corners, 3 cm outside, at wiping height.
    """
    pts = []
    for name, (x, y, yaw) in poses.items():
        if name in ("towel", "banana"):
            pts += [np.array([x, y, 0.012]), np.array([x, y, 0.15])]
        elif name == "bowl":
            pts.append(np.array([x, y, 0.12]))
        elif name == "lamp":
            c, s = np.cos(yaw), np.sin(yaw)
            sx, sy = SWITCH_POS
            p = np.array([x + c * sx - s * sy, y + s * sx + c * sy])
            pts += [np.array([p[0], p[1], 0.03]), np.array([p[0], p[1], 0.15])]
        elif name == "water":
            h = WATER_GRID * WATER_CELL / 2 + 0.03
            pts += [np.array([x + dx, y + dy, 0.015]) for dx in (-h, h) for dy in (-h, h)]
    return pts
