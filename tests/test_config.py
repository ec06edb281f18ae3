"""Config validation and presets."""

from __future__ import annotations

import pytest

from vlmpc.config import CostConfig, PlannerConfig, SamplingConfig, TrackerConfig, preset


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: SamplingConfig(num_samples=0), "num_samples"),
        (lambda: SamplingConfig(horizon=0), "horizon"),
        (lambda: SamplingConfig(sigma=(-1.0,)), "sigma"),
        (lambda: SamplingConfig(w_sub=float("nan")), "w_sub"),
        (lambda: SamplingConfig(ar_beta=1.0), "ar_beta"),
        (lambda: TrackerConfig(search_radius=0), "search_radius"),
        (lambda: TrackerConfig(min_confidence=2.0), "min_confidence"),
        (lambda: CostConfig(repulsion_radius=1.5), "repulsion_radius"),
        (lambda: CostConfig(guide_weight=float("nan")), "guide_weight"),
        (lambda: CostConfig(lost_penalty=-0.1), "lost_penalty"),
        (lambda: PlannerConfig(method="cem"), "method"),  # type: ignore[arg-type]
        (lambda: PlannerConfig(mppi_gamma=0.0), "mppi_gamma"),
    ],
)
def test_bad_values_name_the_field(make: object, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        make()  # type: ignore[operator]


def test_presets() -> None:
    paper, cpu, vp2 = preset("paper"), preset("cpu"), preset("vp2")
    assert (paper.sampling.num_samples, paper.sampling.horizon) == (200, 10)
    assert cpu.sampling.num_samples * cpu.sampling.horizon <= 200  # ≤ 3 s of DMVFN-Act on 2 cores
    assert vp2.method == "vp2-mppi" and vp2.sampling.sigma == (0.5, 0.5, 0.5, 0.1, 0.1)
    assert vp2.mppi_gamma == 0.05 and vp2.sampling.ar_beta == 0.5
    assert paper.with_method("vlmpc-pd").method == "vlmpc-pd"
    # box fusion is a flag: no preset ships it (docs/results/synthetic/, "Box fusion")
    assert all(preset(n).fusion.reply_weight == 1.0 for n in ("paper", "cpu", "vp2", "ur5"))
    with pytest.raises(ValueError, match="preset name"):
        preset("fast")


def test_the_guide_prior_is_on_only_where_it_was_measured() -> None:
    """The UR5 world's preset trusts φ_s on the axes its 2-D boxes cannot see (λ = 1, measured
    in docs/results/ur5_table/tables.md); the shared presets keep the paper's eq. 15."""
    assert preset("ur5").cost.guide_weight == 1.0
    assert all(preset(name).cost.guide_weight == 0.0 for name in ("paper", "cpu", "vp2"))
