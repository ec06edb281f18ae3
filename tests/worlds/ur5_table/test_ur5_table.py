"""The UR5 tabletop world: IK, actions, success tests, state, bad input, determinism."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from vlmpc import worlds
from vlmpc.robots.tool_space import METRES_PER_UNIT, TOOL_SPACE
from vlmpc.worlds.env import Env, Simulator
from vlmpc.worlds.ur5_table.env import TASKS, UR5TableEnv, instructions, tablecloth_for_trial
from vlmpc.worlds.ur5_table.kinematics import DlsIK
from vlmpc.worlds.ur5_table.solvers import ScriptedSolver, run_solver
from vlmpc.worlds.ur5_table.state import EXTRA
from vlmpc.worlds.ur5_table.table_state import N_CELLS
from vlmpc.worlds.ur5_table.tasks import TEMPLATES, default_instruction

LAMP = -EXTRA + 6  # the lamp's slot in the state vector (layout in `ur5_table.state`)
OPEN_STILL = np.array([0.0, 0.0, 0.0, 1.0])  # hold the tool, jaws open


def _settle(env: UR5TableEnv, steps: int = 6) -> bool:
    """Holds the tool still with open jaws for ``steps`` control steps; the last success."""
    return [env.step(OPEN_STILL).success for _ in range(steps)][-1]


def _restored(env: UR5TableEnv, lamp: bool | None = None, wiped: bool | None = None) -> None:
    """Restores the env's own state with the lamp and/or every water cell changed."""
    state = env.get_state()
    if lamp is not None:
        state[LAMP] = float(lamp)
    if wiped is not None:
        state[-N_CELLS:] = float(wiped)
    env.set_state(state)


@pytest.fixture(scope="module")
def envs():
    made = {t: UR5TableEnv(t) for t in TASKS}
    yield made
    for e in made.values():
        e.close()


def test_protocol_and_action_space(envs):
    env = envs["put_banana"]
    assert isinstance(env, Env) and isinstance(env, Simulator)
    assert env.action_space is TOOL_SPACE
    obs = env.reset(seed=0)
    assert obs.image.shape == (64, 64, 3) and obs.image.dtype == np.uint8
    assert env.render_view(192).shape == (192, 192, 3)


@pytest.mark.parametrize("target", [(0.5, 0.0, 0.2), (0.35, -0.3, 0.012), (0.75, 0.3, 0.05)])
def test_ik_reaches_targets_pointing_down(envs, target):
    env = envs["grasp_towel"]
    q, err = env.ik(np.array(target), env.data.ctrl[:6].copy(), iters=80)
    assert err < 1e-4
    assert np.allclose(env.fk(q), target, atol=1e-4)
    ik = DlsIK(env.model)
    ik.fk(q)
    rot = ik.tool_rotation()
    assert rot[2, 2] == pytest.approx(-1.0, abs=1e-3)  # tool axis straight down
    assert env.reachable(np.array(target))
    assert not env.reachable(np.array([1.2, 0.0, 0.02]))


def test_step_moves_the_tool_three_cm_per_unit(envs):
    env = envs["grasp_towel"]
    env.reset(seed=1)
    for axis in range(3):
        before = env.positions()["end_effector"]
        a = np.zeros(4)
        a[axis], a[3] = (1.0 if axis < 2 else 0.5), 1.0
        out = env.step(a)
        moved = out.observation.privileged["positions"]["end_effector"] - before
        assert moved[axis] == pytest.approx(a[axis] * METRES_PER_UNIT, abs=0.004)
        assert not out.info["clipped"]


def test_action_clipping_and_validation(envs):
    env = envs["grasp_towel"]
    env.reset(seed=0)
    out = env.step(np.array([5.0, 0.0, 0.0, 2.0]))
    assert out.info["clipped"]
    assert np.allclose(out.info["action"], [1.0, 0.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        env.step(np.zeros(3))
    with pytest.raises(ValueError):
        env.step(np.array([np.nan, 0.0, 0.0, 1.0]))


def test_workspace_bounds_the_target(envs):
    env = envs["grasp_towel"]
    env.reset(seed=0)
    for _ in range(12):
        out = env.step(np.array([0.0, 0.0, -1.0, 1.0]))
    assert out.info["target"][2] >= 0.012 - 1e-9
    assert env.positions()["end_effector"][2] > 0.005


@pytest.mark.parametrize("task", TASKS)
def test_success_after_the_solver_not_at_start(envs, task):
    env = envs[task]
    env.render_enabled = False
    try:
        env.reset(seed=2)
        assert not env.is_success()
        ok, _ = run_solver(env, seed=2, max_steps=60)
        assert ok and env.is_success()
    finally:
        env.render_enabled = True


def test_grasp_towel_needs_the_towel_held(envs):
    env = envs["grasp_towel"]
    env.render_enabled = False
    try:
        assert run_solver(env, seed=3, max_steps=60)[0]
        env.step(np.array([0.0, 0.0, 0.0, 1.0]))  # open: the towel drops
        for _ in range(5):
            out = env.step(np.array([0.0, 0.0, 0.0, 1.0]))
        assert not out.success and env.attached == -1
    finally:
        env.render_enabled = True


def test_put_banana_accepts_closed_jaws_that_hold_nothing(envs):
    """Changed with the contact physics: the banana released in the bowl is a success whether
    the jaws are open or closed on nothing (before: closed jaws failed the task)."""
    env = envs["put_banana"]
    env.render_enabled = False
    try:
        assert run_solver(env, seed=4, max_steps=60)[0]
        assert env.banana_in_bowl()
        for _ in range(6):
            out = env.step(np.array([0.0, 0.0, 0.0, -1.0]))  # close on nothing above the bowl
        assert out.success and env.attached == -1 and not env.grip_open
    finally:
        env.render_enabled = True


def test_lamp_light_is_visible_in_the_frame(envs):
    env = envs["turn_on_lamp"]
    env.reset(seed=5)
    dark = env.render(64).astype(int)
    assert not env.is_success()
    _restored(env, lamp=True)
    lit = env.render(64).astype(int)
    assert env.lamp_on and env.bulb_visible() and not env.is_success()  # not yet settled
    assert _settle(env) and env.is_success()
    env.reset(seed=5)
    _restored(env, lamp=True)
    assert (lit.sum(axis=2) - dark.sum(axis=2)).max() > 150  # bulb and its light show
    _restored(env, lamp=False)
    assert np.array_equal(env.render(64).astype(int), dark) and not env.is_success()


def test_wipe_needs_the_bottle_upright(envs):
    env = envs["wipe_water"]
    env.reset(seed=6)
    state = env.get_state()
    _restored(env, wiped=True)
    assert not env.is_success() and _settle(env)
    qa = env.model.joint("bottle").qposadr[0]
    env.data.qpos[qa + 2] = 0.03
    env.data.qpos[qa + 3 : qa + 7] = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)  # lying
    import mujoco as mj

    mj.mj_forward(env.model, env.data)
    assert not env.bottle_upright()
    assert not env.step(OPEN_STILL).success  # the goal is tested at the end of each step
    env.set_state(state)
    assert env.wiped_fraction() == 0.0 and env.bottle_upright()


def test_wiped_cells_change_the_image(envs):
    env = envs["wipe_water"]
    env.reset(seed=6)
    before = env.render(64)
    _restored(env, wiped=True)
    after = env.render(64)
    assert np.abs(after.astype(int) - before.astype(int)).sum() > 1000
    env.reset(seed=6)


@pytest.mark.parametrize("task", ["wipe_water", "turn_on_lamp", "put_banana"])
def test_state_round_trip_is_exact(envs, task):
    env = envs[task]
    env.reset(seed=7)
    rng = np.random.default_rng(0)
    for _ in range(8):
        env.step(rng.uniform(-1, 1, 4))
    saved = env.get_state()
    image = env.observe().image
    actions = rng.uniform(-1, 1, (6, 4))
    first = [env.step(a).observation.state for a in actions]
    env.set_state(saved)
    assert np.array_equal(env.get_state(), saved)
    assert np.array_equal(env.observe().image, image)
    again = [env.step(a).observation.state for a in actions]
    for x, y in zip(first, again, strict=True):
        assert np.array_equal(x, y)


def test_a_copy_replays_a_held_object_and_wiped_cells(envs):
    env = envs["wipe_water"]
    env.render_enabled = False
    try:
        obs = env.reset(seed=8)
        solver = ScriptedSolver("wipe_water")
        for _ in range(60):  # until the towel, held, has wiped a part of the patch
            obs = env.step(solver.act(obs)).observation
            if env.attached >= 0 and 0.2 < env.wiped_fraction() < 0.9:
                break
        saved = env.get_state()
        copy = UR5TableEnv("wipe_water", tablecloth="green")
        copy.render_enabled = False
        copy.reset(state=saved)
        assert copy.attached == env.attached >= 0
        assert np.array_equal(copy.wiped, env.wiped) and copy.tablecloth == env.tablecloth
        a = np.array([0.5, -0.3, 0.2, -1.0])
        assert np.array_equal(copy.step(a).observation.state, env.step(a).observation.state)
        copy.close()
    finally:
        env.render_enabled = True


def test_seeded_resets_are_deterministic():
    a, b = UR5TableEnv("wipe_water"), UR5TableEnv("wipe_water")
    sa, sb = a.reset(seed=11).state, b.reset(seed=11).state
    assert np.array_equal(sa, sb) and a.instruction == b.instruction
    assert not np.array_equal(a.reset(seed=12).state, sa)
    a.close()
    b.close()


def test_bad_input_errors_list_the_valid_choices():
    with pytest.raises(ValueError, match="grasp_towel, put_banana"):
        UR5TableEnv("fold_towel")
    with pytest.raises(ValueError, match="grey, green, brown"):
        UR5TableEnv("grasp_towel", tablecloth="purple")
    with pytest.raises(ValueError, match="image_size"):
        UR5TableEnv("grasp_towel", image_size=8)
    with pytest.raises(ValueError, match="trial index"):
        tablecloth_for_trial(-1)


def test_set_state_checks_the_shape(envs):
    with pytest.raises(ValueError, match="shape"):
        envs["grasp_towel"].set_state(np.zeros(5))


def test_nan_state_ends_the_episode_as_a_failure(envs):
    env = envs["grasp_towel"]
    env.reset(seed=0)
    env.data.qvel[env._parts.contacts.cloth.dof[0, 0]] = np.nan  # a vertex of the cloth
    out = env.step(np.array([0.0, 0.0, 0.0, 1.0]))
    assert out.info["unstable"] and out.info["done"] and not out.success
    assert np.isfinite(out.observation.state).all()
    assert env.step(np.zeros(4)).info["unstable"]
    env.reset(seed=0)
    assert not env.failed and not env.step(np.zeros(4)).info["unstable"]


def test_tablecloth_changes_every_ten_trials(envs):
    names = [tablecloth_for_trial(j) for j in range(31)]
    assert names[0] == names[9] == "grey" and names[10] == "green" and names[29] == "brown"
    assert names[30] == "grey"
    env = envs["grasp_towel"]
    env.reset(seed=0)
    grey = env.render(64)
    env.set_tablecloth("green")
    assert not np.array_equal(env.render(64), grey)
    env.set_tablecloth("grey")


def test_instructions_are_paraphrases():
    rng = np.random.default_rng(0)
    for task in TASKS:
        assert default_instruction(task) == TEMPLATES[task][0]
        assert instructions(task, rng) in TEMPLATES[task]
    with pytest.raises(ValueError, match="choose one of"):
        instructions("sweep", rng)


def test_privileged_information_for_the_oracle(envs):
    from vlmpc.types import Task
    from vlmpc.vlm.oracle import OracleVLM
    from vlmpc.worlds.ur5_table.env import ORACLE_GUIDES

    env = envs["wipe_water"]
    obs = env.reset(seed=9)
    priv = obs.privileged
    assert priv["world"] == "ur5_table" and priv["interference"] == ("bottle",)
    for key in ("end_effector", "subgoal_next", "towel", "water", "bottle"):
        assert priv["positions"][key].shape == (3,)
    assert {"end_effector", "towel", "bottle", "water"} <= set(priv["boxes"])
    oracle = OracleVLM(knowledge={"ur5_table": ORACLE_GUIDES})
    task = Task(name="wipe_water", instruction=env.instruction)
    prop = oracle.propose_direction(obs, task, env.action_space)
    assert prop.target == "towel" and prop.gripper == 0 and not prop.done
    loc = oracle.localize(obs, task)
    assert loc.subgoal is not None and loc.interference_names == ("bottle",)


def test_instructions_are_checked():
    from vlmpc.worlds.ur5_table.tasks import task_for_instruction

    assert task_for_instruction("  Switch the lamp ON ") == "turn_on_lamp"
    with pytest.raises(ValueError, match="did not understand 'fold'"):
        task_for_instruction("fold the towel")
    with pytest.raises(ValueError, match="another task"):
        UR5TableEnv("grasp_towel", instruction="turn on the lamp")
    env = UR5TableEnv("grasp_towel", instruction="pick up the towel")
    assert env.reset(seed=3).privileged["instruction"] == "pick up the towel"
    env.close()


def test_the_world_is_registered():
    spec = worlds.get_world("ur5_table")
    assert spec.tasks == TASKS and spec.action_space is TOOL_SPACE and spec.max_steps == 60
    assert set(spec.oracle) == set(TASKS)
    build = spec.build(worlds.WorldRequest(task="turn_on_lamp", instance=10))
    assert build.details["tablecloth"] == tablecloth_for_trial(10)
    assert build.task.goal_image.shape == (64, 64, 3)
    obs = build.env.reset(state=build.start)
    copy = spec.copy(build.env)
    copy.set_state(build.env.get_state())
    assert np.array_equal(copy.observe().image, obs.image)
    with pytest.raises(ValueError, match="instance"):
        spec.build(worlds.WorldRequest(task="turn_on_lamp", instance=30))
    with pytest.raises(ValueError, match="image-size"):
        spec.validate(worlds.WorldRequest(task="turn_on_lamp", image_size=96))


def test_the_world_collects_and_finds_the_effector():
    spec = worlds.get_world("ur5_table")
    env = spec.make_env(task="wipe_water", image_size=64)
    obs = env.reset(seed=1)
    for scripted in (True, False):
        policy = spec.collect_policy(
            task="wipe_water", scripted=scripted, rng=np.random.default_rng(0)
        )
        a = policy.act(obs)
        assert a.shape == (4,) and np.all(np.abs(a) <= 1.0)
    envs = spec.recorded_states(image_size=64)
    for task in ("wipe_water", "grasp_towel"):  # states of different lengths, one helper
        e = UR5TableEnv(task)
        envs.restore(e.reset(seed=2).state)
        box = envs.effector_box("segmentation")
        assert box is not None and box == e.boxes()["end_effector"]
        e.close()
    cover = envs.coverage("end_effector")
    assert cover.shape == (64, 64) and cover.dtype == np.float32 and cover.sum() > 0
    with pytest.raises(ValueError, match="lengths"):
        envs.restore(np.zeros(7))
    envs.close()
    from vlmpc.data.effector import effector_boxes

    e = UR5TableEnv("turn_on_lamp")
    states = [np.stack([e.reset(seed=s).state for s in (0, 1)])]
    boxes = effector_boxes(states, "ur5_table", 64)
    assert len(boxes) == 1 and np.asarray(boxes[0]).shape[0] == 2
    e.close()
