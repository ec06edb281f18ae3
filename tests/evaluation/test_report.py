"""`vlmpc report`: the numbers match the episode files; Wilson intervals; the header."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vlmpc.cli import main
from vlmpc.evaluation.report import summarise, wilson_interval, write_report
from vlmpc.evaluation.runner import EvalConfig, Job, episode_path, run_eval, write_json_atomic


def test_wilson_interval_known_values() -> None:
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(5, 10)
    assert (lo, hi) == (pytest.approx(0.2366, abs=1e-4), pytest.approx(0.7634, abs=1e-4))
    lo, hi = wilson_interval(30, 30)
    assert hi == 1.0 and lo == pytest.approx(0.8865, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(4, 3)


def _episode(job: Job, rng: np.random.Generator) -> dict[str, Any]:
    success = bool(rng.random() < 0.6)
    planned = int(rng.integers(1, 15))
    calls = 3 * planned if job.method != "vp2-mppi" else 0
    return {
        "method": job.method,
        "task": job.task,
        "seed": job.seed,
        "instance": job.instance,
        "success": success,
        "first_success_step": planned if success else None,
        "planned_steps": planned,
        "steps": planned + 1,
        "time_to_success_s": round(float(rng.uniform(1, 50)), 3) if success else None,
        "vlm_calls": calls,
        "vlm_seconds": round(float(rng.uniform(0, 2)) * calls, 4),
        "vlm_kind": "model openai:gpt-4o" if calls else "none (vp2-mppi asks no VLM)",
        "predictor_kind": "DMVFN-Act",
        "checkpoint": "ckpt/robodesk",
        "num_samples": 40,
        "horizon": 4,
    }


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    config = EvalConfig(
        suite="toy", tasks=("reach", "avoid"), instances=7, methods=("vlmpc", "vp2-mppi")
    )
    rng = np.random.default_rng(0)

    def fake(spec: Any, slots: int) -> dict[str, Any]:
        return _episode(spec.job, rng)

    run_eval(tmp_path, config, ["vlmpc", "eval", "--suite", "toy", "--out", "x y"], runner=fake)
    return tmp_path


def test_report_numbers_match_the_episode_files(run_dir: Path) -> None:
    paths = write_report(run_dir)
    rows = list(csv.DictReader(paths["csv"].open()))
    assert len(rows) == 2 * 2 + 2  # (method, task) cells + one "all" row per method
    import json

    for row in rows:
        files = (
            run_dir.glob(f"episodes/{row['method']}/*/*.json")
            if row["task"] == "all"
            else run_dir.glob(f"episodes/{row['method']}/{row['task']}/*.json")
        )
        eps = [json.loads(p.read_text()) for p in files]
        wins = [e for e in eps if e["success"]]
        assert int(row["episodes"]) == len(eps) == (14 if row["task"] == "all" else 7)
        assert int(row["successes"]) == len(wins)
        assert float(row["success_rate"]) == pytest.approx(len(wins) / len(eps))
        lo, hi = wilson_interval(len(wins), len(eps))
        assert float(row["ci_low"]) == pytest.approx(lo) and float(row["ci_high"]) == pytest.approx(
            hi
        )
        if wins:
            t = sum(e["time_to_success_s"] for e in wins) / len(wins)
            s = sum(e["first_success_step"] for e in wins) / len(wins)
            assert float(row["mean_time_to_success_s"]) == pytest.approx(t)
            assert float(row["mean_steps_to_success"]) == pytest.approx(s)
        steps = sum(e["planned_steps"] for e in eps)
        calls = sum(e["vlm_calls"] for e in eps)
        assert float(row["vlm_calls_per_step"]) == pytest.approx(calls / steps)
        secs = sum(e["vlm_seconds"] for e in eps)
        assert float(row["vlm_seconds_per_step"]) == pytest.approx(secs / steps)
        if row["method"] == "vp2-mppi":
            assert row["vlm_seconds_per_call"] == ""
    md = paths["markdown"].read_text()
    first = rows[0]
    assert f"| {first['method']} | {first['task']} | 7 | {first['successes']} |" in md
    assert f"{100 * float(first['success_rate']):.1f}" in md


def test_report_header_states_what_produced_the_numbers(run_dir: Path) -> None:
    md = write_report(run_dir)["markdown"].read_text()
    assert "model openai:gpt-4o" in md and "DMVFN-Act" in md and "ckpt/robodesk" in md
    assert "**Preset**: cpu (N = 40, T = 4)" in md
    assert "`vlmpc eval --suite toy --out 'x y'`" in md  # the exact, quoted command
    assert "**Machine**" in md and "28 of 28 planned present" in md
    assert "Ablation" in md


def test_report_header_names_the_weights(run_dir: Path) -> None:
    import json

    files = sorted(run_dir.glob("episodes/*/*/*.json"))
    for path in files[:-1]:  # the last one is an older record without an identity
        record = json.loads(path.read_text())
        record["checkpoint_id"] = {"weights_sha256": "0123456789abcdef", "step": 4000}
        path.write_text(json.dumps(record))
    md = write_report(run_dir)["markdown"].read_text()
    assert "weights sha256 0123456789abcdef at step 4000; 1 older episode(s) record none" in md


def test_report_plots_and_cli(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    assert main(["report", str(run_dir), "--out", str(out)]) == 0
    for name in ("report.md", "results.csv", "success_by_task.png", "ablation.png"):
        assert (out / name).stat().st_size > 0
    assert (out / "success_by_task.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_of_a_partial_run_counts_what_is_there(run_dir: Path) -> None:
    victim = episode_path(run_dir, Job("vlmpc", "reach", 1, 0))
    victim.unlink()
    write_json_atomic(run_dir / "episodes" / "vlmpc" / "reach" / "notes.json", {"x": 1})
    md = write_report(run_dir)["markdown"].read_text()
    assert "27 of 28 planned present" in md


def test_summarise_orders_by_the_given_methods_and_tasks() -> None:
    eps = [
        {"method": m, "task": t, "success": True, "planned_steps": 1}
        for m in ("b", "a")
        for t in ("y", "x")
    ]
    rows = summarise(eps, methods=("a", "b"), tasks=("x", "y"))
    assert [(r.method, r.task) for r in rows] == [
        ("a", "x"), ("a", "y"), ("b", "x"), ("b", "y"), ("a", "all"), ("b", "all")
    ]  # fmt: skip
    assert rows[0].mean_time_to_success_s is None and not math.isnan(rows[0].success_rate)


V1 = {"python": "3.11.7", "torch": "2.13.0+cpu", "mujoco": "4.1.0", "openai": None}
V2 = {**V1, "mujoco": "4.0.1"}


def _set_versions(run_dir: Path, versions: list[dict[str, Any] | None]) -> None:
    import json

    files = sorted(run_dir.glob("episodes/*/*/*.json"))
    for path, v in zip(files, versions, strict=False):
        record = json.loads(path.read_text())
        if v is not None:
            record["versions"] = v
        path.write_text(json.dumps(record))


def test_report_prints_the_versions_the_episodes_ran_on(run_dir: Path) -> None:
    _set_versions(run_dir, [V1] * 28)
    md = write_report(run_dir)["markdown"].read_text()
    assert "- **Versions**: python 3.11.7, torch 2.13.0+cpu, mujoco 4.1.0, openai (none)\n" in md
    assert "Warning" not in md


def test_report_warns_when_episodes_ran_on_different_versions(run_dir: Path) -> None:
    _set_versions(run_dir, [V1] * 20 + [V2] * 7 + [None])
    md = write_report(run_dir)["markdown"].read_text()
    assert "**Warning: the episodes ran on 2 different software versions**" in md
    assert "1 older episode(s) record none" in md
    assert "  - 20 episode(s): python 3.11.7, torch 2.13.0+cpu, mujoco 4.1.0" in md
    assert "  - 7 episode(s): python 3.11.7, torch 2.13.0+cpu, mujoco 4.0.1" in md


def test_report_of_an_older_run_says_versions_were_not_recorded(run_dir: Path) -> None:
    import json

    meta = json.loads((run_dir / "run.json").read_text())
    meta.pop("versions", None)  # runs before the versions were recorded
    (run_dir / "run.json").write_text(json.dumps(meta))
    md = write_report(run_dir)["markdown"].read_text()
    assert "- **Versions**: not recorded" in md
    meta["versions"] = V1
    (run_dir / "run.json").write_text(json.dumps(meta))
    md = write_report(run_dir)["markdown"].read_text()
    assert "- **Versions** (run.json): python 3.11.7, torch 2.13.0+cpu" in md


def test_report_counts_corrupt_episode_files(run_dir: Path) -> None:
    from vlmpc.evaluation.report import CorruptEpisodeWarning, load_episodes, scan_episodes

    torn = episode_path(run_dir, Job("vlmpc", "reach", 1, 1))
    torn.write_text(torn.read_text()[:40])  # a write cut off half-way
    foreign = episode_path(run_dir, Job("vlmpc", "avoid", 1, 2))
    foreign.write_text("[1, 2]")
    scan = scan_episodes(run_dir)
    assert len(scan.episodes) == 26
    assert sorted(p.name for p, _ in scan.corrupt) == sorted([torn.name, foreign.name])
    md = write_report(run_dir)["markdown"].read_text()
    assert "26 of 28 planned present" in md
    assert "- **Warning**: 2 corrupt episode file(s) left out of every number (" in md
    assert f"reach/{torn.name}: not JSON" in md
    assert f"avoid/{foreign.name}: no episode summary" in md
    with pytest.warns(CorruptEpisodeWarning, match="2 corrupt episode file"):
        assert len(load_episodes(run_dir)) == 26


def test_report_of_only_corrupt_files_says_so(tmp_path: Path) -> None:
    write_json_atomic(tmp_path / "run.json", {"config": {}})
    bad = tmp_path / "episodes" / "vlmpc" / "reach" / "seed0-inst0.json"
    bad.parent.mkdir(parents=True)
    bad.write_text("{")
    with pytest.raises(ValueError, match=r"no finished episode yet \(1 corrupt episode file"):
        write_report(tmp_path)
    (tmp_path / "run.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"run\.json is not valid JSON"):
        write_report(tmp_path)


def test_seed_spread_counts_each_seed_and_its_deviation() -> None:
    from vlmpc.evaluation.report import seed_spread

    def ep(seed: int, instance: int, success: bool, task: str = "reach") -> dict[str, Any]:
        return {"method": "vlmpc", "task": task, "seed": seed, "instance": instance,
                "success": success, "planned_steps": 3}  # fmt: skip

    eps = [ep(1, 0, True), ep(1, 1, True), ep(2, 0, True), ep(2, 1, False), ep(2, 0, False, "b")]
    reach, b, pooled = seed_spread(eps)
    assert (reach.seeds, reach.successes, reach.episodes) == ((1, 2), (2, 1), (2, 2))
    assert reach.mean == pytest.approx(0.75) and reach.std == pytest.approx(math.sqrt(0.125))
    assert (b.seeds, b.std) == ((2,), None)
    assert (pooled.task, pooled.successes, pooled.episodes) == ("all", (2, 1), (2, 3))


def test_report_has_a_seed_table_only_for_several_seeds(tmp_path: Path, run_dir: Path) -> None:
    assert "per planner seed" not in write_report(run_dir)["markdown"].read_text()
    config = EvalConfig(suite="toy", tasks=("reach",), instances=3, seeds=(1, 2))

    def fake(spec: Any, slots: int) -> dict[str, Any]:
        return {**_episode(spec.job, np.random.default_rng(0)), "success": spec.job.seed == 1}

    run_eval(tmp_path / "two", config, ["vlmpc", "eval"], runner=fake)
    md = write_report(tmp_path / "two")["markdown"].read_text()
    assert "| vlmpc | reach | 3/3 | 0/3 | 50.0 ± 70.7 |" in md
