"""Trace one RoboDesk episode step by step: what each stage of VLMPC does to the oracle's direction.

Per planned step it logs the oracle's signs and waypoint, μ_VLM, μ_sub, μ, the chosen action vs
the oracle-only action (clip(w_m·signs), the gripper from φ_s), the pixel and knowledge cost (and
their ranks) of the sample nearest the oracle-only action vs the chosen one, w_D, the tracked
end-effector box one step ahead vs the true box after the step, and the fingertip height.

``--oracle-only`` drives the env by the oracle's direction alone (N = 1, T = 1, σ = 0, w_VLM = 1,
w_sub = 0: the executed action is exactly eq. 2's μ_VLM), the row issue 19 calls "the oracle's
direction alone". ``--set sampling.sigma=0.25`` etc. override planner config fields (dotted
paths into `PlannerConfig`, values parsed as Python literals).

Example::

    MUJOCO_GL=egl python scripts/trace_blocks.py --task flat_block_off_table --instance 0 \
        --predictor dmvfn --out runs/trace/flat0.jsonl
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from vlmpc.config import PlannerConfig
from vlmpc.control import run_episode
from vlmpc.evaluation.compose import EpisodeConfig, build_episode
from vlmpc.planner import Planner, build_planner
from vlmpc.types import Box, Observation, PlanResult, Task


def override(config: Any, path: str, value: Any) -> Any:
    """``config`` with the dotted field ``path`` set to ``value`` (frozen dataclasses)."""
    head, _, rest = path.partition(".")
    if rest:
        return dataclasses.replace(config, **{head: override(getattr(config, head), rest, value)})
    return dataclasses.replace(config, **{head: value})


def oracle_only(config: PlannerConfig) -> PlannerConfig:
    """The config whose one sample is μ_VLM itself (eq. 3 with w_VLM = 1, w_sub = 0, σ = 0)."""
    s = dataclasses.replace(
        config.sampling, num_samples=1, horizon=1, sigma=(0.0,), w_vlm=1.0, w_sub=0.0
    )
    return dataclasses.replace(config, sampling=s, method="vlmpc")


def _box(b: Any) -> list[float] | None:
    if b is None:
        return None
    if isinstance(b, Box):
        return [round(float(v), 1) for v in (b.x1, b.y1, b.x2, b.y2)]
    return [float(v) for v in np.asarray(b).reshape(-1)[:4]]


def _rank(cost: np.ndarray, i: int) -> int | None:
    if not np.all(np.isnan(cost)) and np.isfinite(cost[i]):
        return int((cost[np.isfinite(cost)] < cost[i]).sum())
    return None


class TracingPlanner:
    """Wraps a planner; records the observation and the plan of every step."""

    def __init__(self, inner: Planner, full: bool = False) -> None:
        self.inner = inner
        self.full = full
        self.queries_direction = inner.queries_direction
        self.rows: list[dict[str, Any]] = []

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
        result, nxt = self.inner.plan(obs, prev_image, past_actions, task, mu_sub, rng)
        self.rows.append(self._row(obs, result))
        return result, nxt

    def _row(self, obs: Observation, r: PlanResult) -> dict[str, Any]:
        priv = obs.privileged
        pos = priv.get("positions", {})
        ee = np.asarray(pos.get("end_effector", np.full(3, np.nan)), dtype=np.float64)
        target = np.asarray(pos.get("subgoal_next", np.full(3, np.nan)), dtype=np.float64)
        # The oracle-only action of this step: eq. 2 with w_VLM = 1 (mu_vlm is w_m·signs already).
        oracle_action = np.clip(r.mu_vlm, -1.0, 1.0)
        first = r.samples[:, 0]
        near = int(np.argmin(((first[:, :3] - oracle_action[:3]) ** 2).sum(axis=1)))
        c = r.chosen
        row: dict[str, Any] = {
            "step": obs.step,
            "ee": ee.round(4).tolist(),
            "waypoint": target.round(4).tolist(),
            "subgoal_object": priv.get("subgoal_object"),
            "blocks": {
                k: np.round(np.asarray(pos[k], dtype=np.float64), 4).tolist()
                for k in ("flat_block", "upright_block")
                if k in pos
            },
            "mu_vlm": np.round(r.mu_vlm, 3).tolist(),
            "mu_sub": np.round(r.mu_sub, 3).tolist(),
            "mu": np.round(r.mu, 3).tolist(),
            "action": np.round(r.action, 3).tolist(),
            "oracle_action": np.round(oracle_action, 3).tolist(),
            "w_pixel": r.w_pixel,
            "near_oracle": near,
            "near_oracle_dist": float(np.linalg.norm(first[near, :3] - oracle_action[:3])),
        }
        for name, cost in (("pixel", r.pixel_cost), ("knowledge", r.knowledge_cost)):
            cost = np.asarray(cost, dtype=np.float64)
            row[f"{name}_chosen"] = None if np.isnan(cost[c]) else round(float(cost[c]), 4)
            row[f"{name}_near"] = None if np.isnan(cost[near]) else round(float(cost[near]), 4)
            row[f"{name}_rank_chosen"] = _rank(cost, c)
            row[f"{name}_rank_near"] = _rank(cost, near)
        for term in ("attraction", "repulsion", "lost"):
            v = r.cost_terms.get(term)
            if v is not None and not np.isnan(v[c]):
                row[f"{term}_chosen"] = round(float(v[c]), 4)
                row[f"{term}_near"] = round(float(v[near]), 4)
        if self.full:
            row["first_actions"] = np.round(first, 3).tolist()
            row["chosen"] = c
            arrays: list[tuple[str, np.ndarray | None]] = [
                ("pixel", r.pixel_cost),
                ("knowledge", r.knowledge_cost),
                *((k, r.cost_terms.get(k)) for k in ("attraction", "repulsion", "lost")),
            ]
            for name, values in arrays:
                if values is not None:
                    row[f"all_{name}"] = [
                        None if not np.isfinite(v) else round(float(v), 4)
                        for v in np.asarray(values, dtype=np.float64)
                    ]
        boxes = priv.get("boxes") or {}
        row["ee_box_true"] = _box(boxes.get("end_effector"))
        if r.tracked_boxes is not None:
            row["ee_box_tracked_next"] = np.round(r.tracked_boxes[c, 0, 0], 1).tolist()
        return row


class PlaceWeightVLM:
    """A VLM whose φ_D answers at most ``w_pixel`` while the world's sub-goal is a fixed place.

    Experiment harness only (the oracle publishes ``privileged["subgoal_fixed"]``): tests
    whether the pixel cost against the final goal image misleads the approach to a waypoint.
    """

    def __init__(self, inner: Any, w_pixel: float) -> None:
        self.inner, self.w_pixel = inner, w_pixel

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def choose_weight(self, obs: Observation, task: Task) -> Any:
        reply = self.inner.choose_weight(obs, task)
        if obs.privileged.get("subgoal_fixed") is True:
            return dataclasses.replace(reply, w_pixel=min(reply.w_pixel, self.w_pixel))
        return reply


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="flat_block_off_table")
    ap.add_argument("--instance", type=int, default=0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--predictor", default="dmvfn", choices=("dmvfn", "simulator"))
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--samples", type=int)
    ap.add_argument("--horizon", type=int)
    ap.add_argument("--oracle-only", action="store_true")
    ap.add_argument("--set", action="append", default=[], help="field.path=value")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--full", action="store_true", help="also log every sample's costs")
    ap.add_argument("--place-w-pixel", type=float, help="φ_D's cap while the sub-goal is a place")
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = EpisodeConfig(
        env="robodesk",
        task=args.task,
        predictor=args.predictor,
        preset=args.preset,
        instance=args.instance,
        seed=args.seed,
        num_samples=args.samples,
        horizon=args.horizon,
    )
    ep = build_episode(cfg)
    pconf: PlannerConfig = vars(ep.planner)["config"]
    for item in args.set:
        path, _, text = item.partition("=")
        pconf = override(pconf, path, ast.literal_eval(text))
    if args.oracle_only:
        pconf = oracle_only(pconf)
    vlm: Any = ep.vlm
    if args.place_w_pixel is not None:
        vlm = PlaceWeightVLM(vlm, args.place_w_pixel)
    inner = build_planner(pconf, vlm, ep.recorder, ep.env.action_space)
    tracer = TracingPlanner(inner, full=args.full)
    finals: list[dict[str, Any]] = []

    def on_step(rec: Any) -> None:
        if rec.step > 0 and tracer.rows:
            row = tracer.rows[-1]
            after = ep.env.observe().privileged
            row["ee_after"] = np.round(after["positions"]["end_effector"], 4).tolist()
            row["ee_box_true_after"] = _box((after.get("boxes") or {}).get("end_effector"))
            row["success"] = rec.success
            if not args.quiet:
                print(json.dumps({k: row[k] for k in _SHOW if k in row}))
        finals.append({"step": rec.step, "success": rec.success})

    result = run_episode(
        ep.env,
        tracer,
        ep.task,
        ep.vlm,
        cfg.max_steps or 15,
        rng=ep.rng(),
        state=ep.reset_state,
        on_step=on_step,
    )
    summary = {
        "task": args.task,
        "instance": args.instance,
        "predictor": args.predictor,
        "oracle_only": args.oracle_only,
        "set": args.set,
        "place_w_pixel": args.place_w_pixel,
        "success": result.success,
        "first_success_step": result.first_success_step,
        "steps": result.steps,
    }
    print(json.dumps(summary))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with args.out.open("w") as f:
            f.write(json.dumps({"summary": summary}) + "\n")
            for row in tracer.rows:
                f.write(json.dumps(row) + "\n")
    ep.close()


_SHOW = (
    "step",
    "ee",
    "waypoint",
    "subgoal_object",
    "mu",
    "action",
    "oracle_action",
    "w_pixel",
    "pixel_rank_near",
    "knowledge_rank_near",
    "near_oracle_dist",
    "ee_after",
)

if __name__ == "__main__":
    main()
