import numpy as np
import pytest
from square_world import square_episode

from vlmpc.data.windows import WindowSet
from vlmpc.training.batches import BatchMix, concat, draw, rows, still_windows


def _set(horizon: int = 2, events: bool = True) -> WindowSet:
    rng = np.random.default_rng(0)
    episodes = [square_episode(rng, length=8) for _ in range(3)]
    masks = None
    if events:
        masks = [np.zeros((9, 16, 16), bool) for _ in episodes]
        masks[1][5, 2:4, 2:4] = True  # one event, in frame 5 of episode 1
    return WindowSet(episodes, horizon=horizon, events=masks)


def test_still_windows_hold_the_current_frame_and_the_gripper() -> None:
    ws = _set()
    batch = ws.gather(np.arange(len(ws)))
    batch.past_actions[:, 1, 1] = 0.7  # a_t's value of axis 1, which the still window holds
    still = still_windows(batch, hold_axis=1)
    cur = batch.context[:, 1]
    assert np.array_equal(still.context[:, 0], cur) and np.array_equal(still.context[:, 1], cur)
    assert np.array_equal(still.targets, np.repeat(cur[:, None], 2, axis=1))
    assert np.all(still.past_actions[..., 0] == 0) and np.all(still.actions[..., 0] == 0)
    assert np.all(still.past_actions[..., 1] == 0.7) and np.all(still.actions[..., 1] == 0.7)
    assert still.events is not None and not still.events.any()
    assert np.all(still_windows(batch).actions == 0)


def test_draw_without_a_mix_is_plain_sampling() -> None:
    ws = _set()
    a = draw(ws, 8, np.random.default_rng(3), BatchMix())
    b = ws.sample(8, np.random.default_rng(3))
    assert np.array_equal(a.context, b.context) and np.array_equal(a.actions, b.actions)


def test_draw_puts_event_windows_first_and_still_windows_last() -> None:
    ws = _set()
    hits = ws.event_windows()
    assert hits.size == 2  # the windows whose two targets include frame 5 of episode 1
    batch = draw(ws, 10, np.random.default_rng(1), BatchMix(0.3, 0.2, hold_axis=None))
    assert len(batch) == 10
    assert batch.events is not None
    assert batch.events[:2].reshape(2, -1).any(axis=1).all()  # 0.2 x 10 event windows
    last = batch.context[7:]
    assert np.array_equal(last[:, 0], last[:, 1]) and np.all(batch.actions[7:] == 0)
    assert np.array_equal(batch.targets[7:, 0], last[:, 1])


def test_mix_errors_name_the_share() -> None:
    with pytest.raises(ValueError, match="still_fraction must be in"):
        BatchMix(still_fraction=1.0)
    with pytest.raises(ValueError, match="event_fraction must be in"):
        BatchMix(event_fraction=-0.1)
    with pytest.raises(ValueError, match="must stay below 1"):
        BatchMix(0.5, 0.5)
    with pytest.raises(ValueError, match="needs windows with events"):
        draw(_set(events=False), 8, np.random.default_rng(0), BatchMix(event_fraction=0.25))


def test_rows_and_concat_round_trip() -> None:
    ws = _set()
    batch = ws.gather(np.arange(6))
    back = concat([rows(batch, slice(0, 2)), rows(batch, slice(2, 6))])
    for name in ("context", "past_actions", "actions", "targets", "events"):
        assert np.array_equal(getattr(back, name), getattr(batch, name))
    assert back.boxes is None and rows(batch, slice(0, 6)) is batch
    with pytest.raises(ValueError, match="events is present in some"):
        concat([batch, _set(events=False).gather(np.arange(2))])
