"""DMVFN-Act training loop: teacher forcing or multi-step rollout, validation, resumable runs.

The run directory ``out`` is itself an inference checkpoint (config.json, model.safetensors,
action_norm.json; see `vlmpc.prediction.checkpoint`) plus resume files (`vlmpc.training.state`),
``metrics.jsonl`` (one JSON object per log/validation event) and ``best/`` (the checkpoint with
the best validation PSNR). A checkpoint is written every ``ckpt_every`` steps, at the end, and
when SIGINT/SIGTERM arrives; rerunning the same command resumes from the last one.

Stages (paper §IV-A, two-stage training): pre-train on broad data, then adapt with
``init=<checkpoint>`` and ``max_episodes=20``; optionally ``multistep=K`` fine-tunes through the
autoregressive rollout of K steps (the loss is averaged over the K predicted frames).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from vlmpc.data.effector import union_boxes
from vlmpc.data.windows import ClipBatch, WindowSet
from vlmpc.devices import keep_freed_memory
from vlmpc.prediction.checkpoint import load_checkpoint, save_checkpoint
from vlmpc.prediction.dmvfn_act import DMVFNAct
from vlmpc.prediction.metrics import box_masks, psnr
from vlmpc.prediction.normalization import ActionNorm
from vlmpc.training.batches import BatchMix, draw, rows
from vlmpc.training.distributed import Distributed, StopFlag
from vlmpc.training.losses import LossConfig, prediction_loss
from vlmpc.training.schedule import WarmupCosine
from vlmpc.training.state import STATE_FILE, TrainState, load_train_state, save_train_state

__all__ = ["TrainConfig", "TrainResult", "Trainer"]


@dataclass
class TrainConfig:
    """Options of one training run (see `vlmpc train --help` for the CLI names).

    Attributes:
        out: run directory (checkpoint + logs).
        steps: optimizer steps; or None with ``minutes``.
        minutes: training-time budget; the cosine follows elapsed time / budget.
        batch: windows per step.
        lr, min_lr, warmup, weight_decay: AdamW and the warm-up + cosine schedule.
        multistep: K; 1 = teacher-forced triplets, K >= 2 = loss through a K-step rollout.
        ckpt_every, log_every, val_every: intervals in steps.
        val_windows: validation windows evaluated (spread evenly over the held-out set).
        grad_clip: max gradient norm (0 disables).
        augment: batched photometric jitter (brightness/contrast); no geometric transforms,
            since those would have to transform the actions too.
        seed: seeds the numpy and torch generators of this run.
        loss: loss weights.
        mix: shares of event and still windows in every batch (`vlmpc.training.batches`).
    """

    out: Path
    steps: int | None = None
    minutes: float | None = None
    batch: int = 16
    lr: float = 5e-4
    min_lr: float = 1e-5
    warmup: int = 200
    weight_decay: float = 1e-3
    multistep: int = 1
    ckpt_every: int = 200
    log_every: int = 10
    val_every: int = 500
    val_windows: int = 256
    grad_clip: float = 1.0
    augment: bool = False
    seed: int = 0
    loss: LossConfig = field(default_factory=LossConfig)
    mix: BatchMix = field(default_factory=BatchMix)

    def __post_init__(self) -> None:
        if (self.steps is None) == (self.minutes is None):
            raise ValueError("give exactly one of steps or minutes")
        if self.steps is not None and self.steps < 1:
            raise ValueError(f"steps must be >= 1, got {self.steps}")
        if self.minutes is not None and not 0 < self.minutes <= 7 * 24 * 60:
            raise ValueError(f"minutes must be in (0, 10080], got {self.minutes}")
        if not 1 <= self.batch <= 4096:
            raise ValueError(f"batch must be in [1, 4096], got {self.batch}")
        if not 1 <= self.multistep <= 20:
            raise ValueError(f"multistep must be in [1, 20], got {self.multistep}")
        for name in ("ckpt_every", "log_every", "val_every", "val_windows"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.grad_clip < 0:
            raise ValueError(f"grad_clip must be >= 0, got {self.grad_clip}")
        self.out = Path(self.out)

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["out"] = str(self.out)
        return data


@dataclass
class TrainResult:
    step: int
    interrupted: bool
    last_loss: float
    best_val: float | None
    samples_per_s: float


class Trainer:
    """Trains one DMVFN-Act model on in-RAM windows.

    Args:
        model: the network (freshly built, or loaded from ``--init``).
        action_norm: normalisation stored with every checkpoint.
        train_set: training windows (horizon = ``config.multistep``).
        val_set: held-out windows (horizon 1), or None.
        config: run options.
        device: where to train.
        meta: provenance written into every checkpoint's config.json.
        progress: called with (step, total or None, info dict) after every step (progress bar).
    """

    def __init__(
        self,
        model: DMVFNAct,
        action_norm: ActionNorm,
        train_set: WindowSet,
        val_set: WindowSet | None,
        config: TrainConfig,
        device: str | torch.device = "cpu",
        meta: dict[str, Any] | None = None,
        progress: Callable[[int, int | None, dict[str, float]], None] | None = None,
        dist: Distributed | None = None,
    ):
        if train_set.horizon != config.multistep:
            raise ValueError(
                f"train_set horizon {train_set.horizon} must equal multistep {config.multistep}"
            )
        if config.loss.effector_weight > 0 and train_set.boxes is None:
            raise ValueError("loss.effector_weight > 0 needs a train_set built with boxes")
        if config.loss.event_weight > 0 and train_set.events is None:
            raise ValueError("loss.event_weight > 0 needs a train_set built with events")
        if train_set.action_dim != model.config.action_dim:
            raise ValueError(
                f"data has {train_set.action_dim} action axes, the model expects "
                f"{model.config.action_dim}"
            )
        size = model.config.image_size
        if train_set.image_shape != (size, size, 3):
            raise ValueError(
                f"data frames are {train_set.image_shape}, the model expects ({size}, {size}, 3)"
            )
        keep_freed_memory()  # activations freed and page-faulted back every step (devices.py)
        self.dist = dist or Distributed()
        self.device = self.dist.device_for(torch.device(device))
        self.model = model.to(self.device)
        self.local = self.dist.local_slice(config.batch)  # raises if batch % world != 0
        # what the training step calls: DDP averages gradients over ranks (a no-op alone)
        self.net: torch.nn.Module = self.model
        if self.dist.active:
            from torch.nn.parallel import DistributedDataParallel

            self.net = DistributedDataParallel(
                self.model,
                device_ids=[self.device.index] if self.device.type == "cuda" else None,
                # the router skips blocks per sample: their weights may get no gradient
                find_unused_parameters=model.config.use_router,
            )
        self.norm = action_norm
        self.train_set = train_set
        self.val_set = val_set
        self.cfg = config
        self.meta = meta or {}
        self.progress = progress
        self.optimizer = torch.optim.AdamW(
            self.model.parameters(), lr=config.lr, weight_decay=config.weight_decay
        )
        self.schedule = WarmupCosine(config.lr, min(config.min_lr, config.lr), config.warmup)
        self.rng = np.random.default_rng(config.seed)
        self.gen = torch.Generator().manual_seed(config.seed)
        self.state = TrainState(
            stage="multistep" if config.multistep > 1 else "teacher", args=config.to_json()
        )
        self.metrics_path = config.out / "metrics.jsonl"

    # -- persistence -------------------------------------------------------------------------

    def try_resume(self) -> bool:
        """Restores model, optimizer, RNGs and progress from ``out`` if a run was saved there."""
        out = self.cfg.out
        if not (out / STATE_FILE).is_file():
            return False
        ckpt = load_checkpoint(out, device=self.device)
        if ckpt.config != self.model.config:
            raise ValueError(
                f"{out} holds a run with a different architecture ({ckpt.config}); use a new "
                "--out or the same model options"
            )
        self.model.load_state_dict(ckpt.model.state_dict())
        self.state = load_train_state(out, self.optimizer, self.rng, self.gen)
        self.state.args = self.cfg.to_json()
        return True

    def save(self, directory: Path | None = None) -> None:
        if not self.dist.main:  # rank 0 writes for everyone (same weights after every step)
            return
        out = directory or self.cfg.out
        meta = {**self.meta, "stage": self.state.stage, "elapsed_s": round(self.state.elapsed_s, 1)}
        save_checkpoint(out, self.model, self.norm, step=self.state.step, meta=meta)
        if directory is None:
            save_train_state(out, self.state, self.optimizer, self.rng, self.gen)

    def _log(self, record: dict[str, Any]) -> None:
        if not self.dist.main:
            return
        self.metrics_path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.metrics_path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(record) + "\n")

    # -- one step ----------------------------------------------------------------------------

    def _tensors(self, batch: ClipBatch):
        prev, cur, past, future, targets = batch.to_torch(self.device)
        past = self.norm.normalize(past)
        future = self.norm.normalize(future)
        if self.cfg.augment:
            b = prev.shape[0]
            gain = 1.0 + 0.2 * (torch.rand(b, 1, 1, 1, generator=self.gen) - 0.5)
            bias = 0.1 * (torch.rand(b, 1, 1, 1, generator=self.gen) - 0.5)
            gain, bias = gain.to(self.device), bias.to(self.device)
            prev = (prev * gain + bias).clamp(0, 1)
            cur = (cur * gain + bias).clamp(0, 1)
            targets = (targets * gain[:, None] + bias[:, None]).clamp(0, 1)
        return prev, cur, past, future, targets

    def _loss(self, batch: ClipBatch) -> tuple[torch.Tensor, dict[str, float]]:
        prev, cur, past, future, targets = self._tensors(batch)
        a_prev, a_cur = past[:, 0], past[:, 1]
        total = prev.new_zeros(())
        terms: dict[str, float] = {}
        steps = future.shape[1]
        boxes = None
        if self.cfg.loss.effector_weight > 0:
            if batch.boxes is None:
                raise ValueError("effector_weight > 0 needs a training set built with boxes")
            boxes = torch.from_numpy(union_boxes(batch.boxes[:, :-1], batch.boxes[:, 1:]))
            boxes = boxes.to(self.device)  # (B, K, 4): the box of O_t ∪ O_{t+1} of each step
        events = None
        if self.cfg.loss.event_weight > 0 and batch.events is not None:
            events = torch.from_numpy(batch.events).to(self.device)  # (B, K, H, W)
        for tau in range(steps):
            acts = torch.stack((a_prev, a_cur, future[:, tau]), dim=1)  # (B, 3, A)
            out = self.net(prev, cur, acts, return_blocks=True, generator=self.gen)
            box = None if boxes is None else boxes[:, tau]
            event = None if events is None else events[:, tau]
            loss, t = prediction_loss(out, targets[:, tau], cur, self.cfg.loss, box, event)
            total = total + loss / steps
            for k, v in t.items():
                terms[k] = terms.get(k, 0.0) + v / steps
            prev, cur = cur, out.final
            a_prev, a_cur = a_cur, future[:, tau]
        return total, terms

    @torch.no_grad()
    def validate(self) -> dict[str, float]:
        """Horizon-1 PSNR of the model and of copy-last-frame on held-out windows, and, when the
        set carries boxes, the error / true change inside the effector box of O_t ∪ O_{t+1}."""
        if self.val_set is None or len(self.val_set) == 0:
            return {}
        self.model.eval()
        model_psnr, copy_psnr = [], []
        box_err, box_change = 0.0, 0.0
        for batch in self.val_set.iterate(64, limit=self.cfg.val_windows):
            prev, cur, past, future, targets = batch.to_torch(self.device)
            acts = torch.cat((self.norm.normalize(past), self.norm.normalize(future[:, :1])), 1)
            pred = self.model(prev, cur, acts).final
            model_psnr.append(psnr(pred, targets[:, 0]))
            copy_psnr.append(psnr(cur, targets[:, 0]))
            if batch.boxes is not None:
                box = torch.from_numpy(union_boxes(batch.boxes[:, 0], batch.boxes[:, 1]))
                mask = box_masks(box.to(self.device), pred.shape[-2], pred.shape[-1])[:, None]
                box_err += float(((pred - targets[:, 0]).abs() * mask).sum())
                box_change += float(((cur - targets[:, 0]).abs() * mask).sum())
        self.model.train()
        out = {
            "val_psnr": float(torch.cat(model_psnr).mean()),
            "val_psnr_copy": float(torch.cat(copy_psnr).mean()),
        }
        if box_change > 0:
            out["val_effector_ratio"] = box_err / box_change
        return out

    def _progress(self) -> float:
        if self.cfg.minutes is not None:
            return self.state.elapsed_s / (self.cfg.minutes * 60.0)
        assert self.cfg.steps is not None
        return self.state.step / self.cfg.steps

    # -- the loop ----------------------------------------------------------------------------

    def run(self) -> TrainResult:
        cfg = self.cfg
        cfg.out.mkdir(parents=True, exist_ok=True)
        self.model.train()
        last_loss = math.nan
        window_samples, window_start = 0, time.perf_counter()
        rate = 0.0
        interrupted = False
        total = cfg.steps
        with StopFlag() as stop:
            while True:
                # rank 0's clock and anyone's stop request, so all ranks leave the same step
                self.state.elapsed_s, stopping = self.dist.agree(
                    self.state.elapsed_s, stop.set, self.device
                )
                if self._progress() >= 1.0:
                    break
                if stopping:
                    interrupted = True
                    break
                t0 = time.perf_counter()
                lr = self.schedule(self.state.step, self._progress())
                for group in self.optimizer.param_groups:
                    group["lr"] = lr
                # the same global batch on every rank (same RNG), each training on its slice
                batch = rows(draw(self.train_set, cfg.batch, self.rng, cfg.mix), self.local)
                loss, terms = self._loss(batch)
                if not torch.isfinite(loss):
                    raise FloatingPointError(f"loss became {float(loss)} at step {self.state.step}")
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                if cfg.grad_clip > 0:
                    torch.nn.utils.clip_grad_norm_(self.model.parameters(), cfg.grad_clip)
                self.optimizer.step()
                self.state.step += 1
                self.state.elapsed_s += time.perf_counter() - t0
                last_loss = float(loss.detach())
                window_samples += cfg.batch
                step = self.state.step
                if step % cfg.log_every == 0:
                    last_loss = self.dist.mean(last_loss, self.device)
                    now = time.perf_counter()
                    rate = window_samples / max(now - window_start, 1e-9)
                    window_samples, window_start = 0, now
                    self._log(
                        {
                            "step": step,
                            "lr": lr,
                            "loss": last_loss,
                            "samples_per_s": rate,
                            "elapsed_s": round(self.state.elapsed_s, 2),
                            **terms,
                        }
                    )
                if step % cfg.val_every == 0:
                    self._validate_and_log()
                if step % cfg.ckpt_every == 0:
                    self.save()
                if self.progress is not None:
                    self.progress(step, total, {"loss": last_loss, "lr": lr})
        if window_samples and rate == 0.0:
            rate = window_samples / max(time.perf_counter() - window_start, 1e-9)
        if not interrupted:
            self._validate_and_log()
        self.save()
        self.dist.barrier()  # nobody leaves before rank 0's checkpoint is on disk
        last_loss = self.dist.mean(last_loss, self.device)
        return TrainResult(self.state.step, interrupted, last_loss, self.state.best_val, rate)

    def _validate_and_log(self) -> None:
        if not self.dist.main:  # the others go on and wait for rank 0 at the next all-reduce
            return
        val = self.validate()
        if not val:
            return
        self._log({"step": self.state.step, "split": "val", **val})
        best = self.state.best_val
        if best is None or val["val_psnr"] > best:
            self.state.best_val = val["val_psnr"]
            self.save(self.cfg.out / "best")
