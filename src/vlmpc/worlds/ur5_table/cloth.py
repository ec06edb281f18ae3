"""The deformable towel: a MuJoCo flex grid the jaws must pinch (``towel="flex"``).

The cloth is ``scene.FLEX_GRID`` vertices (bodies "towel_0".. under the world, each with three
slide joints along the world axes, so a vertex's qvel is its world velocity) joined by
triangles; it collides with the table, the objects and every robot geom, and drapes over what
lies under it. Nothing about it attaches: the jaws hold it by friction on the folds they pinch.

What the world reads of it (its position, its height, where it presses on the table) is here, so
that the rest of the world treats "towel" like any other object:

- position (`cloth_centre`): the vertices' centroid; its rest (`success.at_rest`) is measured
  on every vertex (their mean speed), as a cloth has no frame to turn;
- air drag (`add_air_drag`): a damping on every vertex, so that a hanging cloth settles;
- contacts: MuJoCo names a flex contact's flex side by ``contact.flex`` (its geom is −1); the
  contact queries give the flex its pseudo geom id (`vlmpc.worlds.mujoco_env.flex_geom_id`),
  and so does the segmentation (`Renderers.geom_ids`);
- wiping (`cloth_pressed_cells`): a cell is wiped when a contact of a cloth triangle with the
  tablecloth carries at least ``FLEX_WIPE_FORCE`` and the triangle's vertices slide at
  ``WIPE_SPEED`` or more along the table, the cell's centre within ``FLEX_WIPE_REACH`` of the
  contact point.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco as mj
import numpy as np

__all__ = [
    "AIR_DRAG",
    "FLEX_WIPE_FORCE",
    "FLEX_WIPE_REACH",
    "Cloth",
    "add_air_drag",
    "cloth_centre",
    "cloth_height",
    "cloth_parts",
    "cloth_pressed_cells",
    "place_cloth",
    "vertices",
]

# N a contact: about half of the share of the cloth's weight one resting triangle carries
# (0.06 kg over 112 triangles: 5 mN), so a cloth lying flat and dragged wipes, one lifted
# until it barely grazes the table does not
FLEX_WIPE_FORCE = 0.002
FLEX_WIPE_REACH = 0.012  # m: a little over half the grid spacing (2 cm)
WIPE_SPEED = 0.01  # m/s, as the rigid towel's (`mechanics.WIPE_SPEED`)
# N·s/m a vertex dof: a 60 g, 15 x 14 cm cloth falling flat in air ends near 6 m/s
# (m g / v over 72 vertices: 0.06 · 9.81 / 6 / 72)
AIR_DRAG = 0.0014


@dataclass(frozen=True)
class Cloth:
    """Indices of the towel's flex in one model.

    Attributes:
        flex: the flex id.
        qpos: (V, 3) qpos addresses of each vertex's x, y, z slides.
        dof: (V, 3) their dof addresses.
        rest: (V, 3) the vertices' positions at zero slide (the grid as built).
        elements: (E, 3) vertex indices of each triangle.
    """

    flex: int
    qpos: np.ndarray
    dof: np.ndarray
    rest: np.ndarray
    elements: np.ndarray


def cloth_parts(model: mj.MjModel, name: str = "towel") -> Cloth | None:
    """The `Cloth` of the flex ``name``, or None when the model has none of that name."""
    m = model
    fid = mj.mj_name2id(m, mj.mjtObj.mjOBJ_FLEX, name)
    if fid < 0:
        return None
    first, count = int(m.flex_vertadr[fid]), int(m.flex_vertnum[fid])
    bodies = m.flex_vertbodyid[first : first + count]
    joints = np.stack([m.body_jntadr[b] + np.arange(3) for b in bodies])  # (V, 3)
    if not all(m.body_jntnum[b] == 3 for b in bodies):
        raise ValueError(f"flex {name!r}: each vertex body must have three slide joints")
    en = int(m.flex_elemnum[fid])
    dim = int(m.flex_dim[fid])
    data0 = int(m.flex_elemdataadr[fid])
    elements = m.flex_elem[data0 : data0 + en * (dim + 1)].reshape(en, dim + 1)
    return Cloth(
        flex=fid,
        qpos=m.jnt_qposadr[joints],
        dof=m.jnt_dofadr[joints],
        rest=m.body_pos[bodies].copy(),
        elements=np.asarray(elements, dtype=int),
    )


def vertices(data: mj.MjData, cloth: Cloth) -> np.ndarray:
    """(V, 3) world positions of the cloth's vertices."""
    return cloth.rest + data.qpos[cloth.qpos]


def cloth_centre(data: mj.MjData, cloth: Cloth) -> np.ndarray:
    """(3,) the centroid of the cloth's vertices, world metres."""
    return vertices(data, cloth).mean(axis=0)


def add_air_drag(model: mj.MjModel, cloth: Cloth) -> None:
    """Gives the cloth's vertices ``AIR_DRAG`` (air resistance: without it a hanging cloth
    swings for seconds)."""
    model.dof_damping[cloth.dof.ravel()] = AIR_DRAG


def cloth_height(data: mj.MjData, cloth: Cloth) -> float:
    """Height (m) of the cloth's highest vertex: where the jaws pinch it when it hangs."""
    return float(vertices(data, cloth)[:, 2].max())


def place_cloth(data: mj.MjData, cloth: Cloth, x: float, y: float, yaw: float) -> None:
    """Lays the cloth flat as built, its centre at (x, y), turned by ``yaw`` about z."""
    centre = cloth.rest.mean(axis=0)
    c, s = np.cos(yaw), np.sin(yaw)
    rel = cloth.rest - centre
    turned = np.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], axis=1)
    target = cloth.rest.copy()
    target[:, :2] = turned + np.array([x, y])
    data.qpos[cloth.qpos] = target - cloth.rest
    data.qvel[cloth.dof] = 0.0


def cloth_pressed_cells(
    model: mj.MjModel, data: mj.MjData, cloth: Cloth, table: int, cells: np.ndarray
) -> np.ndarray:
    """(C,) bool: the water cells (geom ids (C,)) the cloth wipes now (module docstring)."""
    hit = np.zeros(len(cells), dtype=bool)
    n = data.ncon
    if n == 0 or not cells.size:
        return hit
    con = data.contact
    geom, flex, elem = con.geom[:n], con.flex[:n], con.elem[:n]
    side = np.where(flex[:, 0] == cloth.flex, 0, 1)
    rows = np.arange(n)
    mine = (flex[rows, side] == cloth.flex) & (geom[rows, 1 - side] == table)
    mine &= con.efc_address[:n] >= 0
    if not mine.any():
        return hit
    idx = np.flatnonzero(mine)
    force = np.array([_normal_force(model, data, int(i)) for i in idx])
    speed = np.linalg.norm(data.qvel[cloth.dof][:, :2], axis=1)  # (V,)
    tri = cloth.elements[elem[idx, side[idx]]]  # (K, 3)
    sliding = speed[tri].mean(axis=1) >= WIPE_SPEED
    pressing = (force >= FLEX_WIPE_FORCE) & sliding
    if not pressing.any():
        return hit
    points = con.pos[:n][idx[pressing], :2]  # (P, 2)
    centres = data.geom_xpos[cells][:, :2]  # (C, 2)
    gap = np.linalg.norm(centres[:, None, :] - points[None, :, :], axis=2)  # (C, P)
    return np.asarray((gap <= FLEX_WIPE_REACH).any(axis=1))


def _normal_force(model: mj.MjModel, data: mj.MjData, i: int) -> float:
    force = np.zeros(6)
    mj.mj_contactForce(model, data, i, force)
    return float(force[0])
