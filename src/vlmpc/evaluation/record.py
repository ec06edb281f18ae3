"""Playing one built episode and recording it: the summary shared by `vlmpc run` and `vlmpc eval`.

``play(episode, out_dir=None)`` runs `vlmpc.control.run_episode` on an `Episode` from
`vlmpc.evaluation.compose` and returns the episode summary (a JSON-ready dict, format below).
With ``out_dir`` it also writes::

    OUT/episode.mp4         observations with the φ_C boxes and the executed action
    OUT/episode.json        the summary, each step with its PlanResult (no videos)
    OUT/steps/step_KK.png   per planned step: O_t, G, best and worst predicted videos (Fig. 6)

Summary (``SUMMARY_VERSION`` 2): the episode's identity (env, task, method, seed, instance, goal),
what produced it (VLM, predictor, checkpoint, preset, N, T), the outcome (success,
first_success_step = planned steps to success, steps, stop_reason), wall time and time to
success, VLM calls and seconds, and ``records``, one per env step. Each record keeps the executed
``action`` rounded to 5 decimals (what reports read) and, so that `vlmpc replay` can re-execute
the episode bitwise, ``action_exact`` (the float64 values as JSON numbers, which round-trip
exactly; ``action_dtype`` when the action was not float64) and ``state_sha256`` (`state_hash`
of the state after the step). ``world_request`` holds what rebuilds the episode's world
(the fields of its `vlmpc.worlds.WorldRequest`: task, instance, goals_dir, oracle, quality,
instruction, the env's image_size, predictor, ...). Version-1 summaries lack these three and are
otherwise the same. Worlds that score a reward (the board: in [0, 100], VLP's share of blocks in
distinct areas for ``all_to_areas``, else 0 or 100) add ``reward`` (of the final state) and
``max_reward`` (over the recorded states); language tasks add ``instruction``.

On a robot each record also keeps ``applied``, the action the robot actually sent (after the
safety layer's clipping, or the hold that replaced it), and ``interventions``, what the safety
layer did in that step (kind, detail, requested, applied; `vlmpc.robots.limits.Intervention`);
the summary adds ``interventions`` (all of them, in order) and, when the run ended on a safety
stop or a signal (stop_reason "safety_stop" / "interrupted"), ``stop_detail``, its one-line
reason.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vlmpc.control import EpisodeResult, StepObserver, StepRecord, run_episode
from vlmpc.evaluation.compose import Episode
from vlmpc.evaluation.video import write_video
from vlmpc.evaluation.viz import annotate_observation, localization_pairs, plan_figure, write_png
from vlmpc.types import PlanResult
from vlmpc.versions import environment_versions

__all__ = ["SUMMARY_VERSION", "exact_floats", "plan_to_dict", "play", "state_hash"]

SUMMARY_VERSION = 2


def state_hash(state: Any) -> str:
    """The first 16 hex digits of SHA-256 over ``state`` as contiguous float64 (NaN bits as they
    are): the per-step fingerprint of a record, compared by `vlmpc replay`."""
    arr = np.ascontiguousarray(np.asarray(state, dtype=np.float64).ravel())
    return hashlib.sha256(arr.tobytes()).hexdigest()[:16]


def exact_floats(values: Any) -> list[float]:
    """``values`` flattened to float64 Python floats: `json` writes them with full `repr`
    precision, so reading them back gives the same bits."""
    return [float(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def _floats(values: Any, digits: int = 5) -> Any:
    """A JSON-ready nested list of rounded floats (NaN and inf become None)."""
    arr = np.asarray(values, dtype=np.float64)
    rounded = np.round(arr, digits).astype(object)
    rounded[~np.isfinite(arr)] = None
    return rounded.tolist()


def plan_to_dict(plan: PlanResult, samples: bool = True) -> dict[str, Any]:
    """A PlanResult as JSON-ready data, without videos (``samples`` includes S_t and boxes)."""
    out: dict[str, Any] = {
        "action": _floats(plan.action),
        "chosen": plan.chosen,
        "mu_vlm": _floats(plan.mu_vlm),
        "mu_sub": _floats(plan.mu_sub),
        "mu": _floats(plan.mu),
        "w_pixel": plan.w_pixel,
        "pixel_cost": _floats(plan.pixel_cost),
        "knowledge_cost": _floats(plan.knowledge_cost),
        "total_cost": _floats(plan.total_cost),
        "valid": [bool(v) for v in plan.valid],
        "box_names": list(plan.box_names),
        "cost_terms": {k: _floats(v) for k, v in plan.cost_terms.items()},
        "timings": {k: round(v, 5) for k, v in plan.timings.items()},
        "notes": list(plan.notes),
        "fallbacks": list(plan.fallbacks),
        "done": plan.done,
    }
    if samples:
        out["samples"] = _floats(plan.samples, 4)
        out["tracked_boxes"] = (
            _floats(plan.tracked_boxes, 2) if plan.tracked_boxes is not None else None
        )
    return out


def _record_to_dict(
    rec: StepRecord, state: np.ndarray, vlm_calls: int, vlm_s: float, wall_s: float
) -> dict:
    dtype = np.asarray(rec.action).dtype
    return {
        "step": rec.step,
        "action": _floats(rec.action),
        "action_exact": exact_floats(rec.action),
        **({} if dtype == np.float64 else {"action_dtype": str(dtype)}),
        "state_sha256": state_hash(state),
        "success": rec.success,
        "chosen_cost": None if not np.isfinite(rec.chosen_cost) else round(rec.chosen_cost, 5),
        "w_pixel": None if not np.isfinite(rec.w_pixel) else rec.w_pixel,
        "timings": {k: round(v, 5) for k, v in rec.timings.items()},
        "notes": list(rec.notes),
        "fallbacks": list(rec.fallbacks),
        "vlm_calls": vlm_calls,
        "vlm_seconds": round(vlm_s, 5),
        "wall_s": round(wall_s, 4),
        **_robot_row(rec),
    }


def _robot_row(rec: StepRecord) -> dict[str, Any]:
    """What a robot adds to a record: the action sent and the step's interventions."""
    if rec.applied is None and not rec.interventions:
        return {}
    return {
        "applied": None if rec.applied is None else _floats(rec.applied),
        "interventions": rec.interventions,
    }


class _StepRecorder:
    """`run_episode`'s ``on_step``: one summary row per env step, and with ``out`` the video
    frames and per-step figures.

    Attributes:
        records: the summary rows.
        frames: annotated observations for the episode video (only with ``out``).
        rewards: the world's reward of each recorded state (worlds that score one).
        first_success_s: seconds from ``start`` to the first successful state, or None.
    """

    def __init__(
        self,
        episode: Episode,
        out: Path | None,
        *,
        figures: bool,
        plans: bool,
        scale: int,
        start: float,
    ) -> None:
        self.episode = episode
        self.out = out
        self.figures = figures
        self.plans = plans
        self.scale = scale
        self.start = start
        self.records: list[dict[str, Any]] = []
        self.frames: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.first_success_s: float | None = None
        self._last = (0, 0.0)  # the VLM's (calls, seconds) at the previous step

    def __call__(self, rec: StepRecord) -> None:
        episode, vlm = self.episode, self.episode.vlm
        now = time.perf_counter() - self.start
        after = rec.next_observation
        assert after is not None and rec.observation is not None  # run_episode sets both
        reward = after.privileged.get("reward")
        if reward is not None:
            self.rewards.append(float(reward))
        snap = vlm.snapshot() if vlm is not None else (0, 0.0)
        calls, seconds = snap[0] - self._last[0], snap[1] - self._last[1]
        row = _record_to_dict(rec, after.state, calls, seconds, now)
        self._last = snap
        if rec.success and self.first_success_s is None:
            self.first_success_s = now
        boxes = localization_pairs(rec.plan.localization if rec.plan is not None else None)
        if rec.plan is not None and self.plans:
            row["plan"] = plan_to_dict(rec.plan)
        self.records.append(row)
        if self.out is None:
            return
        shown = rec.observation  # the observation the action was taken from
        caption = f"step {rec.step}" + (" zero" if rec.step == 0 else "")
        space = episode.env.action_space
        self.frames.append(
            annotate_observation(shown.image, boxes, rec.action, space, self.scale, caption)
        )
        videos = episode.recorder.last_videos
        if self.figures and rec.plan is not None and videos is not None:
            figure = plan_figure(
                shown.image,
                episode.goal_image,
                rec.plan,
                videos,
                boxes,
                title=f"{episode.config.task} step {rec.step}",
            )
            write_png(self.out / "steps" / f"step_{rec.step:02d}.png", figure)


def _summary(
    episode: Episode, result: EpisodeResult, recorder: _StepRecorder, wall: float
) -> dict[str, Any]:
    """The episode summary (format in the module docstring)."""
    cfg, vlm = episode.config, episode.vlm
    summary: dict[str, Any] = {
        "format_version": SUMMARY_VERSION,
        "env": cfg.env,
        "task": cfg.task,
        "method": cfg.method,
        "seed": cfg.seed,
        "instance": cfg.instance,
        "goal": cfg.goal,
        **episode.description,
        "max_steps": cfg.max_steps,
        "success": result.success,
        "first_success_step": result.first_success_step,
        "steps": result.steps,
        "planned_steps": sum(1 for r in result.records if r.step > 0),
        "stop_reason": result.stop_reason,
        "wall_s": round(wall, 4),
        "time_to_success_s": (
            None if recorder.first_success_s is None else round(recorder.first_success_s, 4)
        ),
        "vlm_calls": vlm.calls if vlm is not None else 0,
        "vlm_seconds": round(vlm.seconds, 5) if vlm is not None else 0.0,
        "vlm_questions": (
            {
                k: {"calls": q.calls, "seconds": round(q.seconds, 5)}
                for k, q in vlm.questions.items()
            }
            if vlm is not None
            else {}
        ),
        "versions": environment_versions(),
        "world_request": _world_request(episode),
        "records": recorder.records,
    }
    interventions = [i for r in result.records for i in r.interventions]
    interventions += result.late_interventions
    if interventions or any(r.applied is not None for r in result.records):
        summary["interventions"] = interventions
    if result.stop_detail is not None:
        summary["stop_detail"] = result.stop_detail
    if episode.task.instruction is not None:
        summary["instruction"] = episode.task.instruction
    if recorder.rewards:
        summary["reward"] = round(recorder.rewards[-1], 4)
        summary["max_reward"] = round(max(recorder.rewards), 4)
    return summary


def _world_request(episode: Episode) -> dict[str, Any]:
    """What `vlmpc replay` rebuilds the world from: every field of the episode's
    `WorldRequest` but the checkpoint's frame size, with the built env's image size instead (so a
    size the world took from the checkpoint is kept without loading it)."""
    fields = dataclasses.asdict(episode.config.request())
    fields.pop("predictor_size", None)
    fields["image_size"] = int(episode.env.image_size)
    return json.loads(json.dumps(fields))  # JSON-ready (tuples become lists)


def _write_files(
    out: Path,
    episode: Episode,
    result: EpisodeResult,
    frames: list[np.ndarray],
    summary: dict[str, Any],
    fps: float,
    scale: int,
) -> None:
    """OUT/episode.mp4 (the recorded frames and the final observation) and OUT/episode.json."""
    final = result.final_observation
    frames.append(
        annotate_observation(
            final.image,
            [],
            None,
            episode.env.action_space,
            scale,
            "final" + (" SUCCESS" if result.success else ""),
        )
    )
    write_video(out / "episode.mp4", frames, fps=fps, scale=1)
    (out / "episode.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")


def play(
    episode: Episode,
    out_dir: Path | str | None = None,
    *,
    figures: bool = True,
    plans: bool = True,
    fps: float = 2.0,
    scale: int = 4,
    observers: Sequence[StepObserver] = (),
) -> dict[str, Any]:
    """Runs the episode; returns its summary and, with ``out_dir``, writes the files above.

    Args:
        episode: built by `vlmpc.evaluation.compose.build_episode`.
        out_dir: where to write video, JSON and figures; None writes nothing.
        figures: write the per-step PNGs (only with ``out_dir``).
        plans: keep each step's PlanResult (without videos) in the records.
        fps: frames per second of the episode video.
        scale: upscaling of the video frames.
        observers: see each step as it happens (`vlmpc.control.StepObserver`; the viewer).
    """
    cfg = episode.config
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        if figures:
            (out / "steps").mkdir(exist_ok=True)
            episode.recorder.keep = True  # the figures show predicted videos
    if episode.vlm is not None:
        episode.vlm.reset()
    start = time.perf_counter()
    recorder = _StepRecorder(episode, out, figures=figures, plans=plans, scale=scale, start=start)
    assert cfg.max_steps is not None  # EpisodeConfig resolves the world's default
    result = run_episode(
        episode.env,
        episode.planner,
        episode.task,
        episode.vlm,
        cfg.max_steps,
        rng=episode.rng(),
        state=episode.reset_state,
        on_step=recorder,
        keep_plans=plans or out is not None,  # the video draws each step's φ_C boxes
        observers=observers,
    )
    summary = _summary(episode, result, recorder, time.perf_counter() - start)
    if out is not None:
        _write_files(out, episode, result, recorder.frames, summary, fps, scale)
    return summary
