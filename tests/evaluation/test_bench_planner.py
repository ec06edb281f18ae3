"""`vlmpc bench planner` on the toy world with tiny overrides of both presets."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vlmpc.cli import main


def test_bench_planner_reports_every_stage_for_both_presets(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "bench.json"
    code = main(
        ["bench", "planner", "--env", "toy", "--task", "avoid", "--samples", "4", "--horizon",
         "2", "--steps", "1", "--threads", "1", "--json", str(out)]
    )  # fmt: skip
    assert code == 0
    data = json.loads(out.read_text())
    assert [r["preset"] for r in data["results"]] == ["cpu", "paper"]
    for r in data["results"]:
        stages = [r[s] for s in ("vlm", "sampling", "prediction", "tracking", "cost")]
        assert all(s >= 0 for s in stages) and r["prediction"] > 0
        assert r["total"] == pytest.approx(sum(stages))
        assert r["vlm_name"] == data["results"][0]["vlm_name"] != ""
    printed = capsys.readouterr().out
    assert "prediction" in printed
    assert "object object" not in printed  # the VLM's name, not argparse's sentinel


def test_bench_planner_rejects_zero_steps() -> None:
    assert main(["bench", "planner", "--env", "toy", "--task", "avoid", "--steps", "0"]) == 2
