"""Goal instances of the UR5 tabletop: start states, goal states, goal images, solve steps.

Instance j of a task: the tablecloth of trial j (`tablecloth_for_trial`: a new colour every 10),
a reset to a seeded random start (seeds drawn by `vlmpc.worlds.goal_demos.draw_instances`), then
up to ``demo_steps`` steps of the scripted solver with Gaussian action noise (its generator
seeded by the reset seed). The rollout stops at the first state that passes the task's success
test, which asks the goal to have held with the objects at rest for 0.5 s (`success`): the
goal state is a settled scene, and its frame (``image_size``², default 64) the goal image. So
every instance is solvable within the world's episode. Seeds whose rollout fails (or turns
unstable) are skipped and counted. Everything is deterministic in (seed, task).

`verify_goals` re-runs each instance's demonstration from its start state (same tablecloth,
noise and noise seed) and checks its outcome: success first at step ``solve_steps``, in a state
equal to the stored goal state, which passes the success test when restored.

File layout (format version 2: the fields of `vlmpc.worlds.robodesk.goals` plus the tablecloth
and the instruction of each instance and the demonstration's noise), one file per task::

    DIR/<task>.npz
        format_version  ()           int64, = 2
        task            ()           str
        seeds           (n,)         int64    reset seed of each instance
        start_states    (n, S)       float64  UR5TableEnv.get_state()
        goal_states     (n, S)       float64
        goal_images     (n, H, W, 3) uint8
        solve_steps     (n,)         int64    solver steps the demonstration needed
        demo_steps      ()           int64    the demonstration's step limit
        demo_noise      ()           float64  std of the demonstration's action noise
        tablecloths     (n,)         str      tablecloth colour of the instance
        instructions    (n,)         str      the reset's paraphrase
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vlmpc.atomic import write_npz_atomic
from vlmpc.worlds.goal_demos import draw_instances
from vlmpc.worlds.goal_files import read_goal_archive
from vlmpc.worlds.ur5_table.env import EPISODE_STEPS, UR5TableEnv
from vlmpc.worlds.ur5_table.solvers import ScriptedSolver
from vlmpc.worlds.ur5_table.tasks import TASKS, check_task, tablecloth_for_trial

__all__ = [
    "GOALS_FORMAT_VERSION",
    "GoalSet",
    "generate_goals",
    "load_goals",
    "save_goals",
    "verify_goals",
]

GOALS_FORMAT_VERSION = 2
# (reset seed, start state, goal state, goal image, solve steps, tablecloth, instruction)
_Row = tuple[int, np.ndarray, np.ndarray, np.ndarray, int, str, str]


@dataclass
class GoalSet:
    """The goal instances of one task (shapes in the module docstring)."""

    task: str
    seeds: np.ndarray
    start_states: np.ndarray
    goal_states: np.ndarray
    goal_images: np.ndarray
    solve_steps: np.ndarray
    tablecloths: np.ndarray
    instructions: np.ndarray
    demo_steps: int = EPISODE_STEPS
    demo_noise: float = 0.1

    def __len__(self) -> int:
        return int(self.seeds.shape[0])


def generate_goals(
    task: str,
    count: int = 30,
    seed: int = 0,
    noise: float = 0.1,
    image_size: int = 64,
    max_tries: int = 200,
    demo_steps: int = EPISODE_STEPS,
    on_instance: Callable[[], object] | None = None,
) -> tuple[GoalSet, int]:
    """Generates ``count`` instances of ``task``; returns them and the number of failed seeds."""
    check_task(task)
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    if not 2 <= demo_steps <= 500:
        raise ValueError(f"demo_steps must be in [2, 500], got {demo_steps}")
    env = UR5TableEnv(task, image_size=image_size, boxes=False)  # the solver needs no boxes

    def demonstrate(s: int, kept: int) -> _Row | None:
        cloth = tablecloth_for_trial(kept)
        env.set_tablecloth(cloth)
        env.reset(seed=s)
        start = env.get_state()
        k = _demonstrate(env, s, noise, demo_steps)
        if k is None:
            return None
        return (s, start, env.get_state(), env.render(), k, cloth, env.instruction)

    try:
        rows, failures = draw_instances(
            demonstrate,
            task=task,
            task_index=TASKS.index(task),
            count=count,
            seed=seed,
            max_tries=max_tries,
            on_instance=on_instance,
        )
    finally:
        env.close()
    cols = list(zip(*rows, strict=True))
    goals = GoalSet(
        task,
        np.array(cols[0], np.int64),
        np.stack(cols[1]),
        np.stack(cols[2]),
        np.stack(cols[3]),
        np.array(cols[4], np.int64),
        np.array(cols[5]),
        np.array(cols[6]),
        demo_steps,
        noise,
    )
    return goals, failures


def _demonstrate(env: UR5TableEnv, seed: int, noise: float, demo_steps: int) -> int | None:
    """Runs the noisy solver (noise seeded by ``seed``) from the env's current state; the step
    of the first success (the env then in its goal state), or None."""
    solver = ScriptedSolver(env.task, noise=noise, rng=np.random.default_rng(seed))
    env.render_enabled = False
    obs = env.observe()
    try:
        for k in range(1, demo_steps + 1):
            out = env.step(solver.act(obs))
            obs = out.observation
            if out.success:
                return k
            if out.info.get("unstable"):
                return None
        return None
    finally:
        env.render_enabled = True


def save_goals(directory: Path | str, goals: GoalSet) -> Path:
    """Writes ``DIR/<task>.npz`` atomically; returns its path."""
    return write_npz_atomic(
        Path(directory) / f"{goals.task}.npz",
        format_version=np.int64(GOALS_FORMAT_VERSION),
        task=np.array(goals.task),
        seeds=goals.seeds,
        start_states=goals.start_states,
        goal_states=goals.goal_states,
        goal_images=goals.goal_images,
        solve_steps=goals.solve_steps,
        demo_steps=np.int64(goals.demo_steps),
        demo_noise=np.float64(goals.demo_noise),
        tablecloths=goals.tablecloths,
        instructions=goals.instructions,
    )


def load_goals(directory: Path | str, task: str) -> GoalSet:
    """Loads and checks the goal file of ``task``; errors name what is wrong."""
    check_task(task)
    path = Path(directory) / f"{task}.npz"
    if not path.exists():
        raise FileNotFoundError(f"no goal file for task {task!r} at {path} (run `vlmpc goals`)")
    redo = f"regenerate it with `vlmpc goals --env ur5_table --tasks {task}`"
    keys = (
        *("format_version", "task", "seeds", "start_states", "goal_states", "goal_images"),
        *("solve_steps", "tablecloths", "instructions", "demo_steps", "demo_noise"),
    )
    z = read_goal_archive(path, keys, GOALS_FORMAT_VERSION, redo)
    try:
        goals = GoalSet(
            str(z["task"]),
            z["seeds"],
            z["start_states"],
            z["goal_states"],
            z["goal_images"],
            z["solve_steps"],
            z["tablecloths"],
            z["instructions"],
            int(z["demo_steps"]),
            float(z["demo_noise"]),
        )
    except (TypeError, ValueError) as err:
        raise ValueError(f"corrupt goal file {path} ({err}); {redo}") from None
    if goals.task != task:
        raise ValueError(f"goal file {path} holds task {goals.task!r}, expected {task!r}")
    n = len(goals)
    sizes = {a.shape[0] for a in (goals.start_states, goals.goal_states, goals.goal_images)}
    if sizes != {n} or goals.tablecloths.shape != (n,):
        raise ValueError(f"corrupt goal file {path}: arrays disagree on the instance count")
    return goals


def verify_goals(goals: GoalSet) -> list[int]:
    """Indices of instances whose demonstration, re-run from the start state, does not reach
    the stored goal state at step ``solve_steps``, or whose goal state fails the success test.
    """
    env = UR5TableEnv(goals.task, image_size=int(goals.goal_images.shape[1]), boxes=False)
    bad = []
    try:
        for j in range(len(goals)):
            env.set_tablecloth(str(goals.tablecloths[j]))
            env.reset(state=goals.start_states[j])
            k = _demonstrate(env, int(goals.seeds[j]), goals.demo_noise, goals.demo_steps)
            replayed = k == int(goals.solve_steps[j]) and np.array_equal(
                env.get_state(), goals.goal_states[j]
            )
            env.reset(state=goals.goal_states[j])
            if not (replayed and env.is_success()):
                bad.append(j)
    finally:
        env.close()
    return bad
