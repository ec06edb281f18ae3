import dataclasses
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


def test_train_batch_shares(store, tmp_path, capsys) -> None:
    args = ["train", "--data", str(store.root), "--no-progress", "--steps", "2", "--width", "0.1"]
    out = tmp_path / "still"
    assert main([*args, "--out", str(out), "--still-fraction", "0.25"]) == 0
    state = json.loads((out / "train_state.json").read_text())
    assert state["args"]["mix"]["still_fraction"] == 0.25
    capsys.readouterr()
    assert main([*args, "--out", str(tmp_path / "a"), "--still-fraction", "1.5"]) == 2
    assert "--still-fraction must be in [0, 1)" in capsys.readouterr().err
    assert main([*args, "--out", str(tmp_path / "b"), "--event-fraction", "0.2"]) == 2
    assert "need a world with events" in capsys.readouterr().err


def _store(root, names, seed, episodes=6, low=-1.0, high=1.0) -> EpisodeStore:
    meta = {"world": "toy", "image_size": 16, "action_names": names}
    dim = len(names)
    st = EpisodeStore(root, {**meta, "action_low": [low] * dim, "action_high": [high] * dim})
    rng = np.random.default_rng(seed)
    for k in range(episodes):
        episode = square_episode(rng, length=6)
        if dim != 2:
            actions = np.zeros((6, dim), np.float32)
            episode = dataclasses.replace(episode, actions=actions, action_names=tuple(names))
        st.write(k, episode)
    return st


def test_train_on_several_stores_at_once(tmp_path, capsys) -> None:
    # three "pre-training datasets" of one action space, the last with wider bounds
    roots = [tmp_path / f"set{k}" for k in range(3)]
    stores = [_store(r, ["dx", "dy"], seed=k, high=1.0 + k) for k, r in enumerate(roots)]
    out = tmp_path / "pre"
    data_args = [a for r in roots for a in ("--data", str(r))]
    common = ["--batch", "4", "--width", "0.1", "--no-progress", "--threads", "1"]
    args = ["train", *data_args, "--out", str(out), "--steps", "2", "--max-episodes", "4"]
    assert main([*args, *common, "--val-fraction", "0.34"]) == 0
    ck = load_checkpoint(out)
    split = [st.split(0.34, seed=0) for st in stores]
    used = sum(min(4, len(t)) for t, _ in split)  # --max-episodes applies to each store
    assert ck.meta["train_episodes"] == used > 4
    assert ck.meta["val_episodes"] == sum(len(v) for _, v in split) > 0
    assert ck.meta["data"] == [str(r) for r in roots] and ck.meta["world"] == "toy"
    # the normalisation spans every store's bounds: [-1, 3]
    assert ck.action_norm.center == (1.0, 1.0) and ck.action_norm.scale == (2.0, 2.0)
    assert f"{used} training episodes" in capsys.readouterr().out
    # one store keeps its path as a string (older readers of meta["data"])
    single = tmp_path / "single"
    args = ["train", "--data", str(roots[0]), "--out", str(single), "--steps", "1"]
    assert main([*args, *common]) == 0
    assert load_checkpoint(single).meta["data"] == str(roots[0])


def test_several_stores_must_share_the_action_space(tmp_path, capsys) -> None:
    a = _store(tmp_path / "a", ["dx", "dy"], seed=0)
    b = _store(tmp_path / "b", ["dx", "dy", "grip"], seed=1)
    common = ["--steps", "1", "--no-progress", "--threads", "1", "--width", "0.1"]
    args = ["train", "--data", str(a.root), "--data", str(b.root), "--out", str(tmp_path / "x")]
    assert main([*args, *common]) == 2
    err = capsys.readouterr().err
    assert f"--data {b.root} has 16 px frames and 3 action axes" in err
    twice = ["train", "--data", str(a.root), "--data", str(a.root), "--out", str(tmp_path / "y")]
    assert main([*twice, *common]) == 2
    assert "names a store twice" in capsys.readouterr().err
