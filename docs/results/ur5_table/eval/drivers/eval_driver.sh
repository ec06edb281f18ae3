#!/bin/bash
# issue 17 part 5: sequential, resumable eval driver (rerun to resume). CK = predictor checkpoint.
cd "$(dirname "$0")/../../../../.."  # the repository root
export MUJOCO_GL=egl
CK=${CK:?}
V=.venv/bin/vlmpc
C="--suite ur5_table --tasks all --seeds 1 --vlm oracle --workers 1 --threads 1"
NI=${NI:-2}; NL=${NL:-1}; NA=${NA:-1}; NS=${NS:-1}
set -x
nice -n 10 $V eval $C --method vlmpc --goal image --predictor dmvfn --checkpoint $CK --instances $NI --out runs/ur5/t2-image
nice -n 10 $V eval $C --method vlmpc --goal language --predictor dmvfn --checkpoint $CK --instances $NL --out runs/ur5/t2-language
nice -n 10 $V eval $C --method vlmpc-rs,vlmpc-pd,vlmpc-vs,vp2-mppi --goal image --predictor dmvfn --checkpoint $CK --instances $NA --out runs/ur5/t3-image
nice -n 10 $V eval $C --method vlmpc --goal image --predictor simulator --instances $NS --out runs/ur5/sim-image
