"""Which way does each cost term push the first action? (RoboDesk, the synthetic VLM)

Drives one episode by the VLM's direction alone (μ_VLM of eq. 2: a sign step and its gripper),
and at every step also plans with VLMPC on the same observation, to read the candidates' costs:
for each cost term (C_P, C_VLM, the total C, and the per-term breakdown), Spearman's ρ between
the term and
each candidate's first action along dx, dy, dz. ρ > 0 on an axis: the term penalises moving
that way. Prints one JSON line a step (the VLM's signs, the true effector and block positions
for the reader, the ρ per term and axis, the action VLMPC would have chosen).

Example::

    MUJOCO_GL=egl python scripts/cost_axis_bias.py --task flat_block_off_table --instance 0
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from typing import Any

import numpy as np
import torch

from vlmpc.control import run_episode
from vlmpc.evaluation.bench_ranking import rank_correlation
from vlmpc.evaluation.compose import build_episode
from vlmpc.evaluation.options import EpisodeConfig
from vlmpc.types import Observation, PlanResult, Task

AXES = ("dx", "dy", "dz")


class DirectionWithCosts:
    """Plans with VLMPC (to read its costs) and executes the VLM's direction alone."""

    def __init__(self, inner: Any, block: str):
        self.inner, self.block = inner, block
        self.queries_direction = inner.queries_direction

    def initial_mu_sub(self) -> np.ndarray:
        return self.inner.initial_mu_sub()

    def plan(
        self,
        obs: Observation,
        prev_image: np.ndarray,
        past_actions: np.ndarray,
        task: Task,
        mu_sub: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[PlanResult, np.ndarray]:
        r, nxt = self.inner.plan(obs, prev_image, past_actions, task, mu_sub, rng)
        print(json.dumps(self._row(obs, r)), flush=True)
        # the direction alone's action: μ_VLM (eq. 2), the gripper mapped by the action space
        action = self.inner.sampler.vlm_mean(r.direction) if r.direction is not None else r.action
        return dataclasses.replace(r, action=action), nxt

    def _row(self, obs: Observation, r: PlanResult) -> dict[str, Any]:
        first = r.samples[:, 0]
        pos = obs.privileged.positions
        row: dict[str, Any] = {
            "step": obs.step,
            "signs": r.direction.signs if r.direction is not None else None,
            "ee": np.round(pos["end_effector"], 3).tolist(),
            "block": np.round(pos[self.block], 3).tolist(),
            "w_D": r.w_pixel,
            "chosen": np.round(first[r.chosen, :3], 2).tolist(),
        }
        terms = {"C_P": r.pixel_cost, "C_VLM": r.knowledge_cost, "C": r.total_cost}
        terms.update(r.cost_terms)
        for name, values in terms.items():
            cost = np.asarray(values, dtype=np.float64)
            if cost.shape != (len(first),):
                continue
            ok = np.isfinite(cost)
            if ok.sum() >= 5:
                row[name] = {
                    a: round(rank_correlation(cost[ok], first[ok, i]), 2)
                    for i, a in enumerate(AXES)
                }
        return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="flat_block_off_table")
    ap.add_argument("--instance", type=int, default=0)
    ap.add_argument("--vlm", default="synthetic:perfect")
    ap.add_argument("--steps", type=int, default=12)
    args = ap.parse_args()
    torch.set_num_threads(1)
    config = EpisodeConfig(
        env="robodesk",
        task=args.task,
        instance=args.instance,
        seed=1,
        vlm=args.vlm,
        method="vlmpc",
        predictor="dmvfn",
    )
    ep = build_episode(config)
    planner = DirectionWithCosts(ep.planner, args.task.removesuffix("_off_table"))
    result = run_episode(
        ep.env, planner, ep.task, ep.vlm, args.steps, rng=ep.rng(), state=ep.reset_state
    )
    print(json.dumps({"success": result.success, "steps": result.steps}))
    ep.close()


if __name__ == "__main__":
    main()
