"""The rollout's device options on CPU: bf16 autocast, torch.compile, memory layout."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
from vlmpc.prediction.normalization import ActionNorm
from vlmpc.prediction.rollout import DMVFNActPredictor

CFG = DMVFNActConfig(image_size=32, width=0.25, rgb_head_width=8, action_dim=3)


def _predictor(**kwargs) -> DMVFNActPredictor:
    torch.manual_seed(0)
    norm = ActionNorm.from_bounds([-1, -1, 0], [1, 1, 2], ("dx", "dy", "grip"))
    return DMVFNActPredictor(DMVFNAct(CFG), norm, "cpu", **kwargs)


def _inputs(n: int = 4, horizon: int = 3):
    rng = np.random.default_rng(0)
    context = rng.integers(0, 256, size=(2, 32, 32, 3), dtype=np.uint8)
    past = rng.uniform(-1, 1, size=(2, 3)).astype(np.float32)
    return context, past, rng.uniform(-1, 1, size=(n, horizon, 3)).astype(np.float32)


def test_memory_layout_does_not_change_results() -> None:
    a = _predictor(channels_last=True).rollout(*_inputs())
    b = _predictor(channels_last=False).rollout(*_inputs())
    torch.testing.assert_close(a, b, rtol=0, atol=1e-5)


def test_bf16_autocast_stays_close_to_fp32_and_returns_float32() -> None:
    ref = _predictor().rollout(*_inputs())
    half = _predictor(precision="bf16").rollout(*_inputs())
    assert half.dtype == torch.float32 and half.shape == ref.shape
    err = (half - ref).abs()
    assert float(err.mean()) < 0.01 and float(err.max()) < 0.15  # bf16 has an 8-bit mantissa
    with pytest.raises(ValueError, match="precision must be one of"):
        _predictor(precision="fp16")


def test_compile_flag_wraps_the_network_lazily() -> None:
    pred = _predictor(compile=True)  # torch.compile compiles on the first call, not here
    assert pred.compiled and pred.network is not pred.model
    assert pred.image_size == 32  # the raw module stays the API


@pytest.mark.slow
@pytest.mark.skipif(
    not os.environ.get("VLMPC_TEST_COMPILE"),
    reason="Inductor's C++ build takes over 6 minutes on a loaded 2-core machine; set "
    "VLMPC_TEST_COMPILE=1 (scripts/gpu_check.sh checks it on a GPU)",
)
def test_compiled_network_matches_eager() -> None:
    ref = _predictor().rollout(*_inputs())
    compiled = _predictor(compile=True)
    assert compiled.compiled
    torch.testing.assert_close(compiled.rollout(*_inputs()), ref, rtol=0, atol=1e-4)
