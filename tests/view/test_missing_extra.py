"""Without rerun-sdk: vlmpc works, and `--view` is one line naming the extra, exit 2."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from vlmpc.cli import main

TOY = ["--env", "toy", "--task", "avoid", "--samples", "4", "--horizon", "2", "--max-steps", "2"]


@pytest.fixture
def no_rerun(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in list(sys.modules):
        if name == "rerun" or name.startswith("rerun."):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "rerun", None)  # `import rerun` raises ImportError


@pytest.mark.parametrize("view", [[], ["web"], ["x.rrd"]])
def test_run_view_says_how_to_install(
    no_rerun: None, view: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["run", *TOY, "--out", str(out), "--view", *view]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "vlmpc run: error: --view needs Rerun, an optional extra: pip install 'vlmpc[view]'"
    ]
    assert not out.exists()  # nothing was run


def test_view_command_says_how_to_install(
    no_rerun: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["run", *TOY, "--out", str(out)]) == 0  # vlmpc itself needs no rerun
    assert main(["view", str(out), "--out", str(tmp_path / "r.rrd")]) == 2
    assert "pip install 'vlmpc[view]'" in capsys.readouterr().err


def test_a_bad_view_value_names_the_forms(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", *TOY, "--out", str(tmp_path / "r"), "--view", "screen"]) == 2
    assert "--view must be 'native'" in capsys.readouterr().err
