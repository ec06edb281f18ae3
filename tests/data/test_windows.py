import numpy as np
import pytest

from vlmpc.data.episodes import Episode, EpisodeStore
from vlmpc.data.windows import WindowSet, load_episodes


def _episode(length: int, offset: int, dim: int = 2) -> Episode:
    """Frame j is filled with offset + j; action j is (offset + j, -(offset + j))."""
    frames = np.zeros((length + 1, 4, 4, 3), np.uint8)
    frames += (offset + np.arange(length + 1, dtype=np.uint8))[:, None, None, None]
    base = offset + np.arange(length, dtype=np.float32)
    actions = np.stack([base, -base], axis=1)[:, :dim].astype(np.float32)
    return Episode(
        frames=frames,
        actions=actions,
        states=np.zeros((length + 1, 1)),
        task="t",
        seed=0,
        policy="test",
        action_names=("dx", "dy")[:dim],
    )


def test_window_indexing_matches_the_documented_convention() -> None:
    ws = WindowSet([_episode(5, 0), _episode(4, 100)], horizon=1)
    assert len(ws) == 4 + 3  # i = 1 .. L-1 per episode
    b = ws.gather(np.arange(len(ws)))
    i = b.context[:, 1, 0, 0, 0].astype(int)  # O_t = frames[i] -> value offset + i
    assert np.all(b.context[:, 0, 0, 0, 0] == i - 1)
    assert np.all(b.targets[:, 0, 0, 0, 0] == i + 1)
    # a_{t+1} = actions[i] (value offset + i), a_t = actions[i-1], a_{t-1} = actions[i-2] or 0
    assert np.all(b.actions[:, 0, 0] == i)
    assert np.all(b.past_actions[:, 1, 0] == i - 1)
    first = (i == 1) | (i == 101)
    assert np.all(b.past_actions[first, 0] == 0)
    assert np.all(b.past_actions[~first, 0, 0] == i[~first] - 2)
    assert np.all(b.past_actions[:, :, 1] == -b.past_actions[:, :, 0])


def test_multistep_clips() -> None:
    ws = WindowSet([_episode(6, 0)], horizon=3)
    assert len(ws) == 6 - 3  # i = 1 .. 3
    b = ws.gather(np.arange(len(ws)))
    assert b.targets.shape == (3, 3, 4, 4, 3) and b.actions.shape == (3, 3, 2)
    i = b.context[:, 1, 0, 0, 0].astype(int)
    assert np.all(b.targets[:, :, 0, 0, 0] == i[:, None] + 1 + np.arange(3))
    assert np.all(b.actions[:, :, 0] == i[:, None] + np.arange(3))


def test_start_windows() -> None:
    ws = WindowSet([_episode(3, 10)], horizon=1, start_windows=True)
    b = ws.gather(np.array([0]))
    assert np.all(b.context[0, :, 0, 0, 0] == 10)  # frames[0] twice
    assert np.all(b.past_actions == 0)
    assert b.actions[0, 0, 0] == 10 and b.targets[0, 0, 0, 0, 0] == 11


def test_sample_is_seeded_and_to_torch_shapes() -> None:
    ws = WindowSet([_episode(8, 0), _episode(8, 50)])
    a = ws.sample(5, np.random.default_rng(3))
    b = ws.sample(5, np.random.default_rng(3))
    assert np.array_equal(a.context, b.context) and np.array_equal(a.actions, b.actions)
    prev, cur, past, future, tgt = a.to_torch()
    assert prev.shape == (5, 3, 4, 4) and cur.shape == (5, 3, 4, 4)
    assert past.shape == (5, 2, 2) and future.shape == (5, 1, 2) and tgt.shape == (5, 1, 3, 4, 4)
    assert float(tgt.max()) <= 1.0


def test_iterate_covers_and_limits() -> None:
    ws = WindowSet([_episode(10, 0)])
    assert sum(len(b) for b in ws.iterate(4)) == len(ws)
    assert sum(len(b) for b in ws.iterate(4, limit=5)) == 5


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="horizon"):
        WindowSet([_episode(3, 0)], horizon=0)
    with pytest.raises(ValueError, match="at least one"):
        WindowSet([])
    with pytest.raises(ValueError, match="actions must be"):
        WindowSet([_episode(3, 0), _episode(3, 0, dim=1)])


def test_load_from_store(tmp_path) -> None:
    store = EpisodeStore(
        tmp_path,
        meta={
            "world": "toy",
            "image_size": 4,
            "action_names": ["dx", "dy"],
            "action_low": [-1, -1],
            "action_high": [1, 1],
        },
    )
    for k in range(3):
        store.write(k, _episode(4, 10 * k))
    eps = load_episodes(store.paths(), max_episodes=2)
    assert len(eps) == 2
    assert len(WindowSet(eps)) == 2 * 3


def test_boxes_travel_with_their_frames() -> None:
    eps = [_episode(5, 0), _episode(4, 100)]
    # box row j of an episode holds (offset + j) in every coordinate, like its frame
    boxes = [
        np.repeat((off + np.arange(e.frames.shape[0]))[:, None], 4, 1)
        for e, off in zip(eps, (0, 100), strict=True)
    ]
    ws = WindowSet(eps, horizon=2, boxes=[b.astype(float) for b in boxes])
    b = ws.gather(np.arange(len(ws)))
    assert b.boxes is not None and b.boxes.shape == (len(ws), 3, 4)
    i = b.context[:, 1, 0, 0, 0].astype(int)
    assert np.all(b.boxes[:, 0, 0] == i)  # O_t's box
    assert np.all(b.boxes[:, 2, 0] == b.targets[:, 1, 0, 0, 0])  # O_{t+2}'s box
    assert WindowSet(eps).gather(np.arange(2)).boxes is None
    with pytest.raises(ValueError, match=r"boxes\[1\] must be \(5, 4\)"):
        WindowSet(eps, boxes=[boxes[0], boxes[0]])
    with pytest.raises(ValueError, match="1 arrays for 2 episodes"):
        WindowSet(eps, boxes=boxes[:1])


def test_memory_mapped_episodes_gather_the_same_batches(tmp_path):
    eps = [_episode(6, 0), _episode(5, 70)]
    store = EpisodeStore(tmp_path, {"world": "toy", "image_size": 4, "action_names": ["dx", "dy"]})
    for k, ep in enumerate(eps):
        store.write(k, ep)
    mapped = load_episodes(store.paths())
    assert all(isinstance(e.frames, np.memmap) for e in mapped)
    a, b = WindowSet(eps, horizon=2), WindowSet(mapped, horizon=2)
    idx = np.array([0, 5, 3, 3, 1])
    for x, y in zip(vars(a.gather(idx)).values(), vars(b.gather(idx)).values(), strict=True):
        if x is not None:
            np.testing.assert_array_equal(x, y)


def test_events_follow_their_target_frames_and_index_event_windows() -> None:
    episodes = [_episode(5, 0), _episode(4, 100)]
    events = [np.zeros((6, 4, 4), bool), np.zeros((5, 4, 4), bool)]
    events[0][3, 1, 2] = True  # an event shows in frame 3 of episode 0
    events[1][4, 0, 0] = True  # ... and in the last frame of episode 1
    ws = WindowSet(episodes, horizon=2, events=events)
    b = ws.gather(np.arange(len(ws)))
    assert b.events is not None and b.events.shape == (len(ws), 2, 4, 4)
    cur = b.context[:, 1, 0, 0, 0].astype(int)  # offset + i
    hits = ws.event_windows()
    # windows whose targets O_{t+1}, O_{t+2} include frame 3 (ep 0: i = 1, 2) or frame 4 (ep 1)
    assert sorted(cur[hits].tolist()) == [1, 2, 102]
    for w in range(len(ws)):
        for k in range(2):
            frame = cur[w] + 1 + k
            expect = (frame == 3) or (frame == 104)
            assert b.events[w, k].any() == expect
    assert WindowSet(episodes).event_windows().size == 0
    with pytest.raises(ValueError, match="events"):
        WindowSet(episodes, events=[np.zeros((6, 4, 4), bool)])
