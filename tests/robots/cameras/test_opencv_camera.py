"""OpenCV camera on a real video file written by the test; the RealSense import guard; the
frame stamps (the camera's clock where plausible, else the read's start)."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import numpy as np
import pytest
from robot_helpers import VIDEO_FRAMES, VIDEO_SIZE, video_frame

from vlmpc.robots.base import Camera, RobotError
from vlmpc.robots.cameras.frames import VLM_MAX_SIDE, capture_stamp, vlm_frame, wall_to_monotonic
from vlmpc.robots.cameras.opencv import OpenCVCamera
from vlmpc.robots.cameras.realsense import RealSenseCamera


def test_reads_rgb_frames_in_order(video_file: Path) -> None:
    camera = OpenCVCamera(video_file)
    assert isinstance(camera, Camera)
    camera.connect()
    assert camera.resolution == VIDEO_SIZE
    for i in range(3):
        frame = camera.read()
        assert frame.image.shape == (*VIDEO_SIZE, 3) and frame.image.dtype == np.uint8
        # MJPG is lossy: compare loosely; red must come back as red (BGR -> RGB)
        assert np.abs(frame.image.astype(int) - video_frame(i)).mean() < 12
        assert frame.image[:, :8, 0].mean() > 180 and frame.image[:, :8, 2].mean() < 40
    camera.disconnect()


def test_resizes_to_the_requested_size(video_file: Path) -> None:
    camera = OpenCVCamera(str(video_file), size=(24, 20))
    camera.connect()
    assert camera.read().image.shape == (24, 20, 3) and camera.resolution == (24, 20)
    camera.disconnect()


def test_the_vlm_keeps_the_capture_at_its_own_size(video_file: Path) -> None:
    camera = OpenCVCamera(str(video_file), size=(24, 20))
    camera.connect()
    frame = camera.read()
    assert frame.vlm_image is not None and frame.vlm_image.shape == (*VIDEO_SIZE, 3)
    assert np.abs(frame.vlm_image.astype(int) - video_frame(0)).mean() < 12
    camera.disconnect()
    same = OpenCVCamera(str(video_file))  # the planner's frame is the capture: nothing to add
    same.connect()
    assert same.read().vlm_image is None
    same.disconnect()


def test_vlm_frame_downsizes_a_large_capture_and_keeps_its_aspect() -> None:
    big = np.zeros((1536, 2048, 3), np.uint8)
    out = vlm_frame(big, (64, 64))
    assert out is not None and out.shape == (768, VLM_MAX_SIDE, 3)
    small = np.zeros((48, 64, 3), np.uint8)
    assert vlm_frame(small, (64, 64)) is None and vlm_frame(small, None) is None


def test_end_of_file_is_a_clear_error_unless_looping(video_file: Path) -> None:
    camera = OpenCVCamera(video_file)
    camera.connect()
    for _ in range(VIDEO_FRAMES):
        camera.read()
    with pytest.raises(RobotError, match=f"ended after {VIDEO_FRAMES} frames"):
        camera.read()
    looping = OpenCVCamera(video_file, loop=True)
    looping.connect()
    frames = [looping.read().image for _ in range(VIDEO_FRAMES + 1)]
    np.testing.assert_array_equal(frames[0], frames[-1])


def test_missing_file_not_connected_and_bad_device(tmp_path: Path) -> None:
    with pytest.raises(RobotError, match="does not exist"):
        OpenCVCamera(tmp_path / "none.mp4").connect()
    (tmp_path / "junk.mp4").write_bytes(b"not a video")
    with pytest.raises(RobotError, match="cannot decode"):
        OpenCVCamera(tmp_path / "junk.mp4").connect()
    with pytest.raises(RobotError, match="not connected"):
        OpenCVCamera(0).read()
    with pytest.raises(RobotError, match="cannot open camera device 99"):
        OpenCVCamera(99).connect()
    with pytest.raises(ValueError, match="height, width"):
        OpenCVCamera(0, size=(0, 4))


@pytest.mark.skipif(
    importlib.util.find_spec("pyrealsense2") is not None, reason="pyrealsense2 is installed"
)
def test_realsense_guard_names_the_extra() -> None:
    with pytest.raises(ImportError, match=r"pip install 'vlmpc\[realsense\]'"):
        RealSenseCamera("123").connect()


def test_a_camera_clock_stamp_is_used_when_plausible() -> None:
    assert capture_stamp(99.5, read_start=99.0, read_end=100.0) == 99.5
    assert capture_stamp(10.0, read_start=99.0, read_end=100.0) == 10.0  # old: stale, as it is
    # not on this clock (zero, in the future, another epoch): the read's start instead
    for stamp in (None, 0.0, 100.5, 1.7e9):
        assert capture_stamp(stamp, read_start=99.0, read_end=100.0) == 99.0


def test_a_stalled_read_is_as_old_as_the_stall(video_file: Path) -> None:
    camera = OpenCVCamera(video_file)
    camera.connect()
    before = time.monotonic()
    frame = camera.read()  # a file has no camera clock: stamped when the read began
    assert before <= frame.timestamp <= time.monotonic()
    camera.disconnect()
    # a read that began 2 s before it returned is 2 s old at its return
    end = time.monotonic()
    assert end - capture_stamp(None, read_start=end - 2.0, read_end=end) == pytest.approx(2.0)


def test_wall_clock_stamps_move_onto_the_monotonic_clock() -> None:
    assert wall_to_monotonic(1000.0, wall_now=1000.25, mono_now=50.0) == pytest.approx(49.75)
