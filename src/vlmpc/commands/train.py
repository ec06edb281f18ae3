"""`vlmpc train`: train or fine-tune DMVFN-Act on recorded episodes.

Examples::

    # stage 1: pre-train on broad data for 40 minutes of training time
    vlmpc train --data data/robodesk --out checkpoints/robodesk --width 0.5 --batch 16 --minutes 40
    # ... on several stores at once (e.g. the paper's three imported Open X-Embodiment subsets)
    vlmpc train --data data/oxe-ur5 --data data/oxe-pusht --data data/oxe-asu --minutes 240 \\
        --out checkpoints/oxe
    # multi-step (autoregressive) fine-tuning from that checkpoint
    vlmpc train --data data/robodesk --init checkpoints/robodesk --multistep 3 --minutes 15 \\
        --out checkpoints/robodesk-ms3
    # stage 2 of the paper: adapt on 20 episodes of the target world
    vlmpc train --data data/target --init checkpoints/robodesk --max-episodes 20 --steps 500 \\
        --lr 1e-4 --out checkpoints/target
    # rare events and still scenes: a quarter of every batch from windows where a light ring
    # toggles (with an L1 term on those pixels), 15 % still windows (vlmpc.training.batches)
    vlmpc train --data data/robodesk --data data/presses --init default --minutes 35 \\
        --event-fraction 0.25 --event-weight 2 --still-fraction 0.15 --out checkpoints/events
    # ... also across action spaces: the board's (dx, dy) from RoboDesk's 5 axes ("default" is
    # the shipped RoboDesk checkpoint)
    vlmpc train --data data/board --init default --max-episodes 20 --minutes 15 \\
        --out checkpoints/board-adapt

With ``--init`` from a checkpoint whose action axes differ from the data's, the action inputs are
re-mapped by axis name (`vlmpc.prediction.transfer`: namesakes keep their weights, others start at
zero) and the normalisation comes from the data; a different frame size is taken as it is (the
network is convolutional). The mapping is recorded in the checkpoint's meta ("action_mapping").

On several GPUs (or CPU processes), one process per device with torchrun; --batch is the global
batch, split evenly across the processes, and the run resumes under any world size::

    torchrun --nproc-per-node 4 -m vlmpc train --data data/oxe --out checkpoints/oxe \\
        --batch 64 --minutes 240 --device cuda

Rerunning a command whose --out already holds a run resumes it (model, optimizer, RNGs, schedule).
Ctrl-C or SIGTERM saves a checkpoint first. The run directory is a checkpoint usable by
`DMVFNActPredictor.load`; `metrics.jsonl` logs training and validation; `best/` keeps the best
validation checkpoint.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from vlmpc.training.batches import BatchMix


def add_arguments(p: argparse.ArgumentParser) -> None:
    data = p.add_argument_group("data")
    data.add_argument(
        "--data",
        type=Path,
        action="append",
        required=True,
        help="episode store (meta.json + episodes/); repeat to train on several at once (same "
        "frame size and action axes; windows drawn uniformly over all)",
    )
    data.add_argument("--out", type=Path, required=True, help="run/checkpoint directory")
    data.add_argument(
        "--max-episodes",
        type=int,
        default=None,
        help="use the first N training episodes (of each --data store)",
    )
    data.add_argument("--val-fraction", type=float, default=0.1, help="held-out episode fraction")
    data.add_argument(
        "--start-windows",
        action="store_true",
        help="also train on episode starts (first frame twice, zero past actions)",
    )
    model = p.add_argument_group("model (ignored with --init or when resuming)")
    model.add_argument("--width", type=float, default=1.0, help="width multiplier (0.5 = lighter)")
    model.add_argument("--router", action="store_true", help="use DMVFN's routing module")
    model.add_argument("--no-film", action="store_true", help="no FiLM action conditioning")
    model.add_argument("--no-rgb-head", action="store_true", help="no RGB synthesis head")
    model.add_argument(
        "--rgb-full-res-width",
        type=int,
        default=None,
        help="channels of the RGB head's full-resolution stage (default none); with --init it "
        "grows the initial network by that stage",
    )
    model.add_argument(
        "--init",
        type=Path,
        default=None,
        help="start from this checkpoint's weights ('default': the shipped RoboDesk one)",
    )
    opt = p.add_argument_group("optimisation")
    budget = opt.add_mutually_exclusive_group(required=True)
    budget.add_argument("--steps", type=int, help="optimizer steps")
    budget.add_argument("--minutes", type=float, help="training-time budget (time-based cosine)")
    opt.add_argument("--batch", type=int, default=16)
    opt.add_argument("--lr", type=float, default=5e-4, help="peak learning rate (AdamW)")
    opt.add_argument("--min-lr", type=float, default=1e-5)
    opt.add_argument("--warmup", type=int, default=200, help="warm-up steps")
    opt.add_argument("--weight-decay", type=float, default=1e-3)
    opt.add_argument(
        "--multistep",
        type=int,
        default=1,
        help="K >= 2: loss through a K-step autoregressive rollout",
    )
    opt.add_argument(
        "--motion-weight",
        type=float,
        default=1.0,
        help="weight of the L1 term on pixels that move (0 = DMVFN's loss only)",
    )
    opt.add_argument(
        "--effector-weight",
        type=float,
        default=0.0,
        help="weight of an L1 term inside the end-effector box (RoboDesk, board; default 0)",
    )
    opt.add_argument(
        "--event-weight",
        type=float,
        default=0.0,
        help="weight of an L1 term on the pixels where an event shows (RoboDesk: a light ring "
        "toggling; default 0)",
    )
    opt.add_argument(
        "--event-fraction",
        type=float,
        default=0.0,
        help="share of every batch drawn from windows with an event in their targets, in [0, 1) "
        "(default 0)",
    )
    opt.add_argument(
        "--still-fraction",
        type=float,
        default=0.0,
        help="share of every batch made still windows (a frame held, hold actions), in [0, 1) "
        "(default 0)",
    )
    opt.add_argument("--augment", action="store_true", help="photometric jitter (off by default)")
    opt.add_argument("--seed", type=int, default=0)
    run = p.add_argument_group("run")
    run.add_argument("--ckpt-every", type=int, default=200, help="checkpoint interval in steps")
    run.add_argument("--log-every", type=int, default=10)
    run.add_argument("--val-every", type=int, default=500)
    run.add_argument("--val-windows", type=int, default=256)
    run.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    run.add_argument(
        "--device",
        default="auto",
        help="auto (CUDA when present), cpu, cuda or cuda:K; under torchrun each rank takes "
        "GPU LOCAL_RANK",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    # Spinning OpenMP workers collapse throughput ~7x when the 2 cores are shared (measured:
    # 247 vs 36 ms/frame); passive waiting costs little. Effective only before torch loads.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import torch

    from vlmpc.devices import resolve_device
    from vlmpc.training.distributed import Distributed
    from vlmpc.training.losses import LossConfig
    from vlmpc.training.setup import (
        ModelChoice,
        build_model,
        hold_axis,
        load_run_data,
        make_norm,
        make_windows,
    )
    from vlmpc.training.state import STATE_FILE
    from vlmpc.training.trainer import TrainConfig, Trainer

    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")
    torch.set_num_threads(args.threads)
    dist = Distributed.from_env(resolve_device(args.device))  # torchrun: one process per rank
    device = dist.device_for(resolve_device(args.device))
    say = print if dist.main else (lambda *a, **k: None)
    try:
        cfg = TrainConfig(
            out=args.out,
            steps=args.steps,
            minutes=args.minutes,
            batch=args.batch,
            lr=args.lr,
            min_lr=args.min_lr,
            warmup=args.warmup,
            weight_decay=args.weight_decay,
            multistep=args.multistep,
            ckpt_every=args.ckpt_every,
            log_every=args.log_every,
            val_every=args.val_every,
            val_windows=args.val_windows,
            augment=args.augment,
            seed=args.seed,
            loss=LossConfig(
                motion_weight=args.motion_weight,
                effector_weight=args.effector_weight,
                event_weight=args.event_weight,
            ),
        )
        mix = _mix(args)  # bad shares fail before any episode is read
        data = load_run_data(args.data, args.max_episodes, args.val_fraction)
        cfg.mix = dataclasses.replace(mix, hold_axis=hold_axis(data))
        resuming = (args.out / STATE_FILE).is_file()
        choice = ModelChoice(
            width=args.width,
            router=args.router,
            film=not args.no_film,
            rgb_head=not args.no_rgb_head,
            rgb_full_res_width=args.rgb_full_res_width,
            init=args.init,
            resume_from=args.out if resuming else None,
            seed=args.seed,
        )
        model, norm, init_meta = build_model(choice, data, device)
        for note in choice.notes:
            say(note)
        norm = make_norm(data, norm)
        events = args.event_weight > 0 or args.event_fraction > 0
        train_set, val_set = make_windows(
            data, args.multistep, args.start_windows, args.effector_weight, events
        )
        meta = {
            # one store: its path, as before; several: the list
            "data": str(args.data[0]) if len(args.data) == 1 else [str(d) for d in args.data],
            "world": data.world,
            "action_names": list(data.names),
            "train_episodes": len(data.train),
            "val_episodes": len(data.val),
            "init": None if args.init is None else str(args.init),
            "device": str(device),
            "world_size": dist.world,
            **init_meta,
        }
        say(
            f"{len(data.train)} training episodes ({len(train_set)} windows), {len(data.val)} "
            f"held out; model {model.num_parameters() / 1e6:.2f} M parameters on {device}"
            + (f", {dist.world} processes" if dist.active else "")
        )
        bar, progress_cb = (
            _progress_bar(cfg.steps) if dist.main and not args.no_progress else (None, None)
        )
        trainer = Trainer(
            model, norm, train_set, val_set, cfg, device, meta, progress_cb, dist=dist
        )
        if resuming:
            trainer.try_resume()
        if bar is not None:
            bar.start()
        try:
            result = trainer.run()
        finally:
            if bar is not None:
                bar.stop()
    finally:
        dist.close()
    state = "interrupted, checkpoint saved (rerun to resume)" if result.interrupted else "done"
    best = "n/a" if result.best_val is None else f"{result.best_val:.2f} dB"
    say(
        f"{state}: step {result.step}, loss {result.last_loss:.4f}, best val PSNR {best}, "
        f"{result.samples_per_s:.1f} samples/s; checkpoint in {args.out}"
    )
    return 130 if result.interrupted else 0


def _mix(args: argparse.Namespace) -> BatchMix:
    """The batch shares, checked with errors that name the flags."""
    from vlmpc.training.batches import BatchMix

    for name in ("still_fraction", "event_fraction"):
        value = getattr(args, name)
        if not 0.0 <= value < 1.0:
            flag = "--" + name.replace("_", "-")
            raise ValueError(f"{flag} must be in [0, 1), got {value}")
    return BatchMix(args.still_fraction, args.event_fraction)


def _progress_bar(total: int | None) -> tuple[Any, Any]:
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(
        TextColumn("train"),
        BarColumn(),
        TextColumn("step {task.completed}"),
        TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(),
    )
    task = bar.add_task("train", total=total, info="")

    def update(step: int, steps: int | None, info: dict[str, float]) -> None:
        bar.update(task, completed=step, info=f"loss {info['loss']:.4f} lr {info['lr']:.2e}")

    return bar, update
