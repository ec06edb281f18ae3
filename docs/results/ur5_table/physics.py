"""The ur5_table world's contact physics: solver rates, cost per control step, frames.

Run from the repository root (CPU only):

    MUJOCO_GL=egl nice -n 10 .venv/bin/python docs/results/ur5_table/physics.py rates [articulated]
    MUJOCO_GL=egl nice -n 10 .venv/bin/python docs/results/ur5_table/physics.py cost [articulated]
    MUJOCO_GL=egl nice -n 10 .venv/bin/python docs/results/ur5_table/physics.py towel
    MUJOCO_GL=egl nice -n 10 .venv/bin/python docs/results/ur5_table/physics.py flex
    MUJOCO_GL=egl nice -n 10 .venv/bin/python docs/results/ur5_table/physics.py frames

``frames`` writes ``docs/results/ur5_table/frames/<task>_<start|grasp|success>_<64|256>.png``:
the scripted solver's episode from seed 0 (its start, the first step a grasp holds, or for the
lamp the first step its switch is pressed, and the success step). The world's towel is the
deformable cloth (``towel="flex"``); ``articulated`` after ``rates``, ``cost`` or ``frames``
measures the two towel tasks with the rigid towel of before 2026-12-24 (frames named
``<task>-articulated_...``).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from PIL import Image

from vlmpc.worlds.ur5_table.env import EPISODE_STEPS, TASKS, UR5TableEnv, tablecloth_for_trial
from vlmpc.worlds.ur5_table.solvers import ScriptedSolver, run_solver

FRAMES = Path(__file__).resolve().parent / "frames"


def _tasks(towel: str) -> tuple[str, ...]:
    return TASKS if towel == "flex" else ("grasp_towel", "wipe_water")


def rates(towel: str = "flex", trials: int = 30) -> None:
    """Scripted-solver success on seeds 0..trials-1 (tablecloth of trial j), render off."""
    for task in _tasks(towel):
        env = UR5TableEnv(task, boxes=False, towel=towel)
        env.render_enabled = False
        t0 = time.perf_counter()
        wins, steps = 0, []
        for j in range(trials):
            env.set_tablecloth(tablecloth_for_trial(j))
            ok, k = run_solver(env, seed=j, max_steps=EPISODE_STEPS)
            wins += ok
            if ok:
                steps.append(k)
        print(
            f"{task}: {wins}/{trials} = {100 * wins / trials:.1f} % within {EPISODE_STEPS} steps; "
            f"steps to success mean {np.mean(steps):.1f} max {max(steps)}; "
            f"rejected starts {env.rejected_starts}; {time.perf_counter() - t0:.1f} s",
            flush=True,
        )
        env.close()


def cost(towel: str = "flex", seeds: int = 3) -> None:
    """Per control step under the solver's actions (seeds 0..seeds-1, whole episodes): physics
    (IK, 25 physics steps, contact queries, goal test), RGB frame at 64 and 256 px, and the
    privileged information (solver waypoint, segmentation boxes); least / median, ms."""
    for task in _tasks(towel):
        row = []
        for size in (64, 256):
            env = UR5TableEnv(task, image_size=size, towel=towel)
            acc: dict[str, list[float]] = {"physics": [], "render": [], "privileged": []}
            for seed in range(seeds):
                obs = env.reset(seed=seed)
                solver = ScriptedSolver(task)
                for _ in range(EPISODE_STEPS):
                    out = env.step(solver.act(obs))
                    obs = out.observation
                    for k in acc:
                        acc[k].append(out.info["timing"][k])
                    if out.success:
                        break
            env.close()
            keys = ("physics", "render") if size == 256 else tuple(acc)
            row.append(
                f"{size}px "
                + ", ".join(
                    f"{k} {1e3 * np.min(acc[k]):.2f}/{1e3 * np.median(acc[k]):.2f}" for k in keys
                )
            )
        print(f"{task}: {'; '.join(row)} (n={len(acc['physics'])} steps)", flush=True)


def towel(repeats: int = 5, steps: int = 20) -> None:
    """Physics per 0.1 s control step (25 steps of 4 ms, arm still, objects resting) of the
    towel scenes with the world's articulated towel and with a MuJoCo flex grid (9 × 8
    vertices), least of ``repeats`` runs of ``steps`` control steps, ms."""
    import mujoco as mj

    from vlmpc.worlds.ur5_table.scene import OBJECTS, TABLECLOTHS, build_mjcf

    for task in ("grasp_towel", "wipe_water"):
        row = []
        for kind in ("articulated", "flex"):
            xml = build_mjcf(OBJECTS[task], TABLECLOTHS["grey"], 0.004, kind)
            model = mj.MjModel.from_xml_string(xml)
            data = mj.MjData(model)
            for _ in range(25):
                mj.mj_step(model, data)
            best = np.inf
            for _ in range(repeats):
                t0 = time.perf_counter()
                for _ in range(steps * 25):
                    mj.mj_step(model, data)
                best = min(best, (time.perf_counter() - t0) / steps)
            row.append(f"{kind} {1e3 * best:.2f} ms")
        print(f"{task}: {', '.join(row)}", flush=True)


def flex_pinch() -> None:
    """A probe, outside the world: the flex towel (9 × 8 vertices) flat on the table under the
    open jaws at (0.5, 0); close with the fingertips 2 mm and 2.1 cm above the table, lift 14 cm,
    hold 0.5 s; the cloth's lowest and highest vertex, the pads' normal force on it, the cost."""
    import mujoco as mj

    from vlmpc.worlds.ur5_table.kinematics import Q_SEED, DlsIK
    from vlmpc.worlds.ur5_table.scene import (
        FINGER_OPEN,
        FINGER_PUSH,
        TABLECLOTHS,
        TCP_ABOVE_TIPS,
        build_mjcf,
    )

    for tip in (0.002, 0.021):
        model = mj.MjModel.from_xml_string(
            build_mjcf(("towel",), TABLECLOTHS["grey"], 0.004, "flex")
        )
        data = mj.MjData(model)
        ik = DlsIK(model)
        arm = np.array([model.joint(f"j{i}").qposadr[0] for i in range(1, 7)])
        fingers = np.array([model.joint(f"finger_{s}").qposadr[0] for s in ("left", "right")])

        q, _ = ik.solve(np.array([0.5, 0.0, 0.15]), Q_SEED, 80)
        data.qpos[arm], data.ctrl[:6] = q, q
        data.qpos[fingers], data.ctrl[6:8] = FINGER_OPEN, FINGER_OPEN
        for _ in range(100):
            mj.mj_step(model, data)
        grasp_z = tip + TCP_ABOVE_TIPS
        t0 = time.perf_counter()
        plan = [(z, True) for z in np.linspace(0.15, grasp_z, 6)] + [(grasp_z, False)] * 2
        plan += [(z, False) for z in np.linspace(grasp_z, 0.15, 6)] + [(0.15, False)] * 5
        for z, grip_open in plan:
            q, _ = ik.solve(np.array([0.5, 0.0, z]), data.ctrl[:6].copy(), 80)
            start = data.ctrl[:6].copy()
            data.ctrl[6:8] = FINGER_OPEN if grip_open else -FINGER_PUSH
            for k in range(25):
                data.ctrl[:6] = start + min(1.0, (k + 1) / 15) * (q - start)
                mj.mj_step(model, data)
        per_step = (time.perf_counter() - t0) / len(plan)
        pads = (model.geom("finger_left").id, model.geom("finger_right").id)
        force, pad_force = np.zeros(6), [0.0, 0.0]
        for i in range(data.ncon):
            c = data.contact[i]
            for j, g in enumerate(pads):
                if g in (c.geom1, c.geom2):
                    mj.mj_contactForce(model, data, i, force)
                    pad_force[j] += float(force[0])
        z = data.flexvert_xpos[:, 2]
        print(
            f"tips {100 * tip:.1f} cm up: cloth z {z.min():.3f}..{z.max():.3f} m after the lift, "
            f"pads {pad_force[0]:.1f} / {pad_force[1]:.1f} N, {1e3 * per_step:.1f} ms a control "
            "step",
            flush=True,
        )


def frames(towel: str = "flex", seed: int = 0) -> None:
    """The start, a grasp (lamp: the press) and the success of each task, 64 and 256 px."""
    FRAMES.mkdir(exist_ok=True)
    for task in _tasks(towel):
        env = UR5TableEnv(task, image_size=64, boxes=False, towel=towel)
        label = task if towel == "flex" else f"{task}-{towel}"
        obs = env.reset(seed=seed)
        shots = {"start": env.get_state()}
        solver = ScriptedSolver(task)
        for _ in range(EPISODE_STEPS):
            out = env.step(solver.act(obs))
            obs = out.observation
            moment = env.lamp_on if task == "turn_on_lamp" else env.held() is not None
            if "grasp" not in shots and moment:
                shots["grasp"] = env.get_state()
            if out.success:
                shots["success"] = env.get_state()
                break
        for name, state in shots.items():
            env.set_state(state)
            for size in (64, 256):
                path = FRAMES / f"{label}_{name}_{size}.png"
                Image.fromarray(env.render(size)).save(path, optimize=True)
        print(f"{task}: {', '.join(shots)} -> {FRAMES}", flush=True)
        env.close()


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "rates"
    kind = sys.argv[2] if len(sys.argv) > 2 else "flex"
    jobs = {"rates": rates, "cost": cost, "frames": frames}
    if what in jobs:
        jobs[what](kind)
    else:
        {"towel": towel, "flex": flex_pinch}[what]()
