"""End-effector boxes of recorded frames, from the simulator states stored with them.

The predictor's quality where the arm acts (`vlmpc.prediction.bench`) and an optional training
weight (`vlmpc.training.losses`) need to know where the end effector is in each frame. Episodes
store the world's state with every frame, so the box comes from the simulator, two ways:

- ``"segmentation"``: restore the state and box the effector's visible pixels in a segmentation
  render: the same box the tracker and the oracle φ_C give (RoboDesk: ≈ 25 ms a frame on the
  project's 2-core machine);
- ``"projection"``: no render. RoboDesk: the effector's point through the camera and a square
  around it (≈ 17k training frames in well under a second; it ignores the arm's pose). Board:
  the effector cylinder's vertices through the camera (`BoardEnv.boxes`), exact but for
  occlusion.

`effector_coverage` gives, from the same segmentation renders, the fraction of each pixel the
effector covers (RoboDesk: area-resampled from the box render; board: one sample a pixel), so
the bench can tell the effector's pixels from the background and the edges in its box.

Worlds: "robodesk" (76-D VP² states) and "board" (its full simulator state, `BoardEnv.get_state`).
Boxes are (F, 4) float arrays ``x1, y1, x2, y2`` in pixels of the ``image_size`` frame; a frame
whose effector is out of view is a row of NaN.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = [
    "PROJECTION_HALF",
    "SOURCES",
    "WORLDS",
    "effector_boxes",
    "effector_coverage",
    "union_boxes",
]

SOURCES = ("segmentation", "projection")
WORLDS = ("robodesk", "board")
# Half side of the projected square, a fraction of the image side: 8 px at 64, about the
# extent of the hand and fingers that segmentation boxes give at 64 px (≈ 13 × 13 px).
PROJECTION_HALF = 0.125
_VP2_STATE_DIM = 76


def _robodesk_qpos(state: np.ndarray) -> np.ndarray:
    """qpos (38,) of a 76-D VP² state: robot qpos 9, robot qvel 9, object qpos 29, ..."""
    return np.concatenate([state[:9], state[18:47]])


def effector_boxes(
    states: Sequence[np.ndarray],
    world: str,
    image_size: int,
    source: str = "segmentation",
    env: Any = None,
) -> list[np.ndarray]:
    """Effector boxes (L+1, 4) of each episode's states (L+1, S).

    Args:
        states: one (L+1, S) array per episode.
        world: the store's world, "robodesk" or "board".
        image_size: side of the frames the boxes are for.
        source: "segmentation" or "projection" (see the module docstring).
        env: an env of that world rendering ``image_size`` frames to reuse (its physics state
            is overwritten); when None one is built and closed here.
    """
    if source not in SOURCES:
        raise ValueError(f"source must be one of {SOURCES}, got {source!r}")
    return _with_env(states, world, image_size, env, lambda e: _boxes(states, world, source, e))


def effector_coverage(
    states: Sequence[np.ndarray], world: str, image_size: int, env: Any = None
) -> list[np.ndarray]:
    """Effector coverage (L+1, H, W) float32 in [0, 1] of each episode's states (L+1, S).

    Arguments as `effector_boxes` (always from segmentation renders).
    """

    def run(e: Any) -> list[np.ndarray]:
        out = []
        for s in states:
            maps = np.zeros((s.shape[0], image_size, image_size), np.float32)
            for i, state in enumerate(s):
                _restore(e, world, state)
                maps[i] = e.coverage("end_effector")
            out.append(maps)
        return out

    return _with_env(states, world, image_size, env, run)


def _with_env(
    states: Sequence[np.ndarray],
    world: str,
    image_size: int,
    env: Any,
    run: Callable[[Any], list[np.ndarray]],
) -> list[np.ndarray]:
    """Validates the states and calls ``run`` with ``env`` or a fresh env of ``world``."""
    if world not in WORLDS:
        raise ValueError(f"effector boxes need a store of world {WORLDS}; this one is {world!r}")
    if world == "robodesk":
        for k, s in enumerate(states):
            if s.ndim != 2 or s.shape[1] != _VP2_STATE_DIM:
                raise ValueError(
                    f"episode {k}: RoboDesk states must be (L+1, {_VP2_STATE_DIM}), got {s.shape}"
                )
    if env is not None:
        if env.image_size != image_size:
            raise ValueError(f"env renders {env.image_size} px frames, image_size is {image_size}")
        return run(env)
    if world == "robodesk":
        from vlmpc.envs.robodesk import RoboDeskEnv

        with RoboDeskEnv("push_red", image_size=image_size) as own:
            return run(own)
    from vlmpc.envs.board import BoardEnv

    with BoardEnv(image_size=image_size, boxes=False) as board:
        return run(board)


def _restore(env: Any, world: str, state: np.ndarray) -> None:
    if world == "robodesk":
        env.physics.data.qpos[:] = _robodesk_qpos(state)
        env.physics.forward()
    else:
        env.set_state(state)


def _boxes(states: Sequence[np.ndarray], world: str, source: str, env: Any) -> list[np.ndarray]:
    if world == "robodesk" and source == "projection":
        half = PROJECTION_HALF * env.image_size
        out = []
        for s in states:
            uv = env.project(s[:, -3:])  # the IK site, the last 3 entries of the VP² state
            out.append(np.concatenate([uv - half, uv + half], axis=1).clip(0, env.image_size))
        return out
    out = []
    for s in states:
        rows = np.full((s.shape[0], 4), np.nan)
        for i, state in enumerate(s):
            _restore(env, world, state)
            if world == "robodesk":
                box = env.boxes().get("end_effector")
            else:
                box = env.boxes(source=source).get("end_effector")
            if box is not None:
                rows[i] = (box.x1, box.y1, box.x2, box.y2)
        out.append(rows)
    return out


def union_boxes(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise union of (..., 4) xyxy boxes; NaN where either is NaN."""
    return np.concatenate(
        [np.minimum(a[..., :2], b[..., :2]), np.maximum(a[..., 2:], b[..., 2:])], axis=-1
    )
