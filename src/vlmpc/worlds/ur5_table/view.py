"""Frames and privileged information of the UR5 tabletop (`UR5TableEnv`).

``Observation.privileged`` (for the oracle VLM; metres in the world frame, boxes in pixels of
``obs.image``):

- "world" = "ur5_table", "task", "instruction", "tablecloth";
- "positions": (3,) arrays of the task's objects ("towel" = its fold, the flex towel's
  centroid; "water" = the patch centre), "switch" and "bulb" (lamp), "end_effector" (the tcp),
  "tool_target" (the commanded tcp) and the scripted solver's "subgoal_next";
- "subgoal_object" (the entity boxed as s_t), "subgoal_grip" (0 open, 1 closed),
  "subgoal_fixed" (the sub-goal entity is a place: bowl, water, switch), "subgoal_final" (the
  task's last stage, after the grasp: φ_D of the oracle weighs the goal image only then),
  "subgoal_label";
- "interference": ("bottle",) in wipe_water, else ();
- "attached" (the held object or None), "grip_open", "lamp_on", "wiped_fraction", "unstable";
- "boxes": segmentation boxes (visible pixels: an entity hidden entirely is missing) of
  "end_effector" (hand and fingers), each object, and the lamp's "switch" (the lamp's box spans
  lamp and switch; its centre is ≈ 5 cm from the switch);
- "success".
"""

from __future__ import annotations

from typing import Any, Protocol

import mujoco as mj
import numpy as np

from vlmpc.types import Box
from vlmpc.worlds.mujoco_env import flex_geom_id
from vlmpc.worlds.ur5_table.solvers import plan
from vlmpc.worlds.ur5_table.table_state import TableState

__all__ = ["TableView", "geoms_by_entity", "privileged_info", "segmentation_boxes"]


class TableView(Protocol):
    """What `privileged_info` asks of the env (`UR5TableEnv`'s public reads)."""

    task: str
    instruction: str
    tablecloth: str
    objects: tuple[str, ...]
    towel: str
    with_boxes: bool
    failed: bool

    @property
    def table(self) -> TableState: ...

    def positions(self) -> dict[str, np.ndarray]: ...

    def held(self) -> str | None: ...

    def wiped_fraction(self) -> float: ...

    def is_success(self) -> bool: ...

    def boxes(self) -> dict[str, Box]: ...


def geoms_by_entity(model: mj.MjModel, objects: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Geom ids per boxed entity: each object's body subtree (a flex: its pseudo geom id) and
    "end_effector" (the hand)."""
    parent = model.body_parentid

    def under(body: int, root: int) -> bool:
        while body > 0:
            if body == root:
                return True
            body = int(parent[body])
        return False

    out: dict[str, np.ndarray] = {}
    for name in (*objects, "end_effector"):
        flex = mj.mj_name2id(model, mj.mjtObj.mjOBJ_FLEX, name)
        if flex >= 0:  # the cloth: its pseudo geom id (`mujoco_env.Renderers.geom_ids`)
            out[name] = np.array([flex_geom_id(model, flex)])
            continue
        root = model.body("hand" if name == "end_effector" else name).id
        ids = [g for g in range(model.ngeom) if under(int(model.geom_bodyid[g]), root)]
        out[name] = np.array(ids, dtype=int)
    return out


def segmentation_boxes(ids: np.ndarray, entities: dict[str, np.ndarray]) -> dict[str, Box]:
    """Boxes of every entity with visible pixels in the (H, W) geom-id image ``ids``."""
    out: dict[str, Box] = {}
    for name, geoms in entities.items():
        rows, cols = np.nonzero(np.isin(ids, geoms))
        if rows.size:
            out[name] = Box(cols.min(), rows.min(), cols.max() + 1.0, rows.max() + 1.0)
    return out


def privileged_info(env: TableView) -> dict[str, Any]:
    """The privileged information of the env's current state (keys in the module docstring)."""
    positions = env.positions()
    table = env.table
    p = plan(env.task, env.positions(), table, env.towel)
    positions["tool_target"] = table.tool_target.copy()
    positions["subgoal_next"] = p.next.copy()
    priv: dict[str, Any] = {
        "world": "ur5_table",
        "task": env.task,
        "instruction": env.instruction,
        "tablecloth": env.tablecloth,
        "positions": positions,
        "subgoal_object": p.entity,
        "subgoal_grip": p.grip,
        "subgoal_fixed": p.fixed,
        "subgoal_final": p.final,
        "subgoal_label": p.label,
        "interference": ("bottle",) if "bottle" in env.objects else (),
        "attached": env.held(),
        "grip_open": table.grip_open,
        "lamp_on": table.lamp_on,
        "wiped_fraction": env.wiped_fraction(),
        "unstable": env.failed,
        "success": env.is_success(),
    }
    if env.with_boxes:
        priv["boxes"] = env.boxes()
    return priv
