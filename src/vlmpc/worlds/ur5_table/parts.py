"""The UR5 tabletop's parts in its MuJoCo model, and how the model shows the task state.

`Parts` holds the indices the env and its helpers need (joint addresses, the tcp site, the free
objects, the water cells, the towel strips, the geoms of the contact queries), found once per
model by `find_parts`. Two task states show in the model rather than in its physics state: a
lit lamp (the bulb's emissive material and the shade's spot light, `show_lamp`) and the wiped
water cells (alpha 0, so the tablecloth shows, `show_wiped`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco as mj
import numpy as np

from vlmpc.worlds.ur5_table.kinematics import ARM_JOINTS
from vlmpc.worlds.ur5_table.mechanics import ContactParts, contact_parts
from vlmpc.worlds.ur5_table.scene import WATER_GRID

__all__ = ["Parts", "find_parts", "show_lamp", "show_wiped"]


@dataclass(frozen=True)
class Parts:
    """Indices of one scene's parts in its model.

    Attributes:
        arm_q: (6,) qpos addresses of the arm joints, base to flange.
        finger_q: (2,) qpos addresses of the finger slides (left, right).
        tcp: the "tcp" site id.
        switch: qpos address of the lamp's switch slide, −1 without a lamp.
        free: object -> (qpos address, dof address) of its free joint (every object but water
            and the flex towel, whose vertices have joints of their own: ``contacts.cloth``).
        cells: (C,) geom ids of the water cells, row-major (C = ``WATER_GRID``², 0 without water).
        cell_rgba: (C, 4) the cells' colours when dry, or None without water.
        towel_geoms: geom ids of the towel's strips (empty without a towel).
        contacts: the geoms the contact queries of `mechanics` read.
    """

    arm_q: np.ndarray
    finger_q: np.ndarray
    tcp: int
    switch: int
    free: dict[str, tuple[int, int]]
    cells: np.ndarray
    cell_rgba: np.ndarray | None
    towel_geoms: np.ndarray
    contacts: ContactParts


def find_parts(
    model: mj.MjModel, objects: tuple[str, ...], joints: tuple[str, ...] = ARM_JOINTS
) -> Parts:
    """The `Parts` of a model built for ``objects`` (`scene.build_mjcf`) whose arm joints are
    ``joints`` (the built-in arm's, or an arm model's: `arm_model`)."""
    m = model
    cells = np.array(
        [m.geom(f"water_{i}_{j}").id for i in range(WATER_GRID) for j in range(WATER_GRID)]
        if "water" in objects
        else [],
        dtype=int,
    )
    return Parts(
        arm_q=np.array([m.joint(j).qposadr[0] for j in joints]),
        finger_q=np.array([m.joint(f"finger_{s}").qposadr[0] for s in ("left", "right")]),
        tcp=m.site("tcp").id,
        switch=int(m.joint("switch").qposadr[0]) if "lamp" in objects else -1,
        free={
            o: (int(m.joint(o).qposadr[0]), int(m.joint(o).dofadr[0]))
            for o in objects
            if o != "water" and mj.mj_name2id(m, mj.mjtObj.mjOBJ_FLEX, o) < 0
        },
        cells=cells,
        cell_rgba=m.geom_rgba[cells].copy() if cells.size else None,
        towel_geoms=np.array(
            [g for g in range(m.ngeom) if (m.geom(g).name or "").startswith("towel")], dtype=int
        ),
        contacts=contact_parts(m, objects),
    )


def show_lamp(model: mj.MjModel, parts: Parts, on: bool) -> None:
    """Lights the bulb and the shade's spot light (or puts them out); no-op without a lamp."""
    if parts.switch < 0:
        return
    m = model
    m.geom_matid[m.geom("bulb").id] = m.material("bulb_on" if on else "bulb_off").id
    m.light_active[m.light("lamp_light").id] = on


def show_wiped(model: mj.MjModel, parts: Parts, wiped: np.ndarray) -> None:
    """Hides the wiped cells (``wiped``: (C,) bool) and shows the others; no-op without water."""
    if parts.cells.size and parts.cell_rgba is not None:
        rgba = parts.cell_rgba.copy()
        rgba[wiped, 3] = 0.0
        model.geom_rgba[parts.cells] = rgba
