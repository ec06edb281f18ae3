#!/usr/bin/env bash
# One-minute GPU check of the predictor (scripts/gpu_check.py): quality unchanged against CPU
# fp32, frames/s at N = 200, T = 10 for fp32 / bf16 / compiled, the paper-preset rollout time.
#
#   scripts/gpu_check.sh                      # on the GPU machine; report in $OUT or .
#   scripts/gpu_check.sh --small --device cpu --modes fp32,bf16   # the script itself, on a CPU
#   scripts/gpu_check.sh --data data/robodesk --planner           # + true-frame PSNR, a plan
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python}"
[ -x .venv/bin/python ] && PY="${PYTHON:-.venv/bin/python}"
out="${OUT:-.}/gpu_check.json"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || true
exec "$PY" scripts/gpu_check.py --out "$out" "$@"
