"""`OpenCVCamera`: a V4L2 device index or a video file through ``cv2.VideoCapture``.

Frames are uint8 (H, W, 3) RGB resized to the requested (height, width). Stamps: OpenCV's V4L2
backend (Linux) reports each buffer's capture time in ``CAP_PROP_POS_MSEC``, taken by the kernel
on CLOCK_MONOTONIC, the clock of ``time.monotonic()``: that is the frame's stamp. Other backends
and video files (whose POS_MSEC is a position in the file) are stamped when the read began
(`vlmpc.robots.cameras.frames.capture_stamp`), so that a stalled read is stale.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vlmpc.robots.base import CameraFrame, RobotError
from vlmpc.robots.cameras.frames import capture_stamp, check_size, resize, vlm_frame

__all__ = ["OpenCVCamera"]


class OpenCVCamera:
    """A camera read through ``cv2.VideoCapture``.

    Args:
        source: a V4L2 device index (0 for /dev/video0) or the path of a video file.
        size: (height, width) of the returned frames; None keeps the source's size.
        loop: for a video file, start again at its end instead of raising.
        flush: for a device, frames grabbed and dropped before each read, so that the frame
            returned is the newest rather than one waiting in the driver's buffer.
    """

    def __init__(
        self,
        source: int | str | Path,
        size: tuple[int, int] | None = None,
        *,
        loop: bool = False,
        flush: int = 1,
    ) -> None:
        check_size(size)
        self.source = source
        self.size = size
        self.loop = loop
        self.flush = flush
        self._is_file = not isinstance(source, int)
        self._capture: Any = None
        self._native: tuple[int, int] | None = None
        self.frames_read = 0

    @property
    def resolution(self) -> tuple[int, int]:
        if self.size is not None:
            return self.size
        return self._native or (0, 0)  # the source's own size is known once connected

    def connect(self) -> None:
        if isinstance(self.source, int):
            capture = cv2.VideoCapture(self.source)
        else:
            path = Path(self.source)
            if not path.is_file():
                raise RobotError(f"OpenCVCamera: video file {str(path)!r} does not exist")
            capture = cv2.VideoCapture(str(path))
        if not capture.isOpened():
            capture.release()
            if self._is_file:
                raise RobotError(f"OpenCVCamera: cannot decode video file {str(self.source)!r}")
            raise RobotError(
                f"OpenCVCamera: cannot open camera device {self.source} (/dev/video{self.source}):"
                " check that it is plugged in, not used by another program, and readable "
                "(the 'video' group)"
            )
        if not self._is_file:
            capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # keep the driver's queue short
        height = int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        width = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH))
        self._native = (height, width) if height > 0 and width > 0 else None
        self._capture = capture
        self.frames_read = 0

    def read(self) -> CameraFrame:
        if self._capture is None:
            raise RobotError(f"OpenCVCamera({self.source!r}): not connected; call connect()")
        start = time.monotonic()
        if not self._is_file:
            for _ in range(self.flush):
                self._capture.grab()
        ok, bgr = self._capture.read()
        if not ok and self._is_file and self.loop and self.frames_read > 0:
            self._capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, bgr = self._capture.read()
        stamp = capture_stamp(self._device_stamp(), start, time.monotonic())
        if not ok or bgr is None:
            if self._is_file:
                raise RobotError(
                    f"OpenCVCamera: video file {str(self.source)!r} ended after "
                    f"{self.frames_read} frames"
                )
            raise RobotError(
                f"OpenCVCamera: camera device {self.source} returned no frame after "
                f"{self.frames_read} frames: check the cable and that no other program took it"
            )
        self.frames_read += 1
        rgb = np.ascontiguousarray(bgr[:, :, ::-1])  # OpenCV decodes BGR
        return CameraFrame(resize(rgb, self.size), stamp, vlm_frame(rgb, self.size))

    def _device_stamp(self) -> float | None:
        """The V4L2 buffer's capture time (CLOCK_MONOTONIC, s), or None off that backend
        (a video file's POS_MSEC is its position in the file, not a clock)."""
        if self._is_file or self._capture.getBackendName() != "V4L2":
            return None
        return float(self._capture.get(cv2.CAP_PROP_POS_MSEC)) / 1000.0

    def disconnect(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None
