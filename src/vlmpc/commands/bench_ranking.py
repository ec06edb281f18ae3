"""`vlmpc bench ranking`: does the cost rank the candidates as their true futures and the task do?

Runs each (task, instance) episode with the planner and, at the planned ``--steps``, scores the
same N candidates on DMVFN-Act's and on the simulator's futures and grades them by the task
distance of the state each reaches (privileged, grading only; `vlmpc.evaluation.bench_ranking`).
Prints a table per state and the means; ``--json FILE`` keeps every state's metrics. The default
instances start at 10 (the report set; 0–9 tune). Examples::

    vlmpc bench ranking --tasks push_red,flat_block_off_table --instances 2 --steps 1,4,7
    vlmpc bench ranking --vlm synthetic:gpt4o --tasks push_red --instances 1 --steps 1,2
    vlmpc bench ranking --env ur5_table --tasks put_banana --samples 20 --steps 2,6
    vlmpc bench ranking --drive direction --checkpoint DIR --steps 1,3,5

With ``--drive direction`` the VLM's direction alone acts between the ranked steps, so runs with
two checkpoints (or two cost settings) rank the same candidates at the same states.
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "do the cost terms rank candidates as their true futures and the task do?"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from vlmpc.commands.options import add_config_flag, add_dataclass_flags, add_planner_flags
    from vlmpc.evaluation.options import EpisodeConfig

    p.description = __doc__
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("--tasks", default=None, help="comma-separated tasks (default: the world's)")
    p.add_argument("--instances", type=int, default=2, help="instances per task (default 2)")
    p.add_argument(
        "--first-instance", type=int, default=10, help="first instance (default 10: report set)"
    )
    p.add_argument("--steps", default="1,4,7", help="planned steps to rank at (default 1,4,7)")
    p.add_argument("--json", default=None, help="write every state's metrics to this JSON file")
    p.add_argument(
        "--drive",
        choices=("planner", "direction"),
        default="planner",
        help="who acts between ranked steps: the benched planner (default) or the VLM's "
        "direction alone, so that two checkpoints or costs are ranked on the same states "
        "(not with vlmpc-rs)",
    )
    add_config_flag(p)
    add_dataclass_flags(p, EpisodeConfig, exclude=("task", "instance", "max_steps"))
    add_planner_flags(p)


def _steps(text: str) -> list[int]:
    try:
        steps = sorted({int(s) for s in text.split(",") if s.strip()})
    except ValueError:
        raise ValueError(f"--steps must be planned steps like 1,4,7; got {text!r}") from None
    if not steps or steps[0] < 1:
        raise ValueError(f"--steps must be planned steps >= 1, got {text!r}")
    return steps


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from vlmpc.atomic import write_json_atomic
    from vlmpc.commands.options import collect_options
    from vlmpc.evaluation.bench_ranking import RankedState, rank_states, summarise
    from vlmpc.evaluation.options import EpisodeConfig

    steps = _steps(args.steps)
    if args.instances < 1 or args.first_instance < 0:
        raise ValueError("--instances must be >= 1 and --first-instance >= 0")
    fields = collect_options(args, EpisodeConfig)
    world = EpisodeConfig(**fields).world
    tasks = args.tasks.split(",") if args.tasks else list(world.tasks)
    for t in tasks:
        world.check_task(t, "--tasks")
    console = Console(width=150)
    table = Table(title="candidate ranking: Spearman ρ with the task distance (higher = right)")
    columns = (
        "task", "inst", "step", "w_D", "ρ pixel pred", "ρ pixel true", "ρ know pred",
        "ρ know true", "ρ C pred", "ρ C true", "ρ pixel pred~true", "regret pick",
        "regret true-future pick", "regret random",
    )  # fmt: skip
    for c in columns:
        table.add_column(c)
    states: list[RankedState] = []

    def row(s: RankedState) -> None:
        m = s.metrics
        keys = (
            "rho_pixel_predicted", "rho_pixel_simulated", "rho_knowledge_predicted",
            "rho_knowledge_simulated", "rho_total_predicted", "rho_total_simulated",
            "rho_pixel_predicted_vs_simulated", "regret_planner", "regret_true_futures",
            "regret_random",
        )  # fmt: skip
        table.add_row(s.task, str(s.instance), str(s.step), f"{s.w_pixel:g}",
                      *(f"{m[k]:.2f}" for k in keys))  # fmt: skip
        console.print(
            f"{s.task} instance {s.instance} step {s.step}: {len(s.true_distance)} ranked"
        )

    def save() -> None:  # after every state, so an interrupted bench keeps what it ranked
        if not args.json:
            return
        record = {
            "config": {k: str(v) for k, v in fields.items()},
            "tasks": tasks,
            "instances": [args.first_instance, args.first_instance + args.instances - 1],
            "steps": steps,
            "drive": args.drive,
            "mean": summarise(states),
            "states": [
                {
                    "task": s.task,
                    "instance": s.instance,
                    "step": s.step,
                    "w_pixel": s.w_pixel,
                    **s.metrics,
                }
                for s in states
            ],
        }
        write_json_atomic(Path(args.json), record, indent=2)

    for task in tasks:
        for j in range(args.first_instance, args.first_instance + args.instances):
            config = EpisodeConfig(**{**fields, "task": task, "instance": j})
            for s in rank_states(config, steps, drive=args.drive):
                states.append(s)
                row(s)
                save()
    console.print(table)
    console.print({k: round(v, 3) for k, v in summarise(states).items()})
    return 0
