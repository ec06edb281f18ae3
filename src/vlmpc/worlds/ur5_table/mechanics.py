"""What the UR5 tabletop reads off MuJoCo's contacts: what the jaws hold, what the towel wipes.

Nothing here changes the physics: grasps are friction between the finger pads and the object
(`scene`), so an object is "held" exactly while both pads press on it, and it drops when it
slips out. The wiped water cells and the lamp's latch are task state read from the contacts.

- Held: the graspable object (``GRASPABLE``) that both finger pads touch with a normal force of
  at least ``HOLD_FORCE`` each; the flex towel: both pads press on it along the jaws' closing
  axis with at least ``CLOTH_HOLD_FORCE`` while the jaws are commanded closed (a pinch, not
  open pads pushed into a cloth below them).
- Wipe: a water cell is wiped when a towel geom lies over its centre while that geom touches the
  tablecloth with a normal force of at least ``WIPE_FORCE`` and slides at ``WIPE_SPEED`` or more:
  the cloth pressed on the table and moving (the flex towel: `ur5_table.cloth`).
- Press: a gripper geom touches the lamp's switch with at least ``PRESS_FORCE``.

Contacts and their forces must be current (after `mj_forward` or `mj_step`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco as mj
import numpy as np

from vlmpc.worlds.mujoco_env import flex_geom_id
from vlmpc.worlds.ur5_table.cloth import WIPE_SPEED, Cloth, cloth_parts, cloth_pressed_cells

__all__ = [
    "CLOTH_HOLD_FORCE",
    "GRASPABLE",
    "HOLD_FORCE",
    "PRESS_FORCE",
    "WIPE_FORCE",
    "WIPE_SPEED",
    "ContactParts",
    "contact_parts",
    "gripper_touches",
    "held_object",
    "pressed_cells",
    "robot_touches_object",
    "switch_pushed",
    "touches_table",
]

GRASPABLE = ("banana", "towel")
HOLD_FORCE = 1.0  # N a pad
# N a pad on the flex towel, along the closing axis: the jaws close to their stop through a
# pinched cloth, so the pads press on its folds with 0.4-7 N while it hangs from them
# (measured), not with the grip force
CLOTH_HOLD_FORCE = 0.1
WIPE_FORCE = 0.03  # N: a third of one towel strip's weight
PRESS_FORCE = 1.0  # N


@dataclass(frozen=True)
class ContactParts:
    """Geom ids the contact queries need.

    Attributes:
        pads: (2,) the finger pads (left, right).
        gripper: ids of every hand and finger geom.
        robot: ids of every geom of the arm, the hand and the fingers.
        objects: graspable name -> ids of its geoms (present objects only).
        table: the tablecloth geom.
        towel: ids of the towel's geoms (empty without a towel).
        switch: the lamp's switch geom, −1 without a lamp.
        cloth: the towel's flex (`ur5_table.cloth`), None for the rigid towel or none.
    """

    pads: np.ndarray
    gripper: np.ndarray
    robot: np.ndarray
    objects: dict[str, np.ndarray]
    table: int
    towel: np.ndarray
    switch: int
    cloth: Cloth | None = None


def _subtree(model: mj.MjModel, root: int) -> np.ndarray:
    """Ids of the geoms of body ``root`` and every body under it."""
    out = []
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        while b > 0 and b != root:
            b = int(model.body_parentid[b])
        if b == root:
            out.append(g)
    return np.array(out, dtype=int)


def _object_geoms(model: mj.MjModel, name: str) -> np.ndarray:
    """Geom ids of object ``name``: its body subtree, or a flex's pseudo geom id."""
    fid = mj.mj_name2id(model, mj.mjtObj.mjOBJ_FLEX, name)
    if fid >= 0:
        return np.array([flex_geom_id(model, fid)])
    return _subtree(model, model.body(name).id)


def contact_parts(model: mj.MjModel, objects: tuple[str, ...]) -> ContactParts:
    """The `ContactParts` of a model built for ``objects`` (`scene.build_mjcf`)."""
    m = model
    present = {o: _object_geoms(m, o) for o in GRASPABLE if o in objects}
    return ContactParts(
        pads=np.array([m.geom("finger_left").id, m.geom("finger_right").id]),
        gripper=_subtree(m, m.body("hand").id),
        robot=_subtree(m, m.body("base").id),
        objects=present,
        table=m.geom("tablecloth").id,
        towel=present.get("towel", np.zeros(0, dtype=int)),
        switch=m.geom("switch").id if "lamp" in objects else -1,
        cloth=cloth_parts(m) if "towel" in objects else None,
    )


def _contact_geoms(model: mj.MjModel, data: mj.MjData) -> np.ndarray:
    """(ncon, 2) the geom ids of each contact's sides, a flex side's its pseudo geom id."""
    n = data.ncon
    con = data.contact
    return np.where(con.geom[:n] >= 0, con.geom[:n], flex_geom_id(model, con.flex[:n]))


def _contacts(model: mj.MjModel, data: mj.MjData) -> list[tuple[int, int, float]]:
    """(geom1, geom2, normal force N) of every active contact; a flex side (the cloth) has its
    pseudo geom id (`vlmpc.worlds.mujoco_env.flex_geom_id`)."""
    n = data.ncon
    if n == 0:
        return []
    con = data.contact
    geom = _contact_geoms(model, data)
    out = []
    force = np.zeros(6)
    for i in np.flatnonzero(con.efc_address[:n] >= 0):
        mj.mj_contactForce(model, data, int(i), force)
        out.append((int(geom[i, 0]), int(geom[i, 1]), float(force[0])))
    return out


def _force_between(contacts: list[tuple[int, int, float]], a: np.ndarray, b: np.ndarray) -> float:
    """Total normal force (N) of the contacts between geoms ``a`` and geoms ``b``."""
    total = 0.0
    for g1, g2, f in contacts:
        if (g1 in a and g2 in b) or (g2 in a and g1 in b):
            total += f
    return total


def held_object(
    model: mj.MjModel, data: mj.MjData, parts: ContactParts, jaws_open: bool = False
) -> int:
    """Index in ``GRASPABLE`` of the object both pads press on, −1 when none (``jaws_open``:
    the jaws are commanded open, so a cloth they touch is not pinched)."""
    contacts = _contacts(model, data)
    for i, name in enumerate(GRASPABLE):
        geoms = parts.objects.get(name)
        if geoms is None:
            continue
        if name == "towel" and parts.cloth is not None:
            squeeze = min(_squeeze(model, data, p, int(geoms[0])) for p in parts.pads)
            if not jaws_open and squeeze >= CLOTH_HOLD_FORCE:
                return i
            continue
        forces = [_force_between(contacts, np.array([p]), geoms) for p in parts.pads]
        if min(forces) >= HOLD_FORCE:
            return i
    return -1


def _squeeze(model: mj.MjModel, data: mj.MjData, pad: int, target: int) -> float:
    """Normal force (N) of ``pad`` on geom ``target`` (a pseudo geom id: the cloth) along the
    jaws' closing axis: pressing on it from the side, not resting on it from above."""
    if data.ncon == 0:
        return 0.0
    con = data.contact
    geom = _contact_geoms(model, data)
    jaw = data.geom_xmat[pad].reshape(3, 3)[:, 1]  # the pad's y: the closing axis
    total, force = 0.0, np.zeros(6)
    pair = ((geom[:, 0] == pad) & (geom[:, 1] == target)) | (
        (geom[:, 0] == target) & (geom[:, 1] == pad)
    )
    for i in np.flatnonzero(pair):
        if con.efc_address[i] < 0:
            continue
        mj.mj_contactForce(model, data, int(i), force)
        total += float(force[0]) * abs(float(con.frame[i, :3] @ jaw))
    return total


def gripper_touches(model: mj.MjModel, data: mj.MjData, parts: ContactParts, name: str) -> bool:
    """Whether any hand or finger geom touches the graspable object ``name``."""
    geoms = parts.objects.get(name)
    if geoms is None:
        return False
    return _force_between(_contacts(model, data), parts.gripper, geoms) > 0.0


def touches_table(model: mj.MjModel, data: mj.MjData, geoms: np.ndarray) -> bool:
    """Whether any of ``geoms`` touches the tablecloth (any contact, any force)."""
    table = model.geom("tablecloth").id
    return any(
        (g1 == table and g2 in geoms) or (g2 == table and g1 in geoms)
        for g1, g2, _ in _contacts(model, data)
    )


def robot_touches_object(model: mj.MjModel, data: mj.MjData, parts: ContactParts) -> bool:
    """Whether any geom of the robot touches anything but the tablecloth."""
    for i in range(data.ncon):
        c = data.contact[i]
        g1, g2 = int(c.geom1), int(c.geom2)
        if parts.table in (g1, g2):
            continue
        if g1 in parts.robot or g2 in parts.robot:
            return True
    return False


def switch_pushed(model: mj.MjModel, data: mj.MjData, parts: ContactParts) -> bool:
    """Whether a gripper geom presses on the lamp's switch with ``PRESS_FORCE`` or more."""
    if parts.switch < 0:
        return False
    force = _force_between(_contacts(model, data), parts.gripper, np.array([parts.switch]))
    return force >= PRESS_FORCE


def pressed_cells(
    model: mj.MjModel, data: mj.MjData, parts: ContactParts, cells: np.ndarray
) -> np.ndarray:
    """(C,) bool: water cells (geom ids (C,)) under a towel geom pressed on the table and sliding.

    A towel geom counts when its contacts with the tablecloth carry at least ``WIPE_FORCE`` and
    its centre moves at ``WIPE_SPEED`` or more along the table; the cells whose centres lie
    inside its footprint (its box seen from above) are the ones it wipes.
    """
    if parts.cloth is not None:
        return cloth_pressed_cells(model, data, parts.cloth, parts.table, cells)
    hit = np.zeros(len(cells), dtype=bool)
    if not parts.towel.size or not cells.size:
        return hit
    contacts = _contacts(model, data)
    table = np.array([parts.table])
    centres = data.geom_xpos[cells]  # (C, 3)
    vel = np.zeros(6)
    for g in parts.towel:
        if _force_between(contacts, np.array([g]), table) < WIPE_FORCE:
            continue
        mj.mj_objectVelocity(model, data, mj.mjtObj.mjOBJ_GEOM, int(g), vel, 0)
        if float(np.linalg.norm(vel[3:5])) < WIPE_SPEED:
            continue
        rot = data.geom_xmat[g].reshape(3, 3)
        local = (centres - data.geom_xpos[g]) @ rot  # (C, 3) in the geom's frame
        half = model.geom_size[g]
        hit |= (np.abs(local[:, 0]) <= half[0]) & (np.abs(local[:, 1]) <= half[1])
    return hit
