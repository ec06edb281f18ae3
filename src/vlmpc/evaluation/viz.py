"""Pictures of an episode: annotated observations and the per-step figure (paper Fig. 6).

Frames are small (RoboDesk 64×64), so everything is upscaled with nearest neighbour before boxes
and text are drawn with OpenCV. Box colours follow the box order of `vlmpc.tracking`: the end
effector (red), the sub-goal (green), then interference objects (blue). All images are uint8
(H, W, 3) RGB.

- ``annotate_observation``: O_t with the φ_C boxes and a panel of the executed action, one bar
  per named axis in [low, high] (an exact reading, whatever the camera's orientation).
- ``plan_figure``: O_t with its boxes and the goal; then the best (chosen) and the worst valid
  predicted videos with their tracked boxes and their costs C.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import torch

from vlmpc.evaluation.video import upscale
from vlmpc.types import ActionSpace, Box, Localization, PlanResult

__all__ = [
    "annotate_observation",
    "best_and_worst",
    "localization_pairs",
    "plan_figure",
    "write_png",
]

RED = (230, 60, 50)
GREEN = (40, 200, 70)
BLUE = (60, 120, 240)
WHITE = (240, 240, 240)
GREY = (90, 90, 90)
PANEL = (25, 25, 25)
FONT = cv2.FONT_HERSHEY_SIMPLEX


def _colour(index: int) -> tuple[int, int, int]:
    return RED if index == 0 else GREEN if index == 1 else BLUE


def localization_pairs(loc: Localization | None) -> list[tuple[str, Box]]:
    """(name, box) of the end effector, the sub-goal and the interference, skipping missing ones.

    The end effector is always first and the sub-goal second when present (colour order).
    """
    if loc is None:
        return []
    pairs: list[tuple[str, Box]] = []
    if loc.end_effector is not None:
        pairs.append(("end_effector", loc.end_effector))
    if loc.subgoal is not None:
        pairs.append((loc.subgoal_name or "subgoal", loc.subgoal))
    names = loc.interference_names or tuple(f"I{i}" for i in range(len(loc.interference)))
    pairs.extend(zip(names, loc.interference, strict=False))
    return pairs


def _draw_boxes(
    big: np.ndarray,
    boxes: Sequence[np.ndarray],
    scale: float,
    colours: Sequence[tuple[int, int, int]],
    labels: Sequence[str] = (),
) -> None:
    for i, (xyxy, colour) in enumerate(zip(boxes, colours, strict=True)):
        x1, y1, x2, y2 = (round(float(v) * scale) for v in xyxy)
        cv2.rectangle(big, (x1, y1), (max(x1, x2 - 1), max(y1, y2 - 1)), colour, 1)
        if i < len(labels) and labels[i]:
            cv2.putText(big, labels[i][:12], (x1, max(8, y1 - 2)), FONT, 0.3, colour, 1)


def _text(
    img: np.ndarray,
    text: str,
    org: tuple[int, int],
    colour: tuple[int, int, int] = WHITE,
    size: float = 0.35,
) -> None:
    cv2.putText(img, text, org, FONT, size, colour, 1, cv2.LINE_AA)


def annotate_observation(
    image: np.ndarray,
    boxes: Sequence[tuple[str, Box]],
    action: np.ndarray | None,
    action_space: ActionSpace,
    scale: int = 4,
    caption: str = "",
) -> np.ndarray:
    """O_t upscaled, with its boxes and the executed action below it.

    Args:
        image: uint8 (H, W, 3).
        boxes: (name, box) pairs in pixels of ``image`` (see ``localization_pairs``).
        action: the executed action (A,), or None (drawn as an empty panel).
        action_space: names and bounds of the axes.
        scale: upscaling factor.
        caption: text drawn over the top-left corner (e.g. "step 3").

    Returns:
        uint8 (H·scale + 14·A + 6, W·scale, 3).
    """
    big = upscale(np.ascontiguousarray(image), scale)
    _draw_boxes(
        big,
        [b.as_array() for _, b in boxes],
        scale,
        [_colour(i) for i in range(len(boxes))],
        [n for n, _ in boxes],
    )
    if caption:
        _text(big, caption, (3, 11))
    width = big.shape[1]
    row = 14
    panel = np.full((row * action_space.dim + 6, width, 3), PANEL, dtype=np.uint8)
    left, right = 48, width - 40
    mid = (left + right) // 2
    for k, name in enumerate(action_space.names):
        y = 3 + k * row
        _text(panel, name[:6], (3, y + 10))
        cv2.line(panel, (mid, y + 2), (mid, y + row - 2), GREY, 1)
        if action is None:
            continue
        lo, hi = action_space.low[k], action_space.high[k]
        value = float(action[k])
        frac = (np.clip(value, lo, hi) - lo) / (hi - lo)  # in [0, 1]
        x = round(float(left + frac * (right - left)))
        cv2.rectangle(panel, (min(mid, x), y + 3), (max(mid, x), y + row - 3), GREEN, -1)
        _text(panel, f"{value:+.2f}", (right + 3, y + 10))
    return np.concatenate([big, panel], axis=0)


def best_and_worst(plan: PlanResult) -> tuple[int, int | None]:
    """Indices of the executed (best) sample and of the valid sample of highest cost C."""
    finite = np.isfinite(plan.total_cost) & plan.valid
    if not finite.any():
        return plan.chosen, None
    costs = np.where(finite, plan.total_cost, -np.inf)
    worst = int(np.argmax(costs))
    return plan.chosen, (worst if worst != plan.chosen else None)


def _video_frames(video: torch.Tensor) -> np.ndarray:
    """(T, 3, H, W) float in [0, 1] -> uint8 (T, H, W, 3)."""
    arr = video.detach().float().clamp(0, 1).mul(255).round().to(torch.uint8)
    return arr.permute(0, 2, 3, 1).cpu().numpy()


def _video_row(
    frames: np.ndarray,
    tracked: np.ndarray | None,
    scale: int,
    label: str,
    columns: int,
) -> np.ndarray:
    """A labelled strip of up to ``columns`` upscaled frames with their tracked boxes."""
    h, w = frames.shape[1:3]
    strip = np.full((h * scale + 16, columns * w * scale, 3), PANEL, dtype=np.uint8)
    _text(strip, label, (3, 11))
    for t in range(min(columns, frames.shape[0])):
        big = upscale(np.ascontiguousarray(frames[t]), scale)
        if tracked is not None:
            k = tracked.shape[1]
            _draw_boxes(big, list(tracked[t]), scale, [_colour(i) for i in range(k)])
        _text(big, f"t+{t + 1}", (3, h * scale - 4), size=0.3)
        strip[16:, t * w * scale : (t + 1) * w * scale] = big
    return strip


def plan_figure(
    obs_image: np.ndarray,
    goal_image: np.ndarray | None,
    plan: PlanResult,
    videos: torch.Tensor,
    boxes: Sequence[tuple[str, Box]] = (),
    scale: int = 3,
    max_frames: int = 10,
    title: str = "",
) -> np.ndarray:
    """The per-step figure: O_t and G, then the best and the worst predicted videos.

    Args:
        obs_image: O_t, uint8 (H, W, 3).
        goal_image: G, uint8 (H, W, 3), or None (language task).
        plan: the step's PlanResult (costs, chosen index, tracked boxes).
        videos: V_t (N, T, 3, h, w) float in [0, 1] of this step.
        boxes: φ_C boxes on O_t.
        scale: upscaling factor of every frame.
        max_frames: predicted frames shown per video.
        title: text of the header.

    Returns:
        uint8 RGB image.
    """
    n, t = videos.shape[:2]
    if n != plan.samples.shape[0]:
        raise ValueError(f"videos hold {n} samples but the plan has {plan.samples.shape[0]}")
    best, worst = best_and_worst(plan)
    h, w = videos.shape[-2:]
    columns = max(2, min(t, max_frames))
    width = columns * w * scale
    obs = upscale(
        np.ascontiguousarray(cv2.resize(obs_image, (w, h), interpolation=cv2.INTER_AREA)), scale
    )
    if boxes:
        sx, sy = w / obs_image.shape[1], h / obs_image.shape[0]
        _draw_boxes(
            obs,
            [b.scale(sx, sy).as_array() for _, b in boxes],
            scale,
            [_colour(i) for i in range(len(boxes))],
            [name for name, _ in boxes],
        )
    header = np.full((h * scale + 16, width, 3), PANEL, dtype=np.uint8)
    _text(header, title or "O_t | goal", (3, 11))
    header[16:, : w * scale] = obs
    if goal_image is not None:
        goal = cv2.resize(goal_image, (w, h), interpolation=cv2.INTER_AREA)
        header[16:, w * scale : 2 * w * scale] = upscale(np.ascontiguousarray(goal), scale)
    else:
        _text(header, "language goal", (w * scale + 3, 30))
    info = f"w_D={plan.w_pixel:g}  N={n} T={t}"
    if width > 2 * w * scale + 10:
        _text(header, info, (2 * w * scale + 4, 30))
    rows = [header]
    tracked = plan.tracked_boxes
    for label, index in (("best", best), ("worst", worst)):
        if index is None:
            continue
        cost = float(plan.total_cost[index])
        text = f"{label}: n={index}  C={cost:.3f}"
        if np.isfinite(plan.pixel_cost[index]):
            text += f"  C_P={float(plan.pixel_cost[index]):.3f}"
        if np.isfinite(plan.knowledge_cost[index]):
            text += f"  C_VLM={float(plan.knowledge_cost[index]):.3f}"
        frames = _video_frames(videos[index])
        rows.append(
            _video_row(
                frames, tracked[index] if tracked is not None else None, scale, text, columns
            )
        )
    return np.concatenate(rows, axis=0)


def write_png(path: Path | str, image: np.ndarray) -> Path:
    """Writes an RGB uint8 image as PNG."""
    path = Path(path)
    if not cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}")
    return path
