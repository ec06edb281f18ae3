"""Success of the UR5 tabletop's tasks: a goal a person would accept, held over a settling window.

A task's goal (`goal_holds`) is tested on the physics at the end of every control step; the env
counts how long it has held without a break (`TableState.settled`, `settle`), and the task
succeeds once it has held for ``SETTLE_S`` of simulated time. Every goal asks that the task's
objects be at rest (`at_rest`: over the control step they moved slower than ``REST_SPEED`` and
turned slower than ``REST_SPIN`` on average, measured from their poses at the step's start and
end, so that the sub-millimetre chatter of a light object squeezed between the pads does not
count as motion; a held towel in the hand's frame: still in the jaws, however the arm moves), so
a banana still falling into the bowl or a bottle toppling after a knock is no success.

- ``grasp_towel``: both finger pads press on the towel (`mechanics.held_object`), no towel geom
  touches the table and the fold (the flex towel: its highest vertex, where the jaws pinch it)
  is at least ``tasks.LIFT_HEIGHT`` above it.
- ``put_banana``: the bowl is upright (axis within ``BOWL_MAX_TILT_DEG``), the banana's centre
  lies inside it (in the bowl's frame: within ``BOWL_INNER_RADIUS`` − 1.5 cm of its axis, above
  the bottom and below the rim), no gripper geom touches the banana (released; the jaws may be
  open or closed), and banana and bowl are at rest.
- ``turn_on_lamp``: the lamp has latched on (its switch pressed by a gripper's contact force)
  and stands at rest; the env adds that the lit bulb shows in the frame.
- ``wipe_water``: at least ``tasks.WIPE_FRACTION`` of the cells wiped, the bottle upright
  (``tasks.BOTTLE_MAX_TILT_DEG``) and at rest.
"""

from __future__ import annotations

import mujoco as mj
import numpy as np

from vlmpc.worlds.ur5_table.cloth import cloth_height, cloth_parts, vertices
from vlmpc.worlds.ur5_table.mechanics import GRASPABLE, gripper_touches, touches_table
from vlmpc.worlds.ur5_table.parts import Parts
from vlmpc.worlds.ur5_table.scene import BOWL_INNER_RADIUS, BOWL_WALL_TOP
from vlmpc.worlds.ur5_table.table_state import TableState
from vlmpc.worlds.ur5_table.tasks import BOTTLE_MAX_TILT_DEG, LIFT_HEIGHT, WIPE_FRACTION

__all__ = [
    "BOWL_MAX_TILT_DEG",
    "HELD_AT_GOAL",
    "REST_SPEED",
    "REST_SPIN",
    "SETTLE_S",
    "Poses",
    "at_rest",
    "banana_in_bowl",
    "goal_holds",
    "poses",
    "settle",
    "upright",
]

SETTLE_S = 0.5  # s of simulated time the goal must hold
REST_SPEED = 0.02  # m/s
REST_SPIN = 0.5  # rad/s
BOWL_MAX_TILT_DEG = 15.0
# objects whose rest the goal measures in the hand's frame: held still in the jaws
HELD_AT_GOAL: dict[str, tuple[str, ...]] = {"grasp_towel": ("towel",)}

# body -> (position (3,), quaternion (4,)); the flex towel: (vertices (V, 3), empty)
Poses = dict[str, tuple[np.ndarray, np.ndarray]]


def _pose(model: mj.MjModel, data: mj.MjData, body: str, in_hand: bool) -> tuple[np.ndarray, ...]:
    """(position (3,), quaternion (4,)) of ``body`` in the world, or in the hand's frame; the
    flex towel: (its vertices (V, 3), an empty quaternion)."""
    cloth = cloth_parts(model, body)
    if cloth is not None:
        pos, quat = vertices(data, cloth), np.zeros(0)
    else:
        b = model.body(body).id
        pos, quat = data.xpos[b].copy(), data.xquat[b].copy()
    if not in_hand:
        return pos, quat
    h = model.body("hand").id
    rot = data.xmat[h].reshape(3, 3)
    local = (pos - data.xpos[h]) @ rot  # rows in the hand's frame
    if not quat.size:
        return local, quat
    q_inv, rel = np.empty(4), np.empty(4)
    mj.mju_negQuat(q_inv, data.xquat[h])
    mj.mju_mulQuat(rel, q_inv, quat)
    return local, rel


def poses(
    model: mj.MjModel, data: mj.MjData, bodies: tuple[str, ...], in_hand: tuple[str, ...] = ()
) -> Poses:
    """The poses of ``bodies`` now: in the world, those in ``in_hand`` in the hand's frame."""
    out: Poses = {}
    for name in bodies:
        pos, quat = _pose(model, data, name, name in in_hand)
        out[name] = (pos, quat)
    return out


def at_rest(
    model: mj.MjModel, data: mj.MjData, before: Poses, body: str, dt: float, in_hand: bool = False
) -> bool:
    """Whether ``body`` moved slower than ``REST_SPEED`` and turned slower than ``REST_SPIN`` on
    average since its pose in ``before``, ``dt`` seconds ago (in the hand's frame when
    ``in_hand``: a held object at rest in the jaws, however the arm moves)."""
    pos0, quat0 = before[body]
    pos, quat = _pose(model, data, body, in_hand)
    if not quat.size:  # a cloth: the mean speed of its vertices
        return float(np.linalg.norm(pos - pos0, axis=1).mean()) / dt < REST_SPEED
    speed = float(np.linalg.norm(pos - pos0)) / dt
    dot = min(1.0, abs(float(np.dot(quat, quat0))))
    spin = 2.0 * float(np.arccos(dot)) / dt
    return speed < REST_SPEED and spin < REST_SPIN


def upright(model: mj.MjModel, data: mj.MjData, body: str, max_tilt_deg: float) -> bool:
    """Whether ``body``'s z axis is within ``max_tilt_deg`` of vertical."""
    z = float(data.xmat[model.body(body).id].reshape(3, 3)[2, 2])
    return z >= np.cos(np.deg2rad(max_tilt_deg))


def banana_in_bowl(model: mj.MjModel, data: mj.MjData) -> bool:
    """Whether the banana's centre lies inside the bowl, in the bowl's own frame."""
    bowl, banana = model.body("bowl").id, model.body("banana").id
    rot = data.xmat[bowl].reshape(3, 3)
    local = rot.T @ (data.xpos[banana] - data.xpos[bowl])  # (3,) in the bowl's frame
    radial = float(np.linalg.norm(local[:2]))
    return radial <= BOWL_INNER_RADIUS - 0.015 and 0.0 < float(local[2]) < BOWL_WALL_TOP


def goal_holds(
    task: str,
    model: mj.MjModel,
    data: mj.MjData,
    parts: Parts,
    table: TableState,
    before: Poses,
    dt: float,
) -> bool:
    """Whether ``task``'s goal holds at the end of a control step (module docstring).

    Args:
        before: the poses of the task's objects (`poses`) at the step's start.
        dt: the step's duration (s).
    """
    m, d = model, data

    def rest(body: str) -> bool:
        return at_rest(m, d, before, body, dt, in_hand=body in HELD_AT_GOAL.get(task, ()))

    if task == "grasp_towel":
        cloth = parts.contacts.cloth
        fold = float(d.xpos[m.body("towel").id][2]) if cloth is None else cloth_height(d, cloth)
        return (
            table.attached == GRASPABLE.index("towel")
            and not touches_table(m, d, parts.contacts.towel)
            and fold >= LIFT_HEIGHT
            and rest("towel")
        )
    if task == "put_banana":
        return (
            upright(m, d, "bowl", BOWL_MAX_TILT_DEG)
            and banana_in_bowl(m, d)
            and not gripper_touches(m, d, parts.contacts, "banana")
            and rest("banana")
            and rest("bowl")
        )
    if task == "turn_on_lamp":
        return table.lamp_on and rest("lamp")
    if task == "wipe_water":
        return (
            float(table.wiped.mean()) >= WIPE_FRACTION
            and upright(m, d, "bottle", BOTTLE_MAX_TILT_DEG)
            and rest("bottle")
        )
    raise ValueError(f"unknown ur5_table task {task!r}")


def settle(settled: float, holds: bool, dt: float) -> float:
    """The new `TableState.settled` after a control step of ``dt`` s: −1 when the goal does not
    hold, 0 when it starts to hold, else the time it has held."""
    if not holds:
        return -1.0
    return 0.0 if settled < 0 else settled + dt
