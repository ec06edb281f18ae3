"""`vlmpc eval`: a benchmark suite under the VP² protocol, resumable and parallel.

One JSON file per episode under ``OUT/episodes/<method>/<task>/seed<S>-inst<J>.json``, written
atomically when the episode ends; rerunning the same command skips finished episodes.
``OUT/run.json`` records the configuration, the exact commands and the machine. Summarise with
`vlmpc report OUT`.
Examples::

    vlmpc eval --suite robodesk --tasks all --instances 30 --seeds 1 --method vlmpc --out runs/eval
    vlmpc eval --tasks push_red,push_blue --method vlmpc,vlmpc-rs,vp2-mppi --workers 2
    vlmpc eval --predictor simulator --vlm openai:gpt-4o --vlm-concurrency 2 --out runs/gpt4o
    vlmpc eval --ray-address auto --out /shared/runs/big       # needs: pip install 'vlmpc[ray]'
    vlmpc eval --suite toy --tasks all --instances 3 --samples 8 --horizon 3 --out runs/toy
    vlmpc eval --suite board --tasks all --instances 50 --predictor simulator --out runs/board
    vlmpc eval --tasks all --appearance-suite tablecloth3 --out runs/tablecloth   # paper §V-B
    vlmpc eval --tasks push_red --instances 2 --view web --out runs/watch  # needs vlmpc[view]

``--appearance-suite tablecloth3`` is the paper's protocol of three tablecloths changed every 10
trials: instance j runs on colour (j // 10) mod 3 of `vlmpc.appearance.TABLECLOTH3` (sand, navy,
moss), its goal image re-rendered in that look; `vlmpc report` then adds success per look.

A suite is a registered world and takes its defaults (goal kind, preset, episode length): the
block board, for instance, runs language instructions only, so vp2-mppi and vlmpc-pd (which need
a goal image) are refused there. The options shared with `vlmpc run` (`RunOptions`, including
``--config FILE`` and ``--planner.<dotted>``) have the same names and defaults in both.
``--view`` (one worker only) streams every episode to Rerun as its own recording (`vlmpc.view`;
a FILE.rrd target writes FILE-<method>-<task>-seed<S>-inst<J>.rrd per episode).
"""

from __future__ import annotations

import argparse
from typing import Any

from vlmpc.commands.options import (
    add_config_flag,
    add_dataclass_flags,
    add_planner_flags,
    collect_options,
)
from vlmpc.config import METHODS
from vlmpc.evaluation.options import RunOptions
from vlmpc.worlds import default_world


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--suite", default=default_world(), help=f"the world (default {default_world()})"
    )
    p.add_argument("--tasks", default="all", help="'all' or comma-separated task names")
    p.add_argument("--instances", type=int, default=30, help="instances per task (VP²: 30)")
    p.add_argument(
        "--first-instance",
        type=int,
        default=0,
        help="first instance j (default 0); 0-9 tune, a report set starts at 10",
    )
    p.add_argument(
        "--seeds", default="1", help="K for seeds 1..K (VP²: 4), or a comma-separated list"
    )
    p.add_argument(
        "--method", default="vlmpc", help=f"comma-separated, or 'all': {', '.join(METHODS)}"
    )
    add_config_flag(p)
    add_dataclass_flags(p, RunOptions)
    add_planner_flags(p)
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    p.add_argument("--threads", type=int, default=1, help="torch threads per worker (default 1)")
    p.add_argument("--ray-address", default=None, help="Ray cluster address, or 'local'")
    p.add_argument("--vlm-concurrency", type=int, default=4, help="cap on concurrent VLM calls")
    p.add_argument("--out", default="runs/eval", help="run directory (default runs/eval)")


def _seeds(text: str) -> tuple[int, ...]:
    try:
        if "," in text:
            return tuple(int(s) for s in text.split(",") if s.strip())
        count = int(text)
    except ValueError:
        raise ValueError(f"--seeds must be a count K or a list like 1,3; got {text!r}") from None
    if count < 1:
        raise ValueError(f"--seeds must be >= 1, got {count}")
    return tuple(range(1, count + 1))


def eval_config(args: argparse.Namespace) -> Any:
    """The `EvalConfig` the parsed options (and ``--config``) describe."""
    from vlmpc.evaluation.runner import EvalConfig, suite_tasks

    if args.tasks == "all":
        tasks = suite_tasks(args.suite)
    else:
        tasks = tuple(t.strip() for t in args.tasks.split(",") if t.strip())
    methods = (
        METHODS
        if args.method == "all"
        else tuple(m.strip() for m in args.method.split(",") if m.strip())
    )
    return EvalConfig(
        **collect_options(args, RunOptions),
        suite=args.suite,
        tasks=tuple(tasks),
        instances=args.instances,
        first_instance=args.first_instance,
        seeds=_seeds(args.seeds),
        methods=methods,
        workers=args.workers,
        ray_address=args.ray_address,
        vlm_concurrency=args.vlm_concurrency,
        threads=args.threads,
    )


def run(args: argparse.Namespace) -> int:
    import shlex
    import sys

    from vlmpc.atomic import check_writable_dir
    from vlmpc.evaluation.runner import Job, execute_job, run_eval

    config = eval_config(args)
    check_writable_dir(args.out, "--out")
    command = ["vlmpc", *sys.argv[1:]] if sys.argv[0].endswith("vlmpc") else list(sys.argv)

    def on_done(job: Job, summary: dict[str, Any]) -> None:
        mark = "success" if summary["success"] else "failure"
        print(
            f"{job.name}: {mark} in {summary['steps']} steps, {summary['wall_s']:.1f} s", flush=True
        )

    viewer = None
    runner = execute_job
    if config.view is not None:
        from functools import partial

        from vlmpc.view.cli import open_viewer

        viewer = open_viewer(config.view, "vlmpc eval", several=True)
        if viewer is None:
            return 2
        runner = partial(execute_job, observe=lambda episode: [viewer.logger(episode)])
    try:
        progress = run_eval(args.out, config, command, on_done=on_done, runner=runner)
    finally:
        if viewer is not None:
            viewer.close()
    for job, error in progress.failed:
        print(f"{job.name}: ERROR {error}", file=sys.stderr)
    print(
        f"{len(progress.done)} episodes run, {progress.skipped} already done, "
        f"{len(progress.failed)} failed, of {progress.total}; "
        f"`vlmpc report {shlex.quote(args.out)}`"
    )
    if viewer is not None:
        viewer.wait()
    return 1 if progress.failed else 0
