#!/usr/bin/env bash
# The cost of `--view FILE.rrd` at the cpu preset: RoboDesk push_red, DMVFN-Act, 10 env steps,
# run PAIRS times without and with the viewer, alternating (so load on the machine falls on
# both alike). Prints per-step seconds of each run (the loop's wall time between records, the
# zero step left out) and the overhead of the mean.
#
#   bash docs/results/view/overhead.sh [PAIRS] [OUT_DIR]
set -euo pipefail
PAIRS=${1:-3}
OUT=${2:-$(mktemp -d)}
PY=${PYTHON:-python}
for i in $(seq 1 "$PAIRS"); do
  for mode in plain view; do
    extra=()
    [[ $mode == view ]] && extra=(--view "$OUT/$mode-$i.rrd")
    $PY -m vlmpc run --task push_red --predictor dmvfn --preset cpu --max-steps 10 \
      --out "$OUT/$mode-$i" "${extra[@]}" > /dev/null
  done
done
$PY - "$OUT" "$PAIRS" <<'PYEOF'
import json, sys
from pathlib import Path
out, pairs = Path(sys.argv[1]), int(sys.argv[2])
means = {}
for mode in ("plain", "view"):
    per_run = []
    for i in range(1, pairs + 1):
        rows = json.loads((out / f"{mode}-{i}" / "episode.json").read_text())["records"]
        walls = [r["wall_s"] for r in rows]
        steps = [b - a for a, b in zip(walls, walls[1:])]  # planned steps: plan + env + logging
        per_run.append(sum(steps) / len(steps))
    means[mode] = sum(per_run) / len(per_run)
    print(f"{mode:5s} s/step per run: " + ", ".join(f"{s:.3f}" for s in per_run)
          + f"; mean {means[mode]:.3f}")
print(f"overhead of --view FILE.rrd: {100 * (means['view'] / means['plain'] - 1):+.1f} %")
PYEOF
