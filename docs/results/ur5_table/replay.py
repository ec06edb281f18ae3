"""Replays a ur5_table eval episode's recorded actions from its start and prints object and
tool positions every 10 steps (failure diagnosis for tables.md; the env is deterministic).

    cd docs/results/ur5_table/eval/t2-image/episodes/vlmpc
    MUJOCO_GL=egl python ../../../../replay.py turn_on_lamp/seed1-inst0.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from vlmpc.worlds import WorldRequest, get_world

ROOT = Path(__file__).resolve().parents[3]


def main(path: str) -> None:
    d = json.loads(Path(path).read_text(encoding="utf-8"))
    spec = get_world("ur5_table")
    goals = str(ROOT / d["goals_dir"])  # relative to the repository root
    build = spec.build(WorldRequest(d["task"], d["instance"], goals_dir=goals, oracle=False))
    env = build.env
    env.reset(state=build.start)

    def show(label: str) -> None:
        pos = {k: np.round(v, 3).tolist() for k, v in env.positions().items()}
        extra = f" wiped {env.wiped_fraction():.2f}" if d["task"] == "wipe_water" else ""
        print(f"{label}: {pos} held {env.held()} success {env.is_success()}{extra}")

    show("start")
    for i, rec in enumerate(d["records"]):
        env.step(np.array(rec["action_exact"]))
        if i % 10 == 9 or i == len(d["records"]) - 1:
            show(f"step {i + 1} (grip {rec['action'][3]:+.0f})")
    env.close()


if __name__ == "__main__":
    main(sys.argv[1])
