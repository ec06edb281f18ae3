"""What an episode's record says of how it was built (`vlmpc.evaluation.compose.build_episode`):
the VLM and the predictor, in words a report can print, and the instance's identity.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vlmpc.config import PlannerConfig
from vlmpc.evaluation.options import EpisodeConfig
from vlmpc.types import Task
from vlmpc.worlds import World

__all__ = ["describe_episode", "describe_vlm", "instance_identity"]


def describe_vlm(spec: str) -> str:
    """A human label: privileged oracle, or the named model."""
    if spec.strip() == "oracle":
        return "privileged oracle (simulator segmentation + task knowledge; not a VLM result)"
    if spec.strip().lower().startswith("synthetic:"):
        from vlmpc.vlm.synthetic import describe_synthetic

        return describe_synthetic(spec)
    if spec.startswith("replay:"):
        return f"recorded VLM replies ({spec})"
    return f"model {spec}"


def instance_identity(start: np.ndarray, task: Task) -> str:
    """A short SHA-256 of what defines a task instance: its start state, goal image and
    instruction (so two runs on differently generated instances are never paired)."""
    import hashlib

    h = hashlib.sha256(np.ascontiguousarray(start, dtype=np.float64).tobytes())
    if task.goal_image is not None:
        h.update(np.ascontiguousarray(task.goal_image).tobytes())
    h.update((task.instruction or "").encode())
    return h.hexdigest()[:16]


def describe_episode(
    config: EpisodeConfig, spec: World, pconf: PlannerConfig, own_predictor: bool
) -> dict[str, Any]:
    checkpoint = config.checkpoint or ("default" if config.predictor == "dmvfn" else None)
    predictor = config.predictor
    if own_predictor:
        kind, checkpoint, predictor = str(spec.privileged_predictor), None, spec.name
    elif config.predictor == "simulator":
        kind = "simulator (perfect predictor, privileged)"
    else:
        kind = "DMVFN-Act" + (" (UNTRAINED weights)" if config.checkpoint == "untrained" else "")
    description: dict[str, Any] = {
        "vlm": config.vlm,
        "vlm_kind": describe_vlm(str(config.vlm))
        if config.method != "vp2-mppi"
        else "none (vp2-mppi asks no VLM)",
        "predictor": predictor,
        "predictor_kind": kind,
        "checkpoint": checkpoint,
        "preset": config.preset,
        "num_samples": pconf.sampling.num_samples,
        "horizon": pconf.sampling.horizon,
    }
    if config.planner:
        description["planner_overrides"] = dict(config.planner)
    if kind.startswith("DMVFN-Act") and config.checkpoint != "untrained":
        from vlmpc.prediction.checkpoint import checkpoint_identity

        where = spec.checkpoint if checkpoint == "default" else checkpoint
        if where is not None:
            description["checkpoint_id"] = checkpoint_identity(where)
    return description
