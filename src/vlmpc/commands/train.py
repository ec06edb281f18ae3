"""`vlmpc train`: train or fine-tune DMVFN-Act on recorded episodes.

Examples::

    # stage 1: pre-train on broad data for 40 minutes of training time
    vlmpc train --data data/robodesk --out checkpoints/robodesk --width 0.5 --batch 16 --minutes 40
    # multi-step (autoregressive) fine-tuning from that checkpoint
    vlmpc train --data data/robodesk --init checkpoints/robodesk --multistep 3 --minutes 15 \\
        --out checkpoints/robodesk-ms3
    # stage 2 of the paper: adapt on 20 episodes of the target world
    vlmpc train --data data/target --init checkpoints/robodesk --max-episodes 20 --steps 500 \\
        --lr 1e-4 --out checkpoints/target
    # ... also across action spaces: the board's (dx, dy) from RoboDesk's 5 axes ("default" is
    # the shipped RoboDesk checkpoint)
    vlmpc train --data data/board --init default --max-episodes 20 --minutes 15 \\
        --out checkpoints/board-adapt

With ``--init`` from a checkpoint whose action axes differ from the data's, the action inputs are
re-mapped by axis name (`vlmpc.prediction.transfer`: namesakes keep their weights, others start at
zero) and the normalisation comes from the data; a different frame size is taken as it is (the
network is convolutional). The mapping is recorded in the checkpoint's meta ("action_mapping").

Rerunning a command whose --out already holds a run resumes it (model, optimizer, RNGs, schedule).
Ctrl-C or SIGTERM saves a checkpoint first. The run directory is a checkpoint usable by
`DMVFNActPredictor.load`; `metrics.jsonl` logs training and validation; `best/` keeps the best
validation checkpoint.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    data = p.add_argument_group("data")
    data.add_argument(
        "--data", type=Path, required=True, help="episode store (meta.json + episodes/)"
    )
    data.add_argument("--out", type=Path, required=True, help="run/checkpoint directory")
    data.add_argument(
        "--max-episodes", type=int, default=None, help="use the first N training episodes"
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
    opt.add_argument("--augment", action="store_true", help="photometric jitter (off by default)")
    opt.add_argument("--seed", type=int, default=0)
    run = p.add_argument_group("run")
    run.add_argument("--ckpt-every", type=int, default=200, help="checkpoint interval in steps")
    run.add_argument("--log-every", type=int, default=10)
    run.add_argument("--val-every", type=int, default=500)
    run.add_argument("--val-windows", type=int, default=256)
    run.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    run.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    # Spinning OpenMP workers collapse throughput ~7x when the 2 cores are shared (measured:
    # 247 vs 36 ms/frame); passive waiting costs little. Effective only before torch loads.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import numpy as np
    import torch

    from vlmpc.data.effector import WORLDS, effector_boxes
    from vlmpc.data.episodes import EpisodeStore
    from vlmpc.data.windows import WindowSet, load_episodes
    from vlmpc.prediction.checkpoint import load_checkpoint
    from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
    from vlmpc.prediction.normalization import ActionNorm
    from vlmpc.prediction.rollout import checkpoint_dir
    from vlmpc.training.losses import LossConfig
    from vlmpc.training.state import STATE_FILE
    from vlmpc.training.trainer import TrainConfig, Trainer

    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")
    torch.set_num_threads(args.threads)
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
        loss=LossConfig(motion_weight=args.motion_weight, effector_weight=args.effector_weight),
    )
    store = EpisodeStore(args.data)
    train_paths, val_paths = store.split(args.val_fraction, seed=0)
    if not train_paths:
        raise ValueError(f"no training episodes in {args.data}")
    episodes = load_episodes(train_paths, args.max_episodes)
    val_eps = load_episodes(val_paths) if val_paths else []
    first = episodes[0]
    size = int(first.frames.shape[1])
    dim = int(first.actions.shape[1])
    names = tuple(store.meta.get("action_names", ()))

    resuming = (args.out / STATE_FILE).is_file()
    norm: ActionNorm | None = None
    init_mapping: dict[str, str | None] | None = None
    if resuming:
        ckpt = load_checkpoint(args.out, device=args.device)
        model, norm = ckpt.model, ckpt.action_norm
        print(f"resuming {args.out} from step {ckpt.step}")
    elif args.init is not None:
        ckpt = load_checkpoint(checkpoint_dir(args.init), device=args.device)
        model, norm = ckpt.model, ckpt.action_norm
        source_names = norm.names or tuple(ckpt.meta.get("action_names", ()))
        if tuple(source_names) != names or norm.dim != dim or ckpt.config.image_size != size:
            from vlmpc.prediction.transfer import remap_actions

            if not names:
                raise ValueError(f"{args.data}/meta.json names no action axes to map --init onto")
            model, mapping = remap_actions(ckpt.model, source_names, names, image_size=size)
            model.to(args.device)
            norm = None  # the data's own normalisation, below
            init_mapping = mapping
            print(
                f"initialised from {args.init} (step {ckpt.step}), action inputs re-mapped by "
                f"name {mapping}, frames {ckpt.config.image_size} -> {size} px"
            )
        else:
            print(f"initialised from {args.init} (step {ckpt.step})")
        full_res = args.rgb_full_res_width
        if full_res is not None and full_res != model.config.rgb_full_res_width:
            from vlmpc.prediction.transfer import grow

            model = grow(model, rgb_full_res_width=full_res).to(args.device)
            print(f"grown by an RGB full-resolution stage of {full_res} channels")
    else:
        model = DMVFNAct(
            DMVFNActConfig(
                action_dim=dim,
                image_size=size,
                width=args.width,
                use_router=args.router,
                film=not args.no_film,
                rgb_head=not args.no_rgb_head,
                rgb_full_res_width=args.rgb_full_res_width or 0,
            )
        )
    if norm is None:
        if "action_low" in store.meta and "action_high" in store.meta:
            norm = ActionNorm.from_bounds(
                store.meta["action_low"], store.meta["action_high"], names
            )
        else:
            norm = ActionNorm.from_data(np.concatenate([e.actions for e in episodes]), names)
    if norm.dim != dim:
        raise ValueError(f"{args.data} has {dim} action axes but the checkpoint expects {norm.dim}")
    world = str(store.meta.get("world"))
    # projection, not segmentation: ≈ 17k frames would take minutes of renders per run
    boxes, val_boxes = None, None
    if args.effector_weight > 0:
        boxes = effector_boxes([e.states for e in episodes], world, size, "projection")
    if world in WORLDS and val_eps:
        val_boxes = effector_boxes([e.states for e in val_eps], world, size, "projection")
    train_set = WindowSet(
        episodes, horizon=args.multistep, start_windows=args.start_windows, boxes=boxes
    )
    val_set = WindowSet(val_eps, horizon=1, boxes=val_boxes) if val_eps else None
    meta = {
        "data": str(args.data),
        "world": store.meta.get("world"),
        "action_names": list(names),
        "train_episodes": len(episodes),
        "val_episodes": len(val_eps),
        "init": None if args.init is None else str(args.init),
    }
    if args.init is not None:  # "default" changes between releases: name the weights
        from vlmpc.prediction.checkpoint import checkpoint_identity

        meta["init_weights_sha256"] = checkpoint_identity(checkpoint_dir(args.init))[
            "weights_sha256"
        ]
    if init_mapping is not None:
        meta["action_mapping"] = dict(init_mapping)
    print(
        f"{len(episodes)} training episodes ({len(train_set)} windows), {len(val_eps)} held out; "
        f"model {model.num_parameters() / 1e6:.2f} M parameters"
    )

    progress_cb, bar = None, None
    if not args.no_progress:
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        bar = Progress(
            TextColumn("train"),
            BarColumn(),
            TextColumn("step {task.completed}"),
            TextColumn("{task.fields[info]}"),
            TimeElapsedColumn(),
        )
        task = bar.add_task("train", total=cfg.steps, info="")

        def progress_cb(step: int, total: int | None, info: dict[str, float]) -> None:
            bar.update(task, completed=step, info=f"loss {info['loss']:.4f} lr {info['lr']:.2e}")

    trainer = Trainer(model, norm, train_set, val_set, cfg, args.device, meta, progress_cb)
    if resuming:
        trainer.try_resume()
    if bar is not None:
        bar.start()
    try:
        result = trainer.run()
    finally:
        if bar is not None:
            bar.stop()
    state = "interrupted, checkpoint saved (rerun to resume)" if result.interrupted else "done"
    best = "n/a" if result.best_val is None else f"{result.best_val:.2f} dB"
    print(
        f"{state}: step {result.step}, loss {result.last_loss:.4f}, best val PSNR {best}, "
        f"{result.samples_per_s:.1f} samples/s; checkpoint in {args.out}"
    )
    return 130 if result.interrupted else 0
