"""Seeded starts of the UR5 tabletop (`UR5TableEnv.reset`).

Objects are drawn by `tasks.sample_layout`, the tool at z = 0.20 m near (0.45, 0); a draw that
puts the hand over the bottle, or needs a tool pose the arm cannot reach, is re-drawn and
counted (`Start.overlaps`, `Start.unreachable`). `place` then puts the world there; the env
re-draws (and counts as an overlap) a placement where the arm touches an object.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco as mj
import numpy as np

from vlmpc.worlds.ur5_table.cloth import place_cloth
from vlmpc.worlds.ur5_table.kinematics import DlsIK
from vlmpc.worlds.ur5_table.mechanics import robot_touches_object
from vlmpc.worlds.ur5_table.parts import Parts, show_lamp, show_wiped
from vlmpc.worlds.ur5_table.scene import FINGER_OPEN
from vlmpc.worlds.ur5_table.table_state import TableState
from vlmpc.worlds.ur5_table.tasks import needed_tool_points, sample_layout

__all__ = ["Start", "draw_start", "place"]


@dataclass(frozen=True)
class Start:
    """A drawn start and the draws rejected on the way to it.

    Attributes:
        poses: object -> (x, y, yaw) on the table (the water patch: its centre).
        tool: (3,) the tcp's start position, world metres.
        overlaps: draws rejected because objects (or the hand and the bottle) overlapped.
        unreachable: draws rejected because the arm could not reach a pose the task needs.
    """

    poses: dict[str, np.ndarray]
    tool: np.ndarray
    overlaps: int
    unreachable: int


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw / 2.0), 0.0, 0.0, np.sin(yaw / 2.0)])


def draw_start(
    task: str, rng: np.random.Generator, reachable: Callable[[np.ndarray], bool]
) -> Start:
    """Draws layouts and tool positions from ``rng`` until ``reachable`` holds for the tool and
    every point the task needs (``reachable``: a point (3,) -> whether the tool gets there)."""
    overlaps = unreachable = 0
    while True:
        poses, layout_overlaps = sample_layout(task, rng)
        overlaps += layout_overlaps
        tool = np.array([rng.uniform(0.40, 0.50), rng.uniform(-0.10, 0.10), 0.20])
        if "bottle" in poses and np.linalg.norm(tool[:2] - poses["bottle"][:2]) < 0.16:
            overlaps += 1  # the hand would start over the bottle
            continue
        if all(reachable(p) for p in [tool, *needed_tool_points(poses)]):
            return Start(poses, tool, overlaps, unreachable)
        unreachable += 1


def place(
    model: mj.MjModel, data: mj.MjData, parts: Parts, ik: DlsIK, start: Start
) -> TableState | None:
    """Resets the physics, puts the objects and the arm at ``start``, lets the objects settle
    on the table (0.2 s) and returns the fresh task state (tool target at the start); None
    when the arm, so placed, touches an object (the start is to be re-drawn)."""
    m, d = model, data
    mj.mj_resetData(m, d)
    table = TableState()
    show_lamp(m, parts, False)
    show_wiped(m, parts, table.wiped)
    for name, (x, y, yaw) in start.poses.items():
        if name == "water":
            m.body("water").pos[:2] = (x, y)
            continue
        if name == "towel" and parts.contacts.cloth is not None:
            place_cloth(d, parts.contacts.cloth, float(x), float(y), float(yaw))
            continue
        qa, _ = parts.free[name]
        d.qpos[qa : qa + 3] = (x, y, m.body(name).pos[2])
        d.qpos[qa + 3 : qa + 7] = _yaw_quat(float(yaw))
    q, _ = ik.solve(np.asarray(start.tool, dtype=np.float64), ik.seed, 80)
    d.qpos[parts.arm_q] = q
    d.ctrl[:6] = q
    d.qpos[parts.finger_q] = FINGER_OPEN
    d.ctrl[6:8] = FINGER_OPEN
    table.tool_target = start.tool.copy()
    mj.mj_forward(m, d)
    if robot_touches_object(m, d, parts.contacts):
        return None
    for _ in range(50):
        mj.mj_step(m, d)
    mj.mj_forward(m, d)
    return table
