"""Measurements of the ur5_table world: scripted-solver rates and per-step costs (``rates`` is
`physics.py`'s, beside this file: one measure of the solvers for the world as it is).

Run from the repository root (CPU only; `MUJOCO_GL=egl`):

    MUJOCO_GL=egl nice -n 10 .venv/bin/python docs/results/ur5_table/measure.py rates
    MUJOCO_GL=egl nice -n 10 .venv/bin/python docs/results/ur5_table/measure.py speed
    MUJOCO_GL=egl nice -n 10 .venv/bin/python docs/results/ur5_table/measure.py goals
    MUJOCO_GL=egl nice -n 10 .venv/bin/python docs/results/ur5_table/measure.py oracle
"""

from __future__ import annotations

import os
import sys
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco as mj
import numpy as np
from physics import rates  # the script's own folder is on sys.path

from vlmpc.worlds.ur5_table.env import EPISODE_STEPS, TASKS, UR5TableEnv
from vlmpc.worlds.ur5_table.scene import OBJECTS, TABLECLOTHS, build_mjcf

REPEATS = 5


def _physics_cost(objects: tuple[str, ...], timestep: float, substeps: int, towel: str) -> float:
    """Seconds of physics per 0.1 s control step, arm still and the objects resting."""
    model = mj.MjModel.from_xml_string(build_mjcf(objects, TABLECLOTHS["grey"], timestep, towel))
    data = mj.MjData(model)
    for _ in range(substeps):
        mj.mj_step(model, data)
    n, best = 20, np.inf
    for _ in range(REPEATS):  # the least of a few runs: the CPUs are shared with other work
        t0 = time.perf_counter()
        for _ in range(n * substeps):
            mj.mj_step(model, data)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def speed() -> None:
    """Physics (per control step) and render cost (per frame), default vs chosen settings."""
    print("physics per 0.1 s control step (ms): MuJoCo default dt 2 ms x 50 | chosen 4 ms x 25")
    for task in TASKS:
        a = _physics_cost(OBJECTS[task], 0.002, 50, "articulated")
        b = _physics_cost(OBJECTS[task], 0.004, 25, "articulated")
        print(f"  {task:13s} {1e3 * a:7.2f} | {1e3 * b:7.2f}")
    for task in ("grasp_towel", "wipe_water"):
        a = _physics_cost(OBJECTS[task], 0.002, 50, "flex")
        b = _physics_cost(OBJECTS[task], 0.004, 25, "flex")
        print(f"  {task:13s} {1e3 * a:7.2f} | {1e3 * b:7.2f}   (flex towel, 9x8 vertices)")
    print(
        "env step (ms, min / median of 40 steps of put_banana with solver actions): physics "
        "(IK + physics), render (RGB frame), privileged (segmentation boxes + solver waypoint)"
    )
    settings = {
        "default (2 ms x 50, shadows, 4x MSAA)": dict(
            timestep=0.002, substeps=50, shadows=True, offsamples=4
        ),
        "chosen (4 ms x 25, no shadows, no MSAA)": dict(
            timestep=0.004, substeps=25, shadows=False, offsamples=0
        ),
    }
    from vlmpc.worlds.ur5_table.solvers import ScriptedSolver

    for label, kw in settings.items():
        for size in (64, 256):
            env = UR5TableEnv("put_banana", image_size=size, **kw)  # type: ignore[arg-type]
            obs = env.reset(seed=0)
            solver = ScriptedSolver("put_banana")
            acc: dict[str, list[float]] = {"physics": [], "render": [], "privileged": []}
            for _ in range(40):
                out = env.step(solver.act(obs))
                obs = out.observation
                for k in acc:
                    acc[k].append(out.info["timing"][k])
            env.close()
            parts = ", ".join(
                f"{k} {1e3 * np.min(v):.2f} / {1e3 * np.median(v):.2f}" for k, v in acc.items()
            )
            print(f"  {label}, {size}px: {parts}")


def goals(directory: str = "goals/ur5_table", count: int = 30) -> None:
    """Generates, saves and verifies the shipped goal instances (seed 0, noise 0.1, 64 px)."""
    from vlmpc.worlds.ur5_table.goals import generate_goals, save_goals, verify_goals

    for task in TASKS:
        t0 = time.perf_counter()
        g, failures = generate_goals(task, count=count, seed=0)
        path = save_goals(directory, g)
        bad = verify_goals(g)
        print(
            f"{task}: {len(g)} instances, {failures} failed seeds, solve steps mean "
            f"{g.solve_steps.mean():.1f} max {g.solve_steps.max()}, verify failures {bad}, "
            f"{path.stat().st_size / 1024:.0f} KiB, {time.perf_counter() - t0:.1f} s",
            flush=True,
        )


def oracle(trials: int = 10) -> None:
    """The privileged oracle driving the world by its sign answers alone (no planner): action =
    w_m · signs, gripper from φ_s, seeds 0..trials-1, w_m = 1 and 0.5."""
    from vlmpc.types import Task
    from vlmpc.vlm.oracle import OracleVLM
    from vlmpc.worlds.ur5_table.solvers import ORACLE_GUIDES

    for task in TASKS:
        env = UR5TableEnv(task)
        env.render_enabled = False
        row = []
        for w in (1.0, 0.5):
            wins, steps = 0, []
            for seed in range(trials):
                vlm = OracleVLM(knowledge={"ur5_table": ORACLE_GUIDES})
                obs = env.reset(seed=seed)
                t = Task(name=task, instruction=env.instruction)
                for k in range(1, EPISODE_STEPS + 1):
                    p = vlm.propose_direction(obs, t, env.action_space)
                    signs = [p.signs[n] for n in ("dx", "dy", "dz")]
                    a = np.array([*(w * np.array(signs)), -1.0 if p.gripper else 1.0])
                    out = env.step(a)
                    obs = out.observation
                    if out.success:
                        wins += 1
                        steps.append(k)
                        break
            mean = f"{np.mean(steps):.1f}" if steps else "-"
            row.append(f"w_m={w}: {wins}/{trials} (mean steps {mean})")
        print(f"{task}: " + "; ".join(row), flush=True)
        env.close()


if __name__ == "__main__":
    {"rates": rates, "speed": speed, "goals": goals, "oracle": oracle}[
        sys.argv[1] if len(sys.argv) > 1 else "rates"
    ]()
