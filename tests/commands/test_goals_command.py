"""`vlmpc goals --verify` on a folder holding only some tasks' goal files."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pytest

from vlmpc.cli import main
from vlmpc.worlds.ur5_table.goals import load_goals, save_goals

SHIPPED = Path(__file__).resolve().parents[2] / "goals" / "ur5_table"
TASK = "turn_on_lamp"


@pytest.fixture
def one_task(tmp_path: Path) -> Path:
    if not (SHIPPED / f"{TASK}.npz").exists():
        pytest.skip("goal files not generated")
    shutil.copy(SHIPPED / f"{TASK}.npz", tmp_path / f"{TASK}.npz")
    return tmp_path


def _verify(out: Path, *extra: str) -> list[str]:
    return ["goals", "--env", "ur5_table", "--verify", "--out", str(out), *extra]


def test_all_tasks_verifies_the_present_files_and_names_the_absent(
    one_task: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(_verify(one_task)) == 0
    out = capsys.readouterr().out
    assert f"{TASK}: 30/30 instances verify" in out
    assert "grasp_towel, put_banana, wipe_water" in out


def test_an_explicit_task_without_its_file_is_an_error(
    one_task: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(_verify(one_task, "--tasks", f"{TASK},put_banana")) == 1
    out = capsys.readouterr().out
    assert f"{TASK}: 30/30" in out and "no goal file for task 'put_banana'" in out


def test_a_folder_without_any_goal_file_fails(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(_verify(tmp_path)) == 1
    assert "no ur5_table goal files to verify" in capsys.readouterr().out


def test_a_present_file_that_fails_verification_fails(
    one_task: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    goals = load_goals(one_task, TASK)
    goal_states = goals.goal_states.copy()
    goal_states[0] = goals.start_states[0]  # the lamp is still off at the start
    save_goals(one_task, dataclasses.replace(goals, goal_states=goal_states))
    assert main(_verify(one_task)) == 1
    assert f"{TASK}: 29/30 instances verify (failing: [0])" in capsys.readouterr().out
