"""scripts/gpu_check.py runs on a CPU in its small sizes (it is meant for a GPU machine)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "gpu_check.py"


def test_gpu_check_small_on_cpu(tmp_path) -> None:
    spec = importlib.util.spec_from_file_location("gpu_check", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "report.json"
    argv = ["--small", "--device", "cpu", "--modes", "fp32,bf16", "--threads", "1"]
    assert module.main([*argv, "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert set(report["modes"]) == {"fp32", "bf16"} and report["N"] == 8
    fp32 = report["modes"]["fp32"]
    assert fp32["max_abs_diff_vs_cpu_fp32"] == 0.0  # the same device and precision
    assert report["modes"]["bf16"]["psnr_vs_cpu_fp32_db"] > 30
    assert fp32["frames_per_s"] > 0
