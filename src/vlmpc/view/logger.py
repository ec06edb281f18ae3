"""`RerunStepLogger`: the `vlmpc.control.StepObserver` that logs each step to a Rerun recording.

Entity paths (timeline ``step`` everywhere; ``horizon`` = predicted frame 1..T as well where
marked *)::

    task                     the instruction and the task's name (static text)
    goal                     the goal image G (static)
    camera                   O_t, one frame per observation (step k: the frame step k acts from)
    camera/boxes             φ_C's boxes on O_t (end effector, sub-goal, interference)
    plan/summary             φ_s's signs, target and done; φ_C's boxes; φ_D's w_D; the top-k
                             candidates' C, C_P, C_VLM; fallbacks and notes (markdown)
    plan/top{r}/frame *      the predicted frame of the candidate of rank r (0 = the chosen one)
    plan/top{r}/boxes *      the tracked boxes in that frame
    plan/chosen/{axis} *     the chosen sequence S_t[n*, :, axis]
    cost/candidates          C of every candidate (bar chart, non-finite as NaN)
    cost/{total,pixel,knowledge}   the chosen candidate's C, C_P, C_VLM
    vlm/weight               w_D;  vlm/mu_vlm/{axis}: μ_VLM
    action/planned/{axis}    the action to send, logged BEFORE it is sent
    action/sent/{axis}       the action the loop executed;  action/applied/{axis}: what a robot sent
    robot/interventions      the safety layer's interventions (warnings)
    latency/{stage}          seconds per planning stage and "env"
    log                      notes, fallbacks, the success of each step

Only the ``top_k`` cheapest valid candidates' frames are logged (images are what costs time);
the costs of all N are one bar chart per step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from vlmpc.control import StepRecord
from vlmpc.evaluation.viz import BLUE, GREEN, RED, localization_pairs
from vlmpc.types import ActionSpace, Observation, PlanResult, Task

__all__ = ["RerunStepLogger", "step_summary", "top_candidates"]


def top_candidates(plan: PlanResult, k: int) -> list[int]:
    """Indices of the ``k`` valid candidates of lowest C, cheapest first (the chosen one first)."""
    cost = np.where(plan.valid & np.isfinite(plan.total_cost), plan.total_cost, np.inf)
    order = [int(n) for n in np.argsort(cost, kind="stable") if np.isfinite(cost[n])]
    if plan.chosen in order:
        order.remove(plan.chosen)
    return [plan.chosen, *order][:k]


def _colours(count: int) -> list[tuple[int, int, int]]:
    """The box colours of `vlmpc.evaluation.viz`: end effector red, sub-goal green, then blue."""
    return [RED if i == 0 else GREEN if i == 1 else BLUE for i in range(count)]


def _finite(values: np.ndarray) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    return np.where(np.isfinite(arr), arr, np.nan)


def _fmt(value: float) -> str:
    return f"{value:.3f}" if np.isfinite(value) else "-"


class RerunStepLogger:
    """Logs an episode's steps to ``stream`` (see the module docstring for what goes where).

    Args:
        stream: a `rerun.RecordingStream` (`vlmpc.view.viewer.Viewer.open`).
        action_space: the world's named axes.
        videos: returns the last rollout's V_t (N, T, 3, H, W) float in [0, 1], or None (then no
            predicted frames are logged: a recorded episode keeps none).
        goal_image: G, uint8 (H, W, 3), shown also for language tasks; None = the task's.
        top_k: candidates whose predicted frames are logged; >= 1.
    """

    def __init__(
        self,
        stream: Any,
        action_space: ActionSpace,
        *,
        videos: Callable[[], torch.Tensor | None] = lambda: None,
        goal_image: np.ndarray | None = None,
        top_k: int = 3,
    ) -> None:
        if top_k < 1:
            raise ValueError(f"top_k must be >= 1, got {top_k}")
        import rerun as rr

        self.rr = rr
        self.stream = stream
        self.space = action_space
        self.videos = videos
        self.goal_image = goal_image
        self.top_k = top_k

    def _at(self, step: int) -> None:
        self.stream.reset_time()
        self.stream.set_time("step", sequence=step)

    def _scalars(self, prefix: str, names: tuple[str, ...], values: np.ndarray) -> None:
        for name, value in zip(names, np.asarray(values, dtype=np.float64), strict=True):
            self.stream.log(f"{prefix}/{name}", self.rr.Scalars([float(value)]))

    def on_reset(self, obs: Observation, task: Task) -> None:
        rr, stream = self.rr, self.stream
        goal = self.goal_image if self.goal_image is not None else task.goal_image
        if goal is not None:
            stream.log("goal", rr.Image(goal), static=True)
        text = f"**{task.name}**" + (f": {task.instruction}" if task.instruction else "")
        stream.log("task", rr.TextDocument(text, media_type="text/markdown"), static=True)
        self._at(0)
        stream.log("camera", rr.Image(obs.image))

    def on_plan(self, step: int, obs: Observation, plan: PlanResult) -> None:
        rr, stream = self.rr, self.stream
        self._at(step)
        pairs = localization_pairs(plan.localization)
        if pairs:
            stream.log(
                "camera/boxes",
                rr.Boxes2D(
                    array=np.stack([b.as_array() for _, b in pairs]),
                    array_format=rr.Box2DFormat.XYXY,
                    labels=[name for name, _ in pairs],
                    colors=_colours(len(pairs)),
                ),
            )
        else:
            stream.log("camera/boxes", rr.Clear(recursive=False))
        top = top_candidates(plan, self.top_k)
        stream.log(
            "plan/summary",
            rr.TextDocument(step_summary(plan, top, pairs), media_type="text/markdown"),
        )
        stream.log("cost/candidates", rr.BarChart(_finite(plan.total_cost)))
        n = plan.chosen
        for name, values in (
            ("total", plan.total_cost),
            ("pixel", plan.pixel_cost),
            ("knowledge", plan.knowledge_cost),
        ):
            stream.log(f"cost/{name}", rr.Scalars([float(_finite(values)[n])]))
        stream.log("vlm/weight", rr.Scalars([float(plan.w_pixel)]))
        self._scalars("vlm/mu_vlm", self.space.names, plan.mu_vlm)
        self._scalars("action/planned", self.space.names, plan.action)
        for stage, seconds in plan.timings.items():
            stream.log(f"latency/{stage}", rr.Scalars([float(seconds)]))
        for note in plan.notes:
            stream.log("log", rr.TextLog(note, level="WARN"))
        self._horizon(step, plan, top)

    def _horizon(self, step: int, plan: PlanResult, top: list[int]) -> None:
        """The top-k candidates' predicted frames and tracked boxes, and the chosen sequence."""
        rr, stream = self.rr, self.stream
        videos = self.videos()
        frames = None
        if videos is not None and videos.shape[0] == plan.samples.shape[0]:
            chosen = videos[top].detach().float().clamp(0, 1).mul(255).round().to(torch.uint8)
            frames = chosen.permute(0, 1, 3, 4, 2).cpu().numpy()  # (k, T, H, W, 3)
        tracked = plan.tracked_boxes  # (N, T, K, 4) or None
        names = list(plan.box_names) or None
        horizon = plan.samples.shape[1]
        for t in range(horizon):
            stream.set_time("horizon", sequence=t + 1)
            self._scalars("plan/chosen", self.space.names, plan.samples[plan.chosen, t])
            for rank, index in enumerate(top):
                if frames is not None:
                    stream.log(f"plan/top{rank}/frame", rr.Image(frames[rank, t]))
                if tracked is not None:
                    boxes = tracked[index, t]  # (K, 4)
                    stream.log(
                        f"plan/top{rank}/boxes",
                        rr.Boxes2D(
                            array=boxes,
                            array_format=rr.Box2DFormat.XYXY,
                            labels=names,
                            colors=_colours(len(boxes)),
                        ),
                    )
        self._at(step)

    def on_step(self, record: StepRecord, obs: Observation) -> None:
        rr, stream = self.rr, self.stream
        self._at(record.step)
        self._scalars("action/sent", self.space.names, record.action)
        if record.applied is not None:
            self._scalars("action/applied", self.space.names, record.applied)
        for item in record.interventions:
            kind, detail = item.get("kind", "intervention"), item.get("detail", "")
            stream.log("robot/interventions", rr.TextLog(f"{kind}: {detail}", level="WARN"))
        if "env" in record.timings:
            stream.log("latency/env", rr.Scalars([float(record.timings["env"])]))
        for fallback in record.fallbacks:
            stream.log("log", rr.TextLog(f"VLM fallback {fallback}", level="WARN"))
        if record.success:
            stream.log("log", rr.TextLog(f"step {record.step}: success", level="INFO"))
        self._at(record.step + 1)
        stream.log("camera", rr.Image(obs.image))


def step_summary(plan: PlanResult, top: list[int], pairs: list[tuple[str, Any]]) -> str:
    """The step's VLM replies and the top-k candidates' costs as markdown (one paragraph each)."""
    parts: list[str] = []
    d = plan.direction
    if d is not None:
        signs = ", ".join(f"{axis} {s:+d}" for axis, s in d.signs.items())
        grip = f"; gripper {d.gripper}" if d.gripper is not None else ""
        parts.append(
            f"**φ_s** {signs}{grip}; target {d.target or '-'}; done {d.done}"
            + _fallback(d.fallback)
            + _said(d.text)
        )
    if plan.localization is not None:
        boxes = "; ".join(
            f"{name} [{', '.join(f'{v:.0f}' for v in box.as_array())}]" for name, box in pairs
        )
        loc = plan.localization
        parts.append(f"**φ_C** {boxes or 'no boxes'}" + _fallback(loc.fallback) + _said(loc.text))
    said = _said(plan.weight.text) if plan.weight is not None else ""
    parts.append(f"**φ_D** w_D = {plan.w_pixel:g}" + said)
    rows = ["| rank | n | C | C_P | C_VLM |", "|---|---|---|---|---|"]
    for rank, n in enumerate(top):
        rows.append(
            f"| {rank}{' (chosen)' if n == plan.chosen else ''} | {n} | "
            f"{_fmt(plan.total_cost[n])} | {_fmt(plan.pixel_cost[n])} | "
            f"{_fmt(plan.knowledge_cost[n])} |"
        )
    parts.append("\n".join(rows))
    valid = int(np.count_nonzero(plan.valid))
    parts.append(f"{valid} of {plan.samples.shape[0]} candidates valid")
    if plan.notes:
        parts.append("\n".join(f"- {note}" for note in plan.notes))
    return "\n\n".join(parts)


def _said(text: str) -> str:
    """The model's raw reply as a quoted block (network VLMs; offline ones say nothing)."""
    if not text.strip():
        return ""
    return "\n\n" + "\n".join(f"> {line}" for line in text.strip().splitlines())


def _fallback(reason: str | None) -> str:
    return f" (fallback: {reason})" if reason else ""
