"""The UR5 tabletop's contact physics: collisions, friction grasps, settled success tests."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco as mj
import numpy as np
import pytest

from vlmpc.worlds.ur5_table.env import UR5TableEnv
from vlmpc.worlds.ur5_table.mechanics import GRASPABLE, contact_parts
from vlmpc.worlds.ur5_table.scene import (
    BOWL_WALL_TOP,
    FINGER_OPEN,
    GRIP_FORCE,
    OBJECTS,
    TABLECLOTHS,
    TCP_ABOVE_TIPS,
    TOWEL_FOLD,
    build_mjcf,
)
from vlmpc.worlds.ur5_table.solvers import ScriptedSolver

OPEN_STILL = np.array([0.0, 0.0, 0.0, 1.0])
CLOSED_STILL = np.array([0.0, 0.0, 0.0, -1.0])


def _env(task: str) -> UR5TableEnv:
    env = UR5TableEnv(task, boxes=False)
    env.render_enabled = False
    return env


def _move_to(env: UR5TableEnv, target: np.ndarray, grip: float, steps: int = 20) -> None:
    """Proportional tool steps towards ``target`` (3,) with the jaws at ``grip``."""
    for _ in range(steps):
        err = (np.asarray(target) - env.positions()["end_effector"]) / 0.03
        env.step(np.concatenate([np.clip(err, -1.0, 1.0), [grip]]))


def _put(env: UR5TableEnv, body: str, pos: tuple[float, float, float], quat=(1, 0, 0, 0)) -> None:
    """Places a free body at rest (pose in the world) and updates the physics."""
    qa = env.model.joint(body).qposadr[0]
    va = env.model.joint(body).dofadr[0]
    env.data.qpos[qa : qa + 3] = pos
    env.data.qpos[qa + 3 : qa + 7] = quat
    env.data.qvel[va : va + 6] = 0.0
    mj.mj_forward(env.model, env.data)


@pytest.mark.parametrize("task", list(OBJECTS))
def test_every_robot_geom_collides_with_the_world_never_with_itself(task):
    model = mj.MjModel.from_xml_string(build_mjcf(OBJECTS[task], TABLECLOTHS["grey"]))
    robot = contact_parts(model, OBJECTS[task]).robot
    assert robot.size >= 14  # 6 joints, 6 links, palm, 2 fingers
    assert (model.geom_contype[robot] == 2).all() and (model.geom_conaffinity[robot] == 0).all()
    solid = [
        g
        for g in range(model.ngeom)
        if g not in robot and model.geom_contype[g] and not model.geom(g).name.startswith("water")
    ]
    assert (model.geom_conaffinity[solid] & 2).all()  # table and every object meet the robot
    # no weld, connect or joint equality: nothing is attached (the flex towel's edges are the
    # cloth's own constraints)
    assert (model.eq_type == mj.mjtEq.mjEQ_FLEX).all()


def test_the_gripper_has_a_robotiq_2f85_stroke_and_force():
    model = mj.MjModel.from_xml_string(build_mjcf(("banana",), TABLECLOTHS["grey"]))
    assert pytest.approx(0.085) == 2 * FINGER_OPEN
    assert 20.0 <= GRIP_FORCE <= 235.0
    for side in ("left", "right"):
        act = model.actuator(f"finger_{side}")
        assert act.forcerange.tolist() == [-GRIP_FORCE, GRIP_FORCE]


def test_the_arm_does_not_pass_through_the_bottle():
    """Closed jaws at 10 cm driven through where the bottle stands push it away."""
    env = _env("wipe_water")
    env.reset(seed=0)
    _move_to(env, np.array([0.45, 0.0, 0.10]), -1.0, steps=10)
    start = np.array([0.60, 0.0, 0.0])
    _put(env, "bottle", tuple(start))
    for _ in range(8):
        env.step(np.array([1.0, 0.0, 0.0, -1.0]))
    bottle = env.positions()["bottle"]
    moved = float(np.linalg.norm(bottle[:2] - start[:2]))
    ee = env.positions()["end_effector"]
    assert moved > 0.03 or not env.bottle_upright()  # pushed or knocked over
    assert ee[0] > start[0] - 0.05  # the hand got there: the test is not vacuous
    env.close()


@pytest.mark.parametrize("link", ["link3", "joint4", "link5", "palm"])
def test_every_link_meets_a_bottle_in_its_way(link):
    """A bottle standing where a link of the arm is: MuJoCo finds their contact."""
    env = _env("wipe_water")
    env.reset(seed=0)
    g = env.model.geom(link).id
    centre = env.data.geom_xpos[g]
    _put(env, "bottle", (centre[0], centre[1], centre[2] - 0.1))  # its body's middle there
    pairs = {
        frozenset((env.model.geom(int(c.geom1)).name, env.model.geom(int(c.geom2)).name))
        for c in env.data.contact[: env.data.ncon]
        if c.geom1 >= 0 and c.geom2 >= 0  # not the cloth's contacts
    }
    assert frozenset((link, "bottle_body")) in pairs
    env.close()


def test_a_closed_grasp_holds_the_banana_through_a_lift():
    env = _env("put_banana")
    obs = env.reset(seed=0)
    solver = ScriptedSolver("put_banana")
    for _ in range(30):
        obs = env.step(solver.act(obs)).observation
        if env.attached == GRASPABLE.index("banana"):
            break
    assert env.held() == "banana" and not env.grip_open
    for _ in range(5):
        env.step(np.array([0.0, 0.0, 1.0, -1.0]))  # lift 15 cm, jaws closed
    assert env.held() == "banana" and env.positions()["banana"][2] > 0.12
    fingers = env.data.qpos[[env.model.joint(f"finger_{s}").qposadr[0] for s in ("left", "right")]]
    assert (fingers > 0.005).all()  # the jaws rest on the banana, not closed
    env.step(OPEN_STILL)  # open: it drops
    for _ in range(3):
        env.step(OPEN_STILL)
    assert env.held() is None and env.positions()["banana"][2] < 0.08
    env.close()


def test_closing_above_the_towel_grasps_nothing():
    env = _env("grasp_towel")
    env.reset(seed=0)
    towel = env.positions()["towel"]
    top = 2 * TOWEL_FOLD[1]
    above = np.array([towel[0], towel[1], top + 0.015 + TCP_ABOVE_TIPS])  # tips 1.5 cm above
    _move_to(env, above, 1.0)
    assert abs(env.positions()["end_effector"][2] - above[2]) < 0.003
    for _ in range(2):
        env.step(CLOSED_STILL)
    assert env.held() is None
    for _ in range(5):
        out = env.step(np.array([0.0, 0.0, 1.0, -1.0]))
    assert env.held() is None and env.positions()["towel"][2] < 0.03 and not out.success
    env.close()


def test_jaws_closed_on_nothing_hold_nothing_and_lift_nothing():
    env = _env("grasp_towel")
    env.reset(seed=1)
    for _ in range(6):  # close in the air, then hold still lifted
        out = env.step(np.array([0.0, 0.0, 0.5, -1.0]))
    fingers = env.data.qpos[[env.model.joint(f"finger_{s}").qposadr[0] for s in ("left", "right")]]
    assert np.abs(fingers).max() < 0.005  # closed (open: 0.0425 a finger)
    assert env.held() is None and not out.success and env.table.settled < 0
    env.close()


def _bowl_scene(upside_down: bool) -> UR5TableEnv:
    env = _env("put_banana")
    env.reset(seed=2)
    _move_to(env, np.array([0.40, 0.0, 0.30]), 1.0, steps=10)  # the hand out of the way
    bowl = np.array([0.6, 0.0])
    if upside_down:  # turned over: its rim on the table, the banana on its bottom
        _put(env, "bowl", (bowl[0], bowl[1], BOWL_WALL_TOP), (0.0, 1.0, 0.0, 0.0))
        _put(env, "banana", (bowl[0], bowl[1], BOWL_WALL_TOP + 0.03))
    else:
        _put(env, "bowl", (bowl[0], bowl[1], 0.0))
        _put(env, "banana", (bowl[0], bowl[1], 0.03))
    return env


def test_a_banana_on_an_upside_down_bowl_is_no_success():
    upright = _bowl_scene(upside_down=False)
    assert [upright.step(OPEN_STILL).success for _ in range(10)][-1]  # the control case
    upright.close()
    env = _bowl_scene(upside_down=True)
    results = [env.step(OPEN_STILL).success for _ in range(10)]
    assert env.positions()["banana"][2] > BOWL_WALL_TOP  # it rests on the bowl's bottom
    assert not any(results)
    env.close()


def test_a_falling_banana_is_no_success_until_it_rests():
    env = _bowl_scene(upside_down=False)
    bowl = env.positions()["bowl"]
    _put(env, "banana", (bowl[0], bowl[1], 0.25))  # above the bowl, about to fall in
    results = []
    for _ in range(15):
        out = env.step(OPEN_STILL)
        results.append((out.success, float(env.positions()["banana"][2])))
    first = next(i for i, (ok, _) in enumerate(results) if ok)
    assert first >= 6  # ≥ 0.2 s of fall, then ≥ 0.5 s at rest
    assert results[first - 6][1] < 0.06 and results[0][1] > 0.15
    env.close()


def test_a_knocked_bottle_is_no_success():
    env = _env("wipe_water")
    env.reset(seed=6)
    state = env.get_state()
    state[-36:] = 1.0  # every cell wiped
    env.set_state(state)
    va = env.model.joint("bottle").dofadr[0]
    env.data.qvel[va + 3] = 5.0  # knocked: 5 rad/s about x
    results = [env.step(OPEN_STILL).success for _ in range(12)]
    assert not any(results) and not env.bottle_upright()
    env.set_state(state)  # the same scene, not knocked: a success once settled
    assert [env.step(OPEN_STILL).success for _ in range(6)][-1]
    env.close()


def test_a_pushed_down_switch_without_contact_does_not_light_the_lamp():
    env = _env("turn_on_lamp")
    env.reset(seed=0)
    env.data.qpos[env.model.joint("switch").qposadr[0]] = -0.011  # pressed, nothing on it
    mj.mj_forward(env.model, env.data)
    env.step(OPEN_STILL)
    assert not env.lamp_on
    env.close()


def test_a_towel_held_above_the_water_wipes_nothing():
    env = _env("wipe_water")
    obs = env.reset(seed=0)
    solver = ScriptedSolver("wipe_water")
    for _ in range(40):  # grasp and lift the towel
        obs = env.step(solver.act(obs)).observation
        if env.held() == "towel" and env.positions()["end_effector"][2] > 0.09:
            break
    assert env.held() == "towel"
    water = env.positions()["water"]
    for dy in (-0.06, 0.06, -0.06):  # sweep over the patch 10 cm up
        _move_to(env, np.array([water[0], water[1] + dy, 0.12]), -1.0, steps=6)
    assert env.wiped_fraction() == 0.0
    env.close()
