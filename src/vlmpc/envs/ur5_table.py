"""The simulated UR5 tabletop (paper Sec. V-C, Fig. 7) behind `Env`: four tasks, tool-space actions.

Our own MuJoCo world (scene in `ur5_scene`, tasks in `ur5_tasks`, solvers in `ur5_solvers`).

Control (10 Hz): an action (dx, dy, dz, grip) ∈ [−1, 1]⁴ (`TOOL_SPACE`) moves the tool target by
(dx, dy, dz) · ``METRES_PER_UNIT`` (3 cm), clipped to the workspace ``TOOL_LO``..``TOOL_HI``;
damped least squares on the "tcp" site Jacobian (position and orientation: the gripper points
straight down with a fixed yaw) turns the target into six joint set-points, ramped over the
first ``RAMP_SUBSTEPS`` of ``SUBSTEPS`` physics steps of ``TIMESTEP``. A target the arm cannot
reach is replaced by the closest pose the IK finds. grip > 0 opens the jaws, ≤ 0 closes them.

Grasping: closing the jaws (an open → closed change) while a graspable object's grasp point
(banana: its centre, towel: its middle strip) lies between them welds it to the hand (a MuJoCo
weld equality, activated with the current relative pose); opening releases it. The towel's
outer strips swing on their hinges under the held middle strip. This stands in for friction
grasps of thin cloth, which rigid jaws cannot pinch off a flat table.

Wiping: every ``WIPE_EVERY`` physics steps, a water cell whose centre is within
``ur5_mechanics.WIPE_REACH`` of a towel strip (an oriented box) while the towel is held becomes
wiped: it is
hidden (alpha 0), so the tablecloth shows. The lamp latches on once its switch is pressed
8 mm deep; the bulb's material turns emissive and a spot light in the shade switches on.

State (`get_state`): MuJoCo's integration state and warm start, then ``EXTRA`` values: the
tool target (3), grip open (1), attached object (1: −1 none, else index in ``GRASPABLE``), its
pose in the hand (7), lamp on (1), tablecloth index (1), water patch centre (2, a static body),
wiped mask (``WATER_GRID``², zeros without water). Restoring it reproduces the world exactly.

A non-finite physics state (or MuJoCo's reset after a bad qpos, qvel or qacc) ends the episode:
that step and every later one return ``success=False`` with ``info["unstable"] =
info["done"] = True``, the world restored to its last finite state; ``reset`` clears it.

``Observation.privileged`` (for the oracle VLM) holds the scripted solver's waypoint, grip and
sub-goal, the interference objects, segmentation boxes and "success"; the keys are listed in
`ur5_view`. The oracle's table for the four tasks is `ORACLE_GUIDES` (from `ur5_solvers`).
"""

from __future__ import annotations

import os
import time
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco as mj
import numpy as np

from vlmpc.envs.base import StepOutcome
from vlmpc.envs.ur5_kinematics import Q_SEED, DlsIK
from vlmpc.envs.ur5_mechanics import GRASPABLE, find_grasp, set_welds, touched_cells
from vlmpc.envs.ur5_scene import (
    BOWL_INNER_RADIUS,
    BOWL_WALL_TOP,
    FINGER_OPEN,
    OBJECTS,
    TABLECLOTHS,
    WATER_GRID,
    build_mjcf,
)
from vlmpc.envs.ur5_solvers import ORACLE_GUIDES
from vlmpc.envs.ur5_tasks import (
    BOTTLE_MAX_TILT_DEG,
    BULB_MIN_PIXELS,
    LIFT_HEIGHT,
    SWITCH_PRESSED,
    TASKS,
    WIPE_FRACTION,
    check_tablecloth,
    check_task,
    default_instruction,
    instructions,
    needed_tool_points,
    sample_layout,
    tablecloth_for_trial,
    task_for_instruction,
)
from vlmpc.envs.ur5_view import Frames, geoms_by_entity, privileged_info, segmentation_boxes
from vlmpc.robots.tool_space import METRES_PER_UNIT, TOOL_SPACE
from vlmpc.types import Box, Observation, Privileged, Task

__all__ = [
    "EPISODE_STEPS",
    "ORACLE_GUIDES",
    "TASKS",
    "UR5TableEnv",
    "instructions",
    "tablecloth_for_trial",
]

TIMESTEP = 0.004
SUBSTEPS = 25  # 25 × 4 ms = 0.1 s: 10 Hz control
RAMP_SUBSTEPS = 15
EPISODE_STEPS = 60
WIPE_EVERY = 5
TOOL_LO = np.array([0.25, -0.40, 0.012])
TOOL_HI = np.array([0.85, 0.40, 0.40])
REACH_TOL = 0.002  # m: IK residual above which a pose counts as unreachable
N_CELLS = WATER_GRID * WATER_GRID
EXTRA = 3 + 1 + 1 + 7 + 1 + 1 + 2 + N_CELLS


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw / 2.0), 0.0, 0.0, np.sin(yaw / 2.0)])


class UR5TableEnv:
    """The UR5 tabletop behind the `Env` protocol.

    Args:
        task: one of `TASKS`.
        image_size: side of the square observation, in [32, 512] (default 64, the planner's).
        tablecloth: a colour of `ur5_scene.TABLECLOTHS` ("grey", "green", "brown").
        instruction: a fixed instruction; None draws a paraphrase per seeded reset.
        boxes: attach segmentation boxes to each observation's privileged information.
        timestep, substeps: physics settings (a control step lasts timestep · substeps).
        shadows, offsamples: render settings (see `docs/results/ur5_table` for their cost).
    """

    action_space = TOOL_SPACE

    def __init__(
        self,
        task: str = "put_banana",
        image_size: int = 64,
        tablecloth: str = "grey",
        instruction: str | None = None,
        boxes: bool = True,
        timestep: float = TIMESTEP,
        substeps: int = SUBSTEPS,
        shadows: bool = False,
        offsamples: int = 0,
    ) -> None:
        self.task = check_task(task)
        if not 32 <= image_size <= 512:
            raise ValueError(f"image_size must be in [32, 512], got {image_size}")
        check_tablecloth(tablecloth)
        if instruction is not None and task_for_instruction(instruction) != task:
            raise ValueError(f"instruction {instruction!r} asks for another task than {task}")
        if not (0.0005 <= timestep <= 0.01 and 5 <= substeps <= 200):
            raise ValueError("timestep must be in [0.0005, 0.01] s and substeps in [5, 200]")
        self.image_size = image_size
        self.objects = OBJECTS[task]
        self.substeps, self.ramp = substeps, max(1, round(substeps * RAMP_SUBSTEPS / SUBSTEPS))
        xml = build_mjcf(
            self.objects, TABLECLOTHS[tablecloth], timestep, "articulated", shadows, offsamples
        )
        self.model = mj.MjModel.from_xml_string(xml)
        self.data = mj.MjData(self.model)
        self._ik = DlsIK(self.model)
        m = self.model
        self._arm_q = self._ik.arm_q
        self._finger_q = np.array([m.joint(f"finger_{s}").qposadr[0] for s in ("left", "right")])
        self._tcp = m.site("tcp").id
        self._switch = int(m.joint("switch").qposadr[0]) if "lamp" in self.objects else -1
        self._free = {
            o: (int(m.joint(o).qposadr[0]), int(m.joint(o).dofadr[0]))
            for o in self.objects
            if o != "water"
        }
        self._entities = geoms_by_entity(m, self.objects)
        self._towel_geoms = np.array(
            [g for g in range(m.ngeom) if (m.geom(g).name or "").startswith("towel")], dtype=int
        )
        self._cells = np.array(
            [m.geom(f"water_{i}_{j}").id for i in range(WATER_GRID) for j in range(WATER_GRID)]
            if "water" in self.objects
            else [],
            dtype=int,
        )
        self._cell_rgba = m.geom_rgba[self._cells].copy() if self._cells.size else None
        self._state_spec = mj.mjtState.mjSTATE_INTEGRATION | mj.mjtState.mjSTATE_WARMSTART
        self._frames = Frames(m)
        self.render_enabled = True  # False: black frames (solvers, checks that need no pixels)
        self.with_boxes = boxes
        self._fixed_text = instruction
        self.instruction = instruction or default_instruction(task)
        self.tablecloth = tablecloth
        self.rejected_starts: dict[str, int] = {"overlap": 0, "unreachable": 0}
        self.steps = 0
        self.last_step_timing: dict[str, float] = {}
        self._clear_extras()
        self.failed = False
        self._bulb_cache: tuple[int, bool] | None = None
        self._version = 0
        self.reset(seed=0)

    # -- extras ------------------------------------------------------------------------------
    def _clear_extras(self) -> None:
        self.tool_target = np.array([0.45, 0.0, 0.20])
        self.grip_open = True
        self.attached = -1
        self.rel = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        self.lamp_on = False
        self.wiped = np.zeros(N_CELLS, dtype=bool)

    def current_task(self) -> Task:
        """The `Task` of the current episode (name, instruction text)."""
        return Task(name=self.task, instruction=self.instruction)

    def set_tablecloth(self, name: str) -> None:
        """Recolours the tablecloth (visual only); unknown names raise a one-line ValueError."""
        rgb = check_tablecloth(name)
        self.model.mat_rgba[self.model.material("tablecloth").id, :3] = rgb
        self.tablecloth = name
        self._version += 1

    # -- state -------------------------------------------------------------------------------
    def get_state(self) -> np.ndarray:
        size = mj.mj_stateSize(self.model, self._state_spec)
        phys = np.empty(size, dtype=np.float64)
        mj.mj_getState(self.model, self.data, phys, self._state_spec)
        water = self.model.body("water").pos[:2] if "water" in self.objects else np.zeros(2)
        extra = np.concatenate(
            [
                self.tool_target,
                [float(self.grip_open), float(self.attached)],
                self.rel,
                [float(self.lamp_on), float(tuple(TABLECLOTHS).index(self.tablecloth))],
                water,
                self.wiped.astype(np.float64),
            ]
        )
        return np.concatenate([phys, extra])

    def set_state(self, state: np.ndarray) -> None:
        size = mj.mj_stateSize(self.model, self._state_spec)
        state = np.asarray(state, dtype=np.float64)
        if state.shape != (size + EXTRA,):
            raise ValueError(
                f"state must have shape ({size + EXTRA},) as from get_state(), got {state.shape}"
            )
        mj.mj_setState(self.model, self.data, state[:size], self._state_spec)
        e = state[size:]
        self.tool_target = e[0:3].copy()
        self.grip_open, self.attached = bool(e[3] > 0.5), round(float(e[4]))
        self.rel = e[5:12].copy()
        if self.attached >= 0:  # eq_active came with the physics state; the weld pose did not
            eq = self.model.equality(f"hold_{GRASPABLE[self.attached]}").id
            self.model.eq_data[eq, 3:10] = self.rel
        self._set_lamp(bool(e[12] > 0.5))
        self.set_tablecloth(tuple(TABLECLOTHS)[round(float(e[13]))])
        if "water" in self.objects:
            self.model.body("water").pos[:2] = e[14:16]
        self._set_wiped(e[16:] > 0.5)
        mj.mj_forward(self.model, self.data)
        self._version += 1
        if np.isfinite(state).all():
            self._last_good = state.copy()

    def _set_lamp(self, on: bool) -> None:
        self.lamp_on = on
        if "lamp" in self.objects:
            m = self.model
            m.geom_matid[m.geom("bulb").id] = m.material("bulb_on" if on else "bulb_off").id
            m.light_active[m.light("lamp_light").id] = on

    def _set_wiped(self, mask: np.ndarray) -> None:
        self.wiped = np.asarray(mask, dtype=bool).copy()
        if self._cells.size and self._cell_rgba is not None:
            rgba = self._cell_rgba.copy()
            rgba[self.wiped, 3] = 0.0
            self.model.geom_rgba[self._cells] = rgba

    # -- kinematics --------------------------------------------------------------------------
    def ik(self, target: np.ndarray, seed: np.ndarray, iters: int = 40) -> tuple[np.ndarray, float]:
        """Joint angles (6,) putting the tcp at ``target`` (3,) pointing down, and the residual
        (m), from ``seed`` (6,) (`ur5_kinematics.DlsIK`)."""
        return self._ik.solve(np.asarray(target, dtype=np.float64), seed, iters)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """The tcp position (3,) at joint angles ``q`` (6,)."""
        return self._ik.fk(q)

    def reachable(self, point: np.ndarray) -> bool:
        """Whether the tool reaches ``point`` (3,) pointing down: inside the workspace box
        ``TOOL_LO``..``TOOL_HI`` and an IK residual under 2 mm."""
        if np.any(point < TOOL_LO) or np.any(point > TOOL_HI):
            return False
        return self.ik(np.asarray(point, dtype=np.float64), Q_SEED, iters=80)[1] < REACH_TOL

    # -- positions ---------------------------------------------------------------------------
    def positions(self) -> dict[str, np.ndarray]:
        """World positions (3,) in metres: objects, "switch", "bulb", "end_effector"."""
        d, m = self.data, self.model
        pos = {o: d.xpos[m.body(o).id].copy() for o in self.objects}
        if "lamp" in self.objects:
            pos["switch"] = d.geom_xpos[m.geom("switch").id].copy()
            pos["bulb"] = d.geom_xpos[m.geom("bulb").id].copy()
        pos["end_effector"] = d.site_xpos[self._tcp].copy()
        return pos

    def wiped_fraction(self) -> float:
        """Share of the water cells wiped, in [0, 1] (0 without water)."""
        return float(self.wiped.mean()) if self._cells.size else 0.0

    def bottle_upright(self) -> bool:
        """Whether the bottle's axis is within ``BOTTLE_MAX_TILT_DEG`` of vertical."""
        if "bottle" not in self.objects:
            return True
        z = self.data.xmat[self.model.body("bottle").id].reshape(3, 3)[2, 2]
        return bool(z >= np.cos(np.deg2rad(BOTTLE_MAX_TILT_DEG)))

    def banana_in_bowl(self) -> bool:
        """Banana centre inside the bowl (axis distance, below the rim) and not held."""
        if "banana" not in self.objects or self.attached == GRASPABLE.index("banana"):
            return False
        p = self.positions()
        dxy = float(np.linalg.norm(p["banana"][:2] - p["bowl"][:2]))
        dz = float(p["banana"][2] - p["bowl"][2])
        return dxy <= BOWL_INNER_RADIUS - 0.015 and 0.0 < dz < BOWL_WALL_TOP

    def bulb_visible(self) -> bool:
        """Whether at least ``BULB_MIN_PIXELS`` of the bulb show in the observation frame."""
        if "lamp" not in self.objects:
            return False
        if self._bulb_cache is not None and self._bulb_cache[0] == self._version:
            return self._bulb_cache[1]
        ids = self._segmentation((self.image_size, self.image_size))
        seen = int(np.count_nonzero(ids == self.model.geom("bulb").id)) >= BULB_MIN_PIXELS
        self._bulb_cache = (self._version, seen)
        return seen

    def is_success(self) -> bool:
        if self.failed:
            return False
        if self.task == "grasp_towel":
            held = self.attached == GRASPABLE.index("towel")
            return held and float(self.positions()["towel"][2]) >= LIFT_HEIGHT
        if self.task == "put_banana":
            return self.grip_open and self.banana_in_bowl()
        if self.task == "turn_on_lamp":
            return self.lamp_on and self.bulb_visible()
        return self.wiped_fraction() >= WIPE_FRACTION and self.bottle_upright()

    # -- episode -----------------------------------------------------------------------------
    def reset(self, seed: int | None = None, state: np.ndarray | None = None) -> Observation:
        """A seeded random start (objects, tool, wording), or a saved ``state``."""
        self.steps, self.failed = 0, False
        if state is not None:
            self.set_state(state)
            return self.observe()
        rng = np.random.default_rng(seed)
        self.instruction = self._fixed_text or instructions(self.task, rng)
        while True:
            poses, overlaps = sample_layout(self.task, rng)
            self.rejected_starts["overlap"] += overlaps
            tool = np.array([rng.uniform(0.40, 0.50), rng.uniform(-0.10, 0.10), 0.20])
            if "bottle" in poses and np.linalg.norm(tool[:2] - poses["bottle"][:2]) < 0.16:
                self.rejected_starts["overlap"] += 1  # the hand would start over the bottle
                continue
            if self._place(poses, tool):
                break
            self.rejected_starts["unreachable"] += 1
        return self.observe()

    def _place(self, poses: dict[str, np.ndarray], tool: np.ndarray) -> bool:
        """Puts the objects and the arm at a start; False if the arm cannot reach it."""
        if not all(self.reachable(p) for p in [tool, *needed_tool_points(poses)]):
            return False
        m, d = self.model, self.data
        mj.mj_resetData(m, d)
        self._clear_extras()
        self._set_lamp(False)
        self._set_wiped(np.zeros(N_CELLS, dtype=bool))
        for name, (x, y, yaw) in poses.items():
            if name == "water":
                m.body("water").pos[:2] = (x, y)
                continue
            qa, _ = self._free[name]
            d.qpos[qa : qa + 3] = (x, y, m.body(name).pos[2])
            d.qpos[qa + 3 : qa + 7] = _yaw_quat(float(yaw))
        q, _ = self.ik(tool, Q_SEED, iters=80)
        d.qpos[self._arm_q] = q
        d.ctrl[:6] = q
        d.qpos[self._finger_q] = FINGER_OPEN
        d.ctrl[6:8] = FINGER_OPEN
        self.tool_target = tool.copy()
        for _ in range(50):  # let the objects settle on the table (0.2 s)
            mj.mj_step(m, d)
        mj.mj_forward(m, d)
        self._version += 1
        self._last_good = self.get_state()
        return True

    def step(self, action: np.ndarray) -> StepOutcome:
        arr = self.action_space.validate(action)
        act, clipped = self.action_space.clip(arr)
        if self.failed:
            return self._failure(act, clipped)
        t0 = time.perf_counter()
        if not (np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all()):
            return self._fail(act, clipped)
        warn0 = self._instability_warnings()
        target = np.clip(self.tool_target + act[:3] * METRES_PER_UNIT, TOOL_LO, TOOL_HI)
        start = self.data.ctrl[:6].copy()
        goal, err = self.ik(target, start)
        if err > REACH_TOL:  # out of reach: aim at the closest pose the IK found
            target = self.fk(goal)
        self.tool_target = target
        want_open = bool(act[3] > 0)
        if self.grip_open and not want_open:
            self._try_grasp()
        elif want_open and not self.grip_open:
            self.attached = -1
            self._set_weld()
        self.grip_open = want_open
        self.data.ctrl[6:8] = self._finger_target()
        m, d = self.model, self.data
        for k in range(self.substeps):
            d.ctrl[:6] = start + min(1.0, (k + 1) / self.ramp) * (goal - start)
            mj.mj_step(m, d)
            if self._cells.size and (k + 1) % WIPE_EVERY == 0:
                mj.mj_kinematics(m, d)
                self._wipe()
            if self._switch >= 0 and not self.lamp_on and d.qpos[self._switch] <= SWITCH_PRESSED:
                self._set_lamp(True)
        bad = self._instability_warnings() > warn0
        if bad or not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            return self._fail(act, clipped)
        mj.mj_forward(m, d)
        self.steps += 1
        self._version += 1
        self._last_good = self.get_state()
        t1 = time.perf_counter()
        obs = self.observe()
        self.last_step_timing["physics"] = t1 - t0
        info = {
            "clipped": clipped,
            "action": act,
            "target": target.copy(),
            "ik_error": err,
            "unstable": False,
            "done": False,
            "timing": dict(self.last_step_timing),
        }
        return StepOutcome(observation=obs, success=self.is_success(), info=info)

    def _instability_warnings(self) -> int:
        """MuJoCo's count of bad qpos/qvel/qacc events (it resets the data on each of them)."""
        w = self.data.warning
        kinds = (
            mj.mjtWarning.mjWARN_BADQPOS,
            mj.mjtWarning.mjWARN_BADQVEL,
            mj.mjtWarning.mjWARN_BADQACC,
        )
        return sum(int(w[k].number) for k in kinds)

    def _fail(self, act: np.ndarray, clipped: bool) -> StepOutcome:
        """Restores the last finite state and ends the episode as a failure."""
        self.set_state(self._last_good)
        self.failed = True
        return self._failure(act, clipped)

    def _failure(self, act: np.ndarray, clipped: bool) -> StepOutcome:
        self.steps += 1
        info = {"clipped": clipped, "action": act, "unstable": True, "done": True}
        return StepOutcome(observation=self.observe(), success=False, info=info)

    def _finger_target(self) -> float:
        if self.grip_open:
            return FINGER_OPEN
        if self.attached >= 0:  # rest the jaws on the held object
            return 0.012 if GRASPABLE[self.attached] == "banana" else 0.0
        return 0.0

    def _try_grasp(self) -> None:
        found = find_grasp(self.model, self.data, self._tcp, tuple(self._free))
        if found is not None:
            self.attached, self.rel = found
            self._set_weld()

    def _set_weld(self) -> None:
        set_welds(self.model, self.data, tuple(self._free), self.attached, self.rel)

    def _wipe(self) -> None:
        """Marks the cells a held towel touches (geom poses must be current)."""
        if self.attached == GRASPABLE.index("towel"):
            hit = touched_cells(self.model, self.data, self._cells, self._towel_geoms)
            if np.any(hit & ~self.wiped):
                self._set_wiped(self.wiped | hit)

    # -- frames and privileged information (`ur5_view`) ---------------------------------------
    def held(self) -> str | None:
        """The name of the held object, or None."""
        return GRASPABLE[self.attached] if self.attached >= 0 else None

    def _segmentation(self, size: tuple[int, int]) -> np.ndarray:
        return self._frames.geom_ids(self.data, size[0])

    def render(self, size: int | None = None) -> np.ndarray:
        """An RGB frame of the front camera, uint8 (S, S, 3); S defaults to ``image_size``."""
        s = self.image_size if size is None else size
        if not 16 <= s <= 640:
            raise ValueError(f"frame size must be in [16, 640], got {s}")
        return self._frames.rgb(self.data, s)

    def render_view(self, size: int = 256) -> np.ndarray:
        """A larger frame for videos, uint8 (size, size, 3)."""
        return self.render(size)

    def boxes(self) -> dict[str, Box]:
        """Boxes (xyxy pixels of the observation) of the visible entities, from segmentation."""
        return segmentation_boxes(self._frames.geom_ids(self.data, self.image_size), self._entities)

    def coverage(self, entity: str) -> np.ndarray:
        """(H, W) float32, 1 where ``entity`` (an object or "end_effector") is visible in the
        observation-size frame, else 0 (one segmentation sample a pixel)."""
        if entity not in self._entities:
            raise ValueError(f"entity must be one of {tuple(self._entities)}, got {entity!r}")
        ids = self._frames.geom_ids(self.data, self.image_size)
        return np.isin(ids, self._entities[entity]).astype(np.float32)

    def privileged(self) -> dict[str, Any]:
        """Simulator knowledge for the oracle VLM (keys in `ur5_view`)."""
        return privileged_info(self)

    def observe(self) -> Observation:
        t0 = time.perf_counter()
        if self.render_enabled:
            image = self.render()
        else:
            image = np.zeros((self.image_size, self.image_size, 3), dtype=np.uint8)
        t1 = time.perf_counter()
        priv = self.privileged()
        t2 = time.perf_counter()
        self.last_step_timing.update(render=t1 - t0, privileged=t2 - t1)
        return Observation(
            image=image,
            state=self.get_state(),
            step=self.steps,
            privileged=Privileged.from_mapping(priv),
        )

    def close(self) -> None:
        self._frames.close()

    def __enter__(self) -> UR5TableEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
