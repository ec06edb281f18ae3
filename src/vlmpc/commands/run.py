"""`vlmpc run`: one VLMPC episode, recorded for inspection.

Writes under ``--out``: ``episode.mp4`` (observations with the φ_C boxes and the executed action),
``episode.json`` (the summary and every step's PlanResult without videos) and
``steps/step_KK.png`` (O_t, the goal, the best and the worst predicted videos with their costs,
as the paper's Fig. 6). The episode follows the VP² protocol: reset to the instance's start state,
one zero-action step, then planned steps up to ``--max-steps`` env steps in all. On the block
board (``--env board``) a task is a language instruction (sampled per ``--instance``, or given
with ``--instruction``), there is no goal image (w_D = 0: the knowledge cost only), the planner
preset is "board" (2 cm sign steps in metres) and an episode has at most 200 env steps, as in
Language Table's evaluation. Examples::

    vlmpc run --task open_drawer --out runs/drawer
    vlmpc run --task push_red --goal language --vlm openai:gpt-4o --predictor dmvfn
    vlmpc run --task push_green --predictor simulator --preset cpu --max-steps 4
    vlmpc run --env toy --task avoid --samples 16 --horizon 3 --out runs/toy
    vlmpc run --env board --task block_to_area --seed 1 --predictor simulator --out runs/board
    vlmpc run --env board --instruction "push the red moon to the top left corner" \
        --predictor dmvfn --checkpoint checkpoints/board-adapt --out runs/board-moon
"""

from __future__ import annotations

import argparse
from typing import Any

# The methods, worlds and presets, repeated here so that `--help` needs no heavy import.
METHODS = ("vlmpc", "vlmpc-rs", "vlmpc-pd", "vlmpc-vs", "vp2-mppi")
WORLDS = ("robodesk", "board", "toy")
PRESETS = ("cpu", "paper", "board")


def add_episode_arguments(p: argparse.ArgumentParser, single: bool = True) -> None:
    """The options that define an episode, shared by `vlmpc run` and `vlmpc bench planner`."""
    p.add_argument("--env", default="robodesk", choices=WORLDS)
    if single:
        p.add_argument(
            "--task",
            default=None,
            help="task (default: open_drawer; board: the instruction's kind, or block_to_area)",
        )
        p.add_argument(
            "--instance", type=int, default=0, help="goal instance j (board: reset seed; 0)"
        )
        p.add_argument("--method", default="vlmpc", choices=METHODS)
        p.add_argument("--preset", default=None, choices=PRESETS, help="default: cpu; board: board")
        p.add_argument("--seed", type=int, default=0, help="planner seed S (default 0)")
    p.add_argument(
        "--goal", default=None, choices=("image", "language"), help="default image; board: language"
    )
    p.add_argument("--instruction", default=None, help="board: a fixed instruction")
    p.add_argument(
        "--image-size", type=int, default=None, help="board: observation side (default 96)"
    )
    p.add_argument("--vlm", default="oracle", help="VLM spec: oracle | openai:MODEL | replay:DIR")
    p.add_argument("--predictor", default="dmvfn", choices=("dmvfn", "simulator"))
    p.add_argument(
        "--checkpoint", default=None, help="DMVFN-Act checkpoint dir (default: packaged)"
    )
    p.add_argument("--goals", default="goals/robodesk", help="goal instances dir")
    p.add_argument("--samples", type=int, default=None, help="override the preset's N")
    p.add_argument("--horizon", type=int, default=None, help="override the preset's T")
    p.add_argument("--quality", default="fast", help="RoboDesk render quality (default fast)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_episode_arguments(p)
    p.add_argument(
        "--max-steps",
        type=int,
        default=None,
        help="env steps incl. the zero step (default 15; board: 200)",
    )
    p.add_argument("--out", default="runs/run", help="output directory (default runs/run)")
    p.add_argument("--no-figures", action="store_true", help="skip the per-step PNGs")
    p.add_argument("--vlm-cache", default=None, help="reply cache dir for network VLMs")


def episode_config(args: argparse.Namespace, **overrides: Any) -> Any:
    """The `EpisodeConfig` the parsed options describe."""
    from vlmpc.evaluation.compose import EpisodeConfig

    fields: dict[str, Any] = {
        "env": args.env,
        "task": args.task,
        "goal": args.goal,
        "vlm": args.vlm,
        "predictor": args.predictor,
        "checkpoint": args.checkpoint,
        "preset": getattr(args, "preset", None),
        "method": args.method,
        "instance": args.instance,
        "goals_dir": args.goals,
        "seed": args.seed,
        "num_samples": args.samples,
        "horizon": args.horizon,
        "quality": args.quality,
        "instruction": getattr(args, "instruction", None),
        "image_size": getattr(args, "image_size", None),
    }
    fields.update(overrides)
    return EpisodeConfig(**fields)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from vlmpc.evaluation.compose import build_episode
    from vlmpc.evaluation.record import play

    config = episode_config(args, max_steps=args.max_steps, vlm_cache=args.vlm_cache)
    episode = build_episode(config)
    out = Path(args.out)
    try:
        summary = play(episode, out, figures=not args.no_figures)
    finally:
        episode.close()
    d = episode.description
    print(
        f"{config.task} instance {config.instance} ({config.method}, VLM {d['vlm']}, "
        f"predictor {d['predictor']}, N={d['num_samples']} T={d['horizon']}): "
        f"success={summary['success']} after {summary['steps']} steps "
        f"({summary['stop_reason']}), {summary['wall_s']:.1f} s; wrote {out}/episode.mp4, "
        "episode.json" + ("" if args.no_figures else ", steps/*.png")
    )
    return 0
