"""The paper's two-stage training end to end on tiny data: pre-train on an imported LeRobot
dataset, then adapt on 20 target episodes with `vlmpc train --init`."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from square_world import square_episode

from vlmpc.cli import main
from vlmpc.data.episodes import EpisodeStore
from vlmpc.prediction.checkpoint import load_checkpoint
from vlmpc.prediction.rollout import DMVFNActPredictor

pytest.importorskip("pyarrow")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "data"))
from lerobot_fixture import CAMERA, write_v3

RUN = ["--batch", "4", "--width", "0.1", "--no-progress", "--threads", "1", "--device", "cpu"]


def test_pretrain_on_imported_lerobot_then_adapt_on_20_target_episodes(tmp_path) -> None:
    source = write_v3(tmp_path / "lerobot", [12, 10, 11, 9, 12])
    public = tmp_path / "public"
    keys = ["action[0]=dx", "action[1]=dy", "action[2]=dz", "action[3]=grip"]
    imp = ["import", "lerobot", str(source), "--camera", CAMERA, "--out", str(public)]
    assert main([*imp, "--size", "16", "--no-progress", "--action-keys", *keys]) == 0

    pre = tmp_path / "pre"
    assert main(["train", "--data", str(public), "--out", str(pre), "--steps", "3", *RUN]) == 0
    ck = load_checkpoint(pre)
    assert ck.step == 3 and ck.action_norm.names == ("dx", "dy", "dz", "grip")

    target = EpisodeStore(
        tmp_path / "target",
        {"world": "toy", "image_size": 16, "action_names": ["dx", "dy"]}
        | {"action_low": [-1, -1], "action_high": [1, 1]},
    )
    rng = np.random.default_rng(1)
    for k in range(30):
        target.write(k, square_episode(rng, length=5))
    adapt = tmp_path / "adapt"
    stage2 = ["--init", str(pre), "--max-episodes", "20", "--steps", "2", "--lr", "1e-4"]
    assert main(["train", "--data", str(target.root), "--out", str(adapt), *stage2, *RUN]) == 0
    ck = load_checkpoint(adapt)
    assert ck.step == 2 and ck.meta["train_episodes"] == 20
    assert ck.meta["action_mapping"] == {"dx": "dx", "dy": "dy"}  # dz, grip dropped by name
    assert ck.meta["init"] == str(pre) and ck.meta["init_weights_sha256"]
    pred = DMVFNActPredictor.load(adapt)
    video = pred.rollout(
        np.zeros((2, 16, 16, 3), np.uint8), np.zeros((2, 2)), np.zeros((3, 4, 2), np.float32)
    )
    assert tuple(video.shape) == (3, 4, 3, 16, 16)
