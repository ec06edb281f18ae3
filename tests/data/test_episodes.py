import numpy as np
import pytest

from vlmpc.data.episodes import Episode, EpisodeStore

META = {
    "world": "toy",
    "image_size": 8,
    "action_names": ["dx", "dy"],
    "action_low": [-1, -1],
    "action_high": [1, 1],
}


def _episode(length: int = 4, seed: int = 0) -> Episode:
    rng = np.random.default_rng(seed)
    return Episode(
        frames=rng.integers(0, 255, (length + 1, 8, 8, 3), dtype=np.uint8),
        actions=rng.normal(size=(length, 2)).astype(np.float32),
        states=rng.normal(size=(length + 1, 3)),
        task="t",
        seed=seed,
        policy="random",
        action_names=("dx", "dy"),
    )


def test_round_trip(tmp_path):
    store = EpisodeStore(tmp_path, META)
    ep = _episode()
    path = store.write(0, ep)
    back = EpisodeStore(tmp_path).load(path)
    np.testing.assert_array_equal(back.frames, ep.frames)
    np.testing.assert_allclose(back.actions, ep.actions)
    assert (back.task, back.seed, back.policy, back.action_names) == (
        "t",
        0,
        "random",
        ("dx", "dy"),
    )
    assert store.paths() == [path]


def test_mismatched_meta_and_corrupt_file(tmp_path):
    EpisodeStore(tmp_path, META)
    with pytest.raises(ValueError, match="different metadata"):
        EpisodeStore(tmp_path, {**META, "image_size": 16})
    bad = tmp_path / "episodes" / "ep-000001.npz"
    bad.write_bytes(b"not an npz")
    with pytest.raises(ValueError, match="corrupt"):
        EpisodeStore.load(bad)


def test_shape_checks():
    with pytest.raises(ValueError, match="L\\+1 frames"):
        Episode(
            np.zeros((3, 8, 8, 3), np.uint8),
            np.zeros((3, 2), np.float32),
            np.zeros((4, 1)),
            "t",
            0,
            "p",
            ("a", "b"),
        )


def test_split_is_deterministic(tmp_path):
    store = EpisodeStore(tmp_path, META)
    for i in range(40):
        store.write(i, _episode(2, i))
    a = store.split(0.25)
    assert a == store.split(0.25)
    assert len(a[1]) > 0 and len(a[0]) > len(a[1])
    assert not set(a[0]) & set(a[1])


def test_version_2_episodes_are_npy_directories_read_as_memory_maps(tmp_path):
    store = EpisodeStore(tmp_path, META)
    assert store.meta["format_version"] == 2
    path = store.write(3, _episode(5, seed=1))
    assert path.is_dir() and (path / "frames.npy").is_file()
    assert store.paths() == [path]
    back = EpisodeStore.load(path, mmap=True)
    assert isinstance(back.frames, np.memmap) and not back.frames.flags.writeable
    np.testing.assert_array_equal(back.frames, _episode(5, seed=1).frames)
    store.write(3, _episode(5, seed=2))  # rewriting replaces the directory whole
    np.testing.assert_array_equal(EpisodeStore.load(path).frames, _episode(5, seed=2).frames)
    assert [p.name for p in (tmp_path / "episodes").iterdir()] == [path.name]


def test_version_1_stores_stay_readable_and_appendable(tmp_path):
    import json

    store = EpisodeStore(tmp_path, META)
    (tmp_path / "meta.json").write_text(json.dumps({**store.meta, "format_version": 1}))
    old = EpisodeStore(tmp_path, META)  # reopening an old collection keeps its format
    assert old.version == 1
    path = old.write(0, _episode())
    assert path.suffix == ".npz"
    np.testing.assert_array_equal(old.load(path, mmap=True).frames, _episode().frames)
    assert json.loads((tmp_path / "meta.json").read_text())["format_version"] == 1
