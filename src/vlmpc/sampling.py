"""Conditional action sampling (paper Sec. III-A, eqs. 2–3).

μ_VLM maps the VLM's direction signs into action units (eq. 2), μ_t mixes it with μ_sub, the
mean of the remaining actions of the previous step's BEST sequence (eq. 3), and N sequences of T
actions are drawn from N(μ_t, diag σ²), optionally AR(1)-correlated in time, then the gripper is
binarised and everything is clipped to the ``ActionSpace`` bounds.

Gripper rule: the gripper's mean follows eq. 3 like every other axis (μ_VLM holds the VLM's state
mapped to ``gripper_open`` / ``gripper_closed``); each sampled value is then snapped to whichever of
the two values is nearer ("sign" around their midpoint). With a small σ on that axis the gripper
follows the mean; where VLM and μ_sub disagree the mean sits at the midpoint and the samples
explore both states, so the cost decides.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from vlmpc.config import SamplingConfig
from vlmpc.types import ActionSpace, DirectionProposal

__all__ = [
    "GaussianSampler",
    "binarise_gripper",
    "combine_means",
    "elite_mean",
    "guide_distance",
    "mean_pool_remaining",
    "sample_sequences",
    "vlm_mean",
]


def vlm_mean(
    proposal: DirectionProposal, action_space: ActionSpace, w_move: float, w_rot: float
) -> np.ndarray:
    """Eq. 2: μ_VLM = w_m·signs on translation axes ∪ w_r·signs on rotation axes ∪ {g}.

    Args:
        proposal: φ_s reply; ``signs`` maps axis names to -1/0/+1 (missing axes count as 0);
            ``gripper`` 0 = open, 1 = closed, or None (then the midpoint of open and closed).
        action_space: the world's axes and roles.
        w_move: w_m. w_rot: w_r.

    Returns:
        μ_VLM, float64 (A,). Axes with no role stay 0.
    """
    unknown = set(proposal.signs) - set(action_space.names)
    if unknown:
        raise ValueError(
            f"proposal.signs names unknown axes {sorted(unknown)}; axes are {action_space.names}"
        )
    bad = {k: v for k, v in proposal.signs.items() if v not in (-1, 0, 1)}
    if bad:
        raise ValueError(f"proposal.signs values must be -1, 0 or +1, got {bad}")
    mu = action_space.zeros()
    for i in action_space.translation:
        mu[i] = w_move * proposal.signs.get(action_space.names[i], 0)
    for i in action_space.rotation:
        mu[i] = w_rot * proposal.signs.get(action_space.names[i], 0)
    g = action_space.gripper
    if g is not None:
        if proposal.gripper is None:
            mu[g] = 0.5 * (action_space.gripper_open + action_space.gripper_closed)
        elif proposal.gripper in (0, 1):
            mu[g] = (
                action_space.gripper_closed if proposal.gripper == 1 else action_space.gripper_open
            )
        else:
            raise ValueError(f"proposal.gripper must be 0, 1 or None, got {proposal.gripper!r}")
    return mu


def combine_means(mu_vlm: np.ndarray, mu_sub: np.ndarray, w_vlm: float, w_sub: float) -> np.ndarray:
    """Eq. 3: μ_t = w_VLM·μ_VLM + w_sub·μ_sub, all (A,)."""
    mu_vlm = np.asarray(mu_vlm, dtype=np.float64)
    mu_sub = np.asarray(mu_sub, dtype=np.float64)
    if mu_vlm.shape != mu_sub.shape:
        raise ValueError(
            f"mu_vlm {mu_vlm.shape} and mu_sub {mu_sub.shape} must have the same shape"
        )
    return w_vlm * mu_vlm + w_sub * mu_sub


def mean_pool_remaining(best_sequence: np.ndarray) -> np.ndarray:
    """μ_sub for the next step: the mean over the actions after the first, (T, A) -> (A,).

    With T = 1 nothing remains and the only action is used.
    """
    seq = np.asarray(best_sequence, dtype=np.float64)
    if seq.ndim != 2 or seq.shape[0] < 1:
        raise ValueError(f"best_sequence must have shape (T, A) with T >= 1, got {seq.shape}")
    if seq.shape[0] == 1:
        return seq[0].copy()
    return seq[1:].mean(axis=0)


def elite_mean(
    samples: np.ndarray, total: np.ndarray, k: int, action_space: ActionSpace
) -> np.ndarray:
    """The mean of the k lowest-cost sequences, (N, T, A) and (N,) -> (T, A).

    Only finite costs count (an invalid sample has cost inf); with fewer than k of them, the
    valid ones are averaged. The gripper axis is snapped to open/closed after averaging (a
    majority vote of the elite). k = 1 is the best sequence itself.
    """
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    samples = np.asarray(samples, dtype=np.float64)
    total = np.asarray(total, dtype=np.float64)
    if samples.ndim != 3 or total.shape != samples.shape[:1]:
        raise ValueError(
            f"samples must be (N, T, A) and total (N,), got {samples.shape} and {total.shape}"
        )
    finite = np.flatnonzero(np.isfinite(total))
    if finite.size == 0:
        raise ValueError("elite_mean needs at least one finite cost")
    order = finite[np.argsort(total[finite], kind="stable")]
    return binarise_gripper(samples[order[:k]].mean(axis=0), action_space)


def guide_distance(
    samples: np.ndarray, mu: np.ndarray, sigma: np.ndarray, axes: tuple[int, ...]
) -> np.ndarray:
    """D^n = mean_τ Σ_{a in axes} ((S[n, τ, a] − μ_a) / σ_a)², (N,); axes with σ = 0 skipped.

    Args:
        samples: S_t, (N, T, A). mu: μ_t, (A,). sigma: σ per axis, (A,).
        axes: the axes measured (the motion axes: the gripper is binarised, not Gaussian).
    """
    samples = np.asarray(samples, dtype=np.float64)
    if samples.ndim != 3 or samples.shape[2] != np.shape(mu)[0]:
        raise ValueError(f"samples must be (N, T, {np.shape(mu)[0]}), got {samples.shape}")
    used = [a for a in axes if sigma[a] > 0]
    if not used:
        return np.zeros(samples.shape[0])
    z = (samples[:, :, used] - np.asarray(mu)[used]) / np.asarray(sigma)[used]
    return (z**2).sum(axis=2).mean(axis=1)


def binarise_gripper(actions: np.ndarray, action_space: ActionSpace) -> np.ndarray:
    """Snaps the gripper axis of (..., A) actions to the nearer of open / closed (a copy)."""
    out = np.array(actions, dtype=np.float64, copy=True)
    g = action_space.gripper
    if g is None:
        return out
    op, cl = action_space.gripper_open, action_space.gripper_closed
    nearer_open = np.abs(out[..., g] - op) <= np.abs(out[..., g] - cl)
    out[..., g] = np.where(nearer_open, op, cl)
    return out


def sample_sequences(
    mu: np.ndarray,
    sigma: np.ndarray,
    num_samples: int,
    horizon: int,
    action_space: ActionSpace,
    rng: np.random.Generator,
    ar_beta: float = 0.0,
    binarise: bool = True,
    fixed: Literal["mean", "still"] | None = None,
) -> np.ndarray:
    """Draws S_t ~ N(μ, diag σ²) with optional AR(1) time correlation, binarised and clipped.

    Args:
        mu: μ_t, (A,) (the same mean at every step) or (T, A) (a mean per step, for MPPI).
        sigma: σ per axis, (A,).
        num_samples: N. horizon: T.
        action_space: bounds and the gripper axis.
        rng: the only source of randomness.
        ar_beta: β; noise n_0 = σ·ε_0, n_τ = β·n_{τ-1} + (1 − β)·σ·ε_τ (VP²'s form).
        binarise: snap the gripper axis to open/closed (False keeps it continuous, as VP²).
        fixed: sequence 0 without noise (`SamplingConfig.fixed_candidate`): "mean" is μ, "still"
            μ's gripper with every other axis 0; the others keep the draws they have without it.

    Returns:
        S_t, float64 (N, T, A), inside the bounds.
    """
    a = action_space.dim
    mu = np.asarray(mu, dtype=np.float64)
    if mu.shape == (a,):
        mu = np.broadcast_to(mu, (horizon, a))
    if mu.shape != (horizon, a):
        raise ValueError(f"mu must have shape ({a},) or ({horizon}, {a}), got {mu.shape}")
    sigma = np.asarray(sigma, dtype=np.float64)
    if sigma.shape != (a,) or np.any(sigma < 0) or not np.all(np.isfinite(sigma)):
        raise ValueError(f"sigma must be finite, >= 0, shape ({a},), got {sigma.tolist()}")
    if not 0.0 <= ar_beta < 1.0:
        raise ValueError(f"ar_beta must be in [0, 1), got {ar_beta}")
    eps = rng.standard_normal((num_samples, horizon, a))  # (N, T, A)
    noise = np.empty_like(eps)
    noise[:, 0] = sigma * eps[:, 0]
    for t in range(1, horizon):
        noise[:, t] = ar_beta * noise[:, t - 1] + (1.0 - ar_beta) * sigma * eps[:, t]
    samples = mu[None] + noise
    if fixed == "mean":
        samples[0] = mu
    elif fixed == "still":
        samples[0] = 0.0
        if action_space.gripper is not None:
            samples[0, :, action_space.gripper] = mu[:, action_space.gripper]
    elif fixed is not None:
        raise ValueError(f'fixed must be None, "mean" or "still", got {fixed!r}')
    if binarise:
        samples = binarise_gripper(samples, action_space)
    return np.clip(samples, action_space.low_array, action_space.high_array)


class GaussianSampler:
    """The sampling stage: eqs. 2–3 and S_t for one world's action space.

    Args:
        config: N, T, σ (and σ on the rotation axes), w_m, w_r, w_VLM, w_sub, β.
        action_space: the world's axes.
    """

    def __init__(self, config: SamplingConfig, action_space: ActionSpace) -> None:
        self.config = config
        self.action_space = action_space
        self.sigma = np.asarray(config.sigma_for(action_space.dim), dtype=np.float64)
        if config.sigma_rotation is not None:
            self.sigma[list(action_space.rotation)] = config.sigma_rotation

    def vlm_mean(self, proposal: DirectionProposal) -> np.ndarray:
        """Eq. 2 with this config's w_m, w_r; (A,)."""
        return vlm_mean(proposal, self.action_space, self.config.w_move, self.config.w_rot)

    def mean(self, mu_vlm: np.ndarray, mu_sub: np.ndarray) -> np.ndarray:
        """Eq. 3 with this config's w_VLM, w_sub; (A,)."""
        return combine_means(mu_vlm, mu_sub, self.config.w_vlm, self.config.w_sub)

    def sample(self, mu: np.ndarray, rng: np.random.Generator, binarise: bool = True) -> np.ndarray:
        """S_t (N, T, A) around μ (A,) or (T, A)."""
        c = self.config
        return sample_sequences(
            mu,
            self.sigma,
            c.num_samples,
            c.horizon,
            self.action_space,
            rng,
            c.ar_beta,
            binarise,
            fixed=c.fixed_candidate,
        )

    def distance_from_mean(self, samples: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """The guide prior's D (N,) over the translation and rotation axes (`guide_distance`)."""
        axes = (*self.action_space.translation, *self.action_space.rotation)
        return guide_distance(samples, mu, self.sigma, axes)

    def initial_mu_sub(self) -> np.ndarray:
        """μ_sub before the first step, (A,): zero, the gripper at the open/closed midpoint."""
        mu = self.action_space.zeros()
        g = self.action_space.gripper
        if g is not None:
            mu[g] = 0.5 * (self.action_space.gripper_open + self.action_space.gripper_closed)
        return mu
