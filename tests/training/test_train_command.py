import json

import numpy as np
import pytest
from square_world import square_episode

from vlmpc.cli import main
from vlmpc.data.episodes import EpisodeStore
from vlmpc.prediction.checkpoint import load_checkpoint
from vlmpc.prediction.rollout import DMVFNActPredictor


@pytest.fixture
def store(tmp_path):
    st = EpisodeStore(
        tmp_path / "data",
        meta={
            "world": "toy",
            "image_size": 16,
            "action_names": ["dx", "dy"],
            "action_low": [-1, -1],
            "action_high": [1, 1],
        },
    )
    rng = np.random.default_rng(0)
    for k in range(12):
        st.write(k, square_episode(rng, length=6))
    return st


def test_train_init_and_resume(store, tmp_path) -> None:
    common = ["--data", str(store.root), "--batch", "4", "--no-progress", "--threads", "1"]
    out = tmp_path / "ck"
    assert (
        main(
            [
                "train",
                *common,
                "--out",
                str(out),
                "--steps",
                "3",
                "--width",
                "0.1",
                "--val-every",
                "2",
            ]
        )
        == 0
    )
    ck = load_checkpoint(out)
    assert ck.step == 3 and ck.config.width == 0.1 and ck.action_norm.names == ("dx", "dy")
    # rerunning with a larger budget resumes from step 3
    assert main(["train", *common, "--out", str(out), "--steps", "5", "--width", "0.1"]) == 0
    assert load_checkpoint(out).step == 5
    # stage 2: adapt on 2 episodes with a 2-step rollout loss
    out2 = tmp_path / "adapt"
    assert (
        main(
            [
                "train",
                *common,
                "--out",
                str(out2),
                "--steps",
                "2",
                "--init",
                str(out),
                "--max-episodes",
                "2",
                "--multistep",
                "2",
            ]
        )
        == 0
    )
    ck2 = load_checkpoint(out2)
    assert ck2.meta["train_episodes"] == 2 and ck2.meta["stage"] == "multistep"
    from vlmpc.prediction.checkpoint import checkpoint_identity

    assert ck2.meta["init_weights_sha256"] == checkpoint_identity(out)["weights_sha256"]
    records = [json.loads(x) for x in (out2 / "metrics.jsonl").read_text().splitlines()]
    assert records[-1]["step"] == 2
    pred = DMVFNActPredictor.load(out2)
    video = pred.rollout(np.zeros((2, 16, 16, 3), np.uint8), np.zeros((2, 2)), np.zeros((3, 4, 2)))
    assert video.shape == (3, 4, 3, 16, 16)


def test_train_rejects_bad_arguments(store, tmp_path) -> None:
    args = ["train", "--data", str(store.root), "--out", str(tmp_path / "x"), "--no-progress"]
    assert main([*args, "--steps", "0"]) == 2
    assert main([*args, "--steps", "1", "--width", "9"]) == 2
    with pytest.raises(SystemExit):
        main([*args])  # neither --steps nor --minutes
