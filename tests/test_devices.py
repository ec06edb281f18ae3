"""`--device` values and the allocator setup."""

from __future__ import annotations

import subprocess
import sys

import pytest
import torch

from vlmpc.devices import keep_freed_memory, resolve_device


def test_accepted_values() -> None:
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device(" CPU ") == torch.device("cpu")
    auto = resolve_device("auto")
    assert auto.type == ("cuda" if torch.cuda.is_available() else "cpu")
    assert resolve_device(None) == auto


@pytest.mark.parametrize("bad", ["gpu", "cuda:x", "cpu:1", "cuda:", "", "mps"])
def test_bad_values_name_the_flag_and_the_choices(bad: str) -> None:
    with pytest.raises(ValueError, match=r"--device must be one of auto, cpu, cuda, cuda:K"):
        resolve_device(bad)


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
@pytest.mark.parametrize("spec", ["cuda", "cuda:1"])
def test_cuda_asked_for_but_absent_is_a_clear_error(spec: str) -> None:
    with pytest.raises(ValueError, match=rf"--device {spec}: no CUDA device.*--device cpu"):
        resolve_device(spec)


def test_keep_freed_memory_is_idempotent_and_can_be_opted_out() -> None:
    first = keep_freed_memory()
    assert keep_freed_memory() == first
    if sys.platform.startswith("linux"):
        code = "from vlmpc.devices import keep_freed_memory as k; print(k())"
        run = lambda env: subprocess.run(  # noqa: E731
            [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
        ).stdout.strip()
        assert run({"PATH": ""}) == "True"
        assert run({"VLMPC_MALLOC": "system"}) == "False"
        assert run({"GLIBC_TUNABLES": "glibc.malloc.trim_threshold=1"}) == "False"
