"""`vlmpc report RUN_DIR`: tables and plots from a `vlmpc eval` run directory.

Writes ``RUN_DIR/report/report.md`` (success per task with 95 % Wilson intervals, time and planned
steps to success, VLM calls and latency per step, the ablation table; a header naming the VLM,
the predictor and checkpoint, the preset, the machine and the exact command), ``results.csv``,
``success_by_task.png`` (as the paper's Fig. 5) and ``ablation.png`` (as its Table III).
With ``--against OTHER_RUN`` it also writes ``comparison.md`` / ``comparison.csv``: the two runs
paired start by start (method, task, seed, instance): successes of each, starts only one solved,
and steps to success over the starts both solved. ``--across-seeds`` pairs by (method, task,
instance) instead: the same starts under another planner seed.
Examples::

    vlmpc report runs/eval
    vlmpc report runs/eval --out docs/results/robodesk-oracle
    vlmpc report runs/eval-p6 --against runs/eval-p4     # same starts, another checkpoint
    vlmpc report runs/seed2 --against runs/seed1 --across-seeds   # what the planner seed changes
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", help="a `vlmpc eval` run directory")
    p.add_argument("--out", default=None, help="output directory (default RUN_DIR/report)")
    p.add_argument(
        "--against", default=None, help="another run directory to compare with, start by start"
    )
    p.add_argument(
        "--across-seeds",
        action="store_true",
        help="with --against: pair by (method, task, instance), ignoring the planner seed",
    )


def run(args: argparse.Namespace) -> int:
    from vlmpc.evaluation.report import write_report

    if args.across_seeds and args.against is None:
        print("vlmpc report: error: --across-seeds needs --against OTHER_RUN")
        return 2

    paths = write_report(args.run_dir, args.out)
    print(paths["markdown"].read_text(encoding="utf-8"))
    if args.against is not None:
        from vlmpc.evaluation.compare import write_comparison

        try:
            compared = write_comparison(
                args.run_dir, args.against, paths["markdown"].parent, args.across_seeds
            )
        except ValueError as err:
            print(f"vlmpc report: error: --against: {err}")
            return 2
        print(compared["markdown"].read_text(encoding="utf-8"))
        paths = {**paths, **{f"comparison_{k}": v for k, v in compared.items()}}
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0
