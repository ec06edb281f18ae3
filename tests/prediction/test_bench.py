import argparse
import json

import numpy as np
import pytest
import torch

from vlmpc.commands import bench_predictor
from vlmpc.data.episodes import Episode, EpisodeStore
from vlmpc.data.windows import WindowSet
from vlmpc.prediction.bench import count_macs, patch_warp_oracle, quality_report, speed_report
from vlmpc.prediction.checkpoint import save_checkpoint
from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
from vlmpc.prediction.normalization import ActionNorm
from vlmpc.prediction.rollout import DMVFNActPredictor

CFG = DMVFNActConfig(action_dim=2, image_size=16, width=0.1, rgb_head_width=8)
NORM = ActionNorm.from_bounds([-1, -1], [1, 1], ("dx", "dy"))


def _episode(rng: np.random.Generator, length: int = 6) -> Episode:
    frames = np.full((length + 1, 16, 16, 3), 40, np.uint8)
    actions = rng.uniform(-1, 1, size=(length, 2)).astype(np.float32)
    for k in range(length + 1):
        frames[k, 4 + k : 7 + k, 5:8] = 250  # a square moving down
    return Episode(frames, actions, np.zeros((length + 1, 1)), "toy", 0, "random", ("dx", "dy"))


def test_count_macs_matches_hand_count() -> None:
    net = torch.nn.Sequential(torch.nn.Conv2d(3, 4, 3, padding=1))
    assert count_macs(net, torch.zeros(2, 3, 8, 8)) == 8 * 8 * 4 * 3 * 9
    full = DMVFNAct(DMVFNActConfig(film=False, rgb_head=False))
    frame = torch.zeros(1, 3, 64, 64)
    macs = count_macs(full, frame, frame, torch.zeros(1, 3, 5))
    assert 0.15e9 < macs < 0.3e9  # REFERENCE: ≈ 0.19 GMAC per 64x64 frame, all 9 blocks


def test_quality_and_speed_reports() -> None:
    torch.manual_seed(0)
    pred = DMVFNActPredictor(DMVFNAct(CFG), NORM)
    rng = np.random.default_rng(0)
    clips = WindowSet([_episode(rng) for _ in range(3)], horizon=3)
    q = quality_report(pred, clips, max_clips=8)
    assert q["clips"] == 8 and q["horizon"] == 3
    copy = q["per_step"]["copy_last"]["psnr"]
    assert len(copy) == 3 and copy[0] > copy[-1]  # error grows with the horizon
    assert set(q["per_step"]) == {"dmvfn_act", "zero_actions", "copy_last"}
    assert q["sensitivity"]["clips_with_motion"] == 8
    assert q["motion_box"]["true_change_255"] > 10
    ratio = q["motion_box"]["error_over_change"]["dmvfn_act"]
    assert np.isfinite(ratio) and ratio > 0
    assert "effector_box" not in q  # the clips carry no boxes
    s = speed_report(pred, samples=(2, 3), horizon=2, loop_samples=2)
    assert [r["N"] for r in s["rows"]] == [2, 3]
    assert all(r["batched_frames_per_s"] > 0 and r["gflops"] > 0 for r in s["rows"])


def test_command_writes_json(tmp_path) -> None:
    store = EpisodeStore(
        tmp_path / "data",
        meta={
            "world": "toy",
            "image_size": 16,
            "action_names": ["dx", "dy"],
            "action_low": [-1, -1],
            "action_high": [1, 1],
        },
    )
    rng = np.random.default_rng(1)
    for k in range(30):
        store.write(k, _episode(rng))
    torch.manual_seed(0)
    save_checkpoint(tmp_path / "ck", DMVFNAct(CFG), NORM)
    parser = argparse.ArgumentParser()
    bench_predictor.add_arguments(parser)
    args = parser.parse_args(
        [
            "--checkpoint",
            str(tmp_path / "ck"),
            "--data",
            str(store.root),
            "--horizon",
            "3",
            "--samples",
            "2",
            "--speed-horizon",
            "2",
            "--loop-samples",
            "1",
            "--threads",
            "1",
            "--json",
            str(tmp_path / "out.json"),
        ]
    )
    assert bench_predictor.run(args) == 0
    data = json.loads((tmp_path / "out.json").read_text())
    assert "quality" in data and data["speed"]["rows"][0]["N"] == 2
    assert "effector_box" not in data["quality"]  # auto: no simulator boxes for this world
    assert data["quality"]["clips_from"] == "held-out"
    args.clips_from, args.skip_speed = "training", True
    assert bench_predictor.run(args) == 0
    train = json.loads((tmp_path / "out.json").read_text())["quality"]
    assert train["clips_from"] == "training" and train["clips"] == data["quality"]["clips"]
    args.clips_from = "held-out"
    args.effector_boxes = "segmentation"
    with pytest.raises(ValueError, match="effector boxes need a world that can restore its states"):
        bench_predictor.run(args)


def _untrained_and_two_episodes() -> tuple[DMVFNActPredictor, list[Episode]]:
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    return DMVFNActPredictor(DMVFNAct(CFG), NORM), [_episode(rng) for _ in range(2)]


def test_effector_box_ratio_is_measured_inside_the_given_boxes() -> None:
    pred, eps = _untrained_and_two_episodes()
    # a 4 x 4 box where the square is (rows 4+k..7+k), and one clip's box out of view
    boxes = [np.array([[5.0, 4.0 + k, 9.0, 8.0 + k] for k in range(7)]) for _ in eps]
    boxes[1][:] = np.nan
    clips = WindowSet(eps, horizon=1, boxes=boxes)
    q = quality_report(pred, clips, max_clips=len(clips))
    e = q["effector_box"]
    # union of O_t's and O_{t+1}'s boxes: 4 columns x 5 rows; NaN boxes select no pixel
    assert e["pixels_per_clip"] == 20 * 5 / 10
    # the square (3 columns) moves one row a step: 2 rows x 3 columns of the box's 20 pixels
    # change by 210
    assert np.isclose(e["true_change_255"], 210 * 6 / 20, atol=0.5)
    ratio = e["error_over_change"]["dmvfn_act"]
    assert np.isfinite(ratio) and ratio > 0
    # the square moves 1 px a step: a warp that sees the answer finds it exactly
    assert e["patch_warp_oracle"]["shift_1px"] < 0.05


def test_effector_box_parts_partition_the_box_by_coverage() -> None:
    pred, eps = _untrained_and_two_episodes()
    # the moving square is the "effector": rows 4+k..6+k, columns 5..7; its box pads it by 1
    boxes = [np.array([[4.0, 3.0 + k, 9.0, 8.0 + k] for k in range(7)]) for _ in eps]
    coverage = []
    for ep in eps:
        cov = np.zeros(ep.frames.shape[:3], np.float32)
        for k in range(cov.shape[0]):
            cov[k, 4 + k : 7 + k, 5:8] = 1.0
        coverage.append(cov)
    clips = WindowSet(eps, horizon=1, boxes=boxes, coverage=coverage)
    q = quality_report(pred, clips, max_clips=len(clips))
    parts = q["effector_box_parts"]
    # O_t ∪ O_{t+1} box: 5 columns x 6 rows; the square in both frames: 2 rows x 3 columns,
    # enters 1 row, leaves 1 row, ring: the rest of the box within 1 px (all of it here)
    pixels = {k: v["pixels_per_clip"] for k, v in parts.items()}
    assert pixels == {"effector_both": 6, "entering": 3, "leaving": 3, "edge_ring": 18, "rest": 0}
    assert sum(pixels.values()) == q["effector_box"]["pixels_per_clip"]
    assert parts["effector_both"]["true_change_255"] == 0.0  # a flat square moving on itself
    assert np.isclose(parts["entering"]["true_change_255"], 210, atol=0.5)
    assert np.isclose(parts["leaving"]["true_change_255"], 210, atol=0.5)
    shares = [v["share_of_error"] for v in parts.values() if np.isfinite(v["share_of_error"])]
    assert np.isclose(sum(shares), 1.0)


def test_patch_warp_oracle_recovers_a_rigid_shift_within_its_radius() -> None:
    gen = torch.Generator().manual_seed(0)
    cur = torch.rand(1, 3, 16, 16, generator=gen)
    target = torch.roll(cur, shifts=(2, -1), dims=(2, 3))  # moved 2 px down, 1 px left
    inner = (slice(None), slice(None), slice(4, 12), slice(4, 12))  # away from the border
    assert float((patch_warp_oracle(cur, target, 2) - target)[inner].abs().max()) == 0.0
    # too small a radius cannot find it
    assert float((patch_warp_oracle(cur, target, 1) - target)[inner].abs().mean()) > 0.05


def test_error_parts_need_simulator_boxes(tmp_path) -> None:
    store = EpisodeStore(tmp_path / "data", meta={"world": "toy", "image_size": 16})
    rng = np.random.default_rng(1)
    for k in range(30):
        store.write(k, _episode(rng))
    save_checkpoint(tmp_path / "ck", DMVFNAct(CFG), NORM)
    parser = argparse.ArgumentParser()
    bench_predictor.add_arguments(parser)
    args = parser.parse_args(
        ["--checkpoint", str(tmp_path / "ck"), "--data", str(store.root), "--horizon", "2",
         "--skip-speed", "--threads", "1", "--error-parts"]
    )  # fmt: skip
    with pytest.raises(ValueError, match="--error-parts needs effector boxes"):
        bench_predictor.run(args)
