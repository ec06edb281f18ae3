#!/bin/bash
# issue 17 part 5, fourth stage: waits for the towel ablations (pid $1), then the simulator
# bound on every task, instances 0-1 (resumes runs/ur5/sim-image).
cd "$(dirname "$0")/../../../../.."  # the repository root
export MUJOCO_GL=egl
while kill -0 "$1" 2>/dev/null; do sleep 5; done
set -x
nice -n 10 .venv/bin/vlmpc eval --suite ur5_table --seeds 1 --vlm oracle --workers 1 --threads 1 --tasks all --method vlmpc --goal image --predictor simulator --instances 2 --out runs/ur5/sim-image
