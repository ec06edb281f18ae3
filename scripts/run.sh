#!/usr/bin/env bash
# The main job on a fresh machine: set up .venv the first time (scripts/ensure_env.sh), then run
# one VLMPC episode of push_red with the default synthetic VLM (synthetic:gpt4o) and the shipped DMVFN-Act
# checkpoint, recorded under runs/push_red/ (episode.mp4, episode.json, a figure per step).
#
#   bash scripts/run.sh                          # the README's main job
#   bash scripts/run.sh --vlm oracle             # the privileged upper bound
#   bash scripts/run.sh --vlm openai:gpt-4o      # extra flags go to `vlmpc run` (later ones win)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure_env.sh
exec .venv/bin/vlmpc run --task push_red --predictor dmvfn --out runs/push_red "$@"
