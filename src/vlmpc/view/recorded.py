"""A recorded episode (from `vlmpc run` or `vlmpc eval`) as a Rerun recording: `vlmpc view`.

The record keeps each executed action exactly, not the frames, so the episode is re-executed in
its rebuilt world (`vlmpc.evaluation.replay.replay_observations`, the same bitwise replay as
`vlmpc replay`) to get the camera frames; when the world cannot be rebuilt (a robot's run, a
missing goal folder) the frames of ``episode.mp4`` stand in, annotated as they were written.
The rest comes from the record: each step's plan (`vlmpc run` keeps it: the candidates' costs,
S_t, the tracked boxes, w_D, the timings; `vlmpc eval` keeps only the actions and timings), the
actions sent and applied, the interventions, and the per-step figure ``steps/step_KK.png``
(the best and the worst predicted videos, as ``plan/figure``) where `vlmpc run` wrote one.
Predicted frames themselves are not recorded, so ``plan/top{r}/frame`` stays empty.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vlmpc.control import StepRecord
from vlmpc.evaluation.replay import ReplayError, load_record, replay_observations
from vlmpc.types import Observation, PlanResult, Task
from vlmpc.view.logger import RerunStepLogger
from vlmpc.view.viewer import Viewer

__all__ = ["episode_files", "plan_from_dict", "record_from_dict", "view_episode"]


def episode_files(path: Path | str) -> list[Path]:
    """The episode records under ``path``: a file, a `vlmpc run --out` folder (its
    episode.json), or a `vlmpc eval` run folder (every episodes/<method>/<task>/*.json)."""
    where = Path(path)
    if where.is_dir() and not (where / "episode.json").exists():
        found = sorted(where.glob("episodes/*/*/*.json"))
        if not found:
            raise ValueError(
                f"RUN_OR_EPISODE {path}: neither an episode.json nor a `vlmpc eval` run folder "
                "with episodes/<method>/<task>/*.json"
            )
        return found
    return [where]


def _array(values: Any, empty: float = np.nan) -> np.ndarray:
    """A nested JSON list as float64, its Nones (NaN or inf when written) as ``empty``."""
    return np.array(_nested(values, empty), dtype=np.float64)


def _nested(values: Any, empty: float) -> Any:
    if values is None:
        return empty
    if isinstance(values, list):
        return [_nested(v, empty) for v in values]
    return values


def plan_from_dict(data: dict[str, Any]) -> PlanResult:
    """A `PlanResult` from its `vlmpc.evaluation.record.plan_to_dict` form (no videos, no
    VLM replies; a discarded candidate's C back to inf)."""
    total = _array(data["total_cost"], np.inf)
    samples = _array(data.get("samples") or [[data["action"]]])
    tracked = data.get("tracked_boxes")
    return PlanResult(
        action=_array(data["action"]),
        chosen=int(data["chosen"]),
        mu_vlm=_array(data["mu_vlm"]),
        mu_sub=_array(data["mu_sub"]),
        mu=_array(data["mu"]),
        samples=samples,
        pixel_cost=_array(data["pixel_cost"]),
        knowledge_cost=_array(data["knowledge_cost"]),
        total_cost=total,
        w_pixel=float(data["w_pixel"]),
        valid=np.array(data["valid"], dtype=bool),
        tracked_boxes=_array(tracked) if tracked is not None else None,
        box_names=tuple(data.get("box_names", ())),
        timings=dict(data.get("timings", {})),
        notes=list(data.get("notes", [])),
        done=bool(data.get("done", False)),
        cost_terms={k: _array(v) for k, v in data.get("cost_terms", {}).items()},
        fallbacks=list(data.get("fallbacks", [])),
    )


def record_from_dict(row: dict[str, Any]) -> StepRecord:
    """A `StepRecord` from one row of an episode summary's ``records``."""
    action = row.get("action_exact") or row["action"]
    applied = row.get("applied")
    cost = row.get("chosen_cost")
    weight = row.get("w_pixel")
    return StepRecord(
        step=int(row["step"]),
        action=_array(action),
        chosen_cost=float("nan") if cost is None else float(cost),
        success=bool(row.get("success", False)),
        timings=dict(row.get("timings", {})),
        notes=list(row.get("notes", [])),
        fallbacks=list(row.get("fallbacks", [])),
        w_pixel=float("nan") if weight is None else float(weight),
        applied=None if applied is None else _array(applied),
        interventions=list(row.get("interventions", [])),
    )


def _frames(where: Path, record: dict[str, Any], goals_dir: str | None) -> tuple[list[Any], Any]:
    """The observations (steps + 1) and the task: re-executed, else episode.mp4's frames."""
    try:
        return replay_observations(record, goals_dir, where=where)
    except ReplayError as err:
        video = where.parent / "episode.mp4"
        if not video.exists():
            raise ReplayError(f"{err} (and no episode.mp4 beside it to show instead)") from None
        import imageio.v2 as imageio

        frames = [np.ascontiguousarray(f[..., :3]) for f in imageio.mimread(video, memtest=False)]
        task = Task(str(record.get("task", "")), record.get("instruction") or "recorded episode")
        return [Observation(f) for f in frames], task


def view_episode(path: Path | str, viewer: Viewer, goals_dir: str | None = None) -> str:
    """Logs the episode record at ``path`` to a new recording of ``viewer``.

    Returns:
        the recording's name (``<method>/<task>/seed<S>-inst<J>``).
    """
    from vlmpc.worlds import get_world

    where, record = load_record(path)
    space = get_world(str(record["env"]), "the record's env").action_space
    observations, task = _frames(where, record, goals_dir)
    rows = record["records"]
    if len(observations) < len(rows) + 1:
        raise ReplayError(
            f"EPISODE {where}: {len(observations)} frames for {len(rows)} steps (need one more)"
        )
    name = (
        f"{record.get('method', 'run')}/{record.get('task', '')}/"
        f"seed{record.get('seed', 0)}-inst{record.get('instance', 0)}"
    )
    stream = viewer.open(name)
    logger = RerunStepLogger(stream, space, goal_image=task.goal_image, top_k=viewer.top_k)
    logger.on_reset(observations[0], task)
    for row in rows:
        step = int(row["step"])
        if "plan" in row:
            logger.on_plan(step, observations[step], plan_from_dict(row["plan"]))
        figure = where.parent / "steps" / f"step_{step:02d}.png"
        if figure.exists():
            import imageio.v2 as imageio

            stream.set_time("step", sequence=step)
            stream.log("plan/figure", logger.rr.Image(np.asarray(imageio.imread(figure))[..., :3]))
        logger.on_step(record_from_dict(row), observations[step + 1])
    return name
