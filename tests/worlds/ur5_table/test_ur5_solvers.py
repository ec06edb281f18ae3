"""Scripted solvers and goal instances of the UR5 tabletop world."""

from __future__ import annotations

import os
from dataclasses import replace

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from vlmpc.types import Task
from vlmpc.vlm.oracle import OracleVLM
from vlmpc.worlds.ur5_table.env import EPISODE_STEPS, TASKS, UR5TableEnv, tablecloth_for_trial
from vlmpc.worlds.ur5_table.goals import (
    GoalSet,
    generate_goals,
    load_goals,
    save_goals,
    verify_goals,
)
from vlmpc.worlds.ur5_table.solvers import ORACLE_GUIDES, ScriptedSolver, run_solver


@pytest.mark.parametrize("task", TASKS)
def test_the_solver_succeeds_on_a_few_starts(task):
    env = UR5TableEnv(task, boxes=False)
    env.render_enabled = False
    for seed in (0, 1):
        ok, steps = run_solver(env, seed=seed, max_steps=EPISODE_STEPS)
        assert ok, f"{task} seed {seed}"
        assert steps <= EPISODE_STEPS
    env.close()


def test_the_solver_publishes_waypoint_grip_and_subgoal():
    env = UR5TableEnv("put_banana", boxes=False)
    obs = env.reset(seed=0)
    priv = obs.privileged
    assert priv["subgoal_object"] == "banana" and priv["subgoal_grip"] == 0
    assert not priv["subgoal_fixed"]
    a = ScriptedSolver("put_banana").act(obs)
    assert a.shape == (4,) and np.all(np.abs(a) <= 1.0) and a[3] == 1.0
    env.render_enabled = False
    for _ in range(EPISODE_STEPS):  # until the banana is held, the sub-goal becomes the bowl
        obs = env.step(ScriptedSolver("put_banana").act(obs)).observation
        if obs.privileged["attached"] == "banana":
            break
    assert obs.privileged["subgoal_object"] == "bowl" and obs.privileged["subgoal_fixed"]
    assert obs.privileged["subgoal_grip"] == 1
    with pytest.raises(ValueError, match="observation of"):
        ScriptedSolver("grasp_towel").act(obs)
    env.close()


def test_the_lamp_task_boxes_the_switch_as_its_sub_goal():
    """The lamp's box spans lamp and switch; the sub-goal the tool must reach is the switch."""
    env = UR5TableEnv("turn_on_lamp")
    obs = env.reset(seed=0)
    priv = obs.privileged
    assert priv["subgoal_object"] == "switch" and priv["subgoal_fixed"]
    boxes = priv["boxes"]
    switch, lamp = boxes["switch"], boxes["lamp"]
    assert switch.width * switch.height < lamp.width * lamp.height  # the switch alone
    assert lamp.x1 <= switch.x1 and switch.x2 <= lamp.x2  # inside the lamp's subtree box
    assert switch.center != lamp.center
    env.close()


@pytest.mark.parametrize("task", ["turn_on_lamp", "grasp_towel", "put_banana"])
def test_the_oracle_guide_drives_the_world(task):
    """Sign answers of the privileged oracle, a full unit a step, solve the task."""
    env = UR5TableEnv(task)
    oracle = OracleVLM(knowledge={"ur5_table": ORACLE_GUIDES})
    obs = env.reset(seed=3)
    t = Task(name=task, instruction=env.instruction)
    for _ in range(EPISODE_STEPS):
        prop = oracle.propose_direction(obs, t, env.action_space)
        signs = [prop.signs[n] for n in ("dx", "dy", "dz")]
        out = env.step(np.array([*signs, -1.0 if prop.gripper else 1.0], dtype=float))
        obs = out.observation
        if out.success:
            break
    assert out.success
    env.close()


def test_goal_generation_is_deterministic_and_verified(tmp_path):
    a, fa = generate_goals("turn_on_lamp", count=2, seed=5)
    b, fb = generate_goals("turn_on_lamp", count=2, seed=5)
    assert fa == fb
    for name in ("seeds", "start_states", "goal_states", "goal_images", "solve_steps"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert list(a.tablecloths) == [tablecloth_for_trial(0)] * 2
    assert a.goal_images.shape == (2, 64, 64, 3) and a.goal_images.dtype == np.uint8
    save_goals(tmp_path, a)
    c = load_goals(tmp_path, "turn_on_lamp")
    assert np.array_equal(c.goal_states, a.goal_states) and verify_goals(c) == []
    assert c.demo_noise == a.demo_noise == 0.1
    with pytest.raises(FileNotFoundError):
        load_goals(tmp_path, "grasp_towel")
    with pytest.raises(ValueError, match="choose one of"):
        load_goals(tmp_path, "sweep")
    (tmp_path / "put_banana.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="corrupt"):
        load_goals(tmp_path, "put_banana")


def test_verify_re_runs_the_demonstration():
    """A goal state that passes the success test but is not where the demonstration ends, or a
    wrong step count, fails the check."""
    goals, _ = generate_goals("put_banana", count=2, seed=1)
    assert verify_goals(goals) == []
    env = UR5TableEnv("put_banana", boxes=False)
    env.reset(state=goals.goal_states[0])
    env.render_enabled = False
    for _ in range(3):  # later in the same settled scene: still a success, another state
        assert env.step(np.array([0.0, 0.0, 0.0, 1.0])).success
    goals.goal_states[0] = env.get_state()
    goals.solve_steps[1] += 1
    assert verify_goals(goals) == [0, 1]
    env.close()


SHIPPED = os.path.join(os.path.dirname(__file__), "..", "..", "..", "goals", "ur5_table")


def _shipped(task: str) -> GoalSet:
    if not os.path.exists(os.path.join(SHIPPED, f"{task}.npz")):
        pytest.skip("goal files not generated")
    return load_goals(SHIPPED, task)


@pytest.mark.parametrize("task", TASKS)
def test_shipped_goal_files_replay_their_demonstrations(task):
    """Three instances a task here (one a tablecloth); all 30 in the slow test below."""
    goals = _shipped(task)
    assert len(goals) == 30
    assert [str(c) for c in goals.tablecloths] == [tablecloth_for_trial(j) for j in range(30)]
    rows = [0, 15, 29]
    part = replace(
        goals,
        **{
            name: getattr(goals, name)[rows]
            for name in (
                *("seeds", "start_states", "goal_states", "goal_images", "solve_steps"),
                *("tablecloths", "instructions"),
            )
        },
    )
    assert verify_goals(part) == []


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_every_shipped_goal_instance_replays(task):
    assert verify_goals(_shipped(task)) == []


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_the_solver_rate_on_30_starts(task):
    env = UR5TableEnv(task, boxes=False)
    env.render_enabled = False
    wins = 0
    for j in range(30):
        env.set_tablecloth(tablecloth_for_trial(j))
        wins += run_solver(env, seed=j, max_steps=EPISODE_STEPS)[0]
    env.close()
    assert wins >= 27, f"{task}: {wins}/30"
