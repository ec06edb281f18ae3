"""`environment_versions`: every key, installed versions as the metadata says, no heavy import."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

from vlmpc import versions
from vlmpc.versions import environment_versions, version_of

KEYS = ["python", "vlmpc", "torch", "numpy", "mujoco", "dm_control", "robodesk", "gym"]


def test_every_key_in_a_fixed_order() -> None:
    got = environment_versions()
    assert list(got)[: len(KEYS)] == KEYS
    assert list(got)[len(KEYS) :] == ["opencv", "openai", "openblas_core", "vlmpc_commit"]
    assert got["python"] == platform.python_version()
    assert got["numpy"] == metadata.version("numpy")
    assert got["vlmpc"] is not None
    assert all(v is None or isinstance(v, str) for v in got.values())


def test_a_missing_package_is_none(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(versions.DISTRIBUTIONS, "openai", ("no-such-distribution-xyz",))
    assert environment_versions()["openai"] is None
    assert version_of("no-such-distribution-xyz") is None
    assert version_of("no-such-distribution-xyz", "numpy") == metadata.version("numpy")


def test_reading_versions_imports_neither_torch_nor_mujoco() -> None:
    code = (
        "import sys; from vlmpc.versions import environment_versions as e; e(); "
        "print(sorted(m for m in ('torch', 'mujoco', 'cv2', 'dm_control') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_blas_kernel_family_is_recorded(monkeypatch: pytest.MonkeyPatch) -> None:
    # it changes RoboDesk trajectories (docs/results/registry/): a record must say which ran
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Prescott")
    assert environment_versions()["openblas_core"] == "Prescott"
    monkeypatch.delenv("OPENBLAS_CORETYPE")
    core = environment_versions()["openblas_core"]
    assert core is None or (isinstance(core, str) and core)


def test_the_source_commit_of_this_checkout_is_recorded() -> None:
    # the tests run from the project's checkout (CI clones it): the commit must be HEAD's
    root = Path(versions.__file__).resolve().parents[2]
    if not (root / ".git").exists():
        pytest.skip("the package is not in a git checkout here")
    head = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
    ).stdout.strip()
    got = environment_versions()["vlmpc_commit"]
    assert got is not None and got.removesuffix("-dirty") == head


def _checkout(tmp_path: Path) -> tuple[Path, str]:
    """A copy of versions.py at src/vlmpc/ of a fresh one-commit git repository."""
    pkg = tmp_path / "src" / "vlmpc"
    pkg.mkdir(parents=True)
    (pkg / "versions.py").write_text(Path(versions.__file__).read_text())
    env = {
        "GIT_AUTHOR_NAME": "t",
        "GIT_AUTHOR_EMAIL": "t@t",
        "GIT_COMMITTER_NAME": "t",
        "GIT_COMMITTER_EMAIL": "t@t",
        "PATH": os.environ["PATH"],
        "HOME": str(tmp_path),
    }
    for args in (["init", "-q"], ["add", "."], ["commit", "-q", "-m", "x"]):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, env=env)
    head = subprocess.run(
        ["git", "-C", str(tmp_path), "rev-parse", "HEAD"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    return pkg / "versions.py", head


def _commit_of(module: Path) -> str:
    code = (
        "import importlib.util, sys; s = importlib.util.spec_from_file_location('v', sys.argv[1]); "
        "m = importlib.util.module_from_spec(s); s.loader.exec_module(m); print(m.source_commit())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(module)], capture_output=True, text=True, check=True
    )
    return out.stdout.strip()


def test_a_commit_then_dirty_then_none_outside_a_checkout(tmp_path: Path) -> None:
    module, head = _checkout(tmp_path)
    assert _commit_of(module) == head
    module.write_text(module.read_text() + "\n# edited\n")
    assert _commit_of(module) == head + "-dirty"
    outside = tmp_path / "elsewhere" / "src" / "vlmpc"
    outside.mkdir(parents=True)
    (outside / "versions.py").write_text(module.read_text())
    assert _commit_of(outside / "versions.py") == "None"
