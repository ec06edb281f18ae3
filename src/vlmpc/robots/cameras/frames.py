"""What every camera shares: the frame stamp on ``time.monotonic()`` and the resize.

Frames are stamped on the ``time.monotonic()`` clock, by the camera's own clock where it has one
on this clock or on the host's wall clock (`capture_stamp` checks that the stamp is plausible),
otherwise by the time the read *began*, so that a read that stalled (a hanging USB camera)
makes the frame as old as the stall and the safety layer's stale-frame check refuses it.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = [
    "VLM_MAX_SIDE",
    "capture_stamp",
    "check_size",
    "resize",
    "vlm_frame",
    "wall_to_monotonic",
]

# The longer side of the frame kept for a VLM. The planner's frames are small (64 px in VP²)
# while a VLM reads detail a thumbnail loses; the VLM clients downsize further to their own
# send size (`vlmpc.vlm.openai_config.OpenAICompatConfig.send_size`).
VLM_MAX_SIDE = 1024


def resize(image: np.ndarray, size: tuple[int, int] | None) -> np.ndarray:
    """(h, w, 3) -> (H, W, 3) for ``size`` = (H, W); unchanged when None or already that size."""
    if size is None or image.shape[:2] == size:
        return image
    interpolation = cv2.INTER_AREA if size[0] < image.shape[0] else cv2.INTER_LINEAR
    return cv2.resize(image, (size[1], size[0]), interpolation=interpolation)


def vlm_frame(image: np.ndarray, size: tuple[int, int] | None) -> np.ndarray | None:
    """The capture as a VLM is shown it: ``image`` (the camera's own (h, w, 3) frame) with its
    aspect ratio, downsized to at most `VLM_MAX_SIDE` on its longer side; None when the
    planner's frame of ``size`` = (H, W) already has as many pixels (nothing to add)."""
    h, w = image.shape[:2]
    if size is None or h * w <= size[0] * size[1]:
        return None
    scale = min(1.0, VLM_MAX_SIDE / max(h, w))
    if scale == 1.0:
        return np.ascontiguousarray(image)
    target = (max(1, round(h * scale)), max(1, round(w * scale)))
    return resize(image, target)


# a stamp later than the read's end by more than this is not on our clock
_FUTURE_S = 0.05


def capture_stamp(camera_s: float | None, read_start: float, read_end: float) -> float:
    """The frame's capture time on ``time.monotonic()``.

    Args:
        camera_s: the camera's own capture time on that clock (seconds), or None.
        read_start: ``time.monotonic()`` when the read began (before any flushed grab).
        read_end: ``time.monotonic()`` when the read returned.

    Returns:
        ``camera_s`` when it is plausible (> 0, not after ``read_end``), else ``read_start``.
    """
    if camera_s is not None and 0 < camera_s <= read_end + _FUTURE_S:
        return camera_s
    return read_start


def wall_to_monotonic(wall_s: float, wall_now: float, mono_now: float) -> float:
    """A ``time.time()`` stamp moved onto the ``time.monotonic()`` clock (same age)."""
    return mono_now - (wall_now - wall_s)


def check_size(size: tuple[int, int] | None) -> None:
    if size is not None and (len(size) != 2 or min(size) < 1):
        raise ValueError(f"camera size must be (height, width) with both >= 1, got {size}")
