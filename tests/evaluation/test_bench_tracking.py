import numpy as np
import pytest

from vlmpc.config import TrackerConfig
from vlmpc.evaluation.bench_tracking import record_episodes, tracking_error
from vlmpc.prediction import DMVFNActPredictor


def test_tracking_error_on_one_episode():
    recorded = record_episodes(DMVFNActPredictor.load_default(), episodes=1, horizon=2)
    assert len(recorded) == 1
    result = tracking_error(recorded, TrackerConfig(search_radius=8))
    assert result.episodes == 1
    assert result.predicted.shape == (2,) and result.true_video.shape == (2,)
    assert np.all(np.isfinite(result.true_video)) and np.all(result.true_video >= 0)
    # the static box's error is the true displacement of the end effector from the start box
    ep = recorded[0]
    cx, cy = ep.start.center
    tx, ty = ep.truth[0].center
    assert result.static[0] == pytest.approx(np.hypot(tx - cx, ty - cy))


def test_bad_arguments():
    with pytest.raises(ValueError, match="horizon"):
        record_episodes(DMVFNActPredictor.load_default(), episodes=1, horizon=0)
    with pytest.raises(ValueError, match="at least one"):
        tracking_error([])
