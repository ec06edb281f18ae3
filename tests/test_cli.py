import os
import subprocess
import sys
from pathlib import Path

import pytest

from vlmpc.cli import COMMANDS, main


def test_help_lists_every_command(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        assert name in out


@pytest.mark.parametrize("argv", [[name, "--help"] for name in COMMANDS])
def test_every_command_has_help(argv, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 0
    assert "usage: vlmpc" in capsys.readouterr().out


def test_bad_input_is_a_clear_error_not_a_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "vlmpc.cli", "goals", "--tasks", "push_pink", "--out", "unused"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "--tasks must be one of the robodesk tasks" in proc.stderr and "push_pink" in proc.stderr
    assert "Traceback" not in proc.stderr


def _one_line_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    from vlmpc.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_out_is_checked_before_the_episode_is_built(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x")
    toy = ["--env", "toy", "--samples", "4", "--horizon", "2"]
    assert "is a file" in _one_line_error(["run", *toy, "--out", str(afile)], capsys)
    below = ["run", *toy, "--out", str(afile / "sub")]
    assert f"lies below the file {afile}" in _one_line_error(below, capsys)
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if not os.access(locked, os.W_OK):  # root may write anyway
            err = _one_line_error(["run", *toy, "--out", str(locked / "o")], capsys)
            assert "--out" in err
    finally:
        locked.chmod(0o700)
    ev = ["eval", "--suite", "toy", "--instances", "1", "--out", str(afile)]
    assert "--out" in _one_line_error(ev, capsys)


def test_a_truncated_goal_file_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = Path("goals/robodesk/push_red.npz")
    if not src.is_file():
        pytest.skip("run from the repository root")
    (tmp_path / "push_red.npz").write_bytes(src.read_bytes()[:5000])
    argv = ["run", "--task", "push_red", "--goals", str(tmp_path), "--out", str(tmp_path / "o")]
    err = _one_line_error(argv, capsys)
    assert "push_red.npz" in err


def test_plain_run_has_a_default_task_with_goals() -> None:
    from vlmpc.cli import build_parser
    from vlmpc.commands.run import episode_config

    config = episode_config(build_parser().parse_args(["run"]))
    assert config.task == "push_red" and Path(str(config.goals_dir), "push_red.npz").is_file()
