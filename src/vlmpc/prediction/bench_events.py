"""Predictor benchmark, part 2: what the scene does besides the arm moving.

Two measures the per-step PSNR of `vlmpc.prediction.bench.quality_report` averages away:

- `still_report`: still clips. The context is one frame held twice, every action (past and
  future) is zero and every target is that frame again, so copy-last is exact (PSNR capped at
  100 dB) and any change the network paints is error.
- `ring_report`: light toggles. On the clips where a light's state changes (``lit``, per frame
  of the set, from the simulator's recorded state), the mean absolute change inside that light's
  ring mask at the step it toggles: true |O_k − O_{k−1}| against the prediction's own
  |Ô_k − Ô_{k−1}| (Ô_0 = O_t), and their ratio (0 = the light never changes in the prediction,
  1 = as much as in truth). Also the error |Ô_k − O_k| there and the same with zeroed actions.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from vlmpc.data.windows import WindowSet
from vlmpc.prediction.metrics import psnr
from vlmpc.prediction.rollout import DMVFNActPredictor, autoregressive_rollout

__all__ = ["ring_report", "still_report", "toggle_windows"]


def _rollout(
    pred: DMVFNActPredictor,
    prev: torch.Tensor,
    cur: torch.Tensor,
    past: torch.Tensor,
    future: torch.Tensor,
    chunk: int = 64,
) -> torch.Tensor:
    """(B, K, 3, H, W) predicted frames from world-unit actions past (B, 2, A), future (B, K, A)."""
    norm = pred.action_norm.normalize
    past, future = norm(past), norm(future)
    out = []
    with torch.inference_mode():
        for s in range(0, prev.shape[0], chunk):
            sl = slice(s, s + chunk)
            out.append(
                autoregressive_rollout(
                    pred.model,
                    prev[sl],
                    cur[sl],
                    past[sl],
                    future[sl],
                    run_all_blocks=pred.run_all_blocks,
                )
            )
    return torch.cat(out)


def still_report(pred: DMVFNActPredictor, frames: torch.Tensor, horizon: int) -> dict[str, Any]:
    """PSNR per step of the network on still clips built from ``frames`` (B, 3, H, W) in [0, 1]:
    context (frame, frame), zero actions, targets the frame ``horizon`` times."""
    if horizon < 1:
        raise ValueError(f"horizon must be >= 1, got {horizon}")
    b = frames.shape[0]
    dim = pred.action_dim
    zeros_past = torch.zeros(b, 2, dim, device=frames.device)
    zeros_future = torch.zeros(b, horizon, dim, device=frames.device)
    video = _rollout(pred, frames, frames, zeros_past, zeros_future)
    targets = frames[:, None].expand_as(video)
    db = psnr(video, targets)  # (B, K)
    change = (video - targets).abs().mean(dim=(2, 3, 4))  # (B, K)
    return {
        "clips": int(b),
        "psnr": db.mean(dim=0).tolist(),
        "psnr_worst_clip": db.min(dim=0).values.tolist(),
        "mean_abs_change_255": (255 * change.mean(dim=0)).tolist(),
    }


def toggle_windows(clips: WindowSet, lit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Windows of ``clips`` in which some light toggles, and their lit states.

    Args:
        clips: the windows (horizon K).
        lit: (F, R) bool, each light's state in every frame of the set, in the set's frame
            order (the episodes' frames concatenated).

    Returns:
        (N,) window indices and (N, K+1, R) lit states of O_t .. O_{t+K}.
    """
    lit = np.asarray(lit, dtype=bool)
    if lit.ndim != 2 or lit.shape[0] != clips.num_frames:
        raise ValueError(
            f"lit must be (frames, lights) with {clips.num_frames} frames, got {lit.shape}"
        )
    rows = clips.cur_idx[:, None] + np.arange(clips.horizon + 1)
    states = lit[rows]  # (W, K+1, R)
    hit = (states[:, 1:] != states[:, :-1]).any(axis=(1, 2))
    return np.nonzero(hit)[0], states[hit]


def ring_report(
    pred: DMVFNActPredictor,
    clips: WindowSet,
    lit: np.ndarray,
    masks: np.ndarray,
    max_clips: int = 64,
) -> dict[str, Any]:
    """Light-ring change at the toggle step, predicted vs true (see the module docstring).

    Args:
        pred: the predictor.
        clips: windows of horizon K.
        lit: (F, R) bool light states per frame of the set (`toggle_windows`).
        masks: (R, H, W) bool, each light's ring pixels.
        max_clips: at most this many toggle windows, spread evenly over those found.
    """
    masks = np.asarray(masks, dtype=bool)
    if masks.ndim != 3 or masks.shape[0] != np.asarray(lit).shape[-1]:
        raise ValueError(f"masks must be (lights, H, W) like lit's lights, got {masks.shape}")
    if not masks.reshape(masks.shape[0], -1).any(axis=1).all():
        raise ValueError("masks: every light needs at least one ring pixel")
    index, states = toggle_windows(clips, lit)
    if index.size == 0:
        return {"clips": 0, "toggles": 0}
    if index.size > max_clips:
        keep = np.linspace(0, index.size - 1, num=max_clips).round().astype(np.int64)
        index, states = index[keep], states[keep]
    batch = clips.gather(index)
    prev, cur, past, future, targets = batch.to_torch(pred.device)
    videos = {
        "dmvfn_act": _rollout(pred, prev, cur, past, future),
        "zero_actions": _rollout(pred, prev, cur, torch.zeros_like(past), torch.zeros_like(future)),
    }
    truth = torch.cat([cur[:, None], targets], dim=1)  # (B, K+1, 3, H, W): O_t .. O_{t+K}
    ring = torch.from_numpy(masks).to(truth.device)
    b_idx, k_idx, r_idx = np.nonzero(states[:, 1:] != states[:, :-1])  # toggle into step k+1

    def ring_mean(diff: torch.Tensor) -> np.ndarray:
        """(B, K+1 or K, 3, H, W) |differences| -> (toggles,) means over each toggle's ring."""
        per = diff.mean(dim=2)  # (B, *, H, W)
        out = [
            float(per[b, k][ring[r]].mean()) for b, k, r in zip(b_idx, k_idx, r_idx, strict=True)
        ]
        return 255 * np.asarray(out)

    true_change = ring_mean((truth[:, 1:] - truth[:, :-1]).abs())
    rows: dict[str, Any] = {}
    for name, video in videos.items():
        full = torch.cat([cur[:, None], video], dim=1)
        rows[name] = {
            "predicted_change_255": float(ring_mean((full[:, 1:] - full[:, :-1]).abs()).mean()),
            "error_255": float(ring_mean((video - truth[:, 1:]).abs()).mean()),
        }
        rows[name]["change_ratio"] = rows[name]["predicted_change_255"] / float(true_change.mean())
    turned_on = states[b_idx, k_idx + 1, r_idx]
    step1 = k_idx == 0
    net = videos["dmvfn_act"]
    full = torch.cat([cur[:, None], net], dim=1)
    pred_change = ring_mean((full[:, 1:] - full[:, :-1]).abs())

    def subset(sel: np.ndarray) -> dict[str, float]:
        if not sel.any():
            return {"toggles": 0}
        t, p = float(true_change[sel].mean()), float(pred_change[sel].mean())
        return {
            "toggles": int(sel.sum()),
            "true_change_255": t,
            "predicted_change_255": p,
            "change_ratio": p / t,
        }

    return {
        "clips": int(index.size),
        "toggles": int(b_idx.size),
        "ring_pixels": masks.reshape(masks.shape[0], -1).sum(axis=1).tolist(),
        "true_change_255": float(true_change.mean()),
        "predictors": rows,
        "turning_on": subset(turned_on),
        "turning_off": subset(~turned_on),
        "at_step_1": subset(step1),
    }
