"""`environment_versions`: every key, installed versions as the metadata says, no heavy import."""

from __future__ import annotations

import platform
import subprocess
import sys
from importlib import metadata

import pytest

from vlmpc import versions
from vlmpc.versions import environment_versions, version_of

KEYS = ["python", "vlmpc", "torch", "numpy", "mujoco", "dm_control", "robodesk", "gym"]


def test_every_key_in_a_fixed_order() -> None:
    got = environment_versions()
    assert list(got)[: len(KEYS)] == KEYS
    assert list(got)[len(KEYS) :] == ["opencv", "openai", "openblas_core"]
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
