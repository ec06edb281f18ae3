"""Scene cameras: OpenCV (a V4L2 device index or a video file) and Intel RealSense.

The paper's setup is one monocular RGB camera in front of the platform, looking at the arm and
the table; either camera here fills that role. Both return uint8 (H, W, 3) RGB frames resized to
the requested (height, width), stamped with ``time.monotonic()`` when the frame was taken.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vlmpc.robots.base import CameraFrame, RobotError
from vlmpc.robots.extras import import_extra

__all__ = ["OpenCVCamera", "RealSenseCamera"]


def _resize(image: np.ndarray, size: tuple[int, int] | None) -> np.ndarray:
    """(h, w, 3) -> (H, W, 3) for ``size`` = (H, W); unchanged when None or already that size."""
    if size is None or image.shape[:2] == size:
        return image
    interpolation = cv2.INTER_AREA if size[0] < image.shape[0] else cv2.INTER_LINEAR
    return cv2.resize(image, (size[1], size[0]), interpolation=interpolation)


def _check_size(size: tuple[int, int] | None) -> None:
    if size is not None and (len(size) != 2 or min(size) < 1):
        raise ValueError(f"camera size must be (height, width) with both >= 1, got {size}")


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
        _check_size(size)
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
        if not self._is_file:
            for _ in range(self.flush):
                self._capture.grab()
        ok, bgr = self._capture.read()
        if not ok and self._is_file and self.loop and self.frames_read > 0:
            self._capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, bgr = self._capture.read()
        stamp = time.monotonic()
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
        return CameraFrame(_resize(rgb, self.size), stamp)

    def disconnect(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None


class RealSenseCamera:
    """The colour stream of an Intel RealSense camera, through ``pyrealsense2``.

    Args:
        serial: the camera's serial number; None takes the first camera found.
        size: (height, width) of the returned frames (resized from the stream).
        stream: (height, width) the colour stream is opened at (a mode the camera supports).
        fps: stream frame rate.
        timeout_ms: longest wait for one frame.
    """

    def __init__(
        self,
        serial: str | None = None,
        size: tuple[int, int] | None = None,
        *,
        stream: tuple[int, int] = (480, 640),
        fps: int = 30,
        timeout_ms: int = 1000,
    ) -> None:
        _check_size(size)
        self.serial = serial
        self.size = size
        self.stream = stream
        self.fps = fps
        self.timeout_ms = timeout_ms
        self._pipeline: Any = None

    @property
    def resolution(self) -> tuple[int, int]:
        return self.size if self.size is not None else self.stream

    def connect(self) -> None:
        rs = import_extra("pyrealsense2", "realsense", "the RealSense camera")
        config = rs.config()
        if self.serial is not None:
            config.enable_device(self.serial)
        height, width = self.stream
        config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, self.fps)
        pipeline = rs.pipeline()
        try:
            pipeline.start(config)
        except RuntimeError as err:
            which = f"serial {self.serial}" if self.serial else "any serial"
            raise RobotError(
                f"RealSense camera ({which}) did not start: check that it is plugged into a USB 3"
                f" port, that the serial is right (rs-enumerate-devices lists them) and that "
                f"{width}x{height}@{self.fps} is a colour mode it supports ({err})"
            ) from err
        self._pipeline = pipeline

    def read(self) -> CameraFrame:
        if self._pipeline is None:
            raise RobotError("RealSenseCamera: not connected; call connect()")
        try:
            frames = self._pipeline.wait_for_frames(self.timeout_ms)
        except RuntimeError as err:
            raise RobotError(
                f"RealSenseCamera: no frame within {self.timeout_ms} ms: check the USB cable"
            ) from err
        stamp = time.monotonic()
        color = frames.get_color_frame()
        if not color:
            raise RobotError("RealSenseCamera: the frame set has no colour frame")
        rgb = np.ascontiguousarray(np.asanyarray(color.get_data()), dtype=np.uint8)
        return CameraFrame(_resize(rgb, self.size), stamp)

    def disconnect(self) -> None:
        if self._pipeline is not None:
            self._pipeline.stop()
            self._pipeline = None
