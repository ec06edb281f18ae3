import subprocess
import sys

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
