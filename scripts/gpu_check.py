"""One-minute GPU check of DMVFN-Act: quality unchanged, frames/s for fp32 / bf16 / compiled.

Run by scripts/gpu_check.sh on a GPU machine; ``--small`` runs it on a CPU in small sizes (to
test the script itself). Uses the shipped RoboDesk checkpoint (64x64) unless --checkpoint.

1. Quality. The same clips go through every mode and through fp32 on the CPU (the reference
   every shipped number was measured with): mean / max |difference| and the PSNR of each mode
   against the CPU reference. With ``--data STORE`` (e.g. the standing clips' store) also
   PSNR per horizon step against the true frames (`vlmpc.prediction.bench.quality_report`).
2. Speed: ms per rollout and frames/s at N = 200, T = 10 for fp32, bf16 autocast, compiled
   fp32 and compiled bf16 (after a warm-up that also pays compilation).
3. The paper-preset planning step's predictor part is that rollout (N = 200, T = 10, 64x64);
   the goal is under 50 ms. ``--planner`` also times `vlmpc bench planner --presets paper`
   (needs MuJoCo rendering on the machine).

Writes a JSON report (``--out``) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

# before torch loads: spinning OpenMP workers are several-fold slower on shared CPUs
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np
import torch

from vlmpc.devices import keep_freed_memory, resolve_device
from vlmpc.prediction.rollout import DMVFNActPredictor

MODES = {
    "fp32": {"precision": "fp32", "compile": False},
    "bf16": {"precision": "bf16", "compile": False},
    "compiled": {"precision": "fp32", "compile": True},
    "compiled-bf16": {"precision": "bf16", "compile": True},
}


def _load(ckpt: str | None, device: torch.device, **kw: Any) -> DMVFNActPredictor:
    if ckpt in (None, "default"):
        return DMVFNActPredictor.load_default(device, **kw)
    return DMVFNActPredictor.load(Path(ckpt), device, **kw)


def _inputs(pred: DMVFNActPredictor, n: int, horizon: int, seed: int = 0):
    """A smooth context (random images are not what the network saw) and random candidates."""
    rng = np.random.default_rng(seed)
    s = pred.image_size
    ys, xs = np.mgrid[0:s, 0:s]
    base = np.stack([xs * 255 / s, ys * 255 / s, np.full_like(xs, 128.0)], -1)
    context = np.stack([base, np.roll(base, 1, axis=1)]).astype(np.uint8)
    unit = rng.uniform(-1, 1, size=(n, horizon, pred.action_dim)).astype(np.float32)
    norm = pred.action_norm
    cand = np.asarray(norm.center, np.float32) + unit * np.asarray(norm.scale, np.float32)
    return context, np.zeros((2, pred.action_dim), np.float32), cand


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _psnr(a: torch.Tensor, b: torch.Tensor) -> float:
    mse = float(((a - b) ** 2).mean())
    return float("inf") if mse == 0 else 10 * float(np.log10(1.0 / mse))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="auto")
    p.add_argument("--checkpoint", default=None)
    p.add_argument("--data", type=Path, default=None, help="episode store for true-frame PSNR")
    p.add_argument("--small", action="store_true", help="CPU-sized: N = 8, T = 3, 1 rep")
    p.add_argument("--modes", default=",".join(MODES), help=f"subset of {','.join(MODES)}")
    p.add_argument("--planner", action="store_true", help="also time a paper-preset plan")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    p.add_argument("--out", type=Path, default=Path("gpu_check.json"))
    args = p.parse_args(argv)
    keep_freed_memory()
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    device = resolve_device(args.device)
    n, horizon, reps = (8, 3, 1) if args.small else (200, 10, 5)
    q_n = 4 if args.small else 16
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    report: dict[str, Any] = {
        "device": str(device),
        "name": torch.cuda.get_device_name(device) if device.type == "cuda" else "cpu",
        "torch": torch.__version__,
        "N": n,
        "T": horizon,
        "modes": {},
    }
    print(f"device {report['name']} ({device}), torch {torch.__version__}, N={n} T={horizon}")
    cpu = _load(args.checkpoint, torch.device("cpu"))
    q_inputs = _inputs(cpu, q_n, horizon, seed=1)
    reference = cpu.rollout(*q_inputs)
    clips = None
    if args.data is not None:
        from vlmpc.data.episodes import EpisodeStore
        from vlmpc.data.windows import WindowSet, load_episodes

        _, val = EpisodeStore(args.data).split(0.1, seed=0)
        clips = WindowSet(load_episodes(val), horizon=horizon)
    for mode in modes:
        t0 = time.perf_counter()
        pred = _load(args.checkpoint, device, **MODES[mode])
        out = pred.rollout(*q_inputs).cpu()  # also the first call: compiles
        _sync(device)
        first_s = time.perf_counter() - t0
        diff = (out - reference).abs()
        row: dict[str, Any] = {
            "first_call_s": first_s,
            "mean_abs_diff_vs_cpu_fp32": float(diff.mean()),
            "max_abs_diff_vs_cpu_fp32": float(diff.max()),
            "psnr_vs_cpu_fp32_db": _psnr(out, reference),
        }
        if clips is not None:
            from vlmpc.prediction.bench import quality_report

            q = quality_report(pred, clips, 64 if not args.small else 4)
            row["psnr_per_step"] = q["per_step"]["dmvfn_act"]["psnr"]
            row["copy_last_psnr_per_step"] = q["per_step"]["copy_last"]["psnr"]
        inputs = _inputs(pred, n, horizon)
        pred.rollout(*inputs)  # warm-up at this shape (compiles again for a new N)
        _sync(device)
        start = time.perf_counter()
        for _ in range(reps):
            pred.rollout(*inputs)
        _sync(device)
        step_s = (time.perf_counter() - start) / reps
        row.update(ms_per_rollout=1000 * step_s, frames_per_s=n * horizon / step_s)
        report["modes"][mode] = row
        print(
            f"{mode:<14} {row['ms_per_rollout']:9.1f} ms/rollout {row['frames_per_s']:10.0f} "
            f"frames/s   vs CPU fp32: PSNR {row['psnr_vs_cpu_fp32_db']:6.1f} dB, max |d| "
            f"{row['max_abs_diff_vs_cpu_fp32']:.4f}   (first call {first_s:.1f} s)"
        )
        if "psnr_per_step" in row:
            print(
                "               PSNR per step " + " ".join(f"{v:.2f}" for v in row["psnr_per_step"])
            )
    if args.planner:
        cmd = [sys.executable, "-m", "vlmpc", "bench", "planner", "--presets", "paper"]
        cmd += ["--steps", "1" if args.small else "3", "--device", str(device)]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        report["planner"] = {"cmd": " ".join(cmd[1:]), "rc": done.returncode}
        report["planner"]["output"] = (done.stdout + done.stderr)[-2000:]
        print(f"planner (rc {done.returncode}):\n{report['planner']['output']}")
    best = min(r["ms_per_rollout"] for r in report["modes"].values()) if modes else float("nan")
    report["best_ms_per_rollout"] = best
    print(f"fastest rollout at N={n}, T={horizon}: {best:.1f} ms (goal on a GPU: < 50 ms)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
