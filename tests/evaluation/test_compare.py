"""`vlmpc report A --against B`: episodes paired start by start, counted from the files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from vlmpc.cli import main
from vlmpc.evaluation.compare import paired_rows
from vlmpc.evaluation.runner import EvalConfig, run_eval


def _ep(
    task: str, instance: int, success: bool, steps: int, method: str = "vlmpc"
) -> dict[str, Any]:
    return {
        "method": method,
        "task": task,
        "seed": 1,
        "instance": instance,
        "success": success,
        "first_success_step": steps if success else None,
    }


def test_pairs_only_shared_starts_and_counts_each_side() -> None:
    a = [_ep("reach", 0, True, 4), _ep("reach", 1, True, 6), _ep("reach", 2, False, 0)]
    b = [_ep("reach", 0, True, 8), _ep("reach", 1, False, 0), _ep("reach", 2, True, 3)]
    b.append(_ep("reach", 9, True, 1))  # no partner in A
    rows, lone_a, lone_b = paired_rows(a, b)
    reach = rows[0]
    assert (reach.task, reach.pairs, reach.successes_a, reach.successes_b) == ("reach", 3, 2, 2)
    assert (reach.only_a, reach.only_b, reach.both) == (1, 1, 1)
    assert (reach.mean_steps_a, reach.mean_steps_b) == (4.0, 8.0)  # over start 0 only
    assert rows[-1].task == "all" and (lone_a, lone_b) == (0, 1)


def test_runs_on_different_instances_are_never_paired() -> None:
    import pytest

    a = [{**_ep("reach", 0, True, 4), "instance_sha256": "aa"}, _ep("reach", 1, True, 2)]
    b = [{**_ep("reach", 0, True, 5), "instance_sha256": "bb"}, _ep("reach", 1, True, 3)]
    with pytest.raises(ValueError, match="different task instances"):
        paired_rows(a, b)
    b[0]["instance_sha256"] = "aa"
    assert paired_rows(a, b)[0][0].pairs == 2  # same instances (or unrecorded: older runs)


def test_episodes_record_their_instance() -> None:
    from vlmpc.evaluation.compose import EpisodeConfig, build_episode

    one = build_episode(EpisodeConfig(env="toy", task="reach", instance=1)).description
    two = build_episode(EpisodeConfig(env="toy", task="reach", instance=2)).description
    assert one["instance_sha256"] != two["instance_sha256"] and len(one["instance_sha256"]) == 16


def test_report_against_cli(tmp_path: Path) -> None:
    config = EvalConfig(suite="toy", tasks=("reach",), instances=3, methods=("vlmpc",))

    def runner(success: bool):
        def fake(spec: Any, slots: int) -> dict[str, Any]:
            return {**_ep(spec.job.task, spec.job.instance, success, 5), "planned_steps": 5}

        return fake

    run_eval(tmp_path / "a", config, ["vlmpc"], runner=runner(True))
    run_eval(tmp_path / "b", config, ["vlmpc"], runner=runner(False))
    out = tmp_path / "rep"
    assert (
        main(["report", str(tmp_path / "a"), "--against", str(tmp_path / "b"), "--out", str(out)])
        == 0
    )
    md = (out / "comparison.md").read_text()
    assert "| vlmpc | reach | 3 | 3 | 0 | 3 | 0 | 0 | – | – |" in md
    empty = tmp_path / "empty"
    (empty / "episodes").mkdir(parents=True)
    (empty / "run.json").write_text(json.dumps({"config": {}}))
    assert main(["report", str(tmp_path / "a"), "--against", str(empty), "--out", str(out)]) == 2


def test_across_seeds_pairs_the_same_starts_under_another_seed() -> None:
    import pytest

    a = [_ep("reach", 0, True, 4), _ep("reach", 1, False, 0)]
    b = [{**e, "seed": 2} for e in (_ep("reach", 0, True, 6), _ep("reach", 1, True, 3))]
    assert paired_rows(a, b)[0] == []  # by seed: nothing shared
    rows, lone_a, lone_b = paired_rows(a, b, across_seeds=True)
    reach = rows[0]
    assert (reach.pairs, reach.only_b, reach.mean_steps_b, lone_a, lone_b) == (2, 1, 6.0, 0, 0)
    twice = [*b, {**b[0], "seed": 3}]
    with pytest.raises(ValueError, match="under seeds 2 and 3"):
        paired_rows(a, twice, across_seeds=True)


def test_report_across_seeds_cli(tmp_path: Path) -> None:
    def fake(spec: Any, slots: int) -> dict[str, Any]:
        ep = _ep(spec.job.task, spec.job.instance, spec.job.seed == 2, 5)
        return {**ep, "seed": spec.job.seed, "planned_steps": 5}

    for seed in (1, 2):
        config = EvalConfig(suite="toy", tasks=("reach",), instances=2, seeds=(seed,))
        run_eval(tmp_path / f"s{seed}", config, ["vlmpc"], runner=fake)
    out = tmp_path / "rep"
    args = ["report", str(tmp_path / "s2"), "--against", str(tmp_path / "s1"), "--out", str(out)]
    assert main(args) == 2  # by seed the runs share nothing
    assert main([*args, "--across-seeds"]) == 0
    md = (out / "comparison.md").read_text()
    assert "across planner seeds (A: seeds [2], B: seeds [1])" in md
    assert "| vlmpc | reach | 2 | 2 | 0 | 2 | 0 | 0 | – | – |" in md
    assert main(["report", str(tmp_path / "s1"), "--across-seeds"]) == 2
