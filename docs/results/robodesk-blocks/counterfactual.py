"""Counterfactual one-step choice under cost variants, from `scripts/trace_blocks.py --full` traces.

At every traced step, re-picks n* = argmin C over the SAME samples with C rebuilt from the logged
sub-costs (Ĉ min-max normalised as in eq. 15, w_D as used), and reports, per phase (sub-goal a
place or the entity), how often the re-picked first action's translation signs agree with the
oracle's non-zero signs, and its distance to the oracle-only action. One step only: later states
are not re-simulated.

    python docs/results/robodesk-blocks/counterfactual.py \
        docs/results/robodesk-blocks/traces/baseline/*.jsonl
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable

import numpy as np

Costs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]


def norm(c: np.ndarray) -> np.ndarray:
    """Min-max normalisation over the finite entries (eq. 15's Ĉ)."""
    lo, hi = np.nanmin(c), np.nanmax(c)
    return (c - lo) / (hi - lo) if hi > lo else 0.0 * c


def _mix(p: np.ndarray, k: np.ndarray, w: float) -> np.ndarray:
    return w * norm(p) + (1 - w) * norm(k)


VARIANTS: dict[
    str, Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float], np.ndarray]
] = {
    "as run": lambda p, a, r, lo, w: _mix(p, a + r + lo, w),
    "no repulsion": lambda p, a, r, lo, w: _mix(p, a + lo, w),
    "no lost": lambda p, a, r, lo, w: _mix(p, a + r, w),
    "attraction only": lambda p, a, r, lo, w: _mix(p, a, w),
    "w_D = 0": lambda p, a, r, lo, w: norm(a + r + lo),
    "w_D = 0, att. only": lambda p, a, r, lo, w: norm(a),
    "w_D = 1": lambda p, a, r, lo, w: norm(p),
}


def _array(row: dict, key: str) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in row[f"all_{key}"]], dtype=np.float64)


def main(paths: list[str]) -> None:
    res: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for path in paths:
        with open(path) as f:
            rows = [json.loads(line) for line in f][1:]
        for row in rows:
            keys = ("pixel", "attraction", "repulsion", "lost")
            if any(f"all_{k}" not in row for k in keys):
                continue
            p, a, r, lo = (_array(row, k) for k in keys)
            if np.all(np.isnan(p)) or np.all(np.isnan(a)):
                continue
            first = np.array(row["first_actions"])[:, :3]
            oracle = np.array(row["oracle_action"][:3])
            phase = "place" if row.get("subgoal_object") == "subgoal_next" else "entity"
            nz = oracle != 0
            for name, fn in VARIANTS.items():
                i = int(np.nanargmin(fn(p, a, r, lo, row["w_pixel"])))
                agree = (
                    float(np.mean(np.sign(first[i][nz]) == np.sign(oracle[nz])))
                    if nz.any()
                    else np.nan
                )
                res.setdefault((phase, name), []).append(
                    (agree, float(np.linalg.norm(first[i] - oracle)))
                )
    for (phase, name), values in res.items():
        v = np.array(values)
        print(
            f"{phase:6s} {name:20s} n={len(v):3d} sign-agree={np.nanmean(v[:, 0]):.2f} "
            f"dist-to-oracle={v[:, 1].mean():.2f}"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
