"""Typed, validated configs for the planning stages, and named presets.

One dataclass per component; each field names its paper symbol. Every config checks itself in
``__post_init__`` and raises ``ValueError`` naming the field and the accepted range.

Presets (``preset(name)``):

- ``"paper"``: N = 200, T = 10 as in the paper (Sec. IV); σ = 1 per axis (the paper samples
  from N(μ_t, I), eq. 3), w_VLM = w_sub = 0.5 (the authors' release).
- ``"cpu"``: N = 40, T = 4, i.e. 160 predicted frames per step. DMVFN-Act costs about 13–18 ms
  per frame at batch ~200 on a 2-core CPU, so prediction takes ≈ 2.1–2.9 s; tracking 3 boxes
  through 40×4 frames of 64×64 took 0.10 s and the pixel cost 3 ms (1 thread, loaded machine),
  which keeps one RoboDesk step within 3 s (VLM latency not included). It adds the goal-box
  term at κ = 1 (``CostConfig.goal_box_weight``; the paper's cost has none): chosen with
  `synthetic:gpt4o` on RoboDesk's buttons, tuning instances 0–5, against κ = 0, 0.5 and 3
  (`docs/results/synthetic/`, "The goal-box term"). It does not fuse φ_C's boxes across steps
  (``FusionConfig.reply_weight`` = 1): α = 0.5 won on RoboDesk's tuning instances 0–9 with
  `synthetic:gpt4o` and lost on the report set (`docs/results/synthetic/`, "Box fusion").
- ``"vp2"``: the VP² MPPI baseline (REFERENCE.md §1): N = 200, T = 10, γ = 0.05,
  σ = [0.5, 0.5, 0.5, 0.1, 0.1] (RoboDesk's five axes), AR(1) β = 0.5.
- World presets: a world registers its own (e.g. the block board's "board", for actions in
  metres) in `vlmpc.worlds.World.planner_presets`, with their evidence.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal

__all__ = [
    "METHODS",
    "PRESETS",
    "CostConfig",
    "FusionConfig",
    "PlannerConfig",
    "SamplingConfig",
    "TrackerConfig",
    "apply_overrides",
    "planner_fields",
    "preset",
]

Method = Literal["vlmpc", "vlmpc-rs", "vlmpc-pd", "vlmpc-vs", "vp2-mppi", "vlm-direction"]
METHODS: tuple[str, ...] = (
    "vlmpc",
    "vlmpc-rs",
    "vlmpc-pd",
    "vlmpc-vs",
    "vp2-mppi",
    "vlm-direction",
)
PRESETS: tuple[str, ...] = ("paper", "cpu", "vp2")


def _check(ok: bool, name: str, accepted: str, value: object) -> None:
    if not ok:
        raise ValueError(f"{name} must be {accepted}, got {value!r}")


@dataclass(frozen=True)
class SamplingConfig:
    """Conditional Gaussian action sampling (eqs. 2–3).

    Attributes:
        num_samples: N, candidate sequences per step.
        horizon: T, actions per sequence.
        sigma: per-axis standard deviation of N(μ_t, diag σ²), in action units. One value is
            broadcast to every axis; otherwise one per ``ActionSpace`` axis.
        w_move: w_m, scale of the VLM's translation signs (eq. 2).
        w_rot: w_r, scale of the VLM's rotation signs (eq. 2).
        w_vlm: w_VLM, weight of μ_VLM in μ_t (eq. 3).
        w_sub: w_sub, weight of μ_sub in μ_t (eq. 3).
        ar_beta: β of the AR(1) time-correlated noise, 0 = white noise. As in VP²:
            n_0 = σ·ε_0, n_τ = β·n_{τ-1} + (1 − β)·σ·ε_τ.
        sigma_rotation: σ on the ``ActionSpace``'s rotation axes only, replacing ``sigma``'s
            value there; None keeps ``sigma`` on every axis.
        fixed_candidate: what the first of the N sequences is, without noise; the other N − 1
            are the draws made without it. None: the paper's N draws. "mean": μ_t itself (the
            nominal sequence sampling-based MPC keeps among its candidates), so the cost can
            pick the guide's mean exactly. "still": the motion axes at 0 and the gripper at
            μ_t's, so the hand can stand still (a held cloth hangs at rest only then) without
            the guide prior favouring it while μ_t moves.
    """

    num_samples: int = 200
    horizon: int = 10
    sigma: tuple[float, ...] = (1.0,)
    w_move: float = 1.0
    w_rot: float = 0.2
    w_vlm: float = 0.5
    w_sub: float = 0.5
    ar_beta: float = 0.0
    sigma_rotation: float | None = None
    fixed_candidate: Literal["mean", "still"] | None = None

    def __post_init__(self) -> None:
        _check(
            self.sigma_rotation is None
            or (math.isfinite(self.sigma_rotation) and self.sigma_rotation >= 0),
            "SamplingConfig.sigma_rotation",
            "None or finite and >= 0",
            self.sigma_rotation,
        )
        _check(
            self.num_samples >= 1, "SamplingConfig.num_samples (N)", "an int >= 1", self.num_samples
        )
        _check(self.horizon >= 1, "SamplingConfig.horizon (T)", "an int >= 1", self.horizon)
        _check(
            len(self.sigma) >= 1 and all(math.isfinite(s) and s >= 0 for s in self.sigma),
            "SamplingConfig.sigma (σ)",
            "a non-empty tuple of finite values >= 0",
            self.sigma,
        )
        for name in ("w_move", "w_rot", "w_vlm", "w_sub"):
            value = getattr(self, name)
            _check(
                math.isfinite(value) and value >= 0,
                f"SamplingConfig.{name}",
                "finite and >= 0",
                value,
            )
        _check(0.0 <= self.ar_beta < 1.0, "SamplingConfig.ar_beta (β)", "in [0, 1)", self.ar_beta)
        _check(
            self.fixed_candidate in (None, "mean", "still"),
            "SamplingConfig.fixed_candidate",
            'None, "mean" or "still"',
            self.fixed_candidate,
        )
        _check(
            self.fixed_candidate is None or self.num_samples >= 2,
            "SamplingConfig.num_samples (N) with a fixed_candidate",
            "an int >= 2 (the fixed candidate would be the only one)",
            self.num_samples,
        )

    def sigma_for(self, action_dim: int) -> tuple[float, ...]:
        """σ per axis for an action space of ``action_dim`` axes."""
        if len(self.sigma) == 1:
            return self.sigma * action_dim
        if len(self.sigma) != action_dim:
            raise ValueError(
                f"SamplingConfig.sigma has {len(self.sigma)} entries; need 1 or {action_dim} "
                "(one per action axis)"
            )
        return self.sigma


@dataclass(frozen=True)
class TrackerConfig:
    """Batched template tracking of the φ_C boxes through the predicted videos (eq. 11).

    Distances are in pixels of the predicted frames.

    Attributes:
        method: "ncc" (batched normalised cross-correlation, default) or "opencv" (one OpenCV
            tracker per sample and box; slow, for comparison).
        opencv_algorithm: OpenCV tracker for method "opencv": "csrt" (needs
            opencv-contrib-python-headless), "kcf" (contrib) or "mil" (main package).
        search_radius: half-size of the search window around the previous position, pixels.
        template_pad: context margin added around each box when cutting its template, pixels
            (a uniformly coloured box alone has no texture to correlate).
        motion_weight: λ of the motion prior, score = NCC − λ·(d / search_radius)².
        min_confidence: below this NCC peak the box is "lost" and keeps its previous position.
        action_jacobian: optional action prior for the end effector (the first box): its image
            motion per env step ≈ J·a, J given as rows (du, dv) of pixels per action unit, one
            column per action axis (zero-padded to the action's length), measured on frames
            of ``jacobian_size`` pixels (scaled to the predicted frames). The search window
            and the motion prior are then centred on the previous position + J·a of each
            candidate's own action. None: no action prior.
        jacobian_size: frame width (pixels) the Jacobian was measured at.
    """

    method: Literal["ncc", "opencv"] = "ncc"
    opencv_algorithm: Literal["csrt", "kcf", "mil"] = "csrt"
    search_radius: int = 6
    template_pad: int = 2
    motion_weight: float = 0.1
    min_confidence: float = 0.5
    action_jacobian: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    jacobian_size: int = 64

    def __post_init__(self) -> None:
        _check(
            self.method in ("ncc", "opencv"),
            "TrackerConfig.method",
            "'ncc' or 'opencv'",
            self.method,
        )
        _check(
            self.opencv_algorithm in ("csrt", "kcf", "mil"),
            "TrackerConfig.opencv_algorithm",
            "'csrt', 'kcf' or 'mil'",
            self.opencv_algorithm,
        )
        _check(
            1 <= self.search_radius <= 64,
            "TrackerConfig.search_radius",
            "in [1, 64]",
            self.search_radius,
        )
        _check(
            0 <= self.template_pad <= 16,
            "TrackerConfig.template_pad",
            "in [0, 16]",
            self.template_pad,
        )
        _check(
            math.isfinite(self.motion_weight) and self.motion_weight >= 0,
            "TrackerConfig.motion_weight (λ)",
            "finite and >= 0",
            self.motion_weight,
        )
        _check(
            -1.0 <= self.min_confidence <= 1.0,
            "TrackerConfig.min_confidence",
            "in [-1, 1]",
            self.min_confidence,
        )
        if self.action_jacobian is not None:
            rows = tuple(tuple(float(v) for v in row) for row in self.action_jacobian)
            _check(
                len(rows) == 2
                and len(rows[0]) == len(rows[1]) >= 1
                and all(math.isfinite(v) for row in rows for v in row),
                "TrackerConfig.action_jacobian",
                "two equal-length rows (du, dv) of finite numbers",
                self.action_jacobian,
            )
            object.__setattr__(self, "action_jacobian", rows)
        _check(
            8 <= self.jacobian_size <= 4096,
            "TrackerConfig.jacobian_size",
            "in [8, 4096]",
            self.jacobian_size,
        )


@dataclass(frozen=True)
class CostConfig:
    """Hierarchical cost (eqs. 8, 12, 15).

    Knowledge-cost distances are divided by the frame diagonal, so they lie in [0, 1] per step.

    Attributes:
        repulsion_radius: ρ, interference objects repel only within this normalised distance;
            the repulsion per step is w_I·(ρ − min(d_I, ρ)) ∈ [0, w_I·ρ] (eq. 12's "− distance to
            I", bounded and shifted so that it cannot dominate the attraction).
        repulsion_weight: w_I, weight of the repulsion against the attraction ||c(e) − c(s)||.
        lost_penalty: added per predicted step in which the end effector's track is lost.
        attraction_vertical_weight: weight of the image-vertical component of the attraction
            ||c(e) − c(s)|| (1 = eq. 12's plain 2-D distance). A camera looking down at a desk
            maps both height and depth onto the image's vertical axis, so the 2-D distance to
            an object beside the hand is lowered by lifting the hand over it (issue 19).
        guide_weight: λ of the guide prior (ours; 0 = the paper's eq. 15): C += λ·D̂, D = a
            sample's squared distance from μ_t in units of σ on the motion axes, normalised as
            the sub-costs, so that costs blind to an axis (2-D boxes: depth) cannot outvote φ_s.
        goal_box_weight: κ of the goal-box term (ours; 0 = the paper's cost): C += κ·Ĉ_G with
            C_G = Σ_τ ||c(e_τ) − c(e_G)|| (+ the same for the sub-goal entity when φ_C finds it
            in both), the tracked boxes of the predicted frames against φ_C's boxes on the goal
            image, normalised as the sub-costs. It asks φ_C on O_t and on G even where w_D = 1:
            the pixel distance to G cannot tell a blurred arm's place, the boxes can.
        pixel_pool: C_P (eq. 8) on the means of pool × pool pixel blocks (ours; 1 = the paper's
            full-resolution distance); compared with `vlmpc bench ranking` on the tuning set.
    """

    repulsion_radius: float = 0.15
    repulsion_weight: float = 1.0
    lost_penalty: float = 0.1
    attraction_vertical_weight: float = 1.0
    guide_weight: float = 0.0
    pixel_pool: int = 1
    goal_box_weight: float = 0.0

    def __post_init__(self) -> None:
        _check(
            isinstance(self.pixel_pool, int) and 1 <= self.pixel_pool <= 32,
            "CostConfig.pixel_pool",
            "an integer in [1, 32]",
            self.pixel_pool,
        )
        bounds = (
            ("repulsion_radius", "ρ", 1.0, " (fraction of the frame diagonal)"),
            ("repulsion_weight", "w_I", 10.0, ""),
            ("lost_penalty", "", 10.0, ""),
            ("attraction_vertical_weight", "", 1.0, ""),
            ("guide_weight", "λ", 10.0, ""),
            ("goal_box_weight", "κ", 10.0, ""),
        )
        for name, symbol, high, unit in bounds:
            value = getattr(self, name)
            label = f"CostConfig.{name}" + (f" ({symbol})" if symbol else "")
            _check(0.0 <= value <= high, label, f"in [0, {high:g}]{unit}", value)


@dataclass(frozen=True)
class FusionConfig:
    """Temporal fusion of φ_C's boxes across control steps (ours; `vlmpc.fusion`).

    Attributes:
        reply_weight: α, the share of φ_C's new box in the fused box, in (0, 1]: b_t =
            α·b̂_t + (1 − α)·(b_{t-1} tracked onto O_t). 1 = each reply as it is (the paper).
        gate: a reply whose centre lies further than this many box sizes from the carried box
            is taken for another object, and the carried box kept (> 0).
        max_age: steps in a row a carried box may stand in for a missing or far reply (>= 0);
            after that the reply is taken as a new track, or a missing entity dropped.
    """

    reply_weight: float = 1.0
    gate: float = 1.0
    max_age: int = 2

    def __post_init__(self) -> None:
        _check(
            0.0 < self.reply_weight <= 1.0,
            "FusionConfig.reply_weight (α)",
            "in (0, 1]",
            self.reply_weight,
        )
        _check(
            math.isfinite(self.gate) and self.gate > 0,
            "FusionConfig.gate",
            "finite and > 0 (box sizes)",
            self.gate,
        )
        _check(
            isinstance(self.max_age, int) and 0 <= self.max_age <= 100,
            "FusionConfig.max_age",
            "an integer in [0, 100]",
            self.max_age,
        )


@dataclass(frozen=True)
class PlannerConfig:
    """One planning step (Algorithm 1) and its ablations.

    Attributes:
        method: "vlmpc" (full), "vlmpc-rs" (μ_VLM = 0: no conditional sampling),
            "vlmpc-pd" (pixel cost only, w_D = 1), "vlmpc-vs" (VLM-assisted cost only, w_D = 0),
            "vp2-mppi" (VP² baseline: one MPPI round, pixel cost 0.5·Σ(pred − G)², no VLM),
            "vlm-direction" (the VLM's direction alone: N = 1, σ = 0, w_sub = 0, w_VLM = 1, so
            the executed action is μ_VLM, a full sign step; the baseline the planner must beat).
        sampling: the sampler's config (N, T, σ, w's, β).
        tracker: the tracker's config.
        cost: the cost's config.
        mppi_gamma: γ, MPPI inverse temperature: weights ∝ exp(−γ·(C − min C)) ("vp2-mppi").
        rs_drop_mu_sub: for "vlmpc-rs", also set μ_sub = 0, i.e. μ_t = 0 as the paper words its
            random-sampling ablation (Sec. IV-E). The method's config sets it (and the guide
            prior λ = 0, `vlmpc.evaluation.compose.planner_config`), so that rs samples neither
            around φ_s's mean nor toward it; a dotted override may set it back.
        place_pixel_weight: cap on w_D while φ_C marks the sub-goal as a fixed place (an
            intermediate waypoint, `Localization.subgoal_fixed`): the goal image shows the
            task's end, not the place, so its pixel cost pulls the arm past the waypoint.
            None: φ_D's answer is used as it is (the paper's rule). Not applied to "vlmpc-pd"
            (w_D = 1 by definition; φ_C is not asked).
        fusion: temporal fusion of φ_C's boxes across steps (ours; off by default: α = 1).
        pixel_weight_cap: cap on w_D at every step (ours; None: the paper's rule). φ_D answers
            w_D = 1 for a one-stage goal-image task, which drops C_VLM, and on RoboDesk's
            buttons the predicted pixel cost cannot see the press (`vlmpc bench ranking`,
            `docs/results/ranking/`): a cap keeps the effector's attraction to the sub-goal
            in the cost. Not applied to "vlmpc-pd".
        elite: k, the number of lowest-cost sequences whose mean is executed (ours; 1 is the
            paper's rule, S_t[n*, 0]). With k > 1 the executed action is the mean of the k best
            valid sequences' first actions (the gripper snapped to open/closed) and μ_sub is
            mean-pooled from their mean sequence. Tried because the predicted cost ranks the
            candidates noisily (`vlmpc bench ranking`); k = 5 solved 22 of RoboDesk's 50
            tuning starts against k = 1's 23 (`docs/results/synthetic/`), so presets keep 1.
            Ignored by "vp2-mppi", which already executes a weighted mean.
    """

    method: Method = "vlmpc"
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    cost: CostConfig = field(default_factory=CostConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    mppi_gamma: float = 0.05
    rs_drop_mu_sub: bool = False
    place_pixel_weight: float | None = None
    pixel_weight_cap: float | None = None
    elite: int = 1

    def __post_init__(self) -> None:
        _check(self.method in METHODS, "PlannerConfig.method", f"one of {METHODS}", self.method)
        _check(
            isinstance(self.elite, int) and self.elite >= 1,
            "PlannerConfig.elite (k)",
            "an integer >= 1",
            self.elite,
        )
        _check(
            self.place_pixel_weight is None or 0.0 <= self.place_pixel_weight <= 1.0,
            "PlannerConfig.place_pixel_weight",
            "None or in [0, 1]",
            self.place_pixel_weight,
        )
        _check(
            self.pixel_weight_cap is None or 0.0 <= self.pixel_weight_cap <= 1.0,
            "PlannerConfig.pixel_weight_cap",
            "None or in [0, 1]",
            self.pixel_weight_cap,
        )
        _check(
            math.isfinite(self.mppi_gamma) and self.mppi_gamma > 0,
            "PlannerConfig.mppi_gamma (γ)",
            "finite and > 0",
            self.mppi_gamma,
        )

    def with_method(self, method: Method) -> PlannerConfig:
        """The same config with another ``method`` (ablation switch)."""
        return replace(self, method=method)


def preset(name: str) -> PlannerConfig:
    """A named planner config: "paper", "cpu" or "vp2" (see the module docstring); worlds add
    their own (`vlmpc.worlds.World.planner_presets`)."""
    if name == "paper":
        return PlannerConfig(sampling=SamplingConfig(num_samples=200, horizon=10, sigma=(1.0,)))
    if name == "cpu":
        return PlannerConfig(
            sampling=SamplingConfig(num_samples=40, horizon=4, sigma=(0.5,), ar_beta=0.5),
            cost=CostConfig(goal_box_weight=1.0),
        )
    if name == "vp2":
        return PlannerConfig(
            method="vp2-mppi",
            sampling=SamplingConfig(
                num_samples=200,
                horizon=10,
                sigma=(0.5, 0.5, 0.5, 0.1, 0.1),
                ar_beta=0.5,
                w_vlm=0.0,
                w_sub=1.0,
            ),
            mppi_gamma=0.05,
        )
    from vlmpc.worlds import get_world, world_names

    own = {k: v for w in world_names() for k, v in get_world(w).planner_presets.items()}
    if name in own:
        return own[name]
    raise ValueError(f"preset name must be one of {(*PRESETS, *own)}, got {name!r}")


def planner_fields(config: object = None, prefix: str = "") -> dict[str, tuple[type, object]]:
    """Every leaf parameter of `PlannerConfig` by dotted name -> (type hint, default).

    E.g. "sampling.sigma", "cost.repulsion_radius", "tracker.search_radius", "mppi_gamma".
    """
    import dataclasses
    import typing

    config = PlannerConfig() if config is None else config
    hints = typing.get_type_hints(type(config))
    out: dict[str, tuple[type, object]] = {}
    for f in dataclasses.fields(config):  # type: ignore[arg-type]
        if not prefix and f.name == "method":  # chosen by --method, not overridden
            continue
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            out.update(planner_fields(value, f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = (hints[f.name], value)
    return out


def apply_overrides(config: PlannerConfig, overrides: Mapping[str, object]) -> PlannerConfig:
    """``config`` with dotted overrides applied, each value validated against its field's type.

    Values may be given as their type or as text ("0.3", "0.3,0.3" for a tuple, "none"), read
    by `vlmpc.values.parse_value`, the one validator of option values; a key that names no
    parameter, a value of the wrong form or out of its field's range raises a one-line
    ValueError naming the flag ``--planner.<key>``.
    """
    from vlmpc.values import parse_value

    known = planner_fields(config)
    for key, raw in overrides.items():
        if key not in known:
            raise ValueError(
                f"--planner.{key} names no planner parameter; known: {', '.join(known)}"
            )
        value = parse_value(known[key][0], raw, f"--planner.{key}")
        try:
            config = _replace_path(config, key.split("."), value)
        except ValueError as err:  # the field's range, from the config's __post_init__
            raise ValueError(f"--planner.{key} {raw!r}: {err}") from None
    return config


def _replace_path(obj: Any, path: list[str], value: object) -> Any:
    if len(path) == 1:
        return replace(obj, **{path[0]: value})
    return replace(obj, **{path[0]: _replace_path(getattr(obj, path[0]), path[1:], value)})
