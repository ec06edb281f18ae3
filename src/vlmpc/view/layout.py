"""The viewer's default layout (a Rerun blueprint): what a person checks at each step.

Left: the camera frame with φ_C's boxes, the goal. Middle: the predicted frames of the top-k
candidates (cheapest first) with their tracked boxes. Right: the VLM's replies and the costs as
text, the total cost of every candidate, the actions, the latency per stage. The time panel
starts on the ``step`` timeline.
"""

from __future__ import annotations

from typing import Any

from vlmpc.view import require_rerun

__all__ = ["blueprint"]


def blueprint(top_k: int, figure: bool = False) -> Any:
    """The layout for ``top_k`` candidates (a `rerun.blueprint.Blueprint`); with ``figure`` a
    view of ``plan/figure`` too (the per-step PNG of a recorded `vlmpc run`)."""
    require_rerun()
    import rerun.blueprint as rrb

    candidates = [
        rrb.Spatial2DView(origin=f"plan/top{r}", name=f"candidate rank {r}") for r in range(top_k)
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="camera", name="O_t + φ_C boxes"),
                rrb.Spatial2DView(origin="goal", name="goal G"),
            ),
            rrb.Vertical(*candidates, name="predicted futures"),
            rrb.Vertical(
                rrb.TextDocumentView(origin="plan/summary", name="VLM + costs"),
                rrb.BarChartView(origin="cost/candidates", name="C per candidate"),
                rrb.TimeSeriesView(origin="action", name="actions"),
                rrb.TimeSeriesView(origin="latency", name="seconds per stage"),
                rrb.TextLogView(origin="log", name="notes"),
                row_shares=[4, 2, 2, 2, 1],
            ),
            column_shares=[1, 2, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="step", state="collapsed"),  # scrub the steps; one line high
    )
