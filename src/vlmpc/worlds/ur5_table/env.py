"""The simulated UR5 tabletop (paper Sec. V-C, Fig. 7) behind `Env`: four tasks, tool-space actions.

Our own MuJoCo world (scene in `scene`, tasks in `tasks`, solvers in `solvers`). The env owns
the physics (model, data), the task state beside it (`table_state.TableState`: tool target,
grasp, lamp, wiped cells) and the model's parts (`parts.Parts`); the helpers take what they need
and return what they make.

Control (10 Hz, `step.advance`): an action (dx, dy, dz, grip) ∈ [−1, 1]⁴ (`TOOL_SPACE`) moves the
tool target by 3 cm a unit within ``TOOL_LO``..``TOOL_HI``; damped least squares IK (the
gripper points straight down) gives the joint set-points; grip > 0 opens the jaws. Every link
collides; closing the jaws on an object holds it by friction alone; the towel wipes the water
cells it presses on while it slides; the lamp latches on once the gripper presses its switch.
A task succeeds once its goal has held, with its objects at rest, for 0.5 s of simulated time
(`success`). A non-finite physics state ends the episode (``info["unstable"] =
info["done"] = True``, the last finite state restored).

State (`get_state`, layout in `state`): MuJoCo's integration state and warm start, then
``EXTRA`` values (tool target, grip, held object, goal time, lamp, tablecloth, water patch,
wiped mask). Restoring it reproduces the world exactly. Seeded starts: `start`.

``Observation.privileged`` (for the oracle VLM) holds the scripted solver's waypoint, grip and
sub-goal, the interference objects, segmentation boxes and "success"; the keys are listed in
`view`. The oracle's table for the four tasks is `ORACLE_GUIDES` (from `solvers`).
"""

from __future__ import annotations

import os
import time
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco as mj
import numpy as np

from vlmpc.robots.tool_space import TOOL_SPACE
from vlmpc.types import Box, Observation, Task
from vlmpc.worlds.env import StepOutcome
from vlmpc.worlds.mujoco_env import MujocoEnv, Renderers
from vlmpc.worlds.ur5_table.arm_model import ArmModel, arm_seed, build_model, read_arm
from vlmpc.worlds.ur5_table.cloth import add_air_drag, cloth_centre
from vlmpc.worlds.ur5_table.kinematics import DlsIK
from vlmpc.worlds.ur5_table.mechanics import GRASPABLE
from vlmpc.worlds.ur5_table.parts import find_parts, show_lamp, show_wiped
from vlmpc.worlds.ur5_table.scene import OBJECTS, TABLECLOTHS, TOWEL_KINDS, build_mjcf
from vlmpc.worlds.ur5_table.solvers import ORACLE_GUIDES
from vlmpc.worlds.ur5_table.start import draw_start, place
from vlmpc.worlds.ur5_table.state import EXTRA as EXTRA
from vlmpc.worlds.ur5_table.state import pack_state, unpack_state
from vlmpc.worlds.ur5_table.step import (
    RAMP_SUBSTEPS,
    REACH_TOL,
    SUBSTEPS,
    TIMESTEP,
    TOOL_HI,
    TOOL_LO,
    advance,
)
from vlmpc.worlds.ur5_table.step import WIPE_EVERY as WIPE_EVERY
from vlmpc.worlds.ur5_table.success import (
    HELD_AT_GOAL,
    SETTLE_S,
    goal_holds,
    poses,
    settle,
    upright,
)
from vlmpc.worlds.ur5_table.success import banana_in_bowl as _banana_in_bowl
from vlmpc.worlds.ur5_table.table_state import TableState
from vlmpc.worlds.ur5_table.tasks import (
    BOTTLE_MAX_TILT_DEG,
    BULB_MIN_PIXELS,
    TASKS,
    check_tablecloth,
    check_task,
    default_instruction,
    instructions,
    tablecloth_for_trial,
    task_for_instruction,
)
from vlmpc.worlds.ur5_table.view import geoms_by_entity, privileged_info, segmentation_boxes

__all__ = [
    "EPISODE_STEPS",
    "ORACLE_GUIDES",
    "TASKS",
    "UR5TableEnv",
    "check_vlm_image_size",
    "instructions",
    "tablecloth_for_trial",
]

EPISODE_STEPS = 60


class UR5TableEnv(MujocoEnv):
    """The UR5 tabletop behind the `Env` protocol.

    Args:
        task: one of `TASKS`.
        image_size: side of the square observation, in [32, 512] (default 64, the planner's).
        tablecloth: a colour of `ur5_table.scene.TABLECLOTHS` ("grey", "green", "brown").
        instruction: a fixed instruction; None draws a paraphrase per seeded reset.
        boxes: attach segmentation boxes to each observation's privileged information.
        timestep, substeps: physics settings (a control step lasts timestep · substeps).
        shadows, offsamples: render settings (see `docs/results/ur5_table` for their cost).
        arm: an arm model file in place of the built-in UR5 (`ur5_table.arm_model`), or None.
        towel: "flex" (the world's towel: a deformable cloth, `ur5_table.cloth`) or
            "articulated" (rigid strips on hinges with a raised fold, the towel before
            2026-12-24); in the tasks with a towel only.
        vlm_image_size: side of a second frame of the same camera for the VLM, in
            (image_size, 640], its segmentation the boxes' source (boxes stay in observation
            pixels, now fractional); None: the VLM is shown the observation.
    """

    action_space = TOOL_SPACE
    _last_good: np.ndarray  # the last finite state (set by every placement, step and restore)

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
        arm: ArmModel | None = None,
        towel: str = "flex",
        vlm_image_size: int | None = None,
    ) -> None:
        self.task = check_task(task)
        if not 32 <= image_size <= 512:
            raise ValueError(f"image_size must be in [32, 512], got {image_size}")
        check_vlm_image_size(vlm_image_size, image_size)
        check_tablecloth(tablecloth)
        if instruction is not None and task_for_instruction(instruction) != task:
            raise ValueError(f"instruction {instruction!r} asks for another task than {task}")
        if not (0.0005 <= timestep <= 0.01 and 5 <= substeps <= 200):
            raise ValueError("timestep must be in [0.0005, 0.01] s and substeps in [5, 200]")
        if towel not in TOWEL_KINDS:
            raise ValueError(f"towel must be one of {TOWEL_KINDS}, got {towel!r}")
        super().__init__(image_size)
        self.vlm_image_size = vlm_image_size
        self.towel = towel
        self.objects = OBJECTS[task]
        self.substeps, self.ramp = substeps, max(1, round(substeps * RAMP_SUBSTEPS / SUBSTEPS))
        xml = build_mjcf(
            self.objects, TABLECLOTHS[tablecloth], timestep, towel, shadows, offsamples
        )
        self._xml = xml
        self.arm = arm
        if arm is None:
            self.model = mj.MjModel.from_xml_string(xml)
            self._ik = DlsIK(self.model)
        else:
            _, spec = read_arm(arm.path, arm.joints, arm.site)
            self.model = build_model(xml, arm, spec)
            seed = arm_seed(self.model, arm)
            self._ik = DlsIK(self.model, arm.world_joints, seed, limited=True)
        self.data = mj.MjData(self.model)
        m = self.model
        self._parts = find_parts(m, self.objects, self._ik.joints)
        if self._parts.contacts.cloth is not None:
            add_air_drag(m, self._parts.contacts.cloth)
        self._entities = geoms_by_entity(m, self.objects)
        if "lamp" in self.objects:  # the switch is the lamp task's sub-goal: a box of its own
            self._entities["switch"] = geoms_by_entity(m, ("switch",))["switch"]
        self._frames = Renderers(m)
        self.with_boxes = boxes
        self._fixed_text = instruction
        self.instruction = instruction or default_instruction(task)
        self.tablecloth = tablecloth
        self.rejected_starts: dict[str, int] = {"overlap": 0, "unreachable": 0}
        self._table = TableState()
        self.failed = False
        self._bulb_cache: tuple[int, bool] | None = None
        self._version = 0
        self.reset(seed=0)

    # -- task state (`table_state`) ---------------------------------------------------------
    @property
    def table(self) -> TableState:
        """The task state beside the physics (read it; only the env changes it)."""
        return self._table

    @property
    def tool_target(self) -> np.ndarray:
        """(3,) the commanded tcp position, world metres."""
        return self._table.tool_target

    @property
    def grip_open(self) -> bool:
        return self._table.grip_open

    @property
    def attached(self) -> int:
        """The held object's index in ``GRASPABLE``, −1 when none (`held` gives its name)."""
        return self._table.attached

    @property
    def lamp_on(self) -> bool:
        return self._table.lamp_on

    @property
    def wiped(self) -> np.ndarray:
        """(``N_CELLS``,) bool: the wiped water cells."""
        return self._table.wiped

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
        """The state vector (layout in `state`)."""
        water = "water" in self.objects
        return pack_state(self.model, self.data, self._table, self.tablecloth, water)

    def set_state(self, state: np.ndarray) -> None:
        """Restores a vector from `get_state`; a wrong shape raises a one-line ValueError."""
        state = np.asarray(state, dtype=np.float64)
        table, cloth = unpack_state(self.model, self.data, state, "water" in self.objects)
        self._table = table
        show_lamp(self.model, self._parts, table.lamp_on)
        self.set_tablecloth(cloth)
        show_wiped(self.model, self._parts, table.wiped)
        mj.mj_forward(self.model, self.data)
        self._version += 1
        if np.isfinite(state).all():
            self._last_good = state.copy()

    # -- kinematics --------------------------------------------------------------------------
    def ik(self, target: np.ndarray, seed: np.ndarray, iters: int = 40) -> tuple[np.ndarray, float]:
        """Joint angles (6,) putting the tcp at ``target`` (3,) pointing down, and the residual
        (m), from ``seed`` (6,) (`ur5_table.kinematics.DlsIK`)."""
        return self._ik.solve(np.asarray(target, dtype=np.float64), seed, iters)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """The tcp position (3,) at joint angles ``q`` (6,)."""
        return self._ik.fk(q)

    def reachable(self, point: np.ndarray) -> bool:
        """Whether the tool reaches ``point`` (3,) pointing down: inside the workspace box
        ``TOOL_LO``..``TOOL_HI`` and an IK residual under 2 mm."""
        if np.any(point < TOOL_LO) or np.any(point > TOOL_HI):
            return False
        return self.ik(np.asarray(point, dtype=np.float64), self._ik.seed, iters=80)[1] < REACH_TOL

    @property
    def arm_joints(self) -> tuple[str, ...]:
        """The arm's six joints in the model, base to flange ("j1".."j6", or an arm model's)."""
        return self._ik.joints

    def arm_start(self, state: np.ndarray) -> np.ndarray:
        """This env's state for a start ``state`` (S₀,) recorded with the built-in arm (a goal
        file's): the objects, jaws, time and task state as recorded, the arm re-posed at rest by
        the IK at the recorded tool target, tool down. Without an arm model: ``state`` itself."""
        if self.arm is None:
            return np.asarray(state, dtype=np.float64)
        built_in = mj.MjModel.from_xml_string(self._xml)
        data = mj.MjData(built_in)
        water = "water" in self.objects
        table, cloth = unpack_state(built_in, data, state, water)  # its shape checked there
        m, d = self.model, self.data
        mj.mj_resetData(m, d)
        d.time = data.time
        for j in range(built_in.njnt):  # every joint but the arm's has the same name here
            name = built_in.joint(j).name
            if mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, name) < 0:
                continue
            width = {0: (7, 6), 1: (4, 3)}.get(int(built_in.jnt_type[j]), (1, 1))
            qa, va = built_in.jnt_qposadr[j], built_in.jnt_dofadr[j]
            qb, vb = m.joint(name).qposadr[0], m.joint(name).dofadr[0]
            d.qpos[qb : qb + width[0]] = data.qpos[qa : qa + width[0]]
            d.qvel[vb : vb + width[1]] = data.qvel[va : va + width[1]]
        d.ctrl[6:8] = data.ctrl[6:8]
        if water:
            m.body("water").pos[:2] = built_in.body("water").pos[:2]
        q, _ = self._ik.solve(table.tool_target.copy(), self._ik.seed, 80)
        d.qpos[self._parts.arm_q] = q
        d.ctrl[:6] = q
        self._table = table
        show_lamp(m, self._parts, table.lamp_on)
        show_wiped(m, self._parts, table.wiped)
        self.set_tablecloth(cloth)
        mj.mj_forward(m, d)
        return self.get_state()

    # -- positions ---------------------------------------------------------------------------
    def positions(self) -> dict[str, np.ndarray]:
        """World positions (3,) in metres: objects, "switch", "bulb", "end_effector"."""
        d, m = self.data, self.model
        cloth = self._parts.contacts.cloth
        pos = {
            o: cloth_centre(d, cloth) if o == "towel" and cloth else d.xpos[m.body(o).id].copy()
            for o in self.objects
        }
        if "lamp" in self.objects:
            pos["switch"] = d.geom_xpos[m.geom("switch").id].copy()
            pos["bulb"] = d.geom_xpos[m.geom("bulb").id].copy()
        pos["end_effector"] = d.site_xpos[self._parts.tcp].copy()
        return pos

    def wiped_fraction(self) -> float:
        """Share of the water cells wiped, in [0, 1] (0 without water)."""
        return float(self._table.wiped.mean()) if self._parts.cells.size else 0.0

    def bottle_upright(self) -> bool:
        """Whether the bottle's axis is within ``BOTTLE_MAX_TILT_DEG`` of vertical."""
        if "bottle" not in self.objects:
            return True
        return upright(self.model, self.data, "bottle", BOTTLE_MAX_TILT_DEG)

    def banana_in_bowl(self) -> bool:
        """Banana centre inside the bowl (in the bowl's frame: near its axis, below the rim)."""
        if "banana" not in self.objects:
            return False
        return _banana_in_bowl(self.model, self.data)

    def _moving(self) -> tuple[str, ...]:
        """The bodies whose rest the task's goal asks for."""
        return tuple(o for o in self.objects if o != "water")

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
        """Whether the task's goal has held, its objects at rest, for ``SETTLE_S`` of simulated
        time (the lamp: and the lit bulb shows in the frame)."""
        if self.failed or self._table.settled < SETTLE_S - 1e-9:
            return False
        return self.task != "turn_on_lamp" or self.bulb_visible()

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
            start = draw_start(self.task, rng, self.reachable)
            self.rejected_starts["overlap"] += start.overlaps
            self.rejected_starts["unreachable"] += start.unreachable
            table = place(self.model, self.data, self._parts, self._ik, start)
            if table is not None:
                break
            self.rejected_starts["overlap"] += 1  # the arm would start inside an object
        self._table = table
        self._table.settled = -1.0  # rest is measured over a control step: none yet
        self._version += 1
        self._last_good = self.get_state()
        return self.observe()

    def step(self, action: np.ndarray) -> StepOutcome:
        """One control step (`step.advance`); a non-finite physics state ends the episode."""
        arr = self.action_space.validate(action)
        act, clipped = self.action_space.clip(arr)
        if self.failed:
            return self._failure(act, clipped)
        t0 = time.perf_counter()
        m, d = self.model, self.data
        before = poses(m, d, self._moving(), HELD_AT_GOAL.get(self.task, ()))
        motion = advance(m, d, self._parts, self._ik, self._table, act, self.substeps, self.ramp)
        if motion is None:  # back to the last finite state; the episode ends here
            self.set_state(self._last_good)
            self.failed = True
            return self._failure(act, clipped)
        dt = float(m.opt.timestep) * self.substeps
        holds = goal_holds(self.task, m, d, self._parts, self._table, before, dt)
        self._table.settled = settle(self._table.settled, holds, dt)
        self.steps += 1
        self._version += 1
        self._last_good = self.get_state()
        obs = self.observe_after(t0)
        info = {
            "clipped": clipped,
            "action": act,
            "target": motion.target.copy(),
            "ik_error": motion.ik_error,
            "unstable": False,
            "done": False,
            "timing": dict(self.last_step_timing),
        }
        return StepOutcome(observation=obs, success=self.is_success(), info=info)

    def _failure(self, act: np.ndarray, clipped: bool) -> StepOutcome:
        self.steps += 1
        info = {"clipped": clipped, "action": act, "unstable": True, "done": True}
        return StepOutcome(observation=self.observe(), success=False, info=info)

    # -- frames and privileged information (`ur5_table.view`) -----------------------------------
    def held(self) -> str | None:
        """The name of the held object, or None."""
        held = self._table.attached
        return GRASPABLE[held] if held >= 0 else None

    def _segmentation(self, size: tuple[int, int]) -> np.ndarray:
        return self._frames.geom_ids(self.data, "front", size[0], size[1])

    def render(self, size: int | None = None) -> np.ndarray:
        """An RGB frame of the front camera, uint8 (S, S, 3); S defaults to ``image_size``."""
        s = self.image_size if size is None else size
        if not 16 <= s <= 640:
            raise ValueError(f"frame size must be in [16, 640], got {s}")
        return self._frames.rgb(self.data, "front", s, s)

    def render_view(self, size: int = 256) -> np.ndarray:
        """A larger frame for videos, uint8 (size, size, 3)."""
        return self.render(size)

    def render_vlm(self) -> np.ndarray | None:
        """The VLM's frame, uint8 (V, V, 3), or None without ``vlm_image_size``."""
        return None if self.vlm_image_size is None else self.render(self.vlm_image_size)

    def boxes(self) -> dict[str, Box]:
        """Boxes (xyxy pixels of the observation) of the visible entities, from the
        segmentation of the frame the VLM is shown (fractional pixels when it is larger)."""
        side = self.vlm_image_size or self.image_size
        boxes = segmentation_boxes(self._segmentation((side, side)), self._entities)
        if side == self.image_size:
            return boxes
        k = self.image_size / side
        return {n: b.scale(k, k) for n, b in boxes.items()}

    def coverage(self, entity: str) -> np.ndarray:
        """(H, W) float32, 1 where ``entity`` (an object or "end_effector") is visible in the
        observation-size frame, else 0 (one segmentation sample a pixel)."""
        if entity not in self._entities:
            raise ValueError(f"entity must be one of {tuple(self._entities)}, got {entity!r}")
        ids = self._segmentation((self.image_size, self.image_size))
        return np.isin(ids, self._entities[entity]).astype(np.float32)

    def privileged(self) -> dict[str, Any]:
        """Simulator knowledge for the oracle VLM (keys in `ur5_table.view`)."""
        return privileged_info(self)

    def close(self) -> None:
        self._frames.close()


def check_vlm_image_size(vlm_image_size: int | None, image_size: int) -> None:
    """Refuses a VLM frame side outside (image_size, 640], naming ``--vlm-image-size``."""
    if vlm_image_size is not None and not image_size < vlm_image_size <= 640:
        raise ValueError(
            f"--vlm-image-size must be in ({image_size}, 640] (larger than the observation's "
            f"{image_size} px) or unset, got {vlm_image_size}"
        )
