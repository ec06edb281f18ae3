"""`RealSenseCamera`: the colour stream of an Intel RealSense camera through ``pyrealsense2``
(extra ``realsense``).

Frames are uint8 (H, W, 3) RGB resized to the requested (height, width). A frame whose timestamp
domain is the host's system or global time is stamped by it (moved from the wall clock onto
``time.monotonic()``); a hardware-clock frame is stamped when the read began, so that a stalled
read is stale.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from vlmpc.robots.base import CameraFrame, RobotError
from vlmpc.robots.cameras.frames import (
    capture_stamp,
    check_size,
    resize,
    vlm_frame,
    wall_to_monotonic,
)
from vlmpc.robots.extras import import_extra

__all__ = ["RealSenseCamera"]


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
        check_size(size)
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
        start = time.monotonic()
        try:
            frames = self._pipeline.wait_for_frames(self.timeout_ms)
        except RuntimeError as err:
            raise RobotError(
                f"RealSenseCamera: no frame within {self.timeout_ms} ms: check the USB cable"
            ) from err
        color = frames.get_color_frame()
        if not color:
            raise RobotError("RealSenseCamera: the frame set has no colour frame")
        stamp = capture_stamp(self._host_stamp(color), start, time.monotonic())
        rgb = np.ascontiguousarray(np.asanyarray(color.get_data()), dtype=np.uint8)
        return CameraFrame(resize(rgb, self.size), stamp, vlm_frame(rgb, self.size))

    def _host_stamp(self, frame: Any) -> float | None:
        """The frame's capture time on ``time.monotonic()`` when the camera stamps it on the
        host's clock (system or global time domain, ms since the epoch), else None."""
        rs = import_extra("pyrealsense2", "realsense", "the RealSense camera")
        domains = (rs.timestamp_domain.system_time, rs.timestamp_domain.global_time)
        if frame.get_frame_timestamp_domain() not in domains:
            return None  # a hardware clock of its own: not comparable
        return wall_to_monotonic(frame.get_timestamp() / 1000.0, time.time(), time.monotonic())

    def disconnect(self) -> None:
        if self._pipeline is not None:
            self._pipeline.stop()
            self._pipeline = None
