"""The language-instructed block board (Language-Table geometry, REFERENCE.md §4) behind `Env`.

Our own MuJoCo world (scene in `board.scene`, tasks in `board.tasks`): a 2-D end effector at a
fixed height pushes 4 or 8 coloured blocks of 4 shapes on the board.

Control (10 Hz): an action (dx, dy) ∈ [−0.1, 0.1] m moves the servo target of the end effector:
``target ← clip(target + action)`` to the board shrunk by the effector's radius. Each step is
``SUBSTEPS`` = 50 physics steps of ``TIMESTEP`` = 2 ms; the servo set-point slides linearly from
the old to the new target over the first 30 substeps and holds for the last 20, so an unblocked
effector ends the step within ≈ 2 mm of its target. The target lives in ``data.ctrl``, so it is
part of the saved state.

Resets (Language Table's rules, our generator): blocks uniform on the board shrunk by 0.08 m,
uniform yaw, the bounding circles of any two blocks ≥ 0.0175 m apart; the effector uniform on the
same region, clear of every block; resampled while the task's success test already holds. The
``separate`` task starts with its pair adjacent. A seed fixes the start, the goal and the wording.

Frames: the observation is the square planning view (``image_size``², default 96: our blocks are
≈ 4 cm, ≈ 6 px across at 96 and only ≈ 4 px at 64), rendered by its own square camera that shows
the full board width with table above and below — nothing is cropped or squashed. `frame()`
renders Language Table's 180×320 view. Boxes (privileged, for the oracle) are the projections of
every geom's vertices through the camera, so they cost no render and ignore occlusion (only the
effector can cover a block, from above). Frames, projections, boxes and the privileged
information are `board.view.BoardView`, the half of `BoardEnv` that only looks.

``Observation.privileged`` (for the oracle VLM; metres in the world frame, boxes in pixels of
``obs.image``):

- "world": "board"; "task": the task kind; "instruction": the text; "goal": the `BoardGoal`;
- "positions": (3,) arrays for every block, "end_effector" (z = ``EE_HEIGHT``), and per pending
  or done sub-goal block B: "target:B" (where B's centre should go), "behind:B" (effector point
  behind B on the line from the target), "push_end:B" (effector point when B is at its target);
  for the current sub-goal: "subgoal_block", "subgoal_target", "subgoal_behind",
  "subgoal_push_end", and "subgoal_next" (the scripted pusher's next effector point: heading
  there with sign-only steps solves the tasks);
- "boxes": every block, "end_effector", "subgoal_block" (alias of the current block's box) and
  "subgoal_target" (a 6 cm square around the target point);
- "subgoals": list of `board.tasks.Subgoal`; "subgoal_block": its block name or None;
- "assignment": block -> area (all_to_areas, else {}); "yaw": block -> rad; "reward": in
  [0, 100]; "success": bool.

"subgoal_next" keeps a push/approach hysteresis across observations (reset with the episode).
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco as mj
import numpy as np

from vlmpc.types import Observation, Task
from vlmpc.worlds.board.scene import (
    BLOCK_HALF_HEIGHT,
    BOARD_X,
    BOARD_Y,
    EE_HEIGHT,
    EE_RADIUS,
    Appearance,
    block_radius,
    build_mjcf,
)
from vlmpc.worlds.board.tasks import (
    ACTION_SPACE,
    BLOCKS_4,
    BLOCKS_8,
    NAME,
    SEPARATE_START_GAP,
    TASK_KINDS,
    TEMPLATES,
    BoardGoal,
    Subgoal,
    assign_areas,
    is_success,
    parse_instruction,
    render_instruction,
    reward,
    sample_goal,
    subgoals,
)
from vlmpc.worlds.board.view import APPROACH_CLEARANCE as APPROACH_CLEARANCE
from vlmpc.worlds.board.view import BoardView
from vlmpc.worlds.env import StepOutcome
from vlmpc.worlds.mujoco_env import MujocoEnv, Renderers

__all__ = ["ACTION_SPACE", "SUBSTEPS", "TIMESTEP", "BoardEnv"]

TIMESTEP = 0.002
SUBSTEPS = 50  # 50 × 2 ms = 0.1 s: 10 Hz control
RAMP_SUBSTEPS = 30
SPAWN_SHRINK = 0.08
SPAWN_GAP = 0.0175
EE_LIMITS = np.array(
    [
        [BOARD_X[0] + EE_RADIUS, BOARD_X[1] - EE_RADIUS],
        [BOARD_Y[0] + EE_RADIUS, BOARD_Y[1] - EE_RADIUS],
    ]
)


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw / 2.0), 0.0, 0.0, np.sin(yaw / 2.0)])


class BoardEnv(BoardView, MujocoEnv):
    """The block board behind the `Env` protocol.

    Args:
        task: a task kind of `board.tasks.TASK_KINDS`; each seeded reset samples a goal of it.
        instruction: a fixed instruction (parsed by `parse_instruction`; its kind must be
            ``task``); None samples one per reset.
        image_size: side of the square observation, in [32, 512].
        blocks: 8 (all of REFERENCE §4's blocks), 4 (Language Table's 4-block set) or a tuple
            of block names.
        appearance: board colour, light, shadows.
        boxes: attach projected boxes to each observation's privileged information.
    """

    action_space = ACTION_SPACE

    world_name = NAME  # its registered world (`vlmpc.worlds`)

    def __init__(
        self,
        task: str = "block_to_area",
        instruction: str | None = None,
        image_size: int = 96,
        blocks: int | tuple[str, ...] = 8,
        appearance: Appearance | None = None,
        boxes: bool = True,
    ) -> None:
        if task not in TASK_KINDS:
            raise ValueError(f"unknown board task {task!r}; choose one of {', '.join(TASK_KINDS)}")
        if not 32 <= image_size <= 512:
            raise ValueError(f"image_size must be in [32, 512], got {image_size}")
        if isinstance(blocks, int):
            if blocks not in (4, 8):
                raise ValueError(f"blocks must be 4, 8 or a tuple of block names, got {blocks}")
            names = BLOCKS_8 if blocks == 8 else BLOCKS_4
        else:
            names = tuple(blocks)
            bad = [b for b in names if b not in BLOCKS_8]
            if bad or len(set(names)) != len(names) or len(names) < 2:
                raise ValueError(f"blocks must be >= 2 distinct names of {BLOCKS_8}, got {blocks}")
        super().__init__(image_size)
        self.task = task
        self.blocks: tuple[str, ...] = names
        self.appearance = appearance or Appearance()
        self.with_boxes = boxes
        self._fixed_goal: BoardGoal | None = None
        self._fixed_text = instruction
        if instruction is not None:
            goal = parse_instruction(instruction)
            if goal.kind != task:
                raise ValueError(f"instruction {instruction!r} is a {goal.kind} task, not {task}")
            missing = [b for b in (goal.block, goal.other) if b and b not in names]
            if missing:
                raise ValueError(f"instruction {instruction!r} names {missing}, not on the board")
            self._fixed_goal = goal
        self.model = mj.MjModel.from_xml_string(build_mjcf(names, self.appearance, TIMESTEP))
        self.data = mj.MjData(self.model)
        self._qadr = {b: int(self.model.joint(b).qposadr[0]) for b in names}
        self._radius = {b: block_radius(b.split("_", 1)[1]) for b in names}
        self._body_geoms = self._geoms_by_body()
        self._renderers = Renderers(self.model)
        self.goal: BoardGoal = self._fixed_goal or sample_goal(
            task, names, np.random.default_rng(0)
        )
        self.instruction = instruction or render_instruction(self.goal)
        self.assignment: dict[str, str] = {}
        # hysteresis of the scripted pusher behind privileged["positions"]["subgoal_next"]
        self._oracle_mode, self._oracle_block = "approach", ""

    # -- task ------------------------------------------------------------------------------
    def current_task(self) -> Task:
        """The `Task` of the current episode (name = task kind, instruction text)."""
        return Task(name=self.task, instruction=self.instruction)

    def set_goal(self, goal: BoardGoal | str, assignment: dict[str, str] | None = None) -> None:
        """Replaces the goal (a `BoardGoal` or an instruction) without touching the state."""
        g = parse_instruction(goal) if isinstance(goal, str) else goal
        if g.kind != self.task:
            raise ValueError(f"goal {g} is a {g.kind} task, not {self.task}")
        self.goal = g
        self.instruction = goal if isinstance(goal, str) else render_instruction(g)
        if g.kind == "all_to_areas":
            self.assignment = assignment or assign_areas(self.positions(), self.blocks)

    # -- state -----------------------------------------------------------------------------
    def positions(self) -> dict[str, np.ndarray]:
        """World positions (3,) in metres of every block and of "end_effector"."""
        pos = {b: self.data.qpos[a : a + 3].copy() for b, a in self._qadr.items()}
        pos["end_effector"] = np.array([self.data.qpos[0], self.data.qpos[1], EE_HEIGHT])
        return pos

    def yaws(self) -> dict[str, float]:
        out = {}
        for b, a in self._qadr.items():
            w, x, y, z = self.data.qpos[a + 3 : a + 7]
            out[b] = float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
        return out

    def place(
        self,
        blocks: Mapping[str, Sequence[float]] | None = None,
        effector: tuple[float, float] | None = None,
    ) -> None:
        """Plants blocks at (x, y) or (x, y, yaw) and/or the effector (and its target) at (x, y),
        at rest; unnamed blocks stay. No overlap check."""
        for name, pose in (blocks or {}).items():
            if name not in self._qadr:
                raise KeyError(f"unknown block {name!r}; blocks are {self.blocks}")
            if len(pose) not in (2, 3):
                raise ValueError(f"pose of {name} must be (x, y) or (x, y, yaw), got {pose}")
            a = self._qadr[name]
            self.data.qpos[a : a + 3] = (pose[0], pose[1], BLOCK_HALF_HEIGHT)
            if len(pose) == 3:
                self.data.qpos[a + 3 : a + 7] = _yaw_quat(pose[2])
        if effector is not None:
            xy = np.clip(np.asarray(effector, dtype=np.float64), EE_LIMITS[:, 0], EE_LIMITS[:, 1])
            self.data.qpos[0:2] = xy
            self.data.ctrl[:] = xy
        self.data.qvel[:] = 0.0
        mj.mj_forward(self.model, self.data)

    def get_state(self) -> np.ndarray:
        spec = mj.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mj.mj_stateSize(self.model, spec), dtype=np.float64)
        mj.mj_getState(self.model, self.data, state, spec)
        return state

    def set_state(self, state: np.ndarray) -> None:
        spec = mj.mjtState.mjSTATE_INTEGRATION
        size = mj.mj_stateSize(self.model, spec)
        state = np.asarray(state, dtype=np.float64)
        if state.shape != (size,):
            raise ValueError(
                f"state must have shape ({size},) as from get_state(), got {state.shape}"
            )
        mj.mj_setState(self.model, self.data, state, spec)
        mj.mj_forward(self.model, self.data)

    # -- episode ---------------------------------------------------------------------------
    def reset(self, seed: int | None = None, state: np.ndarray | None = None) -> Observation:
        """A seeded random start with a sampled goal (or the fixed one), or a saved ``state``
        (goal and assignment are kept)."""
        self.steps = 0
        self._oracle_mode, self._oracle_block = "approach", ""
        mj.mj_resetData(self.model, self.data)
        if state is not None:
            self.set_state(state)
            return self.observe()
        rng = np.random.default_rng(seed)
        goal = self._fixed_goal or sample_goal(self.task, self.blocks, rng)
        variant = int(rng.integers(len(TEMPLATES[goal.kind])))
        for _ in range(100):
            self._place(rng, goal)
            if not is_success(goal, self.positions(), self.blocks):
                break
        else:  # pragma: no cover - practically unreachable
            raise RuntimeError(f"no start found where {goal} does not already hold")
        self.goal = goal
        self.instruction = self._fixed_text or render_instruction(goal, variant)
        self.assignment = (
            assign_areas(self.positions(), self.blocks) if goal.kind == "all_to_areas" else {}
        )
        return self.observe()

    def _spawn_xy(self, rng: np.random.Generator) -> np.ndarray:
        lo = np.array([BOARD_X[0], BOARD_Y[0]]) + SPAWN_SHRINK
        hi = np.array([BOARD_X[1], BOARD_Y[1]]) - SPAWN_SHRINK
        return rng.uniform(lo, hi)

    def _place(self, rng: np.random.Generator, goal: BoardGoal) -> None:
        placed: dict[str, np.ndarray] = {}
        order = list(self.blocks)
        if goal.kind == "separate":  # the pair first, adjacent
            assert goal.block is not None and goal.other is not None
            order = [goal.other, goal.block] + [
                b for b in order if b not in (goal.block, goal.other)
            ]
        for b in order:
            for _ in range(10_000):
                if goal.kind == "separate" and b == goal.block and goal.other in placed:
                    gap = rng.uniform(SPAWN_GAP, SEPARATE_START_GAP)
                    angle = rng.uniform(0.0, 2.0 * np.pi)
                    d = self._radius[b] + self._radius[goal.other] + gap
                    xy = placed[goal.other] + d * np.array([np.cos(angle), np.sin(angle)])
                    lo = np.array([BOARD_X[0], BOARD_Y[0]]) + SPAWN_SHRINK
                    hi = np.array([BOARD_X[1], BOARD_Y[1]]) - SPAWN_SHRINK
                    if np.any(xy < lo) or np.any(xy > hi):
                        continue
                else:
                    xy = self._spawn_xy(rng)
                if all(
                    np.linalg.norm(xy - p) >= self._radius[b] + self._radius[o] + SPAWN_GAP - 1e-9
                    for o, p in placed.items()
                ):
                    placed[b] = xy
                    break
            else:
                raise RuntimeError(f"could not place {b} on the board")  # pragma: no cover
        poses = {b: (xy[0], xy[1], rng.uniform(-np.pi, np.pi)) for b, xy in placed.items()}
        for _ in range(10_000):
            ee = self._spawn_xy(rng)
            if all(
                np.linalg.norm(ee - p) >= EE_RADIUS + self._radius[b] + SPAWN_GAP
                for b, p in placed.items()
            ):
                break
        self.place(poses, effector=(float(ee[0]), float(ee[1])))

    def step(self, action: np.ndarray) -> StepOutcome:
        arr = self.action_space.validate(action)
        act, clipped = self.action_space.clip(arr)
        t0 = time.perf_counter()
        start = self.data.ctrl.copy()
        target = np.clip(start + act, EE_LIMITS[:, 0], EE_LIMITS[:, 1])
        for k in range(SUBSTEPS):
            frac = min(1.0, (k + 1) / RAMP_SUBSTEPS)
            self.data.ctrl[:] = start + frac * (target - start)
            mj.mj_step(self.model, self.data)
        self.steps += 1
        obs = self.observe_after(t0)
        info = {
            "clipped": clipped,
            "action": act,
            "target": target.copy(),
            "reward": self.reward(),
            "timing": dict(self.last_step_timing),
        }
        return StepOutcome(observation=obs, success=self.is_success(), info=info)

    def is_success(self) -> bool:
        return is_success(self.goal, self.positions(), self.blocks)

    def reward(self) -> float:
        """In [0, 100]; all_to_areas: share of blocks in distinct areas, else 0 or 100."""
        return reward(self.goal, self.positions(), self.blocks)

    def subgoals(self) -> list[Subgoal]:
        return subgoals(self.goal, self.positions(), self.blocks, self.assignment or None)

    def close(self) -> None:
        self._renderers.close()
