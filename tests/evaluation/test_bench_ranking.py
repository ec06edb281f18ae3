"""`vlmpc bench ranking`: rank correlations, regrets, and the probe on a real episode."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vlmpc.cli import main
from vlmpc.evaluation.bench_ranking import (
    IMAGE_DISTANCES,
    RankedState,
    rank_correlation,
    rank_states,
    summarise,
    task_distance,
)
from vlmpc.evaluation.options import EpisodeConfig
from vlmpc.worlds import load_worlds

WORLD_FILE = Path(__file__).parents[1] / "worlds" / "slide_world.py"


def test_rank_correlation_is_spearmans_rho() -> None:
    a = np.array([1.0, 2.0, 3.0, 4.0])
    assert rank_correlation(a, a**3) == pytest.approx(1.0)  # monotone, not linear
    assert rank_correlation(a, -a) == pytest.approx(-1.0)
    assert rank_correlation(a, np.array([1.0, 1.0, 2.0, 2.0])) == pytest.approx(0.894, abs=1e-3)
    assert np.isnan(rank_correlation(a, np.ones(4)))  # a constant ranks nothing
    assert np.isnan(rank_correlation(a, np.array([np.nan, np.nan, 1.0, 2.0])))


def test_task_distance_skips_waypoints_and_effector_parts() -> None:
    at = {"end_effector": [0, 0, 0], "block": [1, 0, 0], "subgoal_next": [9, 9, 9],
          "finger_left": [5, 5, 5]}  # fmt: skip
    goal = {"end_effector": [0, 0, 1], "block": [1, 0, 0], "subgoal_next": [0, 0, 0],
            "finger_left": [0, 0, 0]}  # fmt: skip
    assert task_distance(at, goal) == pytest.approx(1.0)


def _state(truth: list[float], pixel: list[float], chosen: int) -> RankedState:
    cost = np.array(pixel)
    terms = {"pixel": cost, "knowledge": np.full(len(cost), np.nan), "total": cost}
    return RankedState("t", 10, 1, np.array(truth), terms, dict(terms), chosen, 1.0)


def test_regret_and_means() -> None:
    good = _state([0.0, 1.0, 2.0], [0.1, 0.2, 0.3], chosen=0)
    bad = _state([0.0, 1.0, 2.0], [0.3, 0.2, 0.1], chosen=2)
    assert good.metrics["rho_pixel_predicted"] == pytest.approx(1.0)
    assert good.metrics["regret_planner"] == 0.0 and bad.metrics["regret_planner"] == 1.0
    assert bad.metrics["regret_true_futures"] == 1.0  # the cost itself prefers the worst
    assert good.metrics["regret_random"] == pytest.approx(0.5)
    mean = summarise([good, bad])
    assert mean["regret_planner"] == pytest.approx(0.5)
    assert np.isnan(mean["rho_knowledge_predicted"])


def test_true_futures_reproduce_the_planners_costs(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """With the simulator as the predictor, the probe's true futures are the planner's own
    predictions: the costs it recomputes must equal the planner's, pick for pick."""
    monkeypatch.setenv("VLMPC_WORLDS", str(WORLD_FILE))
    load_worlds()
    config = EpisodeConfig(env="slide", predictor="simulator", num_samples=8, horizon=2)
    states = rank_states(config, [1, 2])
    assert [s.step for s in states] == [1, 2]
    for s in states:
        assert {"pixel_pool4", "pixel_last"} <= set(s.predicted)
        # the privileged effector probe: nearer the goal's effector is nearer the goal state
        assert s.metrics["rho_goal_effector_simulated"] > 0.5
        for term in ("pixel", "knowledge", "total", "goal_effector", *IMAGE_DISTANCES):
            np.testing.assert_allclose(s.predicted[term], s.simulated[term], equal_nan=True)
        assert s.metrics["regret_planner"] == s.metrics["regret_true_futures"]
        assert s.true_distance.shape == (8,) and np.ptp(s.true_distance) > 0
    out = tmp_path / "rank.json"
    args = ["bench", "ranking", "--env", "slide", "--predictor", "simulator", "--samples", "8"]
    args += ["--horizon", "2", "--instances", "1", "--first-instance", "0", "--steps", "1"]
    assert main([*args, "--json", str(out)]) == 0
    assert json.loads(out.read_text())["states"][0]["step"] == 1


def test_driving_by_the_direction_ranks_two_costs_on_the_same_states(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Two cost settings that pick differently: driven by the planner their episodes part after
    step 1; driven by the VLM's direction they rank the same candidates at every step."""
    monkeypatch.setenv("VLMPC_WORLDS", str(WORLD_FILE))
    load_worlds()

    def ranked(drive: str, guide_weight: float) -> list[RankedState]:
        config = EpisodeConfig(
            env="slide",
            predictor="simulator",
            num_samples=8,
            horizon=2,
            planner={"cost.guide_weight": guide_weight},
        )
        return rank_states(config, [1, 2, 3], drive=drive)

    for drive, same_after_step_1 in (("planner", False), ("direction", True)):
        a, b = ranked(drive, 0.0), ranked(drive, 5.0)
        assert a[0].chosen != b[0].chosen  # the two costs disagree at the shared first state
        np.testing.assert_array_equal(a[0].true_distance, b[0].true_distance)
        pairs = zip(a[1:], b[1:], strict=True)
        later = [np.array_equal(x.true_distance, y.true_distance) for x, y in pairs]
        assert all(later) if same_after_step_1 else not any(later)
    with pytest.raises(ValueError, match="--drive"):
        rank_states(EpisodeConfig(env="slide", predictor="simulator"), [1], drive="oracle")
    rs = EpisodeConfig(env="slide", predictor="simulator", method="vlmpc-rs")
    with pytest.raises(ValueError, match="vlmpc-rs drops it"):
        rank_states(rs, [1], drive="direction")


def test_bad_steps_are_refused() -> None:
    assert main(["bench", "ranking", "--steps", "0,2"]) == 2
