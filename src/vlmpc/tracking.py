"""Batched tracking of the φ_C boxes through all N predicted videos (paper eq. 11).

All N videos start from the same real frame O_t and the same boxes, so each box has ONE template,
cut from O_t (resized to the predicted frames' size), and each step searches N local windows at
once: normalised cross-correlation (NCC) as a batched ``conv2d`` over the windows, a motion prior
(score = NCC − λ·(d / r)², d the displacement from the previous position, r the search radius),
a parabolic sub-pixel peak, and the NCC peak as confidence. With an action Jacobian configured,
the end effector's (first box's) window and prior are centred on its previous position plus
J·a of each candidate's own action (its expected image motion): on RoboDesk the thin end-effector
box slides along the arm and a template search alone barely beats a box that never moves. A box
whose peak is below ``min_confidence`` (blurred away, occluded) is *lost* at that step and keeps
its expected position.
The template is never updated, so blur in later predicted frames cannot make it drift.

Box order (the convention the knowledge cost relies on): end effector, sub-goal, then the
interference objects; see ``localization_boxes``. Output boxes are xyxy in pixels of the predicted
frames, clipped to the frame. ``OpenCVTracker`` wraps OpenCV's trackers (CSRT needs
opencv-contrib-python-headless) for comparison; it runs one tracker per sample and box.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
import torch
import torch.nn.functional as F

from vlmpc.config import TrackerConfig
from vlmpc.types import Box, Localization, TrackResult, check_image

__all__ = [
    "NCCTracker",
    "OpenCVTracker",
    "TrackResult",
    "Tracker",
    "build_tracker",
    "insert_fixed_box",
    "localization_boxes",
    "localization_names",
]


@runtime_checkable
class Tracker(Protocol):
    """Tracks boxes given on the real frame through N predicted videos.

    ``track`` arguments:
        image: O_t, uint8 (H0, W0, 3), the frame the boxes were measured on.
        boxes: K boxes, xyxy in pixels of ``image``.
        videos: V_t, (N, T, 3, H, W) float in [0, 1].
        actions: optional S_t, (N, T, A), the actions that produced each predicted frame (a
            tracker may use them as a motion prior; others ignore them).

    Returns:
        a TrackResult in pixels of the predicted frames.
    """

    def track(
        self,
        image: np.ndarray,
        boxes: Sequence[Box],
        videos: torch.Tensor,
        actions: np.ndarray | None = None,
    ) -> TrackResult: ...


def insert_fixed_box(result: TrackResult, k: int, box: Box, image: np.ndarray) -> TrackResult:
    """``result`` with a fixed object inserted at index ``k``: ``box`` (pixels of ``image``) in
    every frame, confidence 1, never lost.

    For a sub-goal that is a place, not an object: nothing in the predictions moves it, so it
    is left out of the tracker's input and inserted here (0 <= k <= K).
    """
    n, t, count = result.lost.shape
    if not 0 <= k <= count:
        raise ValueError(f"k must be in [0, {count}], got {k}")
    h, w = result.frame_size
    fixed = np.broadcast_to(_scaled_boxes([box], image, h, w)[0].as_array(), (n, t, 4))
    return TrackResult(
        np.insert(result.boxes, k, fixed, axis=2),
        np.insert(result.confidence, k, 1.0, axis=2),
        np.insert(result.lost, k, False, axis=2),
        result.frame_size,
    )


def localization_names(loc: Localization) -> tuple[str, ...]:
    """The names of a φ_C reply's entities in box order: "end_effector", the sub-goal's
    (or "subgoal"), then each interference object's (or "interference_i")."""
    names = ["end_effector", loc.subgoal_name or "subgoal"]
    for i in range(len(loc.interference)):
        given = loc.interference_names[i] if i < len(loc.interference_names) else ""
        names.append(given or f"interference_{i}")
    return tuple(names)


def localization_boxes(loc: Localization) -> tuple[list[Box], tuple[str, ...]]:
    """The tracker's input from a φ_C reply: [e, s, *I] and their names.

    Raises:
        ValueError: when the end effector or the sub-goal is missing.
    """
    if loc.end_effector is None or loc.subgoal is None:
        raise ValueError("Localization needs both end_effector and subgoal boxes to track")
    return [loc.end_effector, loc.subgoal, *loc.interference], localization_names(loc)


def _check_videos(videos: torch.Tensor) -> tuple[int, int, int, int]:
    if not isinstance(videos, torch.Tensor) or videos.ndim != 5 or videos.shape[2] != 3:
        shape = tuple(videos.shape) if isinstance(videos, torch.Tensor) else type(videos).__name__
        raise ValueError(f"videos must be a (N, T, 3, H, W) tensor, got {shape}")
    n, t, _, h, w = videos.shape
    return n, t, h, w


def _first_frame(image: np.ndarray, h: int, w: int, like: torch.Tensor) -> torch.Tensor:
    """O_t as float (3, h, w) in [0, 1] at the predicted frames' size."""
    check_image(image, "image")
    # a copy: observation images may be read-only views, which torch.from_numpy warns about
    frame = torch.from_numpy(np.array(image, copy=True)).to(like.device, torch.float32)
    frame = frame.permute(2, 0, 1)[None] / 255.0  # (1, 3, H0, W0)
    if frame.shape[-2:] != (h, w):
        larger = frame.shape[-2] >= h and frame.shape[-1] >= w
        frame = F.interpolate(frame, size=(h, w), mode="area" if larger else "bilinear")
    return frame[0]


def _scaled_boxes(boxes: Sequence[Box], image: np.ndarray, h: int, w: int) -> list[Box]:
    sx, sy = w / image.shape[1], h / image.shape[0]
    return [b.scale(sx, sy).clip(w, h) for b in boxes]


def _output_boxes(centers: np.ndarray, sizes: np.ndarray, h: int, w: int) -> np.ndarray:
    """(N, T, K, 2) centres + (K, 2) sizes -> (N, T, K, 4) xyxy clipped to the frame."""
    half = sizes[None, None] / 2.0
    xyxy = np.concatenate([centers - half, centers + half], axis=-1)
    xyxy[..., 0::2] = np.clip(xyxy[..., 0::2], 0, w)
    xyxy[..., 1::2] = np.clip(xyxy[..., 1::2], 0, h)
    return xyxy


class NCCTracker:
    """Batched NCC template matching with a motion prior and a confidence (see module doc)."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()

    def track(
        self,
        image: np.ndarray,
        boxes: Sequence[Box],
        videos: torch.Tensor,
        actions: np.ndarray | None = None,
    ) -> TrackResult:
        n, t, h, w = _check_videos(videos)
        k = len(boxes)
        ee_shift = self._action_shifts(actions, n, t, w)
        if k == 0:
            empty = np.zeros((n, t, 0))
            return TrackResult(np.zeros((n, t, 0, 4)), empty, empty.astype(bool), (h, w))
        scaled = _scaled_boxes(boxes, image, h, w)
        cfg = self.config
        half = [self._half_sizes(b) for b in scaled]
        pad = cfg.search_radius + max(max(hx, hy) for hx, hy in half) + 1
        with torch.no_grad():
            first = F.pad(_first_frame(image, h, w, videos)[None], (pad,) * 4, mode="replicate")[0]
            frames = torch.nan_to_num(
                videos.detach().to(torch.float32), nan=0.0, posinf=1.0, neginf=0.0
            )
            frames = F.pad(frames.reshape(n * t, 3, h, w), (pad,) * 4, mode="replicate")
            frames = frames.reshape(n, t, 3, h + 2 * pad, w + 2 * pad)  # (N, T, 3, Hp, Wp)
            centers = np.zeros((n, t, k, 2))
            confidence = np.zeros((n, t, k))
            lost = np.zeros((n, t, k), dtype=bool)
            for j, box in enumerate(scaled):
                shift = ee_shift if j == 0 else None
                c, conf, lo = self._track_one(first, box, half[j], frames, pad, (h, w), shift)
                centers[:, :, j], confidence[:, :, j], lost[:, :, j] = c, conf, lo
        sizes = np.array([[b.width, b.height] for b in scaled])
        return TrackResult(_output_boxes(centers, sizes, h, w), confidence, lost, (h, w))

    def _action_shifts(
        self, actions: np.ndarray | None, n: int, t: int, width: int
    ) -> np.ndarray | None:
        """Expected per-step image motion J·a of the end effector, (N, T, 2) pixels, or None."""
        jac = self.config.action_jacobian
        if jac is None or actions is None:
            return None
        acts = np.asarray(actions, dtype=np.float64)
        if acts.ndim != 3 or acts.shape[:2] != (n, t):
            raise ValueError(f"actions must be (N, T, A) = ({n}, {t}, A), got {acts.shape}")
        j = np.zeros((2, acts.shape[2]))
        cols = min(len(jac[0]), acts.shape[2])
        j[:, :cols] = np.asarray(jac, dtype=np.float64)[:, :cols]
        shifts = acts @ j.T * (width / self.config.jacobian_size)  # (N, T, 2)
        return np.nan_to_num(shifts, nan=0.0, posinf=0.0, neginf=0.0)

    def _half_sizes(self, box: Box) -> tuple[int, int]:
        """Template half-sizes (x, y) in pixels, context margin included."""
        pad = self.config.template_pad
        return max(1, round(box.width / 2)) + pad, max(1, round(box.height / 2)) + pad

    def _track_one(
        self,
        first: torch.Tensor,
        box: Box,
        half: tuple[int, int],
        frames: torch.Tensor,
        pad: int,
        size: tuple[int, int],
        shift: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One box through all videos: centres (N, T, 2), confidence (N, T), lost (N, T).

        ``first`` (3, Hp, Wp) and ``frames`` (N, T, 3, Hp, Wp) are padded by ``pad`` pixels;
        ``shift`` (N, T, 2) moves each step's expected position (the action prior).
        """
        cfg = self.config
        n, t = frames.shape[:2]
        h, w = size
        r = cfg.search_radius
        hx, hy = half
        cx, cy = box.center
        px0, py0 = min(max(round(cx), 0), w - 1), min(max(round(cy), 0), h - 1)
        offset = np.array([cx - px0, cy - py0])  # sub-pixel offset of the centre
        template = first[
            :, py0 + pad - hy : py0 + pad + hy + 1, px0 + pad - hx : px0 + pad + hx + 1
        ]
        tz = template - template.mean()
        tnorm = float(tz.norm())
        kernel = (2 * hy + 1, 2 * hx + 1)
        m = float(template.numel())
        disp = torch.arange(-r, r + 1, dtype=torch.float32, device=frames.device)
        prior = cfg.motion_weight * (disp[:, None] ** 2 + disp[None, :] ** 2) / float(r * r)
        iy_base = torch.arange(-(r + hy), r + hy + 1, device=frames.device)
        ix_base = torch.arange(-(r + hx), r + hx + 1, device=frames.device)
        rows = torch.arange(n, device=frames.device)[:, None, None]

        pos = np.tile([float(px0), float(py0)], (n, 1))  # (N, 2) integer-grid position + sub-pixel
        centers = np.zeros((n, t, 2))
        conf_out = np.zeros((n, t))
        lost_out = np.zeros((n, t), dtype=bool)
        for step in range(t):
            if shift is not None:
                pos = pos + shift[:, step]
            ip = np.clip(np.rint(pos), 0, [w - 1, h - 1]).astype(np.int64)  # (N, 2)
            ipt = torch.from_numpy(ip).to(frames.device)
            iy = ipt[:, 1:2] + pad + iy_base[None]  # (N, Wh)
            ix = ipt[:, 0:1] + pad + ix_base[None]  # (N, Ww)
            frame = frames[:, step]  # (N, 3, Hp, Wp)
            win = frame[rows, :, iy[:, :, None], ix[:, None, :]].permute(
                0, 3, 1, 2
            )  # (N, 3, Wh, Ww)
            num = F.conv2d(win, tz[None])[:, 0]  # (N, 2r+1, 2r+1)
            s1 = F.avg_pool2d(win.sum(1, keepdim=True), kernel, stride=1)[:, 0] * (m / 3)
            s2 = F.avg_pool2d((win * win).sum(1, keepdim=True), kernel, stride=1)[:, 0] * (m / 3)
            var = (s2 - s1 * s1 / m).clamp_min(0.0)
            ncc = (num / (tnorm * var.sqrt() + 1e-6)).clamp(-1.0, 1.0)
            if tnorm < 1e-6:
                ncc = torch.zeros_like(ncc)
            score = (ncc - prior[None]).reshape(n, -1)
            best = score.argmax(dim=1)  # (N,)
            by, bx = best // (2 * r + 1), best % (2 * r + 1)
            conf = ncc.reshape(n, -1)[torch.arange(n), best]
            sub = self._subpixel(score.reshape(n, 2 * r + 1, 2 * r + 1), by, bx)  # (N, 2) x, y
            moved = ip + np.stack([bx.cpu().numpy() - r, by.cpu().numpy() - r], axis=1) + sub
            conf_np = conf.cpu().numpy().astype(np.float64)
            is_lost = ~(conf_np >= cfg.min_confidence)
            # a lost box keeps its expected position (with the action prior: previous + J·a)
            pos = np.where(is_lost[:, None], pos, moved)
            centers[:, step] = pos + offset
            conf_out[:, step] = np.nan_to_num(conf_np, nan=0.0)
            lost_out[:, step] = is_lost
        return centers, conf_out, lost_out

    @staticmethod
    def _subpixel(score: torch.Tensor, by: torch.Tensor, bx: torch.Tensor) -> np.ndarray:
        """Parabolic refinement of the peak, (N, 2) offsets (x, y) in [-0.5, 0.5]."""
        n, size, _ = score.shape
        idx = torch.arange(n)
        out = np.zeros((n, 2))
        for axis, (centre, other) in enumerate(((bx, by), (by, bx))):
            lo = (centre - 1).clamp(0, size - 1)
            hi = (centre + 1).clamp(0, size - 1)
            if axis == 0:
                s_lo, s_0, s_hi = (
                    score[idx, other, lo],
                    score[idx, other, centre],
                    score[idx, other, hi],
                )
            else:
                s_lo, s_0, s_hi = (
                    score[idx, lo, other],
                    score[idx, centre, other],
                    score[idx, hi, other],
                )
            denom = s_lo - 2 * s_0 + s_hi
            inner = (centre > 0) & (centre < size - 1) & (denom < -1e-9)
            delta = torch.where(inner, 0.5 * (s_lo - s_hi) / torch.where(inner, denom, -1.0), 0.0)
            out[:, axis] = delta.clamp(-0.5, 0.5).cpu().numpy()
        return out


MIN_OPENCV_BOX = 10


class OpenCVTracker:
    """One OpenCV tracker per (sample, box): slow, for comparison with ``NCCTracker``.

    "csrt" and "kcf" need opencv-contrib-python-headless; "mil" is in the main package.
    Confidence is 1 where the tracker reports success, else 0 (then the box is lost and held).
    Boxes are enlarged to at least ``MIN_OPENCV_BOX`` pixels around their centre: OpenCV 5.1's
    MIL tracker hangs in ``init`` on a 4×4 box in a 32×32 image (seen here), not on 10×10.
    """

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig(method="opencv")
        import cv2

        names = {
            "csrt": "TrackerCSRT_create",
            "kcf": "TrackerKCF_create",
            "mil": "TrackerMIL_create",
        }
        attr = names[self.config.opencv_algorithm]
        factory = getattr(cv2, attr, None) or getattr(getattr(cv2, "legacy", None), attr, None)
        if factory is None:
            raise ImportError(
                f"OpenCV tracker {self.config.opencv_algorithm!r} is not in this OpenCV build; "
                "install opencv-contrib-python-headless, or use opencv_algorithm='mil' "
                "or method='ncc'"
            )
        self._factory = factory

    def track(
        self,
        image: np.ndarray,
        boxes: Sequence[Box],
        videos: torch.Tensor,
        actions: np.ndarray | None = None,
    ) -> TrackResult:
        """See `Tracker`; ``actions`` are ignored."""
        n, t, h, w = _check_videos(videos)
        k = len(boxes)
        scaled = _scaled_boxes(boxes, image, h, w)
        first = _first_frame(image, h, w, videos)
        to_u8 = lambda x: np.ascontiguousarray(  # noqa: E731
            (x.permute(1, 2, 0).clamp(0, 1) * 255).round().to(torch.uint8).cpu().numpy()[..., ::-1]
        )
        first_u8 = to_u8(first)
        frames = torch.nan_to_num(videos.detach().float(), nan=0.0)
        centers = np.zeros((n, t, k, 2))
        confidence = np.zeros((n, t, k))
        lost = np.zeros((n, t, k), dtype=bool)
        for j, box in enumerate(scaled):
            bw, bh = max(MIN_OPENCV_BOX, round(box.width)), max(MIN_OPENCV_BOX, round(box.height))
            cx, cy = box.center
            rect = (round(cx - bw / 2), round(cy - bh / 2), bw, bh)
            for i in range(n):
                tracker = self._factory()
                tracker.init(first_u8, rect)
                c = np.array(box.center)
                for step in range(t):
                    ok, r = tracker.update(to_u8(frames[i, step]))
                    if ok:
                        c = np.array([r[0] + r[2] / 2.0, r[1] + r[3] / 2.0])
                    centers[i, step, j] = c
                    confidence[i, step, j] = 1.0 if ok else 0.0
                    lost[i, step, j] = not ok
        sizes = np.array([[b.width, b.height] for b in scaled]).reshape(k, 2)
        return TrackResult(_output_boxes(centers, sizes, h, w), confidence, lost, (h, w))


def build_tracker(config: TrackerConfig) -> Tracker:
    """The tracker a config names."""
    if config.method == "opencv":
        return OpenCVTracker(config)
    return NCCTracker(config)
