"""Frames of LeRobot cameras: mp4 decoding (ffmpeg from imageio-ffmpeg) and image cells.

Both crop the frame to its centred square (optional) and area-resize it to the model's size.
"""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["VideoError", "decode_image", "read_video_frames"]


class VideoError(RuntimeError):
    """A video file is missing, unreadable or shorter than its episode."""


def decode_image(value: Any, size: int, crop: bool) -> np.ndarray:
    """A PNG/JPEG image cell ({"bytes": ...} or bytes) as (size, size, 3) uint8 RGB."""
    import cv2

    data = value.get("bytes") if isinstance(value, dict) else value
    if not data:
        raise VideoError("an image cell holds no bytes (images stored as external paths?)")
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise VideoError("an image cell does not decode")
    img = img[:, :, ::-1]
    if crop:
        h, w = img.shape[:2]
        s = min(h, w)
        img = img[(h - s) // 2 : (h - s) // 2 + s, (w - s) // 2 : (w - s) // 2 + s]
    return np.ascontiguousarray(cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA))


def read_video_frames(
    path: Path, times: np.ndarray, fps: float, size: int, crop: bool = True
) -> np.ndarray:
    """The frames shown at ``times`` (s, non-decreasing) of a video, cropped and resized.

    ffmpeg seeks to half a frame before the first time (input seeking decodes from the previous
    keyframe and drops what precedes, so it is frame-accurate) and decodes forward from there:
    an episode in the middle of a v3.0 file costs its own frames, not the file's.

    Returns:
        (len(times), size, size, 3) uint8.

    Raises:
        VideoError: missing file, a decoding error, or fewer frames than the last time needs.
    """
    if not path.is_file():
        raise VideoError(f"missing video {path}")
    if len(times) == 0:
        return np.zeros((0, size, size, 3), np.uint8)
    number = np.rint(np.asarray(times, np.float64) * fps).astype(np.int64)
    if np.any(np.diff(number) < 0) or number[0] < 0:
        raise ValueError("frame times must be non-negative and non-decreasing")
    rel = number - number[0]
    wanted = np.bincount(rel, minlength=int(rel[-1]) + 1)
    out = np.empty((len(times), size, size, 3), np.uint8)
    k = 0
    seek = max(number[0] / fps - 0.5 / fps, 0.0)
    for i, frame in enumerate(_decode(path, seek, size, crop, int(rel[-1]) + 1)):
        out[k : k + wanted[i]] = frame
        k += int(wanted[i])
    if k != len(times):
        raise VideoError(
            f"{path}: ends before {times[-1]:.2f} s (decoded {k} of {len(times)} frames)"
        )
    return out


def _decode(path: Path, seek: float, size: int, crop: bool, count: int) -> Iterator[np.ndarray]:
    import imageio_ffmpeg

    filters = "crop='min(iw,ih)':'min(iw,ih)'," if crop else ""
    cmd = [
        imageio_ffmpeg.get_ffmpeg_exe(),
        *("-v", "error", "-nostdin", "-ss", f"{seek:.6f}", "-i", str(path)),
        *("-map", "0:v:0", "-fps_mode", "passthrough", "-frames:v", str(count)),
        *("-vf", f"{filters}scale={size}:{size}:flags=area"),
        *("-f", "rawvideo", "-pix_fmt", "rgb24", "-"),
    ]
    nbytes = size * size * 3
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    try:
        while True:
            buf = proc.stdout.read(nbytes)
            if len(buf) < nbytes:
                break
            yield np.frombuffer(buf, np.uint8).reshape(size, size, 3)
        err = proc.stderr.read().decode(errors="replace").strip()
        if proc.wait() != 0:
            raise VideoError(f"{path}: ffmpeg failed: {err.splitlines()[-1] if err else '?'}")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()
