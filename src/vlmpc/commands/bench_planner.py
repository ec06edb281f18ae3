"""`vlmpc bench planner`: seconds per planning stage (VLM, sampling, prediction, tracking, cost).

For each preset, builds the episode of ``--task``/``--instance`` through the composition root,
resets to the instance's start state, takes the zero-action step, plans once to warm up and then
``--steps`` more times from the same state, and prints the mean seconds per stage and in all.
``--checkpoint untrained`` times DMVFN-Act with fresh weights when no trained checkpoint exists
(the latency of the default architecture; the plans themselves mean nothing). Examples::

    vlmpc bench planner                                  # cpu and paper presets, DMVFN-Act
    vlmpc bench planner --checkpoint untrained --steps 2
    vlmpc bench planner --presets cpu --predictor simulator --steps 1
    vlmpc bench planner --env toy --task avoid --presets cpu
"""

from __future__ import annotations

import argparse
from typing import Any

STAGES = ("vlm", "sampling", "prediction", "tracking", "cost")


def add_arguments(p: argparse.ArgumentParser) -> None:
    from vlmpc.commands.run import add_episode_arguments
    from vlmpc.config import METHODS

    p.description = __doc__
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    add_episode_arguments(p, single=False)
    p.add_argument(
        "--task",
        default="flat_block_off_table",
        help="task (default flat_block_off_table: a multi-stage task, every stage runs)",
    )
    p.add_argument("--instance", type=int, default=0, help="goal instance j (default 0)")
    p.add_argument("--method", default="vlmpc", choices=METHODS)
    p.add_argument("--presets", default="cpu,paper", help="comma-separated (default cpu,paper)")
    p.add_argument("--steps", type=int, default=3, help="timed plans per preset (default 3)")
    p.add_argument("--threads", type=int, default=2, help="torch threads (default 2)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default=None, help="also write the numbers to this JSON file")


def bench_preset(args: argparse.Namespace, preset: str) -> dict[str, Any]:
    """Mean seconds per stage of ``args.steps`` plans under ``preset``."""
    import numpy as np

    from vlmpc.commands.run import episode_config
    from vlmpc.evaluation.compose import build_episode

    config = episode_config(args, preset=preset, max_steps=2)
    episode = build_episode(config)
    try:
        env, planner = episode.env, episode.planner
        env.reset(state=episode.reset_state)
        obs = env.step(env.action_space.zeros()).observation
        past = np.zeros((2, env.action_space.dim))
        mu_sub = planner.initial_mu_sub()
        rng = episode.rng()
        planner.plan(obs, obs.image, past, episode.task, mu_sub, rng)  # warm-up
        rows = []
        for _ in range(args.steps):
            plan, _ = planner.plan(obs, obs.image, past, episode.task, mu_sub, rng)
            rows.append([plan.timings.get(s, 0.0) for s in STAGES])
    finally:
        episode.close()
    mean = np.mean(np.asarray(rows), axis=0)
    d = episode.description
    return {
        "preset": preset,
        "num_samples": d["num_samples"],
        "horizon": d["horizon"],
        "predictor": d["predictor_kind"],
        "vlm_name": d["vlm"],  # "vlm" is the φ stage's time below
        "steps": args.steps,
        **{s: float(v) for s, v in zip(STAGES, mean, strict=True)},
        "total": float(mean.sum()),
    }


def run(args: argparse.Namespace) -> int:
    import json
    import platform

    import torch
    from rich.console import Console
    from rich.table import Table

    if args.steps < 1:
        raise ValueError(f"--steps must be >= 1, got {args.steps}")
    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")
    torch.set_num_threads(args.threads)
    presets = [p.strip() for p in args.presets.split(",") if p.strip()]
    results = [bench_preset(args, p) for p in presets]
    title = (
        f"Planner latency per step, s (mean of {args.steps}; {args.env} {args.task}, "
        f"{args.method}, VLM {results[0]['vlm_name']}, {results[0]['predictor']}, "
        f"{args.threads} threads, "
        f"{platform.node()})"
    )
    table = Table(title=title)
    for col in ("preset", "N", "T", *STAGES, "total"):
        table.add_column(col)
    for r in results:
        table.add_row(
            r["preset"],
            str(r["num_samples"]),
            str(r["horizon"]),
            *(f"{r[s]:.3f}" for s in STAGES),
            f"{r['total']:.3f}",
        )
    Console(width=140).print(table)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"threads": args.threads, "results": results}, f, indent=1)
    return 0
