"""The UR5 tabletop's scripted solvers with an arm model in place of the built-in arm.

For each task: seeds 0..S−1, the solver without action noise, 60 steps; prints one markdown
row a task (successes, steps to success, rejected starts, physics ms a step). Without FILE
the built-in arm runs (the same table for comparison). ``--frame PNG`` saves the 256 px start
frame of put_banana, seed 0.

    MUJOCO_GL=egl python docs/results/ur5_table/arm_model.py [FILE] [--seeds 30] [--frame PNG]
"""

from __future__ import annotations

import argparse
import time

import imageio.v3 as iio
import numpy as np

from vlmpc.worlds.ur5_table import WORLD
from vlmpc.worlds.ur5_table.arm_model import read_arm
from vlmpc.worlds.ur5_table.env import EPISODE_STEPS, TASKS, UR5TableEnv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?", default=None, help="arm model MJCF (default: built-in)")
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--frame", default=None, help="PNG of put_banana's start, seed 0")
    args = parser.parse_args()
    arm = None if args.file is None else read_arm(args.file)[0]
    print(
        "| task | success | steps to success (mean / max) | rejected (overlap / unreachable) "
        "| physics ms a step (median) |"
    )
    print("|---|---|---|---|---|")
    for task in TASKS:
        env = UR5TableEnv(task, arm=arm)
        if args.frame and task == "put_banana":
            env.reset(seed=0)
            iio.imwrite(args.frame, env.render(256))
        env.rejected_starts = {"overlap": 0, "unreachable": 0}
        wins: list[int] = []
        cost: list[float] = []
        for seed in range(args.seeds):
            solve = WORLD.scripted_policy(task=task)
            obs = env.reset(seed=seed)
            for k in range(EPISODE_STEPS):
                action = solve(obs)
                t0 = time.perf_counter()
                out = env.step(action)
                cost.append(float(env.last_step_timing.get("physics", time.perf_counter() - t0)))
                obs = out.observation
                if out.success:
                    wins.append(k + 1)
                    break
        steps = f"{np.mean(wins):.1f} / {max(wins)}" if wins else "-"
        rejected = f"{env.rejected_starts['overlap']} / {env.rejected_starts['unreachable']}"
        print(
            f"| {task} | {len(wins)}/{args.seeds} | {steps} | {rejected} | "
            f"{1000 * float(np.median(cost)):.2f} |"
        )
        env.close()


if __name__ == "__main__":
    main()
