"""Predictor benchmark: quality per horizon step, action sensitivity, end-effector error, speed.

Quality is measured on held-out K-step clips (`vlmpc.data.windows.WindowSet`) for three
predictors side by side: DMVFN-Act with the true actions, copy-last-frame, and the same network
with every action zeroed (if it is no better than with true actions, the actions are unused).

Error where the arm acts, at horizon 1, as a ratio = mean |Ô_{t+1} − O_{t+1}| in a box / mean
|O_t − O_{t+1}| in the box (1.0 = no better than copying the last frame, 0 = perfect), in two
boxes:

- "effector_box": the end effector's own box in O_t ∪ O_{t+1}, when the clips carry boxes from
  the simulator (`vlmpc.data.effector`; RoboDesk and the board);
- "motion_box": the bounding box of every pixel that really changes (|O_{t+1} − O_t| >
  ``change_threshold``), padded by 2 px. It needs no simulator, but in RoboDesk's renders the
  arm's shadows change ≈ 2/3 of the frame, so this box is mostly not the effector.

For reference the effector box also gets `patch_warp_oracle`'s ratio, a warp that sees the true
next frame, at shifts of up to 1, 2 and 3 px. When the clips also carry the effector's pixel
coverage (`vlmpc.data.effector.effector_coverage`), "effector_box_parts" splits the box into the
effector's pixels in both frames, those it enters, those it leaves, a one-pixel edge ring around
it and the rest (other links of the arm, shadows, background), each with its error / change and
its share of the box's error.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from vlmpc.data.effector import union_boxes
from vlmpc.data.windows import WindowSet
from vlmpc.prediction.metrics import box_masks, psnr, ssim
from vlmpc.prediction.rollout import DMVFNActPredictor, autoregressive_rollout

__all__ = [
    "count_macs",
    "matmul_gflops",
    "patch_warp_oracle",
    "quality_report",
    "speed_report",
]


@dataclass
class _Clips:
    prev: torch.Tensor  # (B, 3, H, W)
    cur: torch.Tensor
    past: torch.Tensor  # (B, 2, A) normalised
    future: torch.Tensor  # (B, K, A) normalised
    zero_past: torch.Tensor
    zero_future: torch.Tensor
    targets: torch.Tensor  # (B, K, 3, H, W)
    effector: torch.Tensor | None  # (B, 4) effector box of O_t ∪ O_{t+1}, or None
    coverage: torch.Tensor | None  # (B, 2, H, W) effector coverage of O_t, O_{t+1}, or None


def _clips(pred: DMVFNActPredictor, clips: WindowSet, limit: int) -> _Clips:
    batch = next(clips.iterate(limit, limit=limit))
    prev, cur, past, future, targets = batch.to_torch(pred.device)
    norm = pred.action_norm.normalize
    effector = None
    if batch.boxes is not None:
        effector = torch.from_numpy(union_boxes(batch.boxes[:, 0], batch.boxes[:, 1]))
    coverage = None if batch.coverage is None else torch.from_numpy(batch.coverage[:, :2])
    return _Clips(
        prev,
        cur,
        norm(past),
        norm(future),
        norm(torch.zeros_like(past)),
        norm(torch.zeros_like(future)),
        targets,
        effector,
        coverage,
    )


def _rollout(pred: DMVFNActPredictor, c: _Clips, past, future, chunk: int = 64) -> torch.Tensor:
    out = []
    with torch.inference_mode():
        for s in range(0, c.prev.shape[0], chunk):
            sl = slice(s, s + chunk)
            out.append(
                autoregressive_rollout(
                    pred.model,
                    c.prev[sl],
                    c.cur[sl],
                    past[sl],
                    future[sl],
                    run_all_blocks=pred.run_all_blocks,
                )
            )
    return torch.cat(out)


def _motion_boxes(cur: torch.Tensor, target: torch.Tensor, threshold: float) -> torch.Tensor:
    """(B, H, W) bool masks of each clip's padded bounding box of changed pixels."""
    change = (target - cur).abs().amax(dim=1) > threshold  # (B, H, W)
    b, h, w = change.shape
    masks = torch.zeros_like(change)
    for i in range(b):
        ys, xs = torch.nonzero(change[i], as_tuple=True)
        if ys.numel() == 0:
            continue
        y0, y1 = max(int(ys.min()) - 2, 0), min(int(ys.max()) + 3, h)
        x0, x1 = max(int(xs.min()) - 2, 0), min(int(xs.max()) + 3, w)
        masks[i, y0:y1, x0:x1] = True
    return masks


def _in_box(err: torch.Tensor, masks: torch.Tensor) -> float:
    """Mean over the boxes' pixels of (B, 3, H, W) absolute errors."""
    m = masks[:, None].expand_as(err)
    return float(err[m].mean()) if bool(m.any()) else float("nan")


def quality_report(
    pred: DMVFNActPredictor,
    clips: WindowSet,
    max_clips: int = 64,
    change_threshold: float = 10 / 255,
) -> dict[str, Any]:
    """PSNR/SSIM per step, action sensitivity and end-effector box error on held-out clips."""
    c = _clips(pred, clips, max_clips)
    videos = {
        "dmvfn_act": _rollout(pred, c, c.past, c.future),
        "zero_actions": _rollout(pred, c, c.zero_past, c.zero_future),
        "copy_last": c.cur[:, None].expand_as(c.targets),
    }
    per_step = {
        name: {
            "psnr": psnr(v, c.targets).mean(dim=0).tolist(),
            "ssim": ssim(v, c.targets).mean(dim=0).tolist(),
        }
        for name, v in videos.items()
    }
    # action sensitivity: the same contexts with another clip's actions
    perm = torch.roll(torch.arange(c.prev.shape[0]), 1)
    other = _rollout(pred, c, c.past, c.future[perm])
    masks = _motion_boxes(c.cur, c.targets[:, 0], change_threshold)
    diff = (videos["dmvfn_act"][:, 0] - other[:, 0]).abs()
    outside = ~masks[:, None].expand_as(diff)
    truth = c.targets[:, 0]
    boxes = {"motion_box": _box_ratios(videos, c.cur, truth, masks)}
    if c.effector is not None:
        inside = box_masks(c.effector.to(truth.dtype), truth.shape[-2], truth.shape[-1])
        boxes["effector_box"] = _box_ratios(videos, c.cur, truth, inside)
        change = boxes["effector_box"]["true_change_255"] / 255
        boxes["effector_box"]["patch_warp_oracle"] = {
            f"shift_{r}px": _in_box((patch_warp_oracle(c.cur, truth, r) - truth).abs(), inside)
            / change
            for r in (1, 2, 3)
        }
        if c.coverage is not None:
            parts = _effector_parts(c.coverage.to(truth.device), inside)
            boxes["effector_box_parts"] = _part_ratios(
                videos["dmvfn_act"][:, 0], c.cur, truth, parts
            )
    return {
        "clips": int(c.prev.shape[0]),
        "horizon": int(c.targets.shape[1]),
        "per_step": per_step,
        "sensitivity": {
            "mean_abs_diff_255": 255 * float(diff.mean()),
            "in_box_255": 255 * _in_box(diff, masks),
            "outside_box_255": 255 * (float(diff[outside].mean()) if bool(outside.any()) else 0.0),
            "clips_with_motion": int(masks.flatten(1).any(dim=1).sum()),
        },
        **boxes,
    }


def patch_warp_oracle(
    cur: torch.Tensor, target: torch.Tensor, radius: int, patch: int = 5
) -> torch.Tensor:
    """O_t warped, pixel by pixel, by the integer shift within ±``radius`` whose ``patch`` ×
    ``patch`` neighbourhood best matches the true O_{t+1}: a reference for how far a locally
    rigid warp of the last frame can go (it sees the answer). (B, 3, H, W) in and out."""
    h, w = cur.shape[-2:]
    padded = F.pad(cur, (radius,) * 4, mode="replicate")
    best_err: torch.Tensor | None = None
    best = cur
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            shifted = padded[..., radius + dy : radius + dy + h, radius + dx : radius + dx + w]
            err = (shifted - target).abs().mean(dim=1, keepdim=True)
            err = F.avg_pool2d(err, patch, 1, patch // 2, count_include_pad=False)
            if best_err is None:
                best_err, best = err, shifted
                continue
            better = err < best_err
            best_err = torch.where(better, err, best_err)
            best = torch.where(better, shifted, best)
    return best


def _effector_parts(coverage: torch.Tensor, box: torch.Tensor) -> dict[str, torch.Tensor]:
    """(B, H, W) masks partitioning ``box`` by the effector's coverage (B, 2, H, W) of O_t,
    O_{t+1} (a pixel is the effector's where it covers at least half of it)."""
    now, after = coverage[:, 0] >= 0.5, coverage[:, 1] >= 0.5
    seen = (coverage > 0).any(dim=1).float()[:, None]
    near = F.max_pool2d(seen, 3, 1, 1)[:, 0] > 0  # within one pixel of any effector pixel
    neither = ~now & ~after
    return {
        "effector_both": box & now & after,
        "entering": box & after & ~now,
        "leaving": box & now & ~after,
        "edge_ring": box & neither & near,
        "rest": box & neither & ~near,
    }


def _part_ratios(
    pred: torch.Tensor, cur: torch.Tensor, truth: torch.Tensor, parts: dict[str, torch.Tensor]
) -> dict[str, dict[str, float]]:
    """Per part of the box: pixels a clip, true change and error (x255), their ratio, and the
    part's share of the box's summed error."""
    err = (pred - truth).abs().mean(dim=1)  # (B, H, W)
    change = (cur - truth).abs().mean(dim=1)
    total = float(sum(err[m].sum() for m in parts.values()))
    out = {}
    for name, m in parts.items():
        n = int(m.sum())
        e, ch = float(err[m].sum()), float(change[m].sum())
        out[name] = {
            "pixels_per_clip": n / m.shape[0],
            "true_change_255": 255 * ch / n if n else float("nan"),
            "error_255": 255 * e / n if n else float("nan"),
            "error_over_change": e / ch if ch > 0 else float("nan"),
            "share_of_error": e / total if total > 0 else float("nan"),
        }
    return out


def _box_ratios(
    videos: dict[str, torch.Tensor], cur: torch.Tensor, truth: torch.Tensor, masks: torch.Tensor
) -> dict[str, Any]:
    """Step-1 error / true change inside (B, H, W) masks, per predictor but copy-last."""
    change = _in_box((cur - truth).abs(), masks)
    return {
        "true_change_255": 255 * change,
        "pixels_per_clip": float(masks.flatten(1).sum(dim=1).float().mean()),
        "error_over_change": {
            name: _in_box((v[:, 0] - truth).abs(), masks) / change
            for name, v in videos.items()
            if name != "copy_last"
        },
    }


def count_macs(model: nn.Module, *inputs: torch.Tensor, **kwargs: Any) -> int:
    """Multiply-accumulates of one forward pass per sample (conv, transposed conv, linear)."""
    total = 0

    def hook(module: nn.Module, args: tuple[torch.Tensor, ...], out: torch.Tensor) -> None:
        nonlocal total
        x = args[0]
        batch = x.shape[0]
        if isinstance(module, nn.Conv2d):
            kh, kw = module.kernel_size
            total += out.numel() // batch * (module.in_channels // module.groups) * kh * kw
        elif isinstance(module, nn.ConvTranspose2d):
            kh, kw = module.kernel_size
            total += x.numel() // batch * (module.out_channels // module.groups) * kh * kw
        elif isinstance(module, nn.Linear):
            total += out.numel() // batch * module.in_features

    handles = [
        m.register_forward_hook(hook)
        for m in model.modules()
        if isinstance(m, nn.Conv2d | nn.ConvTranspose2d | nn.Linear)
    ]
    try:
        with torch.inference_mode():
            model(*inputs, **kwargs)
    finally:
        for h in handles:
            h.remove()
    return total


def matmul_gflops(
    n: int = 1024, reps: int = 10, device: str | torch.device = "cpu", cpu_time: bool = False
) -> float:
    """Achieved GFLOP/s of an (n x n) @ (n x n) float32 matrix product; with ``cpu_time``, per
    second of this process's CPU time (on CPU: what one core does when not descheduled)."""
    gen = torch.Generator().manual_seed(0)
    a = torch.rand(n, n, generator=gen).to(device)
    b = torch.rand(n, n, generator=gen).to(device)
    a @ b
    clock = time.process_time if cpu_time else time.perf_counter
    start = clock()
    for _ in range(reps):
        a @ b
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize()
    return 2 * n**3 * reps / (clock() - start) / 1e9


def _time(fn: Any, reps: int = 1, device: torch.device | None = None) -> tuple[float, float]:
    """Wall and process-CPU seconds per call of ``fn`` after a warm-up call."""
    cuda = device is not None and device.type == "cuda"
    fn()  # warm-up at this shape (and compilation, with torch.compile)
    if cuda:
        torch.cuda.synchronize(device)
    start, cpu = time.perf_counter(), time.process_time()
    for _ in range(reps):
        fn()
    if cuda:  # kernels run asynchronously: wait for the last one
        torch.cuda.synchronize(device)
    return (time.perf_counter() - start) / reps, (time.process_time() - cpu) / reps


def speed_report(
    pred: DMVFNActPredictor,
    samples: tuple[int, ...] = (50, 100, 200),
    horizon: int = 10,
    loop_samples: int = 10,
    seed: int = 0,
) -> dict[str, Any]:
    """Batched rollout vs a per-sample loop (measured on ``loop_samples`` and scaled to N)."""
    rng = np.random.default_rng(seed)
    size, dim = pred.image_size, pred.action_dim
    context = rng.integers(0, 256, size=(2, size, size, 3), dtype=np.uint8)
    past = np.zeros((2, dim), np.float32)
    frame = torch.rand(1, 3, size, size, device=pred.device)
    macs = count_macs(
        pred.model,
        frame,
        frame,
        torch.zeros(1, 3, dim, device=pred.device),
        run_all_blocks=pred.run_all_blocks,
    )
    gflops_mm = matmul_gflops(device=pred.device)
    # CPU-time rates: other processes on shared cores stretch wall time, much less CPU time
    gflops_mm_cpu = matmul_gflops(device=pred.device, cpu_time=True)
    rows = []
    for n in samples:
        cand = rng.uniform(-1, 1, size=(n, horizon, dim)).astype(np.float32)
        center = np.asarray(pred.action_norm.center, np.float32)
        cand = center + cand * np.asarray(pred.action_norm.scale, np.float32)
        batched, batched_cpu = _time(
            lambda cand=cand: pred.rollout(context, past, cand), device=pred.device
        )
        m = min(loop_samples, n)

        def loop(cand: np.ndarray = cand, m: int = m) -> None:
            for i in range(m):
                pred.rollout(context, past, cand[i : i + 1])

        looped = _time(loop, device=pred.device)[0] * n / m
        fps = n * horizon / batched
        rows.append(
            {
                "N": n,
                "T": horizon,
                "batched_ms_per_step": 1000 * batched,
                "batched_frames_per_s": fps,
                "ms_per_frame": 1000 * batched / (n * horizon),
                "loop_ms_per_step": 1000 * looped,
                "loop_frames_per_s": n * horizon / looped,
                "loop_measured_on": m,
                "gflops": 2 * macs * fps / 1e9,
                "cpu_ms_per_frame": 1000 * batched_cpu / (n * horizon),
                "gflops_per_cpu_s": 2 * macs * n * horizon / max(batched_cpu, 1e-9) / 1e9,
            }
        )
    return {
        "macs_per_frame": macs,
        "params": sum(p.numel() for p in pred.model.parameters()),
        "matmul_gflops": gflops_mm,
        "matmul_gflops_per_cpu_s": gflops_mm_cpu,
        "threads": torch.get_num_threads(),
        "rows": rows,
    }
