"""`SyntheticVLM`: an offline VLM that sees only the camera image and reads only the instruction.

It answers the three questions the way a VLM could from one image and the words, and then errs
the way VLMs err (`vlmpc.vlm.synthetic_errors`):

- what it sees: the segmentation boxes of the observation camera that a simulated world attaches
  (``Observation.privileged.boxes``, a perfect detector's output), restricted to the entities of
  the world's sight table (`vlmpc.vlm.synthetic_sight`) — never a solver's waypoint, place or
  stage flag, never positions — then, once per observation, the φ_C error model: missed
  detections, confusion with a look-alike, centre jitter and scale error;
- φ_C: the perceived boxes of the end effector, the current sub-goal entity and the task's
  interference entities;
- φ_s: the image-plane vector from the effector's box to the stage's aim, mapped to the action
  axes through the world's camera (least squares on the per-axis image directions), a sign per
  axis outside a dead zone; the height axis from the stage's words ("press", "lift"); then the
  per-axis errors (wrong sign, "stay" when it should move, move when it should stay; larger
  along the camera's view axis) and the gripper error;
- sub-goals: the stages read from the instruction, advanced when the perceived boxes show it for
  ``advance_frames`` observations in a row (the VLM's own memory within an episode, as a VLM
  conversation keeps one; reset when the task changes or the observation step goes back);
- φ_C on the goal image (``Observation.step == GOAL_STEP``, the task's ``goal_view``): the same
  perception of the goal state's boxes, with draws of its own, outside the episode's memory;
- φ_D: from the instruction and the goal kind only (the paper's prompt: 0 without a goal image,
  1 for a one-stage instruction, else 0.5), with an error rate.

Every reply has ``privileged=False``; `describe` gives the spec ("synthetic:<preset>") and every
rate, for records and reports. Randomness: one ``numpy.random.Generator`` per episode, seeded from
``seed``, the task's name and instruction and the first image's bytes, so an episode's answers are
a pure function of what the VLM was shown.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qsl

import numpy as np

from vlmpc.types import GOAL_STEP, ActionSpace, Box, Observation, Task
from vlmpc.vlm.base import CostWeight, DirectionProposal, Localization, VLMStats
from vlmpc.vlm.synthetic_errors import ErrorRates, preset, with_rates
from vlmpc.vlm.synthetic_sight import Stage, TaskSight, WorldSight, load_sight

__all__ = ["SyntheticVLM", "describe_synthetic"]

INSIDE_FRACTION = 0.5  # "the object is in the gripper": this share of its box inside the hand's
# "the hand touches it": over the object and its box moved less than this (reference pixels)
# since the last observation; one image cannot tell height, the hand stopping by the table can
STILL_PX = 0.75
# a stage that presses down once over its aim counts as over within this many dead zones: the
# descent itself moves the hand down the image, which the view axis would otherwise chase
PRESS_ZONE = 2.0
GOAL_DRAWS = 7  # a seed word for the goal image's own error draws


@dataclass
class _Episode:
    """The VLM's memory of one episode."""

    key: tuple[str, str]
    sight: TaskSight
    rng: np.random.Generator
    stage: int = 0
    hits: int = 0
    stage_steps: int = 0
    step: int | None = None
    done: bool = False
    gripped: bool = False
    seen: dict[str, Box] = field(default_factory=dict)
    remembered: dict[str, Box] = field(default_factory=dict)
    moved_px: float = float("inf")  # the effector's image motion since the last observation
    rest: Box | None = None  # the stage entity's box when the stage began (where it lay)


def _overlap(inner: Box, outer: Box) -> float:
    """Share of ``inner``'s area that lies inside ``outer``."""
    w = min(inner.x2, outer.x2) - max(inner.x1, outer.x1)
    h = min(inner.y2, outer.y2) - max(inner.y1, outer.y1)
    area = max(inner.width, 1e-9) * max(inner.height, 1e-9)
    return max(w, 0.0) * max(h, 0.0) / area


class SyntheticVLM:
    """A `VLM` that answers from pixels and words only, with a published error model.

    Args:
        world: the simulated world's name (its sight table is ``vlmpc.worlds.<world>.sight``).
        rates: an `ErrorRates` or a preset name ("perfect", "gpt4o", "qwen25vl", "gpt4ox2").
        seed: mixed into every episode's generator.
        sight: the world's `WorldSight` (None loads it by the world's name).
        advance_frames: observations in a row the image must show a stage done (k >= 1).
        dead_zone: overrides the world's `WorldSight.dead_zone` (a fraction of the sub-goal
            box's mean side, >= 0); None keeps it.
        name: the preset's name for labels (default: ``rates`` when it is a name, else
            "custom").
    """

    def __init__(
        self,
        world: str,
        rates: ErrorRates | str = "perfect",
        seed: int = 0,
        sight: WorldSight | None = None,
        advance_frames: int = 2,
        dead_zone: float | None = None,
        name: str | None = None,
    ) -> None:
        if advance_frames < 1:
            raise ValueError(f"SyntheticVLM.advance_frames must be >= 1, got {advance_frames}")
        if dead_zone is not None and not dead_zone >= 0:
            raise ValueError(f"SyntheticVLM.dead_zone must be >= 0 or None, got {dead_zone}")
        self.rates = preset(rates) if isinstance(rates, str) else rates
        self.preset = name or (rates.strip().lower() if isinstance(rates, str) else "custom")
        self.sight = sight if sight is not None else load_sight(world)
        if self.sight.world != world:
            raise ValueError(f"the sight table is for world {self.sight.world!r}, not {world!r}")
        self.world = world
        self.seed = int(seed)
        self.advance_frames = advance_frames
        self.dead_zone = float(self.sight.dead_zone if dead_zone is None else dead_zone)
        self.stats = VLMStats()
        self._episode: _Episode | None = None

    @property
    def spec(self) -> str:
        return f"synthetic:{self.preset}"

    def describe(self) -> dict[str, Any]:
        """What records and reports must state about this VLM."""
        return {
            "vlm": self.spec,
            "privileged": False,
            "sees": "segmentation boxes of the observation camera + the instruction",
            "rates": self.rates.as_dict(),
            "seed": self.seed,
            "advance_frames": self.advance_frames,
            "dead_zone": self.dead_zone,
        }

    def reset(self) -> None:
        """Forgets the episode (the next observation starts a new one)."""
        self._episode = None

    # ---- seeing -----------------------------------------------------------------------------

    def _visible(self, obs: Observation) -> dict[str, Box]:
        """The true boxes the camera shows of the sight table's entities."""
        boxes = obs.privileged.boxes
        out = {n: boxes[n] for n in self.sight.entities if isinstance(boxes.get(n), Box)}
        return self.sight.hide(out) if self.sight.hide is not None else out

    def _perceive(self, obs: Observation, rng: np.random.Generator) -> dict[str, Box]:
        """One observation's boxes after the φ_C error model (fixed draws per entity)."""
        true = self._visible(obs)
        h, w = obs.image.shape[:2]
        out: dict[str, Box] = {}
        for name in self.sight.entities:
            group = {o for g in self.sight.similar if name in g for o in g}
            alike = [(o, true[o]) for o in self.sight.entities if o in group - {name} and o in true]
            box = self.rates.perceive(name, true.get(name), alike, w, h, rng)
            if box is not None:
                out[name] = box
        return out

    def _remember(self, ep: _Episode, seen: dict[str, Box], side: int) -> dict[str, Box]:
        """``seen`` plus the last box of each entity now hidden under the effector.

        A VLM that watched the hand move onto the button still knows the button is there: an
        entity last seen where the effector's box now lies, and now unseen or seen at less than
        half its former area, keeps its former box. Anything else that is not seen (a miss, an
        object gone from view) stays unseen.
        """
        ee = seen.get(self.sight.effector)
        before = ep.remembered.get(self.sight.effector)
        if ee is not None and before is not None:
            step = np.subtract(ee.center, before.center) * (self.sight.reference_size / side)
            ep.moved_px = float(np.linalg.norm(step))
        else:
            ep.moved_px = float("inf")
        out = dict(seen)
        for name, box in ep.remembered.items():
            now = out.get(name)
            hidden = now is None or now.width * now.height < 0.5 * box.width * box.height
            if hidden and ee is not None and _overlap(box, ee) > 0:
                out[name] = box
        ep.remembered = dict(out)
        return out

    def _new_episode(self, obs: Observation, task: Task) -> _Episode:
        key = (task.name, task.instruction or "")
        words = zlib.crc32(f"{key[0]}\n{key[1]}".encode())
        pixels = zlib.crc32(np.ascontiguousarray(obs.image).tobytes())
        rng = np.random.default_rng([self.seed, words, pixels])
        return _Episode(key, self.sight.read(task.name, task.instruction), rng)

    def _frame(self, obs: Observation, task: Task) -> _Episode:
        """The episode's memory, updated once per new observation."""
        ep = self._episode
        key = (task.name, task.instruction or "")
        if ep is None or ep.key != key or (ep.step is not None and obs.step < ep.step):
            ep = self._episode = self._new_episode(obs, task)
        if ep.step != obs.step:
            ep.step = obs.step
            ep.seen = self._remember(ep, self._perceive(obs, ep.rng), obs.image.shape[1])
            self._advance(ep, obs.image.shape[1])
        return ep

    # ---- geometry in the image ----------------------------------------------------------------

    def _stage(self, ep: _Episode) -> Stage:
        return ep.sight.stages[ep.stage]

    def _effector_point(self, seen: dict[str, Box]) -> tuple[float, float] | None:
        ee = seen.get(self.sight.effector)
        if ee is None:
            return None
        fx, fy = self.sight.effector_anchor
        return ee.x1 + fx * ee.width, ee.y1 + fy * ee.height

    def _aim(self, stage: Stage, seen: dict[str, Box], side: int) -> tuple[float, float] | None:
        if stage.aim is not None:
            return stage.aim(seen, side)
        box = seen.get(stage.entity)
        if box is None:
            return None
        cx, cy = box.center
        return cx + stage.offset[0] * box.width, cy + stage.offset[1] * box.height

    def _planar(self, stage: Stage, seen: dict[str, Box], side: int) -> dict[str, int] | None:
        """True signs of the ground-plane axes toward the aim, or None when not seen."""
        found = self._toward(stage, seen, side)
        return None if found is None else found[0]

    def _over(self, stage: Stage, seen: dict[str, Box], side: int) -> bool:
        """The effector is over the stage's aim in the image (where "down_when_over" presses)."""
        found = self._toward(stage, seen, side)
        return found is not None and found[1]

    def _toward(
        self, stage: Stage, seen: dict[str, Box], side: int
    ) -> tuple[dict[str, int], bool] | None:
        """(signs of the ground-plane axes toward the aim, over the aim), or None unseen."""
        aim = self._aim(stage, seen, side)
        ee = self._effector_point(seen)
        if aim is None or ee is None:
            return None
        scale = self.sight.reference_size / side
        err = np.array([aim[0] - ee[0], aim[1] - ee[1]]) * scale  # reference pixels
        names = list(self.sight.axes)
        dirs = np.array([self.sight.axes[n] for n in names], dtype=np.float64).T  # (2, m)
        action = np.linalg.lstsq(dirs, err, rcond=None)[0]  # (m,)
        box = seen.get(stage.entity)
        size = 0.5 * (box.width + box.height) * scale if box is not None else 4.0
        zone = max(self.sight.min_zone_px, self.dead_zone * size)
        moved = action * np.linalg.norm(dirs, axis=0)  # (m,) pixels along each axis's motion
        signs = [0 if abs(m) <= zone else int(np.sign(m)) for m in moved]
        if stage.height == "down_when_over" and self.sight.servo_descent:
            # over within PRESS_ZONE dead zones, as below, but every axis keeps answering: the
            # view axis holds the sinking fingertips on the aim
            return dict(zip(names, signs, strict=True)), bool(
                np.all(np.abs(moved) <= PRESS_ZONE * zone)
            )
        if stage.height == "down_when_over" and np.all(np.abs(moved) <= PRESS_ZONE * zone):
            return dict.fromkeys(names, 0), True  # over it: press, without fidgeting sideways
        return dict(zip(names, signs, strict=True)), not any(signs)

    def _advance(self, ep: _Episode, side: int) -> None:
        """Moves to the next stage once the image has shown this one done k times in a row."""
        if ep.done:
            return
        stage = self._stage(ep)
        ep.stage_steps += 1
        seen = ep.seen
        if ep.stage_steps == 1:
            ep.rest = seen.get(stage.entity)
        if stage.advance == "never":
            shown = False
        elif stage.advance == "steps":
            shown = ep.stage_steps > stage.steps
        elif stage.advance == "gripped":
            shown = ep.gripped
        elif stage.advance == "shown" and stage.shown is not None:
            shown = stage.shown(seen, side)
        elif stage.advance == "gone":
            shown = stage.entity not in seen
        elif stage.advance == "lifted":
            shown = self._lifted(ep, stage, side)
        elif stage.advance == "stopped":
            shown = self._over(stage, seen, side) and ep.moved_px < STILL_PX
        elif stage.advance == "inside":
            ee, obj = seen.get(self.sight.effector), seen.get(stage.entity)
            shown = ee is not None and obj is not None and _overlap(obj, ee) >= INSIDE_FRACTION
        else:  # reached
            planar = self._planar(stage, seen, side)
            shown = planar is not None and not any(planar.values())
        if stage.retry_after and not shown and ep.stage_steps >= stage.retry_after:
            # the image still shows it where it lay: the step before failed; reopen, redo it
            ep.hits, ep.stage_steps, ep.gripped = 0, 0, False
            ep.stage = max(ep.stage - 1, 0)
            return
        if stage.advance == "steps":
            if not shown:
                return
        else:
            ep.hits = ep.hits + 1 if shown else 0
            if ep.hits < self.advance_frames:
                return
        ep.hits, ep.stage_steps, ep.gripped = 0, 0, False
        if ep.stage + 1 < len(ep.sight.stages):
            ep.stage += 1
        else:
            ep.done = True

    def _lifted(self, ep: _Episode, stage: Stage, side: int) -> bool:
        """The entity's box touches the hand's and its centre rose ``rise_px`` from its rest."""
        ee, obj, rest = ep.seen.get(self.sight.effector), ep.seen.get(stage.entity), ep.rest
        if ee is None or obj is None or rest is None or _overlap(obj, ee) <= 0:
            return False
        return rest.center[1] - obj.center[1] >= stage.rise_px * side / self.sight.reference_size

    def _gripper(self, ep: _Episode, stage: Stage, over: bool) -> int:
        if stage.grip == "open":
            return 0
        if stage.grip == "closed":
            return 1
        if stage.grip == "open_when_over":
            return 0 if over else 1
        ee, obj = ep.seen.get(self.sight.effector), ep.seen.get(stage.entity)
        still = ep.moved_px < STILL_PX  # pressed down and not moving: the hand is on it
        if ee is not None and obj is not None and over and still and _overlap(obj, ee) > 0:
            ep.gripped = True  # the VLM remembers it closed the hand on the object
        return 1 if ep.gripped else 0

    # ---- the three questions ------------------------------------------------------------------

    def propose_direction(
        self, obs: Observation, task: Task, action_space: ActionSpace
    ) -> DirectionProposal:
        self.stats.calls += 1
        ep = self._frame(obs, task)
        stage = self._stage(ep)
        found = None if ep.done else self._toward(stage, ep.seen, obs.image.shape[1])
        planar, over = (None, False) if found is None else found
        if planar is not None and stage.advance == "lifted":
            planar = dict.fromkeys(planar, 0)  # straight up: its rise is then the hand's
        truth: dict[str, int] = {}
        for i in (*action_space.translation, *action_space.rotation):
            name = action_space.names[i]
            if planar is not None and name in planar:
                truth[name] = planar[name]
            elif planar is not None and name == self.sight.height_axis:
                truth[name] = {"hold": 0, "down": -1, "up": 1}.get(stage.height, -1 if over else 0)
            elif planar is None and not ep.done and stage.entity not in ep.seen:
                truth[name] = int(self.sight.search.get(name, 0))  # look for it
            else:
                truth[name] = 0
        signs = {n: self.rates.sign(s, n == self.sight.view_axis, ep.rng) for n, s in truth.items()}
        grip = self.rates.gripper(self._gripper(ep, stage, over), ep.rng)
        return DirectionProposal(
            signs=signs,
            gripper=grip if action_space.gripper is not None else None,
            target=stage.entity,
            done=ep.done,
            privileged=False,
        )

    def localize(self, obs: Observation, task: Task) -> Localization:
        self.stats.calls += 1
        if obs.step == GOAL_STEP:
            return self._localize_goal(obs, task)
        ep = self._frame(obs, task)
        stage = self._stage(ep)
        found = [
            (n, ep.seen[n]) for n in ep.sight.interference if n != stage.entity and n in ep.seen
        ]
        return Localization(
            end_effector=ep.seen.get(self.sight.effector),
            subgoal=ep.seen.get(stage.entity),
            interference=tuple(b for _, b in found),
            subgoal_name=stage.entity,
            interference_names=tuple(n for n, _ in found),
            subgoal_fixed=stage.fixed,
            privileged=False,
        )

    def _localize_goal(self, goal: Observation, task: Task) -> Localization:
        """φ_C on the goal image: the effector and the current stage's entity as the goal
        image shows them, after the error model. The episode's memory is not touched, and the
        draws depend on the goal image only, so the answer is the same at every step (as one
        cached reply of a VLM would be)."""
        key = (task.name, task.instruction or "")
        ep = self._episode if self._episode is not None and self._episode.key == key else None
        sight = ep.sight if ep is not None else self.sight.read(task.name, task.instruction)
        stage = sight.stages[ep.stage if ep is not None else 0]
        pixels = zlib.crc32(np.ascontiguousarray(goal.image).tobytes())
        seen = self._perceive(goal, np.random.default_rng([self.seed, pixels, GOAL_DRAWS]))
        return Localization(
            end_effector=seen.get(self.sight.effector),
            subgoal=seen.get(stage.entity),
            subgoal_name=stage.entity,
            subgoal_fixed=stage.fixed,
            privileged=False,
        )

    def choose_weight(self, obs: Observation, task: Task) -> CostWeight:
        self.stats.calls += 1
        ep = self._frame(obs, task)
        truth = 0.0 if task.goal_image is None else 0.5 if ep.sight.multi_stage else 1.0
        return CostWeight(w_pixel=self.rates.weight(truth, ep.rng), privileged=False)


def describe_synthetic(spec: str) -> str:
    """A human label of a ``synthetic:<preset>`` spec, with its rates (for records)."""
    name, _, query = spec.strip().partition(":")[2].partition("?")
    changed = {k: v for k, v in parse_qsl(query) if k != "seed"}
    rates = with_rates(preset(name or "perfect"), changed)
    shown = ", ".join(
        f"{k} {v:g}" for k, v in rates.as_dict().items() if k != "source" and isinstance(v, float)
    )
    return (
        f"synthetic VLM {spec.strip()} (sees the camera's segmentation boxes and the instruction "
        f"only; not privileged; rates: {shown}; source: {rates.source})"
    )
