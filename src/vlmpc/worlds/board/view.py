"""What the block board shows (`vlmpc.worlds.board.env`): frames, projections, boxes, oracle view.

`BoardView` is the half of `BoardEnv` that looks at the world without moving it: renders of the
"square" planning camera and Language Table's 180×320 "frame" camera, projections of world
points, boxes (geom vertices through the camera, or a segmentation render), per-pixel coverage,
and the privileged information of each observation (keys in the `vlmpc.worlds.board.env` docstring).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import mujoco as mj
import numpy as np

from vlmpc.types import Box
from vlmpc.worlds.board.scene import (
    BLOCK_HALF_HEIGHT,
    CAMERA_FOVY,
    EE_HEIGHT,
    EE_RADIUS,
    FRAME_SIZE,
)
from vlmpc.worlds.board.solvers import next_point
from vlmpc.worlds.board.tasks import NAME, BoardGoal, Subgoal
from vlmpc.worlds.mujoco_env import Renderers

APPROACH_CLEARANCE = 0.012  # "behind" point: this gap between effector and block outline


class BoardView:
    """Rendering, projection, boxes, coverage and privileged information of `BoardEnv`."""

    if TYPE_CHECKING:  # set and defined by BoardEnv
        task: str
        image_size: int
        blocks: tuple[str, ...]
        with_boxes: bool
        goal: BoardGoal
        instruction: str
        assignment: dict[str, str]
        model: mj.MjModel
        data: mj.MjData
        _radius: dict[str, float]
        _body_geoms: dict[str, list[int]]
        _renderers: Renderers
        _oracle_mode: str
        _oracle_block: str

        def positions(self) -> dict[str, np.ndarray]: ...
        def yaws(self) -> dict[str, float]: ...
        def subgoals(self) -> list[Subgoal]: ...
        def reward(self) -> float: ...
        def is_success(self) -> bool: ...

    # -- rendering ---------------------------------------------------------------------------
    def render(self, camera: str = "square", size: tuple[int, int] | None = None) -> np.ndarray:
        """An RGB frame, uint8 (H, W, 3): camera "square" (default size image_size²) or
        "frame" (default 180×320)."""
        if camera not in CAMERA_FOVY:
            raise ValueError(f"camera must be one of {tuple(CAMERA_FOVY)}, got {camera!r}")
        if size is None:
            size = (self.image_size, self.image_size) if camera == "square" else FRAME_SIZE
        return self._renderers.rgb(self.data, camera, *size)

    def frame(self) -> np.ndarray:
        """Language Table's 180×320 view, uint8 (180, 320, 3)."""
        return self.render("frame")

    def _geoms_by_body(self) -> dict[str, list[int]]:
        out: dict[str, list[int]] = {}
        for name in (*self.blocks, "end_effector"):
            bid = self.model.body(name).id
            out[name] = [g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] == bid]
        return out

    def _geom_points(self, g: int) -> np.ndarray:
        """(P, 3) world points whose hull is geom ``g``."""
        m = self.model
        if m.geom_type[g] == mj.mjtGeom.mjGEOM_MESH:
            mid = int(m.geom_dataid[g])
            adr, n = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
            local = m.mesh_vert[adr : adr + n].astype(np.float64)
        else:
            c, h = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            local = c + signs * h
            if m.geom_type[g] == mj.mjtGeom.mjGEOM_CYLINDER:  # a ring of rim points, not a box
                a = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
                r, hz = m.geom_size[g, 0], m.geom_size[g, 1]
                ring = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=1)
                up = np.array([0.0, 0.0, hz])
                local = np.concatenate([ring - up, ring + up])
        rot = self.data.geom_xmat[g].reshape(3, 3)
        return self.data.geom_xpos[g] + local @ rot.T

    def project(
        self, points: np.ndarray, camera: str = "square", size: tuple[int, int] | None = None
    ) -> np.ndarray:
        """World points (P, 3) -> pixel coordinates (P, 2) as (u right, v down) of ``camera``."""
        if size is None:
            size = (self.image_size, self.image_size) if camera == "square" else FRAME_SIZE
        h, w = size
        cid = self.model.camera(camera).id
        rot = self.data.cam_xmat[cid].reshape(3, 3)
        pc = (np.asarray(points, dtype=np.float64) - self.data.cam_xpos[cid]) @ rot
        f = 0.5 * h / np.tan(np.deg2rad(self.model.cam_fovy[cid]) / 2.0)
        depth = -pc[:, 2]
        return np.stack([0.5 * w + f * pc[:, 0] / depth, 0.5 * h - f * pc[:, 1] / depth], axis=1)

    def boxes(
        self,
        camera: str = "square",
        size: tuple[int, int] | None = None,
        source: str = "projection",
    ) -> dict[str, Box]:
        """Boxes (xyxy pixels of ``camera``'s frame) of every block and the effector.

        Args:
            camera: "square" or "frame".
            size: (H, W) of the frame; default that camera's observation size.
            source: "projection" (geom vertices through the camera: no render, ignores
                occlusion) or "segmentation" (a segmentation render: visible pixels only, an
                entity hidden entirely is missing).
        """
        if size is None:
            size = (self.image_size, self.image_size) if camera == "square" else FRAME_SIZE
        if source == "segmentation":
            return self._segmentation_boxes(camera, size)
        if source != "projection":
            raise ValueError(f"source must be 'projection' or 'segmentation', got {source!r}")
        h, w = size
        out: dict[str, Box] = {}
        for name, geoms in self._body_geoms.items():
            pts = np.concatenate([self._geom_points(g) for g in geoms])
            uv = self.project(pts, camera, size)
            box = Box(uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())
            if box.x2 <= 0 or box.y2 <= 0 or box.x1 >= w or box.y1 >= h:
                continue
            out[name] = box.clip(w, h)
        return out

    def _segmentation(self, camera: str, size: tuple[int, int]) -> np.ndarray:
        """(H, W) geom id of every pixel, -1 where no geom is seen."""
        return self._renderers.geom_ids(self.data, camera, *size)

    def coverage(self, entity: str, camera: str = "square") -> np.ndarray:
        """(H, W) float32, 1 where ``entity`` (a block or "end_effector") is visible in the
        camera's observation-size frame, else 0 (one segmentation sample a pixel)."""
        if entity not in self._body_geoms:
            raise ValueError(f"entity must be one of {tuple(self._body_geoms)}, got {entity!r}")
        size = (self.image_size, self.image_size) if camera == "square" else FRAME_SIZE
        ids = self._segmentation(camera, size)
        return np.isin(ids, self._body_geoms[entity]).astype(np.float32)

    def _segmentation_boxes(self, camera: str, size: tuple[int, int]) -> dict[str, Box]:
        ids = self._segmentation(camera, size)
        out: dict[str, Box] = {}
        for name, geoms in self._body_geoms.items():
            rows, cols = np.nonzero(np.isin(ids, geoms))
            if rows.size:
                out[name] = Box(cols.min(), rows.min(), cols.max() + 1.0, rows.max() + 1.0)
        return out

    # -- observation -------------------------------------------------------------------------
    def privileged(self) -> dict[str, Any]:
        """Simulator knowledge for the oracle VLM (see the module docstring of board.tasks and
        the keys below)."""
        positions = self.positions()
        subs = self.subgoals()
        anchors: dict[str, np.ndarray] = {}
        for s in subs:
            p = positions[s.block][:2]
            t = np.asarray(s.target)
            d = t - p
            n = float(np.linalg.norm(d))
            u = d / n if n > 1e-6 else np.array([1.0, 0.0])
            contact = self._radius[s.block] + EE_RADIUS
            anchors[f"target:{s.block}"] = np.array([t[0], t[1], BLOCK_HALF_HEIGHT])
            anchors[f"behind:{s.block}"] = np.array(
                [*(p - u * (contact + APPROACH_CLEARANCE)), EE_HEIGHT]
            )
            anchors[f"push_end:{s.block}"] = np.array([*(t - u * contact), EE_HEIGHT])
        pending = [s for s in subs if not s.done]
        current = pending[0] if pending else (subs[-1] if subs else None)
        if current is not None:
            b = current.block
            anchors["subgoal_block"] = positions[b].copy()
            anchors["subgoal_target"] = anchors[f"target:{b}"].copy()
            anchors["subgoal_behind"] = anchors[f"behind:{b}"].copy()
            anchors["subgoal_push_end"] = anchors[f"push_end:{b}"].copy()
            ee = positions["end_effector"][:2]
            point, self._oracle_mode = next_point(
                ee,
                positions[b][:2],
                np.asarray(current.target),
                self._radius[b] + EE_RADIUS,
                self._oracle_mode if b == self._oracle_block else "approach",
            )
            self._oracle_block = b
            anchors["subgoal_next"] = np.array([point[0], point[1], EE_HEIGHT])
        priv: dict[str, Any] = {
            "world": NAME,
            "task": self.task,
            "instruction": self.instruction,
            "goal": self.goal,
            "positions": {**positions, **anchors},
            "yaw": self.yaws(),
            "subgoals": subs,
            "subgoal_block": None if current is None else current.block,
            # what φ_C should avoid: every block but the one being pushed
            "interference": tuple(b for b in self.blocks if current is None or b != current.block),
            "assignment": dict(self.assignment),
            "reward": self.reward(),
            "success": self.is_success(),
        }
        if self.with_boxes:
            boxes = self.boxes()
            if current is not None and current.block in boxes:
                boxes["subgoal_block"] = boxes[current.block]
            if current is not None:
                t = np.asarray(current.target)
                corners = np.array(
                    [[t[0] + dx, t[1] + dy, 0.0] for dx in (-0.03, 0.03) for dy in (-0.03, 0.03)]
                )
                uv = self.project(corners)
                box = Box(uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())
                boxes["subgoal_target"] = box.clip(self.image_size, self.image_size)
            priv["boxes"] = boxes
        return priv
