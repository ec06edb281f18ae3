"""One VLMPC step: wiring, ablations, μ_sub from the best sequence, faults, toy-world goal."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pytest
import torch

from vlmpc.config import CostConfig, PlannerConfig, SamplingConfig
from vlmpc.control import run_episode
from vlmpc.planner import AllSamplesInvalidError, MPPIPlanner, VLMPCPlanner, build_planner
from vlmpc.types import GOAL_STEP, Box, Observation, Task
from vlmpc.vlm.base import Localization
from vlmpc.worlds.toy.env import ToyOracleVLM, ToyPointEnv, ToyPredictor

SAMPLING = SamplingConfig(num_samples=12, horizon=3, sigma=(0.4,))


def _setup(method: str = "vlmpc", seed: int = 0, w_pixel: float = 0.5, **cfg_kw: object) -> tuple:
    env = ToyPointEnv(with_obstacle=True)
    obs = env.reset(seed=seed)
    vlm = ToyOracleVLM(w_pixel=w_pixel)
    cfg = PlannerConfig(method=method, sampling=SAMPLING, **cfg_kw)  # type: ignore[arg-type]
    planner = build_planner(cfg, vlm, ToyPredictor(env), env.action_space)
    return env, obs, vlm, planner, env.goal_task()


def _plan(
    planner: object, obs: Observation, task: Task, seed: int = 0, mu_sub: np.ndarray | None = None
):
    mu = planner.initial_mu_sub() if mu_sub is None else mu_sub  # type: ignore[attr-defined]
    return planner.plan(obs, obs.image, np.zeros((2, 2)), task, mu, np.random.default_rng(seed))  # type: ignore[attr-defined]


def test_full_step_result_and_mu_sub_from_the_best_sequence() -> None:
    _, obs, vlm, planner, task = _setup()
    mu_sub = np.array([0.2, -0.1])
    res, next_mu_sub = _plan(planner, obs, task, mu_sub=mu_sub)
    assert vlm.calls == {"direction": 1, "localize": 1, "weight": 1}
    assert res.samples.shape == (12, 3, 2) and res.tracked_boxes.shape == (12, 3, 3, 4)
    assert set(res.timings) == {"vlm", "sampling", "prediction", "tracking", "cost"}
    assert res.box_names == ("end_effector", "goal", "obstacle") and res.w_pixel == 0.5
    np.testing.assert_allclose(res.mu, 0.5 * res.mu_vlm + 0.5 * mu_sub)  # eq. 3
    assert res.chosen == int(np.argmin(res.total_cost))
    np.testing.assert_array_equal(res.action, res.samples[res.chosen, 0])
    np.testing.assert_allclose(next_mu_sub, res.samples[res.chosen, 1:].mean(axis=0))
    # eq. 15 on the normalised sub-costs
    norm = lambda c: (c - c.min()) / (c.max() - c.min())  # noqa: E731
    np.testing.assert_allclose(
        res.total_cost, 0.5 * norm(res.pixel_cost) + 0.5 * norm(res.knowledge_cost)
    )
    np.testing.assert_allclose(
        res.knowledge_cost,
        res.cost_terms["attraction"] + res.cost_terms["repulsion"] + res.cost_terms["lost"],
    )


def test_elite_executes_the_mean_of_the_k_best_sequences() -> None:
    _, obs, _, paper, task = _setup()
    _, _, _, planner, _ = _setup(elite=3)
    ref, _ = _plan(paper, obs, task)
    res, next_mu_sub = _plan(planner, obs, task)
    np.testing.assert_array_equal(res.samples, ref.samples)  # the same draws and costs
    np.testing.assert_array_equal(res.total_cost, ref.total_cost)
    best3 = res.samples[np.argsort(res.total_cost)[:3]].mean(axis=0)
    np.testing.assert_allclose(res.action, best3[0])
    np.testing.assert_allclose(next_mu_sub, best3[1:].mean(axis=0))
    assert not np.allclose(res.action, ref.action)
    assert res.chosen == ref.chosen  # n* is still recorded


def test_elite_must_be_a_positive_integer() -> None:
    with pytest.raises(ValueError, match=r"PlannerConfig\.elite"):
        PlannerConfig(elite=0)


def test_a_fixed_subgoal_is_not_tracked() -> None:
    class PlaceVLM(ToyOracleVLM):
        def localize(self, obs: Observation, task: Task) -> Localization:
            loc = super().localize(obs, task)
            return replace(loc, subgoal=Box(1, 1, 5, 5), subgoal_fixed=True)

    env = ToyPointEnv(with_obstacle=True)
    obs = env.reset(seed=0)
    cfg = PlannerConfig(method="vlmpc", sampling=SAMPLING)
    planner = build_planner(cfg, PlaceVLM(w_pixel=0.5), ToyPredictor(env), env.action_space)
    given: list[int] = []
    track = planner.tracker.track

    def counting_track(image, boxes, videos, actions=None):  # type: ignore[no-untyped-def]
        given.append(len(boxes))
        return track(image, boxes, videos, actions)

    planner.tracker.track = counting_track  # type: ignore[method-assign]
    res, _ = _plan(planner, obs, env.goal_task())
    assert given == [res.tracked_boxes.shape[2] - 1]  # the place never reaches the tracker
    np.testing.assert_allclose(
        res.tracked_boxes[:, :, 1], np.broadcast_to([1, 1, 5, 5], (12, 3, 4))
    )
    assert np.ptp(res.tracked_boxes[:, :, 0, 0]) > 0  # the end effector is still tracked


class _PlaceVLM(ToyOracleVLM):
    def localize(self, obs: Observation, task: Task) -> Localization:
        loc = super().localize(obs, task)
        return replace(loc, subgoal=Box(1, 1, 5, 5), subgoal_fixed=True)


@pytest.mark.parametrize(
    ("method", "cap", "fixed", "expected"),
    [
        ("vlmpc", None, True, 0.5),  # off by default: φ_D's answer
        ("vlmpc", 0.0, True, 0.0),  # a place: capped
        ("vlmpc", 0.0, False, 0.5),  # the entity itself: φ_D's answer
        ("vlmpc-rs", 0.0, True, 0.0),  # rs changes μ_VLM only, the cost stays VLMPC's
        ("vlmpc-pd", 0.0, True, 1.0),  # pd is w_D = 1 by definition
    ],
)
def test_place_pixel_weight_caps_w_d_only_at_a_place(
    method: str, cap: float | None, fixed: bool, expected: float
) -> None:
    env = ToyPointEnv(with_obstacle=True)
    obs = env.reset(seed=0)
    cfg = PlannerConfig(method=method, sampling=SAMPLING, place_pixel_weight=cap)  # type: ignore[arg-type]
    vlm = _PlaceVLM(w_pixel=0.5) if fixed else ToyOracleVLM(w_pixel=0.5)
    planner = build_planner(cfg, vlm, ToyPredictor(env), env.action_space)
    res, _ = _plan(planner, obs, env.goal_task())
    assert res.w_pixel == expected
    if expected == 0.0:
        assert np.all(np.isnan(res.pixel_cost))  # a zero weight computes no pixel cost
        assert any("capped" in n for n in res.notes)
    with pytest.raises(ValueError, match="place_pixel_weight"):
        PlannerConfig(place_pixel_weight=1.5)


@pytest.mark.parametrize(
    ("method", "cap", "answer", "expected"),
    [
        ("vlmpc", None, 1.0, 1.0),  # off by default: φ_D's answer, φ_C not asked
        ("vlmpc", 0.5, 1.0, 0.5),  # capped: the knowledge cost is computed and mixed
        ("vlmpc", 0.5, 0.0, 0.0),  # below the cap: φ_D's answer
        ("vlmpc-pd", 0.5, 1.0, 1.0),  # pd is w_D = 1 by definition
    ],
)
def test_pixel_weight_cap_keeps_the_knowledge_cost(
    method: str, cap: float | None, answer: float, expected: float
) -> None:
    env = ToyPointEnv(with_obstacle=True)
    obs = env.reset(seed=0)
    cfg = PlannerConfig(method=method, sampling=SAMPLING, pixel_weight_cap=cap)  # type: ignore[arg-type]
    planner = build_planner(cfg, ToyOracleVLM(w_pixel=answer), ToyPredictor(env), env.action_space)
    res, _ = _plan(planner, obs, env.goal_task())
    assert res.w_pixel == expected
    assert np.all(np.isfinite(res.knowledge_cost)) == (expected < 1.0)
    assert any("capped" in n for n in res.notes) == (expected != answer)
    with pytest.raises(ValueError, match="pixel_weight_cap"):
        PlannerConfig(pixel_weight_cap=-0.1)


def test_the_still_candidate_is_chosen_when_the_goal_is_reached() -> None:
    env = ToyPointEnv()
    obs = env.reset(state=np.array([0.5, 0.5, 0.5, 0.5, np.nan, np.nan]))  # agent on the goal
    task = env.goal_task()
    moved = []
    for fixed in (None, "still"):
        sampling = replace(SAMPLING, fixed_candidate=fixed)
        cfg = PlannerConfig(method="vlmpc-pd", sampling=sampling)
        planner = build_planner(cfg, ToyOracleVLM(), ToyPredictor(env), env.action_space)
        res, _ = _plan(planner, obs, task)
        moved.append(float(np.abs(res.action).max()))
        if fixed == "still":
            assert res.chosen == 0 and np.all(res.samples[0] == 0.0)
    assert moved[0] > 0.01 and moved[1] == 0.0  # only the still candidate stays on the goal


def test_best_is_not_sample_zero() -> None:
    """Guards the authors' release bug (warm start from sample 0): over seeds n* varies."""
    _, obs, _, planner, task = _setup()
    chosen = {_plan(planner, obs, task, seed=s)[0].chosen for s in range(6)}
    assert len(chosen) > 1 and chosen != {0}


def test_rs_changes_only_mu_vlm() -> None:
    _, obs, _, full, task = _setup("vlmpc")
    _, _, _, rs, _ = _setup("vlmpc-rs")
    mu_sub = np.array([0.1, 0.05])
    a, _ = _plan(full, obs, task, mu_sub=mu_sub)
    b, _ = _plan(rs, obs, task, mu_sub=mu_sub)
    assert np.abs(a.mu_vlm).sum() > 0 and np.all(b.mu_vlm == 0)
    np.testing.assert_allclose(b.mu, 0.5 * mu_sub)
    np.testing.assert_allclose(b.mu_sub, a.mu_sub)
    unclipped = (np.abs(a.samples) < 1).all(axis=(1, 2)) & (np.abs(b.samples) < 1).all(axis=(1, 2))
    assert unclipped.any()
    # same generator -> same noise: the samples differ exactly by the shift of the mean
    np.testing.assert_allclose(
        (a.samples - b.samples)[unclipped],
        np.broadcast_to(a.mu - b.mu, (3, 2))[None].repeat(unclipped.sum(), 0),
    )
    _, _, _, rs0, _ = _setup("vlmpc-rs", rs_drop_mu_sub=True)
    c, _ = _plan(rs0, obs, task, mu_sub=mu_sub)
    np.testing.assert_array_equal(c.mu, [0.0, 0.0])


def test_pd_uses_only_the_pixel_cost() -> None:
    _, obs, vlm, pd, task = _setup("vlmpc-pd")
    res, _ = _plan(pd, obs, task)
    assert res.w_pixel == 1.0 and res.tracked_boxes is None and np.isnan(res.knowledge_cost).all()
    assert vlm.calls["localize"] == 0 and vlm.calls["weight"] == 0 and vlm.calls["direction"] == 1
    assert res.chosen == int(np.argmin(res.pixel_cost))
    with pytest.raises(ValueError, match="needs a task with a goal_image"):
        _plan(pd, obs, Task("reach", "go"))


def test_vs_uses_only_the_knowledge_cost() -> None:
    _, obs, vlm, vs, task = _setup("vlmpc-vs")
    res, _ = _plan(vs, obs, task)
    assert res.w_pixel == 0.0 and np.isnan(res.pixel_cost).all() and res.tracked_boxes is not None
    assert vlm.calls["weight"] == 0 and vlm.calls["localize"] == 1
    assert res.chosen == int(np.argmin(res.knowledge_cost))


def test_language_task_falls_back_to_the_knowledge_cost() -> None:
    _, obs, vlm, planner, _ = _setup()
    res, _ = _plan(planner, obs, Task("reach", "move the red square onto the green one"))
    assert (
        res.w_pixel == 0.0
        and any("no goal image" in n for n in res.notes)
        and vlm.calls["weight"] == 0
    )


@dataclass
class _NoBoxes(ToyOracleVLM):
    def localize(self, obs: Observation, task: Task) -> Localization:
        return Localization(None, Box(0, 0, 2, 2), fallback="unparseable reply")


def test_missing_end_effector_falls_back_to_the_pixel_cost() -> None:
    env, obs, _, _, task = _setup()
    vlm = _NoBoxes(w_pixel=0.5)
    planner = build_planner(
        PlannerConfig(sampling=SAMPLING), vlm, ToyPredictor(env), env.action_space
    )
    res, _ = _plan(planner, obs, task)
    assert res.w_pixel == 1.0 and res.fallbacks == ["localize: unparseable reply"]
    res2, _ = _plan(planner, obs, Task("reach", "go"))  # no usable cost at all
    assert any("nearest μ_t" in n for n in res2.notes)
    d = ((res2.samples - res2.mu) ** 2).sum(axis=(1, 2))
    assert res2.chosen == int(np.argmin(d))
    still = build_planner(
        PlannerConfig(sampling=replace(SAMPLING, fixed_candidate="still")),
        vlm,
        ToyPredictor(env),
        env.action_space,
    )
    at_goal = env.reset(state=np.array([0.5, 0.5, 0.5, 0.5, np.nan, np.nan]))  # μ_t = 0
    res3, _ = _plan(still, at_goal, Task("reach", "go"))  # the still draw is μ_t: not chosen
    d3 = ((res3.samples - res3.mu) ** 2).sum(axis=(1, 2))
    assert int(np.argmin(d3)) == 0 and res3.chosen == 1 + int(np.argmin(d3[1:]))


@dataclass
class _Faulty:
    inner: ToyPredictor
    bad: list[int] = field(default_factory=list)

    def rollout(self, context: np.ndarray, past: np.ndarray, cand: np.ndarray) -> torch.Tensor:
        v = self.inner.rollout(context, past, cand)
        for i in self.bad:
            v[i, -1, 0, 0, 0] = float("nan") if i % 2 else float("inf")
        return v


def test_non_finite_samples_are_discarded_and_all_invalid_raises() -> None:
    env, obs, _, _, task = _setup()
    bad = list(range(11))  # only sample 11 survives
    faulty = _Faulty(ToyPredictor(env), bad)
    planner = build_planner(
        PlannerConfig(sampling=SAMPLING), ToyOracleVLM(), faulty, env.action_space
    )
    res, _ = _plan(planner, obs, task)
    assert res.valid.tolist() == [False] * 11 + [True] and res.chosen == 11
    assert np.isinf(res.total_cost[:11]).all() and any("discarded 11/12" in n for n in res.notes)
    faulty.bad = list(range(12))
    with pytest.raises(AllSamplesInvalidError, match="all 12 samples are invalid"):
        _plan(planner, obs, task)


def test_build_planner_checks() -> None:
    env = ToyPointEnv()
    with pytest.raises(ValueError, match="needs a VLM"):
        build_planner(PlannerConfig(), None, ToyPredictor(env), env.action_space)
    with pytest.raises(ValueError, match="sigma has 5 entries"):
        build_planner(
            PlannerConfig(sampling=SamplingConfig(sigma=(0.5,) * 5)),
            ToyOracleVLM(),
            ToyPredictor(env),
            env.action_space,
        )
    assert isinstance(
        build_planner(PlannerConfig(method="vp2-mppi"), None, ToyPredictor(env), env.action_space),
        MPPIPlanner,
    )
    assert isinstance(
        build_planner(PlannerConfig(), ToyOracleVLM(), ToyPredictor(env), env.action_space),
        VLMPCPlanner,
    )


def test_mppi_weighted_mean_and_shifted_warm_start() -> None:
    env = ToyPointEnv()
    obs = env.reset(seed=3)
    task = env.goal_task()
    cfg = PlannerConfig(
        method="vp2-mppi",
        sampling=SamplingConfig(num_samples=16, horizon=3, sigma=(0.5,), ar_beta=0.5),
        mppi_gamma=0.5,
    )
    planner = build_planner(cfg, None, ToyPredictor(env), env.action_space)
    warm = np.array([[0.1, 0.0], [0.2, 0.0], [0.3, 0.0]])
    res, next_mean = planner.plan(
        obs, obs.image, np.zeros((2, 2)), task, warm, np.random.default_rng(0)
    )
    c = res.pixel_cost
    w = np.exp(-0.5 * (c - c.min()))
    mean = (w[:, None, None] * res.samples).sum(0) / w.sum()
    np.testing.assert_allclose(res.action, mean[0])
    np.testing.assert_allclose(next_mean, np.concatenate([mean[1:], mean[-1:]]))
    np.testing.assert_allclose(res.samples.mean(axis=0), warm, atol=0.35)
    assert res.timings["vlm"] == 0.0 and not res.done


def _episode(method: str, seed: int, n: int = 8, steps: int = 7) -> float:
    """Progress towards the goal per planned step (world units) over a fixed number of steps."""
    env = ToyPointEnv()
    env.reset(seed=seed)
    task, state = env.goal_task(), env.get_state()
    cfg = PlannerConfig(
        method=method,
        rs_drop_mu_sub=True,
        sampling=SamplingConfig(num_samples=n, horizon=4, sigma=(0.5,)),
    )  # type: ignore[arg-type]
    planner = build_planner(cfg, ToyOracleVLM(w_pixel=1.0), ToyPredictor(env), env.action_space)
    run_episode(
        env,
        planner,
        task,
        None,
        steps,
        rng=np.random.default_rng(100 + seed),
        state=state,
        stop_on_success=False,
    )
    end = env.get_state()
    return (np.linalg.norm(state[:2] - state[2:4]) - np.linalg.norm(end[:2] - end[2:4])) / (
        steps - 1
    )


def test_toy_world_planner_beats_random_sampling() -> None:
    """Same N = 8, pixel cost, exact predictor; seeds 0–9. Measured: VLMPC 0.062 ± 0.005 per step
    (the max is 0.085), pure random sampling (μ_t = 0) 0.023 ± 0.010."""
    vlmpc = np.array([_episode("vlmpc", s) for s in range(10)])
    rs = np.array([_episode("vlmpc-rs", s) for s in range(10)])
    sem = np.hypot(vlmpc.std(), rs.std()) / np.sqrt(10)
    assert vlmpc.mean() > 2.0 * rs.mean()
    assert vlmpc.mean() - rs.mean() > 3 * sem


def test_toy_world_planner_reaches_the_goal() -> None:
    for seed in range(3):
        env = ToyPointEnv(with_obstacle=True)
        env.reset(seed=seed)
        task, state = env.goal_task(), env.get_state()
        cfg = PlannerConfig(sampling=SamplingConfig(num_samples=16, horizon=4, sigma=(0.5,)))
        planner = build_planner(cfg, ToyOracleVLM(w_pixel=0.5), ToyPredictor(env), env.action_space)
        result = run_episode(
            env, planner, task, None, 16, rng=np.random.default_rng(seed), state=state
        )
        assert result.success and result.stop_reason == "success" and result.steps <= 16


def test_guide_prior_adds_the_normalised_distance_from_mu_t() -> None:
    """λ > 0: C = eq. 15 + λ·D̂, D = mean_τ Σ_a ((S − μ_t)/σ)²; a large λ picks the sample
    nearest μ_t, λ = 0 reproduces eq. 15 exactly (the same samples, the same choice)."""
    _, obs, _, plain, task = _setup()
    base, _ = _plan(plain, obs, task)
    assert "guide" not in base.cost_terms
    for weight in (0.7, 10.0):
        cost = replace(PlannerConfig().cost, guide_weight=weight)
        _, _, _, guided, _ = _setup(cost=cost)
        res, _ = _plan(guided, obs, task)
        np.testing.assert_array_equal(res.samples, base.samples)
        dist = (((res.samples - res.mu) / 0.4) ** 2).sum(axis=2).mean(axis=1)
        np.testing.assert_allclose(res.cost_terms["guide"], dist)
        norm = lambda c: (c - c.min()) / (c.max() - c.min())  # noqa: E731
        np.testing.assert_allclose(res.total_cost, base.total_cost + weight * norm(dist))
    assert res.chosen == int(np.argmin(dist)) != base.chosen


def _goal_task(env: ToyPointEnv, obs: Observation) -> Task:
    """The toy task with a goal view: the effector's box in G is the goal square's."""
    task = env.goal_task()
    goal_box = obs.privileged["boxes"]["goal"]
    view = Observation(
        task.goal_image,
        step=GOAL_STEP,
        privileged={"boxes": {"end_effector": goal_box, "goal": goal_box}},
    )
    return replace(task, goal_view=view)


def test_goal_box_term_adds_kappa_times_the_normalised_box_distance_to_g() -> None:
    env = ToyPointEnv(with_obstacle=True)
    obs = env.reset(seed=0)
    vlm = ToyOracleVLM(w_pixel=1.0)  # φ_D: pixel cost only, yet φ_C is asked for C_G
    cfg = PlannerConfig(method="vlmpc", sampling=SAMPLING, cost=CostConfig(goal_box_weight=2.0))
    planner = build_planner(cfg, vlm, ToyPredictor(env), env.action_space)
    task = _goal_task(env, obs)
    res, _ = _plan(planner, obs, task)
    assert vlm.calls["localize"] == 2  # O_t and G
    assert res.goal_localization is not None and res.w_pixel == 1.0
    goal_c = np.asarray(task.goal_view.privileged["boxes"]["goal"].center)  # type: ignore[union-attr]
    centres = (res.tracked_boxes[:, :, :2, :2] + res.tracked_boxes[:, :, :2, 2:]) / 2
    diag = np.hypot(*obs.image.shape[:2])
    # the effector's gap and the sub-goal's (the same entity "goal" in O_t and G)
    expected = np.linalg.norm(centres - goal_c, axis=-1).sum(axis=(1, 2)) / diag
    np.testing.assert_allclose(res.cost_terms["goal_box"], expected, rtol=1e-6)
    norm = lambda c: (c - c.min()) / (c.max() - c.min())  # noqa: E731
    np.testing.assert_allclose(
        res.total_cost, norm(res.pixel_cost) + 2.0 * norm(res.cost_terms["goal_box"])
    )


@pytest.mark.parametrize("method", ["vlmpc-pd", "vlmpc-vs"])
def test_pd_and_vs_keep_their_one_cost_without_the_goal_box_term(method: str) -> None:
    env = ToyPointEnv(with_obstacle=True)
    obs = env.reset(seed=0)
    vlm = ToyOracleVLM(w_pixel=1.0)
    cfg = PlannerConfig(method=method, sampling=SAMPLING, cost=CostConfig(goal_box_weight=2.0))  # type: ignore[arg-type]
    planner = build_planner(cfg, vlm, ToyPredictor(env), env.action_space)
    res, _ = _plan(planner, obs, _goal_task(env, obs))
    assert res.goal_localization is None and "goal_box" not in res.cost_terms
    assert vlm.calls["localize"] == (0 if method == "vlmpc-pd" else 1)


def test_a_vlm_that_fails_on_the_goal_image_only_drops_the_goal_box_term() -> None:
    class NoGoalVLM(ToyOracleVLM):
        def localize(self, obs: Observation, task: Task) -> Localization:
            if obs.step == GOAL_STEP:
                raise KeyError("end_effector")
            return super().localize(obs, task)

    env = ToyPointEnv(with_obstacle=True)
    obs = env.reset(seed=0)
    cfg = PlannerConfig(method="vlmpc", sampling=SAMPLING, cost=CostConfig(goal_box_weight=2.0))
    planner = build_planner(cfg, NoGoalVLM(w_pixel=1.0), ToyPredictor(env), env.action_space)
    res, _ = _plan(planner, obs, env.goal_task())  # no goal view: G alone
    assert "goal_box" not in res.cost_terms and np.isfinite(res.total_cost).all()
    assert any("localize goal: no boxes (KeyError" in f for f in res.fallbacks)


def test_phi_c_on_the_goal_image_is_asked_once_per_sub_goal() -> None:
    env = ToyPointEnv(with_obstacle=True)
    obs = env.reset(seed=0)
    vlm = ToyOracleVLM(w_pixel=1.0)
    cfg = PlannerConfig(method="vlmpc", sampling=SAMPLING, cost=CostConfig(goal_box_weight=2.0))
    planner = build_planner(cfg, vlm, ToyPredictor(env), env.action_space)
    task = _goal_task(env, obs)
    first, _ = _plan(planner, obs, task, seed=0)
    second, _ = _plan(planner, obs, task, seed=1)
    assert vlm.calls["localize"] == 3  # O_t twice, G once
    assert first.goal_localization == second.goal_localization
    other = replace(task, goal_image=task.goal_image[::-1].copy(), goal_view=None)
    _plan(planner, obs, other)  # another goal image is another question
    assert vlm.calls["localize"] == 5


class _ShiftingVLM(ToyOracleVLM):
    """The toy oracle whose sub-goal box is 3 px further right from the second reply on."""

    def localize(self, obs: Observation, task: Task) -> Localization:
        reply = super().localize(obs, task)
        if self.calls["localize"] < 2 or reply.subgoal is None:
            return reply
        s = reply.subgoal
        return replace(reply, subgoal=Box(s.x1 + 3, s.y1, s.x2 + 3, s.y2))


@pytest.mark.parametrize("alpha", [1.0, 0.5])
def test_box_fusion_blends_the_reply_with_the_carried_box(alpha: float) -> None:
    env = ToyPointEnv(with_obstacle=True)
    obs = env.reset(seed=0)
    vlm = _ShiftingVLM(w_pixel=0.5)
    cfg = PlannerConfig(sampling=SAMPLING)
    cfg = replace(cfg, fusion=replace(cfg.fusion, reply_weight=alpha, gate=2.0))
    planner = build_planner(cfg, vlm, ToyPredictor(env), env.action_space)
    task, rng, past = env.goal_task(), np.random.default_rng(0), np.zeros((2, 2))
    first, mu = planner.plan(obs, obs.image, past, task, planner.initial_mu_sub(), rng)
    second, _ = planner.plan(obs, obs.image, past, task, mu, rng)  # the same frame again
    assert first.localization is not None and second.localization is not None
    x0 = first.localization.subgoal.center[0]  # type: ignore[union-attr]
    x1 = second.localization.subgoal.center[0]  # type: ignore[union-attr]
    # α = 1: the reply as it is (+3 px); α = 0.5: halfway between it and the carried box
    assert x1 - x0 == pytest.approx(3.0 * alpha, abs=0.35)
