"""The shipped checkpoints predict what they predicted before the channels-last input builder.

``data/dmvfn_reference.npz`` holds frames each shipped checkpoint predicted for fixed inputs,
written by the network before `vlmpc.prediction.layout` (``torch.cat`` of NCHW inputs converted
to channels-last by each convolution). Regenerate only on purpose, with the code whose numbers
should become the reference::

    python tests/prediction/test_shipped_reference.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from vlmpc.prediction.rollout import DMVFNActPredictor

REFERENCE = Path(__file__).parent / "data" / "dmvfn_reference.npz"
WORLDS = ("robodesk", "board", "ur5_table")
N, T = 2, 3
TOLERANCE = 1e-4  # on [0, 1] frames: oneDNN's summation order may differ between layouts


def _inputs(pred: DMVFNActPredictor, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth frames with squares and actions spread over the checkpoint's normalised range."""
    rng = np.random.default_rng(seed)
    size, dim = pred.image_size, pred.action_dim
    yy, xx = np.mgrid[0:size, 0:size] / size
    frame = np.stack([xx, yy, 0.5 * (xx + yy)], axis=-1)
    frames = np.stack([frame, frame])
    for k in range(2):  # the square moves between O_{t-1} and O_t
        y, x = size // 3 + 2 * k, size // 4 + 3 * k
        frames[k, y : y + size // 5, x : x + size // 5] = (0.9, 0.2, 0.1)
    context = (frames * 255).round().astype(np.uint8)
    center = np.asarray(pred.action_norm.center, dtype=np.float32)
    scale = np.asarray(pred.action_norm.scale, dtype=np.float32)
    past = center + scale * rng.uniform(-0.8, 0.8, size=(2, dim)).astype(np.float32)
    cand = center + scale * rng.uniform(-0.8, 0.8, size=(N, T, dim)).astype(np.float32)
    return context, past, cand


def _predict(world: str, channels_last: bool) -> np.ndarray:
    torch.set_num_threads(1)
    pred = DMVFNActPredictor.load_default(world=world, channels_last=channels_last)
    return pred.rollout(*_inputs(pred, seed=len(world))).numpy()


@pytest.mark.parametrize("channels_last", [True, False], ids=["channels_last", "nchw"])
@pytest.mark.parametrize("world", WORLDS)
def test_shipped_checkpoint_predicts_the_reference(world: str, channels_last: bool) -> None:
    reference = np.load(REFERENCE)[world]
    video = _predict(world, channels_last)
    assert video.shape == reference.shape == (N, T, 3, *video.shape[-2:])
    # the reference is not trivial: the candidates lead to different futures
    assert float(np.abs(reference[0] - reference[1]).max()) > 1e-2
    assert float(np.abs(video - reference).max()) < TOLERANCE


if __name__ == "__main__":
    REFERENCE.parent.mkdir(exist_ok=True)
    frames = {w: _predict(w, channels_last=True) for w in WORLDS}
    np.savez_compressed(REFERENCE, **frames)
    print(f"wrote {REFERENCE}: {', '.join(f'{w} {v.shape}' for w, v in frames.items())}")
