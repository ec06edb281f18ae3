#!/bin/bash
# issue 17 part 5, second stage: waits for the image run (pid $1), then language, then the
# ablations on turn_on_lamp, then on grasp_towel (1 trial each), then the simulator bound on the lamp.
cd "$(dirname "$0")/../../../../.."  # the repository root
export MUJOCO_GL=egl
while kill -0 "$1" 2>/dev/null; do sleep 5; done
CK=src/vlmpc/assets/checkpoints/ur5_table
V=.venv/bin/vlmpc
C="--suite ur5_table --seeds 1 --vlm oracle --workers 1 --threads 1"
set -x
nice -n 10 $V eval $C --tasks all --method vlmpc --goal language --predictor dmvfn --checkpoint $CK --instances 1 --out runs/ur5/t2-language
nice -n 10 $V eval $C --tasks turn_on_lamp --method vlmpc-rs,vlmpc-pd,vlmpc-vs,vp2-mppi --goal image --predictor dmvfn --checkpoint $CK --instances 1 --out runs/ur5/t3-image-lamp
nice -n 10 $V eval $C --tasks grasp_towel --method vlmpc-rs,vlmpc-pd,vlmpc-vs,vp2-mppi --goal image --predictor dmvfn --checkpoint $CK --instances 1 --out runs/ur5/t3-image-towel
nice -n 10 $V eval $C --tasks turn_on_lamp --method vlmpc --goal image --predictor simulator --instances 1 --out runs/ur5/sim-image
