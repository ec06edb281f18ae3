"""`vlmpc eval`: a benchmark suite under the VP² protocol, resumable and parallel.

One JSON file per episode under ``OUT/episodes/<method>/<task>/seed<S>-inst<J>.json``, written
atomically when the episode ends; rerunning the same command skips finished episodes.
``OUT/run.json`` records the configuration, the exact commands and the machine. Summarise with
`vlmpc report OUT`.
Examples::

    vlmpc eval --suite robodesk --tasks all --instances 30 --seeds 1 --method vlmpc --out runs/eval
    vlmpc eval --tasks push_red,open_drawer --method vlmpc,vlmpc-rs,vp2-mppi --workers 2
    vlmpc eval --predictor simulator --vlm openai:gpt-4o --vlm-concurrency 2 --out runs/gpt4o
    vlmpc eval --ray-address auto --out /shared/runs/big       # needs: pip install 'vlmpc[ray]'
    vlmpc eval --suite toy --tasks all --instances 3 --samples 8 --horizon 3 --out runs/toy
    vlmpc eval --suite board --tasks all --instances 50 --predictor simulator --out runs/board

Suite "board" (the block board, language instructions only) takes preset "board", goal language
and 200 env steps unless told otherwise; vp2-mppi and vlmpc-pd need a goal image and are refused.
"""

from __future__ import annotations

import argparse
from typing import Any

from vlmpc.commands.run import METHODS, PRESETS, WORLDS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--suite", default="robodesk", choices=WORLDS)
    p.add_argument("--tasks", default="all", help="'all' or comma-separated task names")
    p.add_argument("--instances", type=int, default=30, help="instances per task (VP²: 30)")
    p.add_argument(
        "--seeds", default="1", help="K for seeds 1..K (VP²: 4), or a comma-separated list"
    )
    p.add_argument(
        "--method", default="vlmpc", help=f"comma-separated, or 'all': {', '.join(METHODS)}"
    )
    p.add_argument(
        "--goal", default=None, choices=("image", "language"), help="default image; board: language"
    )
    p.add_argument("--vlm", default="oracle", help="VLM spec: oracle | openai:MODEL | replay:DIR")
    p.add_argument("--predictor", default="dmvfn", choices=("dmvfn", "simulator"))
    p.add_argument(
        "--checkpoint", default=None, help="DMVFN-Act checkpoint dir (default: packaged)"
    )
    p.add_argument("--preset", default=None, choices=PRESETS, help="default cpu; board: board")
    p.add_argument("--samples", type=int, default=None, help="override the preset's N")
    p.add_argument("--horizon", type=int, default=None, help="override the preset's T")
    p.add_argument("--quality", default="fast", help="RoboDesk render quality (default fast)")
    p.add_argument("--goals", default="goals/robodesk", help="goal instances dir")
    p.add_argument(
        "--max-steps",
        type=int,
        default=None,
        help="env steps incl. the zero step (default 15; board: 200)",
    )
    p.add_argument(
        "--image-size", type=int, default=None, help="board: observation side (default 96)"
    )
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
    """The `EvalConfig` the parsed options describe."""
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
        suite=args.suite,
        tasks=tuple(tasks),
        instances=args.instances,
        seeds=_seeds(args.seeds),
        methods=methods,
        goal=args.goal,
        vlm=args.vlm,
        predictor=args.predictor,
        checkpoint=args.checkpoint,
        preset=args.preset,
        num_samples=args.samples,
        horizon=args.horizon,
        quality=args.quality,
        goals_dir=args.goals,
        max_steps=args.max_steps,
        workers=args.workers,
        ray_address=args.ray_address,
        vlm_concurrency=args.vlm_concurrency,
        threads=args.threads,
        image_size=args.image_size,
    )


def run(args: argparse.Namespace) -> int:
    import shlex
    import sys

    from vlmpc.evaluation.runner import Job, run_eval

    config = eval_config(args)
    command = ["vlmpc", *sys.argv[1:]] if sys.argv[0].endswith("vlmpc") else list(sys.argv)

    def on_done(job: Job, summary: dict[str, Any]) -> None:
        mark = "success" if summary["success"] else "failure"
        print(
            f"{job.name}: {mark} in {summary['steps']} steps, {summary['wall_s']:.1f} s", flush=True
        )

    progress = run_eval(args.out, config, command, on_done=on_done)
    for job, error in progress.failed:
        print(f"{job.name}: ERROR {error}", file=sys.stderr)
    print(
        f"{len(progress.done)} episodes run, {progress.skipped} already done, "
        f"{len(progress.failed)} failed, of {progress.total}; "
        f"`vlmpc report {shlex.quote(args.out)}`"
    )
    return 1 if progress.failed else 0
