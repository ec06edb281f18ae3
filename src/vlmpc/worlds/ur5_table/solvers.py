"""Scripted solvers of the UR5 tabletop's four tasks: waypoint machines read off the state.

`plan` picks the current waypoint from the world's state alone (where the tool and the objects
are, what the hand holds, whether the jaws are open, which water cells are left), so a world
restored from a saved state publishes the same waypoint, and the oracle VLM can follow it:
``UR5TableEnv`` publishes it as ``privileged["positions"]["subgoal_next"]`` with the grip
("subgoal_grip": 0 open, 1 closed), the sub-goal entity ("subgoal_object") and whether that
entity is a place ("subgoal_fixed"). `ScriptedSolver` turns the published waypoint into a
`TOOL_SPACE` action: the position error in units of ``METRES_PER_UNIT``, clipped to ±1 per axis.

Phases (each advances when the tool is within ``XY_TOL`` / ``Z_TOL`` of its waypoint, per axis):

- grasp (towel, banana): above the object at ``HOVER_Z``, down to the grasp height, close; jaws
  closed on nothing (a missed grasp) reopen and rise first;
- grasp_towel: lift to ``LIFT_TCP``;
- put_banana: lift to ``CARRY_Z``, over the bowl, down to ``RELEASE_Z``, open; once the banana
  lies over the bowl unheld, rise;
- turn_on_lamp: jaws closed, above the switch (round the lamp's pole, ``LAMP_CLEARANCE``),
  press it down to ``PRESS_Z``; once on, rise and back off towards the robot (out of the
  camera's line to the bulb);
- wipe_water: lift to ``CARRY_Z``, travel to the patch's near (−x) edge, go down to ``WIPE_Z``
  and sweep along y over the wet cells (to ``WIPE_OVERSHOOT`` beyond the farther one: the
  towel wipes only while it moves), until ≥ 90 % is wiped. Every
  travel goes round the bottle (``BOTTLE_CLEARANCE`` from its axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlmpc.robots.tool_space import METRES_PER_UNIT
from vlmpc.types import Observation
from vlmpc.vlm.knowledge import Guide
from vlmpc.worlds.env import Env
from vlmpc.worlds.ur5_table.scene import SWITCH_TOP, TCP_ABOVE_TIPS, WATER_CELL, WATER_GRID
from vlmpc.worlds.ur5_table.table_state import TableState

__all__ = ["ORACLE_GUIDES", "Plan", "ScriptedSolver", "plan", "run_solver"]

XY_TOL = 0.018  # per axis, so that sign steps stopping in a 1.5 cm dead zone advance
Z_TOL = 0.018
HOVER_Z = 0.10
GRASP_Z = {"towel": 0.015, "banana": 0.015}
# the flex towel lies flat: the jaws close with the fingertips 2 mm above the table, so the tool
# goes to the workspace floor and closes only there (a cloth closed on from 2 cm up stays put)
FLEX_GRASP_Z = 0.012
FLEX_CLOSE_TOL = 0.004
# the descent aims this far below the floor (the tool stops on it), so that a follower of the
# published waypoint with a dead zone (the oracle's 1.5 cm) goes all the way down
FLEX_BELOW_FLOOR = 0.02
LIFT_TCP = 0.15
CARRY_Z = 0.13
RELEASE_Z = 0.09
WIPE_CARRY_Z = 0.10
WIPE_Z = 0.015
WIPE_OVERSHOOT = 0.03  # m past the wet cell aimed at
# the flex towel, pinched in its middle, lies on the table from 1 cm before the jaws to 3.5 cm
# past them (+x): the jaws go this far before the nearest wet row
FLEX_WIPE_LEAD = -0.005
# m: at a row's end the sweep turns; above the oracle's 1.5 cm dead zone, whose sign steps
# stop short of the end (at 5 mm its direction alone stalled in 8 of 10 wipes)
FLEX_AT_END = 0.016
PRESS_HOVER = SWITCH_TOP + 0.05
PRESS_Z = SWITCH_TOP + TCP_ABOVE_TIPS - 0.03  # 3 cm down: past the latch, and beyond the dead zone
BOTTLE_CLEARANCE = 0.13
LAMP_CLEARANCE = 0.115  # from the middle of the lamp's pole and bulb: pole, shade and the hand
WIPE_DONE = 0.9

# The oracle VLM's table for this world (`vlmpc.vlm.knowledge.Guide`): follow the published
# waypoint. Dead zone 1.5 cm = half of a full 3 cm step, so full sign steps settle instead of
# oscillating about a waypoint; under the solver's 1.8 cm per-axis tolerances, so they never
# stall short of a waypoint the solver still waits for.
_DEAD_ZONE = 0.015
ORACLE_GUIDES: dict[str, Guide] = {
    # two stages for φ_D (`Plan.final`: w_D = 0 until the grasp, then 1 while lifting what is
    # held): with the pixel cost alone (w_D = 1) the arm heads for the goal image's lifted pose
    # and never goes down to close on the towel (oracle + simulator, instance 0: 0 grasps in 60)
    "grasp_towel": Guide("grasp the towel, then lift it", dead_zone_m=_DEAD_ZONE),
    "put_banana": Guide(
        "grasp the banana, then open the gripper over the bowl", dead_zone_m=_DEAD_ZONE
    ),
    "turn_on_lamp": Guide(
        "press the lamp's push switch", multi_stage=False, dead_zone_m=_DEAD_ZONE
    ),
    "wipe_water": Guide(
        "grasp the towel, then wipe the water with it; keep clear of the bottle",
        dead_zone_m=_DEAD_ZONE,
    ),
}


@dataclass
class Plan:
    """The solver's current waypoint.

    Attributes:
        next: (3,) tool target, world metres.
        grip: 0 open, 1 closed.
        entity: the sub-goal entity (boxed as s_t).
        fixed: the entity is a place (bowl, water patch, the lamp's switch).
        label: the phase, for logs.
        final: the task's last stage (everything after the grasp, or a single-stage task):
            the stage the goal image shows.
    """

    next: np.ndarray
    grip: int
    entity: str
    fixed: bool
    label: str
    final: bool = True


def _at(xy: np.ndarray, z: float) -> np.ndarray:
    return np.array([float(xy[0]), float(xy[1]), z])


def _detour(p: np.ndarray, g: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """Next xy (2,) from ``p`` towards ``g`` that keeps ``r`` from ``c`` (points (2,))."""
    if np.linalg.norm(p - c) < r:  # inside: straight out first
        u = p - c
        n = float(np.linalg.norm(u))
        return c + (r + 0.03) * (u / n if n > 1e-6 else np.array([-1.0, 0.0]))
    d = g - p
    length2 = float(d @ d)
    if length2 < 1e-12 or np.linalg.norm(g - c) < r:
        return g
    t = float(np.clip((c - p) @ d / length2, 0.0, 1.0))
    q = p + t * d
    dist = float(np.linalg.norm(q - c))
    if dist >= r:
        return g
    n = (q - c) / dist if dist > 1e-6 else np.array([-d[1], d[0]]) / np.sqrt(length2)
    return c + (r + 0.03) * n


def _off(a: np.ndarray, b: np.ndarray) -> float:
    """Largest per-axis xy distance (m) between points ``a`` and ``b``."""
    return float(np.max(np.abs(np.asarray(a)[:2] - np.asarray(b)[:2])))


def _grasp(ee: np.ndarray, obj: np.ndarray, name: str, grip_open: bool, flex: bool = False) -> Plan:
    z, z_tol = (FLEX_GRASP_Z, FLEX_CLOSE_TOL) if flex else (GRASP_Z[name], Z_TOL)
    aim = z - FLEX_BELOW_FLOOR if flex else z
    if not grip_open:  # closed on nothing: reopen, rising clear first
        return Plan(
            _at(ee, max(float(ee[2]), z + 0.04)), 0, name, False, f"reopen over {name}", False
        )
    dxy = _off(ee, obj)
    if dxy > 0.04:
        return Plan(_at(obj, HOVER_Z), 0, name, False, f"above the {name}", False)
    if dxy > XY_TOL or abs(float(ee[2]) - z) > z_tol:
        return Plan(_at(obj, aim), 0, name, False, f"down to the {name}", False)
    return Plan(_at(obj, aim), 1, name, False, f"close on the {name}", False)


def plan(
    task: str, positions: dict[str, np.ndarray], table: TableState, towel: str = "articulated"
) -> Plan:
    """The scripted solver's waypoint for ``task`` in the world's current state.

    Args:
        positions: world positions (3,) of the objects, "switch" and "end_effector"
            (`UR5TableEnv.positions`).
        table: the task state (held object, jaws, lamp, wiped cells).
        towel: the scene's towel kind (`scene.TOWEL_KINDS`): the flex one is grasped lower.
    """
    flex = towel == "flex"
    pos = positions
    ee = pos["end_effector"]
    held = table.attached >= 0
    if task == "grasp_towel":
        if not held:
            return _grasp(ee, pos["towel"], "towel", table.grip_open, flex)
        return Plan(_at(ee, LIFT_TCP), 1, "towel", False, "lift the towel")
    if task == "put_banana":
        bowl = pos["bowl"]
        over_bowl = float(np.linalg.norm(pos["banana"][:2] - bowl[:2])) <= 0.055
        if not held and over_bowl and table.grip_open:
            return Plan(_at(ee, 0.2), 0, "bowl", True, "rise from the bowl")
        if not held:
            return _grasp(ee, pos["banana"], "banana", table.grip_open)
        if _off(ee, bowl) > XY_TOL:
            if float(ee[2]) < CARRY_Z - 0.02:
                return Plan(_at(ee, CARRY_Z), 1, "bowl", True, "lift the banana")
            return Plan(_at(bowl, CARRY_Z), 1, "bowl", True, "carry the banana over the bowl")
        grip = 0 if abs(float(ee[2]) - RELEASE_Z) <= Z_TOL else 1
        return Plan(_at(bowl, RELEASE_Z), grip, "bowl", True, "lower and release")
    if task == "turn_on_lamp":
        s = pos["switch"]
        if table.lamp_on:
            if float(ee[2]) < 0.14:
                return Plan(_at(s, 0.16), 1, "switch", True, "rise from the switch")
            # back towards the robot: the camera faces it, so the hand no longer hides the bulb
            back = np.array([max(float(s[0]) - 0.15, 0.3), float(s[1])])
            return Plan(_at(back, 0.16), 1, "switch", True, "clear the view of the bulb")
        if _off(ee, s) > XY_TOL:  # round the lamp's pole: the arm collides with it
            lamp = 0.5 * (pos["lamp"][:2] + pos["bulb"][:2])
            z = PRESS_HOVER
            if np.linalg.norm(ee[:2] - lamp) < LAMP_CLEARANCE:
                z = max(z, float(ee[2]))
            via = _detour(ee[:2], s[:2], lamp, LAMP_CLEARANCE)
            return Plan(_at(via, z), 1, "switch", True, "above the switch")
        return Plan(_at(s, PRESS_Z), 1, "switch", True, "press the switch")
    if task == "wipe_water":
        return _wipe_plan(table, pos, ee, held, flex)
    raise ValueError(f"unknown ur5_table task {task!r}")


def _wipe_plan(
    table: TableState, pos: dict[str, np.ndarray], ee: np.ndarray, held: bool, flex: bool
) -> Plan:
    bottle = pos["bottle"][:2]

    def travel(goal_xy: np.ndarray, z: float) -> np.ndarray:
        if np.linalg.norm(ee[:2] - bottle) < BOTTLE_CLEARANCE:  # near the bottle: no lower
            z = max(z, float(ee[2]))
        return _at(_detour(ee[:2], goal_xy, bottle, BOTTLE_CLEARANCE), z)

    if not held:
        p = _grasp(ee, pos["towel"], "towel", table.grip_open, flex)
        if p.label.startswith("above"):
            p.next = travel(p.next[:2], HOVER_Z)
        return p
    w = pos["water"][:2]
    left = ~table.wiped
    h = WATER_GRID * WATER_CELL / 2
    if float(table.wiped.mean()) >= WIPE_DONE or not left.any():  # a water scene: cells exist
        return Plan(_at(ee, WIPE_CARRY_Z), 1, "water", True, "lift the towel off the patch")
    if np.all(np.abs(ee[:2] - w) <= h + 0.04):
        # the towel wipes only while it slides: sweep along y (the towel's fold lies along x,
        # as long as the patch) to beyond the wet cell farther from the tool; the cells it
        # passes are wiped, so the farther side stays ahead until the sweep is done
        idx = np.flatnonzero(left)
        offsets = np.stack([idx // WATER_GRID, idx % WATER_GRID], axis=1) - (WATER_GRID - 1) / 2
        cells = w + offsets * WATER_CELL  # (K, 2) centres of the wet cells
        if flex:
            return _flex_wipe(cells, ee)
        lo, hi = float(cells[:, 1].min()), float(cells[:, 1].max())
        y = hi + WIPE_OVERSHOOT if hi - ee[1] >= ee[1] - lo else lo - WIPE_OVERSHOOT
        target = np.array([float(cells[:, 0].mean()), y])
        return Plan(_at(target, WIPE_Z), 1, "water", True, "wipe")
    if float(ee[2]) < WIPE_CARRY_Z - 0.03:
        return Plan(_at(ee, WIPE_CARRY_Z), 1, "water", True, "lift the towel")
    edge = np.array([w[0] - h - 0.02, w[1]])
    return Plan(travel(edge, WIPE_CARRY_Z), 1, "water", True, "carry the towel to the water")


def _flex_wipe(cells: np.ndarray, ee: np.ndarray) -> Plan:
    """The wipe's waypoint for the flex towel, which wipes a band 4 cm wide behind the jaws:
    row by row from the robot's side; along a row to the nearer of the points ``WIPE_OVERSHOOT``
    past its wet ends, and from there to the other (``cells``: (K, 2) wet cell centres)."""
    x = float(cells[:, 0].min())
    row = cells[cells[:, 0] <= x + WATER_CELL / 2]
    ends = (float(row[:, 1].min()) - WIPE_OVERSHOOT, float(row[:, 1].max()) + WIPE_OVERSHOOT)
    near, far = sorted(ends, key=lambda y: abs(y - float(ee[1])))
    y = far if abs(near - float(ee[1])) <= FLEX_AT_END else near
    return Plan(_at(np.array([x + FLEX_WIPE_LEAD, y]), WIPE_Z), 1, "water", True, "wipe")


class ScriptedSolver:
    """Follows the world's published waypoint with proportional `TOOL_SPACE` actions.

    Args:
        task: the task (checked against the observation's).
        noise: std of Gaussian noise added to the translation (action units), for data.
        rng: noise generator.
    """

    def __init__(
        self, task: str, noise: float = 0.0, rng: np.random.Generator | None = None
    ) -> None:
        self.task = task
        self.noise = noise
        self.rng = rng or np.random.default_rng(0)

    def act(self, obs: Observation) -> np.ndarray:
        """The action (4,) for the published waypoint of ``obs``."""
        priv = obs.privileged
        if priv.get("task") != self.task:
            raise ValueError(f"solver for {self.task!r} got an observation of {priv.get('task')!r}")
        pos = priv["positions"]
        delta = (
            np.asarray(pos["subgoal_next"]) - np.asarray(pos["end_effector"])
        ) / METRES_PER_UNIT
        if self.noise > 0:
            delta = delta + self.rng.normal(0.0, self.noise, 3)
        grip = -1.0 if priv["subgoal_grip"] == 1 else 1.0
        return np.concatenate([np.clip(delta, -1.0, 1.0), [grip]])


def run_solver(env: Env, seed: int, max_steps: int, noise: float = 0.0) -> tuple[bool, int]:
    """Resets ``env`` to ``seed`` and runs the solver; (success, steps taken)."""
    obs = env.reset(seed=seed)
    solver = ScriptedSolver(env.task, noise, np.random.default_rng(seed))
    for k in range(1, max_steps + 1):
        out = env.step(solver.act(obs))
        obs = out.observation
        if out.success:
            return True, k
        if out.info.get("unstable"):
            return False, k
    return False, max_steps
