"""RoboDesk under the VP² protocol (REFERENCE.md §1).

`PatchedRoboDesk` subclasses upstream ``robodesk.RoboDesk`` and fixes its three bugs without
touching the installed package:

1. ``_get_obs()['qpos_objects']`` returned ``qvel[9:]``; we return ``qpos[9:]``.
2. ``reset()`` stored the objects' start positions as live views of ``xpos``, so "the other
   objects did not move" was always true; we store copies.
3. ``render()`` used ``Image.ANTIALIAS`` (removed in Pillow 10); we use LANCZOS.

`RoboDeskEnv` wraps it behind the `Env` protocol: seeded starts from our own generator, the VP²
camera and crop, configurable render quality, full state save/restore, per-task success tests
and segmentation boxes of the named scene entities for the privileged oracle.

Guide anchors (privileged, for the oracle VLM): the env runs the task's `ScriptedSolver`
(noise 0) alongside, advanced once per new env step on the observed positions, and publishes its
current waypoint: ``positions["subgoal_next"]`` (fingertip target, world metres),
"subgoal_grip" (0 open / 1 closed), "subgoal_wrist" (the waypoint's wrist action),
"subgoal_object" (the entity whose box is the sub-goal: the button, or the entity in the final
push or pull; before it, "subgoal_next", the waypoint's own box that `observe` adds to "boxes"),
"subgoal_fixed" (True for a waypoint: a place, which the tracker must not follow),
"interference" (entities to avoid) and "success". The oracle follows them without knowing any
RoboDesk geometry. The guide's waypoint tolerances are widened to `GUIDE_REACH_M`: sign actions
move the fingertip in ≈ 8 cm steps, so a sign-driven effector stops up to half a step per axis
from a target and would never meet the solver's 0.5–2 cm tolerances (the guide stalled at the
first waypoint).
"""

from __future__ import annotations

import contextlib
import io
import os
import time
from dataclasses import dataclass, replace
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco as mj
import numpy as np
from PIL import Image

from vlmpc.envs.base import StepOutcome
from vlmpc.envs.robodesk_solvers import ScriptedSolver, Waypoint
from vlmpc.envs.robodesk_world import ACTION_SPACE, NAME, TASKS
from vlmpc.types import Box, Observation

# VP² camera (REFERENCE.md §1): crop box given for a 120-px render.
CAMERA = {"distance": 1.8, "azimuth": 90.0, "elevation": -60.0, "lookat": (0.0, 0.535, 1.1)}
CROP_120 = (16.75, 25.0, 105.0, 88.75)

# Entities with boxes and positions: name -> (kind, MuJoCo name). Boxes come from the
# segmentation of every geom of the body (or the single geom named).
ENTITIES: dict[str, tuple[str, str]] = {
    "end_effector": ("bodies", "panda0_leftfinger,panda0_rightfinger,panda0_link7"),
    "red_button": ("bodies", "red_button"),
    "green_button": ("bodies", "green_button"),
    "blue_button": ("bodies", "blue_button"),
    "slide_handle": ("geom", "desk_slide_handle"),
    "drawer_handle": ("geom", "drawer_handle"),
    "upright_block": ("bodies", "upright_block"),
    "flat_block": ("bodies", "flat_block"),
    "ball": ("bodies", "ball"),
}


_MOVABLE = ("upright_block", "flat_block", "ball")


def _subgoal_object(task: str) -> str:
    """The entity whose box is the sub-goal s_t of ``task``."""
    if task.startswith("push_"):
        return f"{task.removeprefix('push_')}_button"
    if task == "open_drawer":
        return "drawer_handle"
    if task == "open_slide":
        return "slide_handle"
    return task.removesuffix("_off_table")


# The sub-goal s_t of φ_C is the entity the hand is to touch or move (a button; a block, the
# slide or the drawer handle in the final push or pull), and on the way there, the solver's
# waypoint: a place beside the entity. Boxing the block during the approach drew the end
# effector onto it, against φ_s's detour to its left side; a place past the desk's edge during
# the push rewarded lifting the hand over the block, which moves faster than pushing it
# (measured with the simulator predictor, flat block, instance 0).
WAYPOINT_ENTITY = "subgoal_next"
WAYPOINT_BOX = 0.125  # side of the waypoint's box, a fraction of the image side (8 px at 64)


def _subgoal_is_place(task: str, phase: int, phases: int) -> bool:
    """Whether waypoint ``phase`` of ``phases`` is a place to reach rather than the entity."""
    return not task.startswith("push_") and phase < phases - 1


# Distance (m) at which the guide counts a waypoint as reached: ≈ the residual of a sign
# controller with ±4 cm dead zones (measured: 0.02 stalls the pushes, 0.07 skips block drops).
GUIDE_REACH_M = 0.05


class _GuideSolver(ScriptedSolver):
    """The scripted solver with every waypoint tolerance at least `GUIDE_REACH_M`."""

    def waypoints(self, pos: dict[str, np.ndarray]) -> list[Waypoint]:
        return [replace(w, tol=max(w.tol, GUIDE_REACH_M)) for w in super().waypoints(pos)]


class _Guide:
    """The scripted solver's current waypoint of one task, advanced once per env step."""

    def __init__(self, task: str) -> None:
        self.solver = _GuideSolver(task)
        self.object = _subgoal_object(task)
        self.interference = tuple(o for o in _MOVABLE if o != self.object)
        self.step = -1
        self.anchors: dict[str, Any] = {}
        self.place = False

    def reset(self) -> None:
        self.solver.reset()
        self.step = -1

    def update(self, step: int, positions: dict[str, np.ndarray]) -> dict[str, Any]:
        """Privileged guide keys for the observation at ``step`` (repeated calls are cached)."""
        if step != self.step:
            self.step = step
            action = self.solver.act(Observation(image=_BLANK, privileged={"positions": positions}))
            points = self.solver.waypoints(positions)
            wp = points[self.solver.phase]
            self.anchors = {
                "subgoal_next": np.asarray(wp.target, dtype=np.float64).copy(),
                "subgoal_grip": 1 if action[4] < 0 else 0,
                "subgoal_wrist": float(wp.wrist),
            }
            self.place = _subgoal_is_place(self.solver.task, self.solver.phase, len(points))
        return {
            **self.anchors,
            "subgoal_object": WAYPOINT_ENTITY if self.place else self.object,
            "subgoal_fixed": self.place,
            "interference": self.interference,
        }


@dataclass(frozen=True)
class RenderQuality:
    """MuJoCo visual settings that set the cost of a frame (see `vlmpc bench env`).

    Attributes:
        shadowsize: shadow map side in texels (RoboDesk: 4096).
        offsamples: MSAA samples of the offscreen buffer (RoboDesk: 4).
        reflection: planar reflections on.
    """

    shadowsize: int = 1024
    offsamples: int = 4
    reflection: bool = False


QUALITY_PRESETS: dict[str, RenderQuality] = {
    "robodesk": RenderQuality(shadowsize=4096, offsamples=4, reflection=True),
    "fast": RenderQuality(shadowsize=1024, offsamples=4, reflection=False),
    "draft": RenderQuality(shadowsize=512, offsamples=0, reflection=False),
}


def _import_robodesk() -> Any:
    # dm_control's IK logs a warning whenever a target is out of reach; that is routine here.
    from absl import logging as absl_logging

    absl_logging.set_verbosity(absl_logging.ERROR)
    try:
        # gym 0.26 (RoboDesk's base class only) prints an "unmaintained" notice on import.
        with contextlib.redirect_stderr(io.StringIO()):
            import gym  # noqa: F401
        import robodesk
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ImportError("RoboDesk is not installed: pip install 'vlmpc[robodesk]'") from err
    return robodesk


def make_patched_robodesk(**kwargs: Any) -> Any:
    """Upstream RoboDesk with its three bugs fixed by subclassing (see module docstring)."""
    robodesk = _import_robodesk()

    class PatchedRoboDesk(robodesk.RoboDesk):  # type: ignore[name-defined]
        def _get_obs(self) -> dict[str, np.ndarray]:
            obs = super()._get_obs()
            obs["qpos_objects"] = self.physics.data.qpos[self.num_joints :].copy()  # fix 1
            obs["end_effector"] = obs["end_effector"].copy()
            return obs

        def reset(self) -> dict[str, np.ndarray]:
            obs = super().reset()
            for name in ("ball", "upright_block", "flat_block"):  # fix 2
                self.original_pos[name] = self.physics.named.data.xpos[name].copy()
            return obs

        external_renderer: Any = None  # set by RoboDeskEnv: a persistent, configured camera

        def render(self, mode: str = "rgb_array", resize: bool = True) -> np.ndarray:
            if self.external_renderer is not None:
                return self.external_renderer()
            from dm_control import mujoco as dm_mujoco

            camera = dm_mujoco.Camera(physics=self.physics, height=120, width=120, camera_id=-1)
            camera._render_camera.distance = CAMERA["distance"]
            camera._render_camera.azimuth = CAMERA["azimuth"]
            camera._render_camera.elevation = CAMERA["elevation"]
            camera._render_camera.lookat[:] = CAMERA["lookat"]
            image = camera.render(depth=False, segmentation=False)
            camera._scene.free()
            if resize:
                pil = Image.fromarray(image).crop(box=CROP_120)
                image = np.asarray(
                    pil.resize(
                        (self.image_size, self.image_size), resample=Image.Resampling.LANCZOS
                    )  # fix 3
                )
            return image

    return PatchedRoboDesk(**kwargs)


def _success_tests(strict_off_table: bool) -> dict[str, Any]:
    """Per-task success tests on a PatchedRoboDesk (RoboDesk's 'success' reward, VP² rules)."""

    def light(color: str) -> Any:
        return lambda d: bool(d.physics.named.data.qpos[f"{color}_light"][0] < -0.00453)

    def off_table(block: str) -> Any:
        others = [b for b in ("flat_block", "upright_block", "ball") if b != block]

        def test(d: Any) -> bool:
            fell = bool(d.physics.named.data.qpos[block][2] < 0.6)
            # VP²'s upstream bug made the "others did not move" clause vacuous; strict mode
            # applies it with the start positions fixed (bug 2).
            return fell and (not strict_off_table or all(d._did_not_move(o) for o in others))

        return test

    return {
        "push_red": light("red"),
        "push_green": light("green"),
        "push_blue": light("blue"),
        "open_slide": lambda d: bool(d.physics.named.data.qpos["slide_joint"][0] > 0.55),
        "open_drawer": lambda d: bool(d.physics.named.data.qpos["drawer_joint"][0] < -0.2),
        "upright_block_off_table": off_table("upright_block"),
        "flat_block_off_table": off_table("flat_block"),
    }


class RoboDeskEnv:
    """RoboDesk under the VP² protocol, behind the `Env` protocol.

    Args:
        task: one of `TASKS`.
        image_size: side of the square observation (VP²: 64).
        quality: a `RenderQuality` or the name of a preset in `QUALITY_PRESETS`.
        boxes: attach segmentation boxes of `ENTITIES` to each observation (≈ 20–40 ms a frame).
        box_resolution: side of the segmentation render used for boxes (≥ 120 px).
        strict_off_table: also require the other objects to stay put in *_off_table tasks
            (upstream's intent; VP² ignores it).
        table_rgb: optional RGB in [0, 1] for the desk material (appearance robustness).
        light_scale: multiplies the diffuse strength of every light.
    """

    action_space = ACTION_SPACE

    world_name = NAME  # its registered world (`vlmpc.worlds`)

    def __init__(
        self,
        task: str = "open_drawer",
        image_size: int = 64,
        quality: RenderQuality | str = "fast",
        boxes: bool = False,
        box_resolution: int = 160,
        strict_off_table: bool = False,
        table_rgb: tuple[float, float, float] | None = None,
        light_scale: float = 1.0,
    ) -> None:
        if task not in TASKS:
            raise ValueError(f"unknown RoboDesk task {task!r}; choose one of {', '.join(TASKS)}")
        if not 16 <= image_size <= 1024:
            raise ValueError(f"image_size must be in [16, 1024], got {image_size}")
        if box_resolution < 120:
            raise ValueError(f"box_resolution must be >= 120, got {box_resolution}")
        if isinstance(quality, str):
            if quality not in QUALITY_PRESETS:
                raise ValueError(
                    f"unknown quality {quality!r}; choose one of {list(QUALITY_PRESETS)}"
                )
            quality = QUALITY_PRESETS[quality]
        self.task = task
        self.image_size = image_size
        self.quality = quality
        self.with_boxes = boxes
        self.box_resolution = box_resolution
        self._desk = make_patched_robodesk(
            task=task, reward="success", action_repeat=50, episode_length=0, image_size=image_size
        )
        self._success = _success_tests(strict_off_table)[task]
        self._apply_appearance(table_rgb, light_scale)
        self._render_px = max(120, image_size)
        self._camera: Any = None
        self._seg_camera: Any = None
        self._entity_of_geom = self._map_entities()
        self._desk.external_renderer = self._render_frame
        self.last_step_timing: dict[str, float] = {}
        # False skips rendering (black frames): for solvers and checks that need no pixels.
        self.render_enabled = True
        self._guide = _Guide(task)
        # A copy that is only ever set_state()'d (the simulator predictor's) is never reset:
        # without these, upstream's step raised KeyError once a block left the desk.
        self._remember_start()

    # -- appearance and cameras ------------------------------------------------------------
    @property
    def physics(self) -> Any:
        return self._desk.physics

    def _apply_appearance(self, table_rgb: tuple[float, float, float] | None, light: float) -> None:
        model = self.physics.model
        model.vis.quality.shadowsize = self.quality.shadowsize
        model.vis.quality.offsamples = self.quality.offsamples
        if table_rgb is not None:
            if len(table_rgb) != 3 or not all(0.0 <= c <= 1.0 for c in table_rgb):
                raise ValueError(f"table_rgb must be 3 values in [0, 1], got {table_rgb}")
            desk = model.name2id("desk", "body")
            for g in range(model.ngeom):
                if model.geom_bodyid[g] == desk:
                    model.geom_matid[g] = -1
                    model.geom_rgba[g, :3] = table_rgb
        if not 0.0 <= light <= 3.0:
            raise ValueError(f"light_scale must be in [0, 3], got {light}")
        model.light_diffuse[:] *= light

    def _make_camera(self, size: int) -> Any:
        from dm_control import mujoco as dm_mujoco

        camera = dm_mujoco.Camera(physics=self.physics, height=size, width=size, camera_id=-1)
        camera._render_camera.distance = CAMERA["distance"]
        camera._render_camera.azimuth = CAMERA["azimuth"]
        camera._render_camera.elevation = CAMERA["elevation"]
        camera._render_camera.lookat[:] = CAMERA["lookat"]
        camera._scene.flags[mj.mjtRndFlag.mjRND_REFLECTION] = int(self.quality.reflection)
        return camera

    def _crop(self, px: int) -> tuple[float, float, float, float]:
        s = px / 120.0
        return (CROP_120[0] * s, CROP_120[1] * s, CROP_120[2] * s, CROP_120[3] * s)

    def _render_frame(self) -> np.ndarray:
        if self._camera is None:
            self._camera = self._make_camera(self._render_px)
        image = self._camera.render(depth=False, segmentation=False)
        pil = Image.fromarray(image).crop(self._crop(self._render_px))
        return np.asarray(pil.resize((self.image_size, self.image_size), Image.Resampling.LANCZOS))

    def _map_entities(self) -> dict[int, str]:
        model = self.physics.model
        owner: dict[int, str] = {}
        for entity, (kind, names) in ENTITIES.items():
            if kind == "geom":
                owner[model.name2id(names, "geom")] = entity
                continue
            bodies = {model.name2id(n, "body") for n in names.split(",")}
            for g in range(model.ngeom):
                if int(model.geom_bodyid[g]) in bodies:
                    owner[g] = entity
        return owner

    def _entity_masks(self) -> dict[str, np.ndarray]:
        """Each entity's visible pixels (bool, box_resolution²) in a segmentation render."""
        if self._seg_camera is None:
            self._seg_camera = self._make_camera(self.box_resolution)
        seg = self._seg_camera.render(segmentation=True)
        ids = np.where(seg[..., 1] == int(mj.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        return {
            entity: np.isin(ids, [g for g, e in self._entity_of_geom.items() if e == entity])
            for entity in ENTITIES
        }

    def coverage(self, entity: str) -> np.ndarray:
        """(H, W) float32 in [0, 1]: the fraction of each observation pixel that ``entity``'s
        visible geoms cover (the segmentation render cropped and area-resampled like a frame)."""
        if entity not in ENTITIES:
            raise ValueError(f"entity must be one of {tuple(ENTITIES)}, got {entity!r}")
        mask = Image.fromarray(self._entity_masks()[entity].astype(np.float32), mode="F")
        mask = mask.crop(self._crop(self.box_resolution))
        size = (self.image_size, self.image_size)
        return np.asarray(mask.resize(size, Image.Resampling.BOX), dtype=np.float32).clip(0, 1)

    def boxes(self) -> dict[str, Box]:
        """Boxes of the visible `ENTITIES` in pixels of the observation image."""
        x0, y0, x1, y1 = self._crop(self.box_resolution)
        sx, sy = self.image_size / (x1 - x0), self.image_size / (y1 - y0)
        out: dict[str, Box] = {}
        for entity, mask in self._entity_masks().items():
            if not mask.any():
                continue
            rows, cols = np.nonzero(mask)
            box = Box(
                (cols.min() - x0) * sx,
                (rows.min() - y0) * sy,
                (cols.max() + 1 - x0) * sx,
                (rows.max() + 1 - y0) * sy,
            )
            if box.x2 <= 0 or box.y2 <= 0 or box.x1 >= self.image_size or box.y1 >= self.image_size:
                continue
            out[entity] = box.clip(self.image_size, self.image_size)
        return out

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixels (K, 2) as (x, y) in the observation image of world points (K, 3) in metres.

        The VP² camera's pinhole matrix, then the crop and resize of `_render_frame`; points
        behind the camera come out as NaN.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self._seg_camera is None:
            self._seg_camera = self._make_camera(self.box_resolution)
        uvw = np.hstack([pts, np.ones((len(pts), 1))]) @ self._seg_camera.matrix.T
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = uvw[:, :2] / uvw[:, 2:3]
        uv[uvw[:, 2] >= 0] = np.nan  # dm_control's matrix gives w < 0 in front of the camera
        x0, y0, x1, y1 = self._crop(self.box_resolution)
        scale = np.array([self.image_size / (x1 - x0), self.image_size / (y1 - y0)])
        return (uv - np.array([x0, y0])) * scale

    def waypoint_box(self, point: np.ndarray) -> Box | None:
        """A square of side `WAYPOINT_BOX` × image size around ``point`` (world metres).

        A point beyond the image is moved onto its border, so that the box still says in which
        direction the place lies (the push targets of the off-table tasks lie past the desk's
        edge, outside the view); None if the point is behind the camera.
        """
        uv = self.project(np.asarray(point).reshape(1, 3))[0]
        if not np.isfinite(uv).all():
            return None
        half = 0.5 * WAYPOINT_BOX * self.image_size
        cx, cy = np.clip(uv, half, self.image_size - half)
        return Box(cx - half, cy - half, cx + half, cy + half)

    # -- state ---------------------------------------------------------------------------
    def positions(self) -> dict[str, np.ndarray]:
        """World positions (metres) of the entities; the end effector is its IK site.

        Also "hand_base" (the wrist link's origin) and "finger_left"/"finger_right" (the finger
        pads): the scripted solvers read the hand's tilt and the gripper's roll from them.
        """
        named = self.physics.named.data
        pos = {
            name: named.xpos[name].copy()
            for name in (
                "red_button",
                "green_button",
                "blue_button",
                "upright_block",
                "flat_block",
                "ball",
            )
        }
        pos["end_effector"] = named.site_xpos["end_effector"].copy()
        pos["slide_handle"] = named.site_xpos["slide_handle"].copy()
        pos["drawer_handle"] = named.geom_xpos["drawer_handle"].copy()
        # The hand's pose as points: its base (the fingertip lies along base -> end_effector)
        # and the two finger pads (their difference is the gripper's wide, finger-opening axis).
        pos["hand_base"] = named.xpos["panda0_link7"].copy()
        for side, sign in (("left", 1.0), ("right", -1.0)):
            body = f"panda0_{side}finger"
            pad = named.xmat[body].reshape(3, 3) @ np.array([0.0, sign * 0.014, 0.045])
            pos[f"finger_{side}"] = named.xpos[body] + pad
        return pos

    def joints(self) -> dict[str, float]:
        q = self.physics.named.data.qpos
        names = ("drawer_joint", "slide_joint", "red_light", "green_light", "blue_light")
        return {n: float(q[n][0]) for n in names}

    def vp2_state(self) -> np.ndarray:
        """The 76-D VP² state: qpos_robot 9, qvel_robot 9, qpos_objects 29, qvel_objects 26,
        end effector 3."""
        d = self.physics.data
        ee = self.physics.named.data.site_xpos["end_effector"]
        return np.concatenate([d.qpos[:9], d.qvel[:9], d.qpos[9:], d.qvel[9:], ee]).astype(
            np.float64
        )

    def get_state(self) -> np.ndarray:
        m, d = self.physics.model.ptr, self.physics.data.ptr
        spec = mj.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mj.mj_stateSize(m, spec), dtype=np.float64)
        mj.mj_getState(m, d, state, spec)
        return state

    def set_state(self, state: np.ndarray) -> None:
        m, d = self.physics.model.ptr, self.physics.data.ptr
        spec = mj.mjtState.mjSTATE_INTEGRATION
        state = np.asarray(state, dtype=np.float64)
        if state.shape != (mj.mj_stateSize(m, spec),):
            raise ValueError(
                f"state must have shape ({mj.mj_stateSize(m, spec)},) as from get_state(), "
                f"got {state.shape}"
            )
        mj.mj_setState(m, d, state, spec)
        self.physics.forward()
        self._desk.physics_copy.data.qpos[:] = self.physics.data.qpos[:]

    # -- episode -------------------------------------------------------------------------
    def reset(self, seed: int | None = None, state: np.ndarray | None = None) -> Observation:
        """Seeded random start (RoboDesk's distribution, our generator), or a saved state."""
        desk, physics = self._desk, self.physics
        desk.success, desk.num_steps = False, 0
        physics.reset()
        if state is not None:
            self.set_state(state)
        else:
            rng = np.random.default_rng(seed)
            q = physics.named.data.qpos
            q["drawer_joint"] -= 0.10 * rng.random()
            q["slide_joint"] += 0.20 * rng.random()
            q["flat_block"][0] += 0.3 * rng.random()
            q["flat_block"][1] += 0.07 * rng.random()
            q["ball"][0] += 0.48 * rng.random()
            q["ball"][1] += 0.08 * rng.random()
            q["upright_block"][0] += 0.3 * rng.random() + 0.05
            q["upright_block"][1] += 0.05 * rng.random()
            ctrl = physics.model.actuator_ctrlrange[:9]
            robot = np.array([-0.30, -0.4, 0.28, -2.5, 0.13, 1.87, 0.91, 0.01, 0.01])
            physics.data.qpos[:9] = robot + 0.15 * rng.uniform(ctrl[:, 0], ctrl[:, 1])
            physics.data.qvel[:9] = 0.0
            physics.forward()
            desk.physics_copy.data.qpos[:] = physics.data.qpos[:]
        self._remember_start()
        desk.drawer_opened = False
        self._guide.reset()
        return self.observe()

    def _remember_start(self) -> None:
        """Upstream's start positions of the movable objects (its off-table rewards read them)."""
        for name in _MOVABLE:
            self._desk.original_pos[name] = self.physics.named.data.xpos[name].copy()

    def observe(self) -> Observation:
        t0 = time.perf_counter()
        if self.render_enabled:
            image = self._render_frame()
        else:
            image = np.zeros((self.image_size, self.image_size, 3), dtype=np.uint8)
        t1 = time.perf_counter()
        step = self._desk.num_steps // 50
        positions = self.positions()
        guide = self._guide.update(step, positions)
        privileged: dict[str, Any] = {
            "world": NAME,
            "task": self.task,
            "positions": {**positions, "subgoal_next": guide.pop("subgoal_next").copy()},
            "joints": self.joints(),
            "gripper": float(np.clip(self.physics.data.qpos[7] / 0.04, 0.0, 1.0)),
            "success": self.is_success(),
            **guide,
        }
        if self.with_boxes and self.render_enabled:
            privileged["boxes"] = self.boxes()
            place = self.waypoint_box(privileged["positions"]["subgoal_next"])
            if place is not None:
                privileged["boxes"][WAYPOINT_ENTITY] = place
        t2 = time.perf_counter()
        self.last_step_timing.update(render=t1 - t0, boxes=t2 - t1)
        return Observation(
            image=image,
            state=self.vp2_state(),
            step=step,
            privileged=privileged,
        )

    def step(self, action: np.ndarray) -> StepOutcome:
        arr = self.action_space.validate(action)
        clipped_action, clipped = self.action_space.clip(arr)
        self._desk.external_renderer = _skip_render
        t0 = time.perf_counter()
        try:
            self._desk.step(clipped_action)
        finally:
            self._desk.external_renderer = self._render_frame
        t1 = time.perf_counter()
        obs = self.observe()
        self.last_step_timing["physics_ik"] = t1 - t0
        info = {"clipped": clipped, "action": clipped_action, "timing": dict(self.last_step_timing)}
        return StepOutcome(observation=obs, success=self.is_success(), info=info)

    def is_success(self) -> bool:
        return self._success(self._desk)

    def close(self) -> None:
        for cam in (self._camera, self._seg_camera):
            if cam is not None:
                cam._scene.free()
        self._camera = self._seg_camera = None

    def __enter__(self) -> RoboDeskEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_BLANK = np.zeros((1, 1, 3), dtype=np.uint8)


def _skip_render() -> np.ndarray:
    """Upstream step() renders inside _get_obs; we render once, after it, with our camera."""
    return _BLANK
