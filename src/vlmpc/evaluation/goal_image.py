"""The goal image an episode plans with: re-rendered in the episode's look where the world can,
and the record's note when its size is not the predicted frames' (`vlmpc.evaluation.compose`).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from vlmpc.evaluation.options import EpisodeConfig
from vlmpc.types import Task
from vlmpc.worlds import World, WorldBuild
from vlmpc.worlds.env import Env

_log = logging.getLogger("vlmpc.episode")

__all__ = ["goal_in_look", "goal_resize"]


def goal_in_look(
    config: EpisodeConfig, spec: World, built: WorldBuild
) -> tuple[Task, dict[str, Any]]:
    """The task with its goal image in the episode's look, and what the record says of it.

    The goal image is re-rendered from the instance's goal state in the live env when the
    episode's look differs from the goal image's, ``--goal-look run`` and the world can
    (`World.render_state`, `WorldBuild.goal_state`); otherwise a look that differs is
    warned about (one line, logged and recorded as ``appearance_warning``).
    """
    from vlmpc.appearance import DEFAULT_LOOK

    look = config.look()
    goal_look = built.goal_look if built.goal_look is not None else DEFAULT_LOOK
    task = built.task
    record: dict[str, Any] = {
        "appearance": look.as_dict(),
        "goal_appearance": goal_look.as_dict(),
        "goal_rerendered": False,
    }
    if config.appearance_suite is not None:
        record["appearance_suite"] = config.appearance_suite
    if task.goal_image is None or look.same_as(goal_look):
        return task, record
    can = spec.supports("render_state") and built.goal_state is not None
    if config.goal_look == "run" and can:
        assert built.goal_state is not None
        # an own, writable copy
        image = np.array(spec.render_state(env=built.env, state=built.goal_state))
        record["goal_rerendered"] = True
        return Task(task.name, task.instruction, image), record
    if config.goal != "image":
        return task, record  # the goal image only illustrates the figures: nothing to warn
    why = (
        "--goal-look file"
        if config.goal_look == "file"
        else f"the {spec.name} world cannot re-render it"
    )
    warning = (
        f"{config.task} instance {config.instance}: the goal image is in look "
        f"'{goal_look.label}', the episode in '{look.label}' ({why})"
    )
    _log.warning("%s", warning)
    record["appearance_warning"] = warning
    return task, record


def goal_resize(
    goal_image: np.ndarray | None, predictor: Any, env: Env, config: EpisodeConfig
) -> dict[str, Any]:
    """``goal_resized_from`` / ``goal_resized_to`` when the goal image is not the size of the
    predicted frames the pixel cost compares it with (`vlmpc.cost.goal_tensor` resizes it);
    logs one line. Empty when the sizes agree or there is no goal image."""
    if goal_image is None:
        return {}
    side = int(getattr(predictor, "image_size", 0) or getattr(env, "image_size", 0) or 0)
    h, w = (int(x) for x in np.shape(goal_image)[:2])
    if side <= 0 or (h, w) == (side, side):
        return {}
    _log.warning(
        "%s instance %s: the goal image is %dx%d, resized to the predicted frames' "
        "%dx%d for the pixel cost",
        config.task,
        config.instance,
        h,
        w,
        side,
        side,
    )
    return {"goal_resized_from": [h, w], "goal_resized_to": [side, side]}
