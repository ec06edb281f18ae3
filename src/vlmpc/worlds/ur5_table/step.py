"""The physics of one control step of the UR5 tabletop (`UR5TableEnv.step`): IK, grasps, wiping.

Control (10 Hz): an action (dx, dy, dz, grip) ∈ [−1, 1]⁴ (`TOOL_SPACE`) moves the tool target by
(dx, dy, dz) · ``METRES_PER_UNIT`` (3 cm), clipped to the workspace ``TOOL_LO``..``TOOL_HI``;
damped least squares on the "tcp" site Jacobian (position and orientation: the gripper points
straight down with a fixed yaw) turns the target into six joint set-points, ramped over the
first ``RAMP_SUBSTEPS`` of ``SUBSTEPS`` physics steps of ``TIMESTEP``. A target the arm cannot
reach is replaced by the closest pose the IK finds. grip > 0 opens the jaws, ≤ 0 closes them.

Grasping: grip ≤ 0 drives both fingers closed with the grip force (`scene.GRIP_FORCE`); an
object between them is held by the pads' friction alone and drops when it slips out. After the
control step the held object is read off the contacts (`mechanics.held_object`: both pads press
on it) into ``TableState.attached``.

Wiping: every ``WIPE_EVERY`` physics steps, a water cell under a towel geom that presses on the
table while it slides (`mechanics.pressed_cells`) becomes wiped: it is hidden (alpha 0), so the
tablecloth shows. The lamp latches on once its switch is pressed 8 mm deep by a gripper geom in
contact with it (`mechanics.switch_pushed`); the bulb's material turns emissive and a spot
light in the shade switches on.

A non-finite physics state (or MuJoCo's reset after a bad qpos, qvel or qacc) makes `advance`
return None; the env then ends the episode: that step and every later one return
``success=False`` with ``info["unstable"] = info["done"] = True``, the world restored to its
last finite state; ``reset`` clears it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco as mj
import numpy as np

from vlmpc.robots.tool_space import METRES_PER_UNIT
from vlmpc.worlds.ur5_table.kinematics import DlsIK
from vlmpc.worlds.ur5_table.mechanics import held_object, pressed_cells, switch_pushed
from vlmpc.worlds.ur5_table.parts import Parts, show_lamp, show_wiped
from vlmpc.worlds.ur5_table.scene import FINGER_OPEN, FINGER_PUSH
from vlmpc.worlds.ur5_table.table_state import TableState
from vlmpc.worlds.ur5_table.tasks import SWITCH_PRESSED

__all__ = [
    "RAMP_SUBSTEPS",
    "REACH_TOL",
    "SUBSTEPS",
    "TIMESTEP",
    "TOOL_HI",
    "TOOL_LO",
    "WIPE_EVERY",
    "Motion",
    "advance",
]

TIMESTEP = 0.004
SUBSTEPS = 25  # 25 × 4 ms = 0.1 s: 10 Hz control
RAMP_SUBSTEPS = 15
WIPE_EVERY = 5
TOOL_LO = np.array([0.25, -0.40, 0.012])
TOOL_HI = np.array([0.85, 0.40, 0.40])
REACH_TOL = 0.002  # m: IK residual above which a pose counts as unreachable


@dataclass(frozen=True)
class Motion:
    """Where one control step sent the tool.

    Attributes:
        target: (3,) the tool target reached for, world metres (the closest reachable pose
            when the commanded one is out of reach).
        ik_error: the IK's position residual (m) for the commanded target.
    """

    target: np.ndarray
    ik_error: float


def advance(
    model: mj.MjModel,
    data: mj.MjData,
    parts: Parts,
    ik: DlsIK,
    table: TableState,
    act: np.ndarray,
    substeps: int,
    ramp: int,
) -> Motion | None:
    """Runs one control step of the clipped action ``act`` (4,) on the physics and ``table``.

    Args:
        substeps: physics steps of the control step.
        ramp: physics steps over which the joint set-points move to the IK solution.

    Returns:
        The motion, or None when the physics is (or became) non-finite: the caller restores
        its last finite state.
    """
    m, d = model, data
    if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
        return None
    warn0 = _instability_warnings(d)
    target = np.clip(table.tool_target + act[:3] * METRES_PER_UNIT, TOOL_LO, TOOL_HI)
    start = d.ctrl[:6].copy()
    goal, err = ik.solve(np.asarray(target, dtype=np.float64), start)
    if err > REACH_TOL:  # out of reach: aim at the closest pose the IK found
        target = ik.fk(goal)
    table.tool_target = target
    table.grip_open = bool(act[3] > 0)
    # open: to the full stroke; closed: aimed past closed, so the force limit sets the grip
    d.ctrl[6:8] = FINGER_OPEN if table.grip_open else -FINGER_PUSH
    for k in range(substeps):
        d.ctrl[:6] = start + min(1.0, (k + 1) / ramp) * (goal - start)
        mj.mj_step(m, d)  # contacts, forces and poses in d are those of the step's start
        if parts.cells.size and (k + 1) % WIPE_EVERY == 0:
            _wipe(m, d, parts, table)
        if (
            parts.switch >= 0
            and not table.lamp_on
            and d.qpos[parts.switch] <= SWITCH_PRESSED
            and switch_pushed(m, d, parts.contacts)
        ):
            table.lamp_on = True
            show_lamp(m, parts, True)
    bad = _instability_warnings(d) > warn0
    if bad or not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
        return None
    mj.mj_forward(m, d)
    table.attached = held_object(m, d, parts.contacts, table.grip_open)
    return Motion(target=target, ik_error=err)


def _instability_warnings(data: mj.MjData) -> int:
    """MuJoCo's count of bad qpos/qvel/qacc events (it resets the data on each of them)."""
    w = data.warning
    kinds = (
        mj.mjtWarning.mjWARN_BADQPOS,
        mj.mjtWarning.mjWARN_BADQVEL,
        mj.mjtWarning.mjWARN_BADQACC,
    )
    return sum(int(w[k].number) for k in kinds)


def _wipe(model: mj.MjModel, data: mj.MjData, parts: Parts, table: TableState) -> None:
    """Marks the cells the towel presses on while it slides."""
    hit = pressed_cells(model, data, parts.contacts, parts.cells)
    if np.any(hit & ~table.wiped):
        table.wiped = np.asarray(table.wiped | hit, dtype=bool).copy()
        show_wiped(model, parts, table.wiped)
