"""The state vector of the UR5 tabletop (`UR5TableEnv.get_state` / ``set_state``).

MuJoCo's integration state and warm start (``STATE_SPEC``), then ``EXTRA`` values: the tool
target (3), grip open (1), held object (1: −1 none, else index in ``GRASPABLE``; read off the
contacts after each step), the seconds the task's goal has held at rest (1: −1 when it does not
hold; `success`), lamp on (1), tablecloth index (1), water patch centre (2, a static body),
wiped mask (``WATER_GRID``², zeros without water). Restoring it reproduces the world exactly.
"""

from __future__ import annotations

import mujoco as mj
import numpy as np

from vlmpc.worlds.ur5_table.scene import TABLECLOTHS
from vlmpc.worlds.ur5_table.table_state import N_CELLS, TableState

__all__ = ["EXTRA", "N_CELLS", "STATE_SPEC", "pack_state", "unpack_state"]

EXTRA = 3 + 1 + 1 + 1 + 1 + 1 + 2 + N_CELLS
STATE_SPEC = mj.mjtState.mjSTATE_INTEGRATION | mj.mjtState.mjSTATE_WARMSTART


def pack_state(
    model: mj.MjModel, data: mj.MjData, table: TableState, tablecloth: str, water: bool
) -> np.ndarray:
    """The state vector (float64, physics then ``EXTRA`` values) of the world in ``model``,
    ``data`` and ``table``, with its tablecloth's name; ``water``: the scene has the patch."""
    size = mj.mj_stateSize(model, STATE_SPEC)
    phys = np.empty(size, dtype=np.float64)
    mj.mj_getState(model, data, phys, STATE_SPEC)
    extra = np.concatenate(
        [
            table.tool_target,
            [float(table.grip_open), float(table.attached), table.settled],
            [float(table.lamp_on), float(tuple(TABLECLOTHS).index(tablecloth))],
            model.body("water").pos[:2] if water else np.zeros(2),
            table.wiped.astype(np.float64),
        ]
    )
    return np.concatenate([phys, extra])


def unpack_state(
    model: mj.MjModel, data: mj.MjData, state: np.ndarray, water: bool
) -> tuple[TableState, str]:
    """Puts the physics of ``state`` (from `pack_state`) into ``data`` and the water patch into
    ``model``; returns the task state and the tablecloth's name.

    The caller shows the lamp, the wiped cells and the tablecloth, then runs ``mj_forward``.
    A wrong shape raises ValueError.
    """
    size = mj.mj_stateSize(model, STATE_SPEC)
    state = np.asarray(state, dtype=np.float64)
    if state.shape != (size + EXTRA,):
        raise ValueError(
            f"state must have shape ({size + EXTRA},) as from get_state(), got {state.shape}"
        )
    mj.mj_setState(model, data, state[:size], STATE_SPEC)
    e = state[size:]
    table = TableState(
        tool_target=e[0:3].copy(),
        grip_open=bool(e[3] > 0.5),
        attached=round(float(e[4])),
        settled=float(e[5]),
        lamp_on=bool(e[6] > 0.5),
        wiped=np.asarray(e[10:] > 0.5, dtype=bool).copy(),
    )
    if water:
        model.body("water").pos[:2] = e[8:10]
    return table, tuple(TABLECLOTHS)[round(float(e[7]))]
