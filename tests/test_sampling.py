"""Eqs. 2–3, μ_sub pooling and the Gaussian sampler, against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from vlmpc.config import SamplingConfig
from vlmpc.sampling import (
    GaussianSampler,
    binarise_gripper,
    combine_means,
    elite_mean,
    guide_distance,
    mean_pool_remaining,
    sample_sequences,
    vlm_mean,
)
from vlmpc.types import ActionSpace
from vlmpc.vlm.base import DirectionProposal

DESK = ActionSpace(
    ("dx", "dy", "dz", "wrist", "grip"),
    (-1.0,) * 5,
    (1.0,) * 5,
    translation=(0, 1, 2),
    rotation=(3,),
    gripper=4,
    gripper_open=1.0,
    gripper_closed=-1.0,
)
WIDE = ActionSpace(("x", "y"), (-100.0, -100.0), (100.0, 100.0), translation=(0, 1))


def test_vlm_mean_eq2_hand_values() -> None:
    prop = DirectionProposal({"dx": 1, "dy": -1, "dz": 0, "wrist": 1}, gripper=1)
    mu = vlm_mean(prop, DESK, w_move=0.5, w_rot=0.2)
    np.testing.assert_allclose(mu, [0.5, -0.5, 0.0, 0.2, -1.0])  # closed -> gripper_closed


def test_vlm_mean_gripper_open_none_and_missing_axes() -> None:
    assert vlm_mean(DirectionProposal({}, gripper=0), DESK, 1.0, 1.0)[4] == 1.0
    mu = vlm_mean(DirectionProposal({"dz": -1}, gripper=None), DESK, 0.3, 1.0)
    np.testing.assert_allclose(mu, [0.0, 0.0, -0.3, 0.0, 0.0])  # None -> open/closed midpoint


@pytest.mark.parametrize(
    ("signs", "gripper", "match"),
    [({"dx": 2}, None, "-1, 0 or \\+1"), ({"roll": 1}, None, "unknown axes"), ({}, 3, "gripper")],
)
def test_vlm_mean_rejects_bad_replies(
    signs: dict[str, int], gripper: int | None, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        vlm_mean(DirectionProposal(signs, gripper=gripper), DESK, 1.0, 1.0)


def test_combine_means_eq3() -> None:
    np.testing.assert_allclose(
        combine_means(np.array([1.0, 2.0]), np.array([3.0, 4.0]), 0.3, 0.7), [2.4, 3.4]
    )
    with pytest.raises(ValueError, match="same shape"):
        combine_means(np.zeros(2), np.zeros(3), 0.5, 0.5)


def test_mean_pool_uses_the_actions_after_the_first() -> None:
    seq = np.array([[10.0, 10.0], [2.0, 4.0], [4.0, 8.0]])
    np.testing.assert_allclose(mean_pool_remaining(seq), [3.0, 6.0])
    np.testing.assert_allclose(mean_pool_remaining(seq[:1]), [10.0, 10.0])


def test_samples_shape_bounds_and_seeded_determinism() -> None:
    mu = np.array([0.9, -0.9, 0.0, 0.5, 0.0])
    a = sample_sequences(mu, np.full(5, 0.8), 64, 6, DESK, np.random.default_rng(3), ar_beta=0.3)
    b = sample_sequences(mu, np.full(5, 0.8), 64, 6, DESK, np.random.default_rng(3), ar_beta=0.3)
    c = sample_sequences(mu, np.full(5, 0.8), 64, 6, DESK, np.random.default_rng(4), ar_beta=0.3)
    assert a.shape == (64, 6, 5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.min() >= -1.0 and a.max() <= 1.0
    assert np.any(a[..., 0] == 1.0)  # clipping happened at the upper bound


def test_gaussian_moments_per_axis_sigma() -> None:
    s = sample_sequences(
        np.array([1.0, -2.0]), np.array([0.5, 2.0]), 20000, 2, WIDE, np.random.default_rng(0)
    )
    np.testing.assert_allclose(s.mean(axis=(0, 1)), [1.0, -2.0], atol=0.05)
    np.testing.assert_allclose(s.std(axis=(0, 1)), [0.5, 2.0], rtol=0.03)


def test_ar1_noise_matches_hand_computed_moments() -> None:
    # n_0 = σ ε_0, n_1 = β n_0 + (1 − β) σ ε_1: Var n_1 = σ²(β² + (1 − β)²),
    # corr(n_0, n_1) = β / sqrt(β² + (1 − β)²) = 0.7071 for β = 0.5.
    s = sample_sequences(
        np.zeros(2), np.ones(2), 40000, 3, WIDE, np.random.default_rng(1), ar_beta=0.5
    )
    n0, n1 = s[:, 0, 0], s[:, 1, 0]
    assert n1.var() == pytest.approx(0.5, rel=0.04)
    assert np.corrcoef(n0, n1)[0, 1] == pytest.approx(0.7071, abs=0.02)
    white = sample_sequences(np.zeros(2), np.ones(2), 40000, 3, WIDE, np.random.default_rng(1))
    assert abs(np.corrcoef(white[:, 0, 0], white[:, 1, 0])[0, 1]) < 0.02


def test_gripper_is_binary_and_follows_the_mean() -> None:
    sigma = np.array([0.3, 0.3, 0.3, 0.1, 0.1])
    closed = sample_sequences(
        np.array([0, 0, 0, 0, -1.0]), sigma, 200, 4, DESK, np.random.default_rng(0)
    )
    assert set(np.unique(closed[..., 4])) == {-1.0}
    tie = sample_sequences(np.zeros(5), sigma, 2000, 1, DESK, np.random.default_rng(0))
    assert set(np.unique(tie[..., 4])) == {-1.0, 1.0}
    assert 0.4 < np.mean(tie[..., 4] == 1.0) < 0.6  # at the midpoint both states are explored
    cont = sample_sequences(
        np.zeros(5), sigma, 50, 1, DESK, np.random.default_rng(0), binarise=False
    )
    assert len(np.unique(cont[..., 4])) > 2
    np.testing.assert_array_equal(binarise_gripper(np.array([0.2, -0.3]), WIDE), [0.2, -0.3])


def test_fixed_candidates_leave_the_other_draws_alone() -> None:
    mu = np.array([0.4, 0.0, -0.2, 0.3, -1.0])
    sigma = np.array([0.5, 0.5, 0.5, 0.1, 0.1])
    plain = sample_sequences(mu, sigma, 8, 4, DESK, np.random.default_rng(2), ar_beta=0.5)
    nominal = sample_sequences(
        mu, sigma, 8, 4, DESK, np.random.default_rng(2), ar_beta=0.5, fixed="mean"
    )
    still = sample_sequences(
        mu, sigma, 8, 4, DESK, np.random.default_rng(2), ar_beta=0.5, fixed="still"
    )
    np.testing.assert_array_equal(nominal[0], np.broadcast_to(mu, (4, 5)))
    np.testing.assert_array_equal(still[0], np.broadcast_to([0, 0, 0, 0, -1.0], (4, 5)))
    np.testing.assert_array_equal(nominal[1:], plain[1:])
    np.testing.assert_array_equal(still[1:], plain[1:])
    assert not np.array_equal(plain[0], nominal[0])
    with pytest.raises(ValueError, match="fixed must be"):
        sample_sequences(mu, sigma, 2, 1, DESK, np.random.default_rng(0), fixed="zero")


def test_sampler_passes_the_fixed_candidate_and_config_checks_it() -> None:
    config = SamplingConfig(num_samples=3, horizon=2, fixed_candidate="still")
    first = GaussianSampler(config, DESK).sample(np.full(5, 0.7), np.random.default_rng(0))[0]
    np.testing.assert_array_equal(first, np.broadcast_to([0, 0, 0, 0, 1.0], (2, 5)))
    with pytest.raises(ValueError, match="fixed_candidate"):
        SamplingConfig(fixed_candidate="zero")  # type: ignore[arg-type]


def test_sampler_wires_config_and_checks_sigma_length() -> None:
    sampler = GaussianSampler(
        SamplingConfig(num_samples=5, horizon=3, sigma=(0.1,), w_move=0.5), DESK
    )
    mu_vlm = sampler.vlm_mean(DirectionProposal({"dx": 1}, gripper=0))
    np.testing.assert_allclose(sampler.mean(mu_vlm, sampler.initial_mu_sub()), [0.25, 0, 0, 0, 0.5])
    assert sampler.sample(mu_vlm, np.random.default_rng(0)).shape == (5, 3, 5)
    with pytest.raises(ValueError, match="sigma has 2 entries"):
        GaussianSampler(SamplingConfig(sigma=(0.1, 0.2)), DESK)


def test_sigma_rotation_replaces_sigma_on_rotation_axes_only() -> None:
    sampler = GaussianSampler(SamplingConfig(sigma=(0.5,), sigma_rotation=0.1), DESK)
    np.testing.assert_allclose(sampler.sigma, [0.5, 0.5, 0.5, 0.1, 0.5])
    np.testing.assert_allclose(GaussianSampler(SamplingConfig(sigma=(0.5,)), DESK).sigma, [0.5] * 5)
    np.testing.assert_allclose(  # a world without rotation axes is unchanged
        GaussianSampler(SamplingConfig(sigma=(2.0,), sigma_rotation=0.0), WIDE).sigma, [2.0, 2.0]
    )
    with pytest.raises(ValueError, match="sigma_rotation"):
        SamplingConfig(sigma_rotation=-0.1)


def test_sample_sequences_rejects_bad_shapes() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="mu must have shape"):
        sample_sequences(np.zeros(3), np.ones(2), 2, 2, WIDE, rng)
    with pytest.raises(ValueError, match="sigma"):
        sample_sequences(np.zeros(2), -np.ones(2), 2, 2, WIDE, rng)


def test_guide_distance_in_units_of_sigma_on_the_given_axes() -> None:
    samples = np.array([[[1.0, 0.0, 5.0], [0.0, 2.0, 5.0]], [[0.5, 0.5, -5.0], [0.5, 0.5, 5.0]]])
    mu = np.array([0.0, 0.0, 0.0])
    sigma = np.array([0.5, 1.0, 0.1])
    # axes 0, 1: sample 0 -> ((2² + 0) + (0 + 2²)) / 2 = 4; sample 1 -> (1 + 0.25) each step
    np.testing.assert_allclose(guide_distance(samples, mu, sigma, (0, 1)), [4.0, 1.25])
    np.testing.assert_allclose(guide_distance(samples, mu, np.array([0.0, 0.0, 1.0]), (0, 1)), 0)
    with pytest.raises(ValueError, match="samples must be"):
        guide_distance(samples[0], mu, sigma, (0,))


def test_elite_mean_averages_the_k_cheapest_finite_sequences_and_votes_the_gripper() -> None:
    samples = np.zeros((4, 2, 5))
    samples[:, :, 0] = [[0.1, 0.2], [0.3, 0.4], [0.9, 0.9], [-0.5, -0.5]]
    samples[:, :, 4] = [[1, 1], [-1, -1], [-1, -1], [1, 1]]
    total = np.array([0.2, 0.1, np.inf, 0.3])
    np.testing.assert_array_equal(elite_mean(samples, total, 1, DESK), samples[1])
    two = elite_mean(samples, total, 2, DESK)
    np.testing.assert_allclose(two[:, 0], [0.2, 0.3])
    assert set(two[:, 4]) <= {1.0, -1.0}  # a tie (mean 0) snaps to open, as binarise_gripper
    three = elite_mean(samples, total, 3, DESK)  # the inf sample is never averaged in
    np.testing.assert_allclose(three[:, 0], [(0.1 + 0.3 - 0.5) / 3, (0.2 + 0.4 - 0.5) / 3])
    np.testing.assert_array_equal(three[:, 4], [1.0, 1.0])  # two of three open
    np.testing.assert_allclose(elite_mean(samples, total, 9, DESK), three)  # fewer than k valid


def test_elite_mean_rejects_bad_input() -> None:
    samples = np.zeros((3, 2, 5))
    with pytest.raises(ValueError, match="k must be >= 1"):
        elite_mean(samples, np.zeros(3), 0, DESK)
    with pytest.raises(ValueError, match="total"):
        elite_mean(samples, np.zeros(2), 1, DESK)
    with pytest.raises(ValueError, match="finite"):
        elite_mean(samples, np.full(3, np.inf), 1, DESK)
