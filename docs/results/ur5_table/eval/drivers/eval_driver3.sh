#!/bin/bash
# issue 17 part 5, third stage: waits for the lamp ablations (pid $1), then the simulator bound
# on turn_on_lamp instance 0, then the grasp_towel ablations.
cd "$(dirname "$0")/../../../../.."  # the repository root
export MUJOCO_GL=egl
while kill -0 "$1" 2>/dev/null; do sleep 5; done
CK=src/vlmpc/assets/checkpoints/ur5_table
V=.venv/bin/vlmpc
C="--suite ur5_table --seeds 1 --vlm oracle --workers 1 --threads 1"
set -x
nice -n 10 $V eval $C --tasks turn_on_lamp --method vlmpc --goal image --predictor simulator --instances 1 --out runs/ur5/sim-image
nice -n 10 $V eval $C --tasks grasp_towel --method vlmpc-rs,vlmpc-pd,vlmpc-vs,vp2-mppi --goal image --predictor dmvfn --checkpoint $CK --instances 1 --out runs/ur5/t3-image-towel
