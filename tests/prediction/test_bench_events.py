"""Still clips and light-ring toggles of `vlmpc bench predictor` on tiny synthetic data."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from vlmpc.data.episodes import Episode
from vlmpc.data.windows import WindowSet
from vlmpc.prediction.bench_events import ring_report, still_report, toggle_windows
from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
from vlmpc.prediction.normalization import ActionNorm
from vlmpc.prediction.rollout import DMVFNActPredictor

CFG = DMVFNActConfig(action_dim=2, image_size=16, width=0.1, rgb_head_width=8)
NORM = ActionNorm.from_bounds([-1, -1], [1, 1], ("dx", "dy"))
RING = (slice(1, 3), slice(10, 14))  # the "light ring": 2 x 4 pixels at the top right


class _Copy(DMVFNAct):
    """A network that returns the current frame (a perfect still predictor)."""

    def forward(self, prev, cur, actions, **kwargs):
        return SimpleNamespace(final=cur)


def _episode(on_at: int, off_at: int, length: int = 6) -> tuple[Episode, np.ndarray]:
    """A still scene whose ring lights (+150) from frame ``on_at`` until ``off_at``."""
    frames = np.full((length + 1, 16, 16, 3), 60, np.uint8)
    lit = np.zeros((length + 1, 1), bool)
    lit[on_at:off_at] = True
    frames[lit[:, 0], RING[0], RING[1]] = 210
    actions = np.zeros((length, 2), np.float32)
    ep = Episode(frames, actions, np.zeros((length + 1, 1)), "toy", 0, "p", ("dx", "dy"))
    return ep, lit


def _masks() -> np.ndarray:
    masks = np.zeros((1, 16, 16), bool)
    masks[0, RING[0], RING[1]] = True
    return masks


def test_toggle_windows_find_every_window_with_a_change() -> None:
    (a, lit_a), (b, lit_b) = _episode(3, 5), _episode(7, 7)  # b never lights
    clips = WindowSet([a, b], horizon=2)  # windows at i = 1..4 per episode
    index, states = toggle_windows(clips, np.concatenate([lit_a, lit_b]))
    # a: lit frames 3, 4; window i covers frames i..i+2: toggles into 3 (i = 1, 2) and 5 (3, 4)
    assert index.tolist() == [0, 1, 2, 3]
    assert states.shape == (4, 3, 1)
    with pytest.raises(ValueError, match="lit must be"):
        toggle_windows(clips, lit_a)


def test_ring_report_is_zero_for_a_copying_network_and_one_for_the_truth() -> None:
    ep, lit = _episode(3, 5)
    clips = WindowSet([ep], horizon=2)
    copying = DMVFNActPredictor(_Copy(CFG), NORM)
    r = ring_report(copying, clips, lit, _masks())
    assert r["clips"] == 4 and r["toggles"] == 4
    assert np.isclose(r["true_change_255"], 150.0)
    net = r["predictors"]["dmvfn_act"]
    assert net["predicted_change_255"] == 0.0 and net["change_ratio"] == 0.0
    assert np.isclose(net["error_255"], 150.0)
    assert r["turning_on"]["toggles"] == 2 and r["turning_off"]["toggles"] == 2
    # the toggle into frame 3 is step 1 of window i = 2 only (and into frame 5 of i = 4)
    assert r["at_step_1"]["toggles"] == 2
    # no toggle at all: nothing to report
    still, never = _episode(7, 7)
    assert ring_report(copying, WindowSet([still], horizon=2), never, _masks())["toggles"] == 0
    with pytest.raises(ValueError, match="masks"):
        ring_report(copying, clips, lit, np.zeros((1, 16, 16), bool))


def test_still_report_is_exact_for_a_copy_and_lower_for_an_untrained_net() -> None:
    torch.manual_seed(0)
    frames = torch.rand(3, 3, 16, 16)
    copying = DMVFNActPredictor(_Copy(CFG), NORM)
    s = still_report(copying, frames, horizon=3)
    assert s["clips"] == 3 and s["psnr"] == [100.0, 100.0, 100.0]
    assert s["mean_abs_change_255"] == [0.0, 0.0, 0.0]
    net = DMVFNActPredictor(DMVFNAct(CFG), NORM)
    with torch.no_grad():  # an RGB head that paints: the net no longer copies exactly
        for p in net.model.parameters():
            p.add_(0.05 * torch.randn_like(p))
    s = still_report(net, frames, horizon=3)
    assert len(s["psnr"]) == 3 and all(v < 100.0 for v in s["psnr"])
    with pytest.raises(ValueError, match="horizon"):
        still_report(net, frames, horizon=0)
