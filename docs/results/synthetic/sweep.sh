#!/usr/bin/env bash
# The sweep of success against the synthetic VLM's error level: one command per row (a method),
# each cell a `vlmpc eval` run on the report set (instances 10 onward; 0-9 tune), resumable:
# a rerun skips finished episodes, and a larger INSTANCES grows every cell.
#
#   bash docs/results/synthetic/sweep.sh WORLD ROW [INSTANCES] [LEVELS]
#
#   WORLD      robodesk (the five solvable tasks) | ur5_table (its four tasks)
#   ROW        vlmpc      VLMPC with the world's shipped preset
#              guide      VLMPC with the trusted-guide settings (RoboDesk: blocks-guide.toml; the
#                         ur5 preset ships them, so on ur5_table this row is the vlmpc row)
#              direction  the VLM's direction alone (N = 1, sigma = 0, a full sign step)
#              pd | vs | rs  the ablations VLMPC-PD, -VS, -rs
#              mppi       VP2-MPPI (asks no VLM: one cell, level "none")
#   INSTANCES  report-set instances per task (default 10: instances 10-19)
#   LEVELS     comma-separated synthetic presets (default perfect,gpt4o,qwen25vl,qwen25vlx2:
#              no errors, the two calibrated presets, twice the worse one's rates)
#
# VLMPC and WORKERS (default 2) name the command and its worker processes.
# Cells land in runs/sweep/WORLD/ROW/LEVEL; docs/results/synthetic/plot.py reads them.
set -euo pipefail
world=${1:?WORLD: robodesk or ur5_table}
row=${2:?ROW: vlmpc, guide, direction, pd, vs, rs or mppi}
instances=${3:-10}
levels=${4:-perfect,gpt4o,qwen25vl,qwen25vlx2}
here=$(cd "$(dirname "$0")" && pwd)
vlmpc=${VLMPC:-vlmpc}
workers=${WORKERS:-2}

case $world in
robodesk)
  args=(--suite robodesk --preset cpu
    --tasks push_red,push_green,push_blue,flat_block_off_table,upright_block_off_table)
  # relative to the working directory, so that run.json names it as the user would
  guide=(--config "$(realpath --relative-to="$PWD" "$here/../robodesk-blocks/blocks-guide.toml")") ;;
ur5_table)
  args=(--suite ur5_table --tasks all)
  if [ "$row" = guide ]; then  # the ur5 preset ships the guide prior: its vlmpc row is this one
    echo "ur5_table's preset already trusts the guide (lambda = 1): its guide row is the vlmpc row" >&2
    exit 2
  fi ;;
*) echo "WORLD must be robodesk or ur5_table, got '$world'" >&2; exit 2 ;;
esac

case $row in
vlmpc) method=(--method vlmpc) ;;
guide) method=(--method vlmpc "${guide[@]}") ;;
direction) method=(--method vlm-direction) ;;
pd | vs | rs) method=(--method "vlmpc-$row") ;;
mppi) method=(--method vp2-mppi); levels=none ;;
*) echo "ROW must be vlmpc, guide, direction, pd, vs, rs or mppi, got '$row'" >&2; exit 2 ;;
esac

IFS=, read -ra cells <<<"$levels"
for level in "${cells[@]}"; do
  vlm=(--vlm "synthetic:$level")
  [ "$level" = none ] && vlm=(--vlm synthetic:gpt4o)  # not asked by MPPI; recorded only
  out="runs/sweep/$world/$row/$level"
  echo "== $world $row $level -> $out"
  "$vlmpc" eval "${args[@]}" --instances "$instances" --first-instance 10 --seeds 1 \
    "${method[@]}" "${vlm[@]}" --predictor dmvfn --workers "$workers" --threads 1 --out "$out"
done
