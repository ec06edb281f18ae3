"""`vlmpc goals`: generate or verify a world's task instances (start state, goal image, goal state).

Every instance comes from a noisy scripted demonstration that succeeds: its start state, its
final frame as the goal image and its final state as the goal state (the VP² protocol). Worlds
that have goal files register how to make them (`vlmpc.worlds.World.load_goals`).
Examples::

    vlmpc goals --out goals/robodesk                        # 7 tasks × 30 instances
    vlmpc goals --out /tmp/g --tasks push_red --count 5
    vlmpc goals --verify                                    # re-check goals/robodesk
    vlmpc goals --env ur5_table --verify
    vlmpc goals --verify --out /tmp/g    # --tasks all: checks the files present, names the absent
    vlmpc goals --out goals/navy --tasks push_red --table-rgb 0.1,0.15,0.4   # another look

With ``--table-rgb`` / ``--light-scale`` (worlds with appearance options) the goal images are
rendered in that look (the demonstrations are the same: the look changes no physics) and the
file records the look, so that runs in another look know to re-render them (`vlmpc run
--goal-look`).
"""

from __future__ import annotations

import argparse
from functools import partial
from typing import Any


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--env", default=None, help="world (default robodesk)")
    p.add_argument("--out", default=None, help="goal directory (default: the world's goals dir)")
    p.add_argument("--tasks", default="all", help="comma-separated task names or 'all'")
    p.add_argument("--count", type=int, default=30, help="instances per task (default 30)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise", type=float, default=0.1, help="demo action noise std (default 0.1)")
    p.add_argument(
        "--demo-steps",
        type=int,
        default=None,
        help="demonstration step limit (default: the world's for the task; VP²: 15)",
    )
    p.add_argument("--max-tries", type=int, default=400, help="seeds tried per task (default 400)")
    p.add_argument("--verify", action="store_true", help="re-check every goal state")
    p.add_argument("--table-rgb", default=None, help="table colour R,G,B in [0, 1] of the images")
    p.add_argument("--light-scale", default=1.0, help="light strength factor in [0, 3]")


def _look(args: argparse.Namespace, spec: Any) -> Any:
    from vlmpc.appearance import Look, check_light, parse_rgb

    look = Look(parse_rgb(args.table_rgb), check_light(args.light_scale))
    if not look.is_default and not spec.appearance:
        raise ValueError(
            f"--table-rgb, --light-scale: the {spec.name} world has no appearance options"
        )
    return look


def run(args: argparse.Namespace) -> int:
    from rich.progress import Progress

    from vlmpc.worlds import default_world, get_world

    spec = get_world(args.env or default_world(), "--env")
    if not spec.supports("load_goals"):
        raise ValueError(f"the {spec.name} world has no goal files (its instances are seeds)")
    out = args.out or spec.goals_dir
    if out is None:
        raise ValueError(f"--out: the {spec.name} world has no default goals dir; give one")
    tasks = list(spec.tasks) if args.tasks == "all" else args.tasks.split(",")
    for t in tasks:
        spec.check_task(t, "--tasks")
    look = _look(args, spec)
    if args.verify:
        return _verify(spec, out, tasks, every_task=args.tasks == "all")
    # a limit given is passed on; else the world's generator picks its own (per task: RoboDesk
    # demonstrates open_drawer for up to 60 steps)
    with Progress() as bar:
        for t in tasks:
            job = bar.add_task(t, total=args.count)
            goals, failures = spec.generate_goals(
                task=t,
                count=args.count,
                seed=args.seed,
                noise=args.noise,
                max_tries=args.max_tries,
                on_instance=partial(bar.advance, job),
                demo_steps=args.demo_steps,
                look=None if look.is_default else look,  # only a world with looks gets one
            )
            path = spec.save_goals(directory=out, goals=goals)
            limit = getattr(goals, "demo_steps", args.demo_steps or spec.goal_demo_steps)
            bar.console.print(
                f"{t}: {len(goals)} instances ({failures} seeds failed, demo <= "
                f"{limit} steps, mean {goals.solve_steps.mean():.1f}; look "
                f"{look.label}) -> {path}"
            )
    return 0


def _verify(spec: Any, out: str, tasks: list[str], *, every_task: bool) -> int:
    """Re-checks the goal states of `tasks` in `out`; returns the exit code.

    With every task asked for (``--tasks all``) a folder may hold only some of them: the tasks
    whose files are present are verified and the absent ones named. Tasks named one by one must
    all have a file.

    Returns:
        0 when every file checked verifies (and, with ``--tasks all``, at least one was found);
        1 otherwise.
    """
    failed = 0
    absent: list[str] = []
    for t in tasks:
        try:
            goals = spec.load_goals(directory=out, task=t)
        except FileNotFoundError as err:  # report every task, then decide
            if every_task:
                absent.append(t)
            else:
                print(f"{t}: {err}")
                failed += 1
            continue
        bad = spec.verify_goals(goals=goals)
        failed += len(bad)
        print(
            f"{t}: {len(goals) - len(bad)}/{len(goals)} instances verify"
            + (f" (failing: {bad})" if bad else "")
        )
    if absent:
        print(f"no goal file in {out} for: {', '.join(absent)}")
    if every_task and len(absent) == len(tasks):
        print(f"{out}: no {spec.name} goal files to verify (run `vlmpc goals --out {out}`)")
        return 1
    return 1 if failed else 0
