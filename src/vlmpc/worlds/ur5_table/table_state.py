"""`TableState`: what the UR5 tabletop knows besides MuJoCo's physics state.

The env (`vlmpc.worlds.ur5_table.env.UR5TableEnv`) owns one and hands it to the helpers that
read or change it: a control step (`step.advance`) moves the tool target, opens or closes the
jaws, reads what they hold, wipes cells and latches the lamp, and the env times the goal
(`success`); a start (`start.place`) makes a fresh one; the state vector (`state.pack_state` /
``unpack_state``) stores and restores it; the scripted solvers (`solvers.plan`) read it. It
loads no physics, so the world's registration can import it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vlmpc.worlds.ur5_table.scene import WATER_GRID

__all__ = ["N_CELLS", "TableState"]

N_CELLS = WATER_GRID * WATER_GRID


def _start_target() -> np.ndarray:
    return np.array([0.45, 0.0, 0.20])


def _dry() -> np.ndarray:
    return np.zeros(N_CELLS, dtype=bool)


@dataclass
class TableState:
    """The tabletop's task state beside MuJoCo's (the ``EXTRA`` values of the state vector).

    Attributes:
        tool_target: (3,) commanded tcp position, world metres.
        grip_open: whether the jaws are commanded open.
        attached: the index in ``mechanics.GRASPABLE`` of the object both finger pads pressed on
            at the end of the last control step, −1 when none.
        settled: seconds (simulated) the task's goal has held with the objects at rest, −1 when
            it did not hold at the end of the last control step (`success`).
        lamp_on: the lamp has latched on.
        wiped: (``N_CELLS``,) bool, the water cells wiped (all False without water).
    """

    tool_target: np.ndarray = field(default_factory=_start_target)
    grip_open: bool = True
    attached: int = -1
    settled: float = -1.0
    lamp_on: bool = False
    wiped: np.ndarray = field(default_factory=_dry)
