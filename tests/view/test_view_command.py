"""`vlmpc view` on recorded episodes, and `vlmpc eval --view`: .rrd outputs, no viewer opened."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("rerun")

from rrd_readback import read_rrd

from vlmpc.cli import main

TOY = ["--env", "toy", "--task", "avoid", "--samples", "5", "--horizon", "2", "--max-steps", "3"]


@pytest.fixture(scope="module")
def toy_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("view") / "run"
    assert main(["run", *TOY, "--out", str(out)]) == 0
    return out


def test_view_turns_a_run_into_a_recording(toy_run: Path, tmp_path: Path) -> None:
    rrd = tmp_path / "run.rrd"
    assert main(["view", str(toy_run), "--out", str(rrd)]) == 0
    data = read_rrd(rrd)
    summary = json.loads((toy_run / "episode.json").read_text())
    steps = summary["steps"]
    assert data["camera"]["step"] == list(range(steps + 1))  # re-executed frames
    planned = [r["step"] for r in summary["records"] if "plan" in r]
    assert data["plan/figure"]["step"] == planned  # the per-step PNGs
    assert data["cost/candidates"]["step"] == planned
    assert data["plan/top0/boxes"]["horizon"] == [1, 2] * len(planned)  # tracked boxes from S_t
    assert "plan/top0/frame" not in data  # a record keeps no predicted frames
    assert data["action/sent/dx"]["step"] == list(range(steps))


def test_view_of_an_eval_run_writes_one_recording_per_episode(tmp_path: Path) -> None:
    run = tmp_path / "eval"
    rrd = tmp_path / "live.rrd"
    code = main(
        ["eval", "--suite", "toy", "--tasks", "avoid", "--instances", "2", "--samples", "4",
         "--horizon", "2", "--max-steps", "2", "--out", str(run), "--view", str(rrd)]
    )  # fmt: skip
    assert code == 0
    live = sorted(p.name for p in tmp_path.glob("live-*.rrd"))
    assert live == ["live-vlmpc-avoid-seed1-inst0.rrd", "live-vlmpc-avoid-seed1-inst1.rrd"]
    assert read_rrd(tmp_path / live[0])["camera"]["step"] == [0, 1, 2]
    assert main(["view", str(run), "--out", str(tmp_path / "old.rrd")]) == 0
    replayed = sorted(p.name for p in tmp_path.glob("old-*.rrd"))
    assert replayed == [n.replace("live", "old") for n in live]
    data = read_rrd(tmp_path / replayed[1])
    assert data["camera"]["step"] == [0, 1, 2]
    assert "cost/candidates" not in data  # eval records keep no plans


def test_eval_view_needs_one_worker(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        ["eval", "--suite", "toy", "--tasks", "avoid", "--instances", "1", "--workers", "2",
         "--out", str(tmp_path / "e"), "--view", "web"]
    )  # fmt: skip
    assert code == 2
    assert "--view shows the episodes of one worker" in capsys.readouterr().err


def test_view_rejects_what_is_no_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["view", str(tmp_path), "--out", str(tmp_path / "x.rrd")]) == 2
    assert "RUN_OR_EPISODE" in capsys.readouterr().err
    assert main(["view", str(tmp_path), "--out", str(tmp_path / "x.txt")]) == 2
    assert "--out must be" in capsys.readouterr().err
