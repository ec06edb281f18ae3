"""Shared vocabulary of vlmpc: actions, boxes, tasks, observations, plan results.

Every stage module (vlm, sampling, prediction, tracking, cost) knows only this module.
Conventions (see DESIGN.md): images are uint8 (H, W, 3) at the edges; boxes are xyxy in
pixels of the image they were measured on; costs are lower-is-better.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "GOAL_STEP",
    "ActionSpace",
    "Box",
    "CostWeight",
    "DirectionProposal",
    "Localization",
    "Observation",
    "PlanResult",
    "Privileged",
    "Task",
    "TrackResult",
    "check_image",
    "goal_observation",
]


@dataclass(frozen=True)
class ActionSpace:
    """A named, bounded action vector.

    Attributes:
        names: axis names in order, e.g. ("dx", "dy", "dz", "wrist", "grip").
        low: lower bound per axis, shape (A,).
        high: upper bound per axis, shape (A,).
        translation: indices of the Cartesian movement axes (paper's d^x, d^y, d^z).
        rotation: indices of the rotation axes (paper's r^x, r^y, r^z).
        gripper: index of the binary grasp axis (paper's g), or None.
        gripper_open: action value that opens the gripper; ``gripper_closed`` closes it.
    """

    names: tuple[str, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]
    translation: tuple[int, ...] = ()
    rotation: tuple[int, ...] = ()
    gripper: int | None = None
    gripper_open: float = 1.0
    gripper_closed: float = -1.0

    def __post_init__(self) -> None:
        a = len(self.names)
        if a == 0:
            raise ValueError("ActionSpace.names must name at least one axis")
        if len(self.low) != a or len(self.high) != a:
            raise ValueError(
                f"ActionSpace: low/high need {a} entries (one per name), got "
                f"{len(self.low)} and {len(self.high)}"
            )
        if any(lo >= hi for lo, hi in zip(self.low, self.high, strict=True)):
            raise ValueError(f"ActionSpace: every low must be < high, got {self.low} / {self.high}")
        used = [*self.translation, *self.rotation] + (
            [self.gripper] if self.gripper is not None else []
        )
        if len(set(used)) != len(used) or any(not 0 <= i < a for i in used):
            raise ValueError(f"ActionSpace: axis roles {used} must be distinct indices in [0, {a})")

    @property
    def dim(self) -> int:
        return len(self.names)

    @property
    def low_array(self) -> np.ndarray:
        return np.asarray(self.low, dtype=np.float64)

    @property
    def high_array(self) -> np.ndarray:
        return np.asarray(self.high, dtype=np.float64)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"unknown action axis {name!r}; axes are {self.names}") from None

    def validate(self, action: Any) -> np.ndarray:
        """Checks shape and finiteness; returns the action as float64 (A,). Does not clip."""
        arr = np.asarray(action, dtype=np.float64)
        if arr.shape != (self.dim,):
            raise ValueError(
                f"action must have shape ({self.dim},) for axes {self.names}, got {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"action must be finite, got {arr.tolist()}")
        return arr

    def clip(self, action: np.ndarray) -> tuple[np.ndarray, bool]:
        """Clips (..., A) actions into the bounds. Returns (clipped, whether anything changed)."""
        clipped = np.clip(action, self.low_array, self.high_array)
        return clipped, bool(np.any(clipped != action))

    def zeros(self) -> np.ndarray:
        return np.zeros(self.dim, dtype=np.float64)


@dataclass(frozen=True)
class Box:
    """Axis-aligned box, xyxy in pixels of the image it was measured on."""

    x1: float
    y1: float
    x2: float
    y2: float

    def __post_init__(self) -> None:
        if not all(np.isfinite([self.x1, self.y1, self.x2, self.y2])):
            raise ValueError(f"Box coordinates must be finite, got {self}")
        if self.x2 < self.x1 or self.y2 < self.y1:
            raise ValueError(f"Box needs x1 <= x2 and y1 <= y2, got {self}")

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x1 + self.x2) / 2.0, (self.y1 + self.y2) / 2.0)

    @property
    def width(self) -> float:
        return self.x2 - self.x1

    @property
    def height(self) -> float:
        return self.y2 - self.y1

    def as_array(self) -> np.ndarray:
        return np.array([self.x1, self.y1, self.x2, self.y2], dtype=np.float64)

    @classmethod
    def from_array(cls, xyxy: Any) -> Box:
        x1, y1, x2, y2 = (float(v) for v in np.asarray(xyxy, dtype=np.float64).reshape(4))
        return cls(x1, y1, x2, y2)

    def clip(self, width: int, height: int) -> Box:
        """Clipped to an image of ``width`` x ``height`` pixels."""
        return Box(
            float(np.clip(self.x1, 0, width)),
            float(np.clip(self.y1, 0, height)),
            float(np.clip(self.x2, 0, width)),
            float(np.clip(self.y2, 0, height)),
        )

    def scale(self, sx: float, sy: float) -> Box:
        """The same box in an image resized by (sx, sy)."""
        return Box(self.x1 * sx, self.y1 * sy, self.x2 * sx, self.y2 * sy)


@dataclass(frozen=True)
class Task:
    """What the robot must do: a named task with a goal image and/or a language instruction.

    Attributes:
        name: task identifier within its world, e.g. "open_drawer".
        instruction: language instruction L, or None.
        goal_image: goal image G, uint8 (H, W, 3), or None.
        goal_view: G as an observation (step ``GOAL_STEP``) for a VLM asked φ_C on the goal
            image, with the simulator's knowledge of the goal state where one exists (its
            segmentation boxes, for the synthetic VLM); None: G alone (see ``goal_observation``).
    """

    name: str
    instruction: str | None = None
    goal_image: np.ndarray | None = None
    goal_view: Observation | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.instruction is None and self.goal_image is None:
            raise ValueError("Task needs a goal_image, an instruction, or both")
        if self.goal_image is not None:
            check_image(self.goal_image, "Task.goal_image")


@dataclass
class Privileged:
    """What a simulator knows about one observation, which only privileged components may read.

    The oracle VLM, the scripted solvers and the benchmarks read it; a real robot's observations
    carry an empty one (``bool(p)`` is False). The typed fields are what every simulated world
    gives; ``extra`` holds a world's own keys (the solver's waypoint state a `Guide` names,
    rewards, goals, ...). It reads like a mapping too (``p["positions"]``, ``p.get("reward")``),
    fields first, then ``extra``.

    Attributes:
        world: the registered world's name ("" on a robot).
        task: the task's name.
        positions: entity -> (3,) position in world metres; includes "end_effector".
        boxes: entity -> box in pixels of the observation image (segmentation or projection).
        success: the task's success test in this state.
        extra: world-specific keys.
    """

    world: str = ""
    task: str = ""
    positions: dict[str, np.ndarray] = field(default_factory=dict)
    boxes: dict[str, Box] = field(default_factory=dict)
    success: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    _FIELDS = ("world", "task", "positions", "boxes", "success")

    @classmethod
    def from_mapping(cls, data: Any) -> Privileged:
        """A `Privileged` from a world's dict (known keys to fields, the rest to ``extra``)."""
        if isinstance(data, Privileged):
            return data
        items = dict(data or {})
        known = {k: items.pop(k) for k in cls._FIELDS if k in items}
        if "success" in known:
            known["success"] = bool(known["success"])
        return cls(**known, extra=items)

    def __bool__(self) -> bool:
        return bool(self.world or self.positions or self.boxes or self.extra)

    def __contains__(self, key: object) -> bool:
        if key in self._FIELDS:
            return key == "success" or bool(getattr(self, str(key)))
        return key in self.extra

    def __getitem__(self, key: str) -> Any:
        if key in self._FIELDS:
            return getattr(self, key)
        return self.extra[key]

    def get(self, key: str, default: Any = None) -> Any:
        if key in self._FIELDS:
            return getattr(self, key)
        return self.extra.get(key, default)

    def __setitem__(self, key: str, value: Any) -> None:
        if key in self._FIELDS:
            setattr(self, key, value)
        else:
            self.extra[key] = value


@dataclass
class Observation:
    """One camera observation O_t with what the world knows about it.

    Attributes:
        image: uint8 (H, W, 3) RGB frame.
        state: flat simulator/robot state vector, or an empty array when unknown.
        step: control step index within the episode.
        privileged: simulator-only knowledge (`Privileged`: world, task, positions, boxes,
            success and the world's own keys) for the oracle VLM and the solvers; a world may
            pass a dict, which becomes a `Privileged`. Empty on a real robot.
        vlm_image: uint8 (h, w, 3) RGB: the same camera frame at the resolution a VLM is
            shown (a real camera's native frame, downsized), or None when ``image`` is all
            there is. The predictor and the cost never see it; a VLM's boxes on it are mapped
            back to ``image``'s pixels axis by axis, so its aspect ratio may differ.
    """

    image: np.ndarray
    state: np.ndarray = field(default_factory=lambda: np.zeros(0))
    step: int = 0
    privileged: Privileged = field(default_factory=Privileged)
    vlm_image: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_image(self.image, "Observation.image")
        if self.vlm_image is not None:
            check_image(self.vlm_image, "Observation.vlm_image")
        if not isinstance(self.privileged, Privileged):
            self.privileged = Privileged.from_mapping(self.privileged)

    @property
    def vlm_view(self) -> np.ndarray:
        """The frame a VLM is shown: ``vlm_image`` where there is one, else ``image``."""
        return self.image if self.vlm_image is None else self.vlm_image


# Observation.step of the goal image shown to a VLM: not a frame of the episode's stream.
GOAL_STEP = -1


def goal_observation(task: Task) -> Observation | None:
    """The goal image as an observation (``task.goal_view``, else G with no privileged
    knowledge); None without a goal image."""
    if task.goal_image is None:
        return None
    if task.goal_view is not None:
        return task.goal_view
    return Observation(image=task.goal_image, step=GOAL_STEP)


def check_image(image: Any, name: str = "image") -> np.ndarray:
    """Validates an edge image: numpy uint8 of shape (H, W, 3)."""
    if not isinstance(image, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise TypeError(f"{name} must be uint8 in [0, 255], got dtype {image.dtype}")
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"{name} must have shape (H, W, 3), got {image.shape}")
    return image


@dataclass(frozen=True)
class DirectionProposal:
    """φ_s reply (eq. 1): a coarse direction per action axis.

    Attributes:
        signs: {axis name: -1 | 0 | +1} for every translation and rotation axis.
        gripper: 0 (open) or 1 (closed), or None when the world has no gripper.
        target: name of the object the robot should interact with next.
        done: the VLM judges the task complete.
        fallback: None for a genuine reply, else why a fallback was used.
        privileged: True when produced from simulator knowledge (the oracle).
        text: the model's raw reply ("" for offline VLMs), shown by the viewer.
    """

    signs: dict[str, int]
    gripper: int | None = None
    target: str = ""
    done: bool = False
    fallback: str | None = None
    privileged: bool = False
    text: str = ""


@dataclass(frozen=True)
class Localization:
    """φ_C reply (eq. 10): boxes in pixels of the observation.

    Attributes:
        end_effector: e_t, or None if not found.
        subgoal: s_t (the next object to interact with), or None.
        interference: I_t, every object to avoid (may be empty).
        subgoal_name / interference_names: what the boxes are.
        subgoal_fixed: s_t is a place rather than an object: it stays where it is in every
            predicted frame instead of being tracked.
        text: the model's raw reply ("" for offline VLMs), shown by the viewer.
    """

    end_effector: Box | None
    subgoal: Box | None
    interference: tuple[Box, ...] = ()
    subgoal_name: str = ""
    interference_names: tuple[str, ...] = ()
    fallback: str | None = None
    privileged: bool = False
    subgoal_fixed: bool = False
    text: str = ""


@dataclass(frozen=True)
class CostWeight:
    """φ_D reply (eq. 14): w_D ∈ {0, 0.5, 1}, the weight of the pixel cost (``text``: the
    model's raw reply, "" for offline VLMs)."""

    w_pixel: float
    fallback: str | None = None
    privileged: bool = False
    text: str = ""

    def __post_init__(self) -> None:
        if self.w_pixel not in (0.0, 0.5, 1.0):
            raise ValueError(f"w_pixel must be one of 0, 0.5, 1, got {self.w_pixel}")


@dataclass
class TrackResult:
    """Boxes of K objects in every frame of N predicted videos of T frames.

    Attributes:
        boxes: (N, T, K, 4) xyxy in pixels of the predicted frames.
        confidence: (N, T, K) peak NCC (OpenCV: 1 tracked / 0 failed).
        lost: (N, T, K) bool, True where the box kept its previous position.
        frame_size: (H, W) of the predicted frames.
    """

    boxes: np.ndarray
    confidence: np.ndarray
    lost: np.ndarray
    frame_size: tuple[int, int]


@dataclass
class PlanResult:
    """Everything one planning step (Algorithm 1, one iteration) produced.

    Shapes: N samples, T horizon, A action dim, K tracked boxes.

    Attributes:
        action: the executed action a*_{t+1}, (A,).
        chosen: index n* of the best sequence.
        mu_vlm: μ_VLM (A,), eq. 2.
        mu_sub: μ_sub (A,) used this step.
        mu: μ_t (A,), eq. 3.
        samples: S_t (N, T, A).
        pixel_cost: C_P (N,), eq. 8 (NaN where not computed).
        knowledge_cost: C_VLM (N,), eq. 12 (NaN where not computed).
        total_cost: C (N,), eq. 15 (inf for discarded samples).
        w_pixel: w_D used, eq. 14.
        valid: (N,) bool, False for samples discarded (NaN/inf predictions or costs).
        tracked_boxes: (N, T, K, 4) xyxy or None.
        box_names: names of the K tracked boxes.
        timings: seconds per stage ("vlm", "sampling", "prediction", "tracking", "cost").
        notes: fallbacks and warnings raised during the step.
        done: the VLM's φ_s reply judged the task complete (False when φ_s was not asked).
        cost_terms: per-term cost breakdown, name -> (N,) (e.g. "attraction", "repulsion").
        fallbacks: the VLM replies of this step that were fallbacks, as "question: reason".
        localization: the φ_C reply of this step (boxes in pixels of O_t), or None when φ_C
            was not asked.
        direction: the φ_s reply of this step, or None when φ_s was not asked.
        weight: the φ_D reply of this step, or None when φ_D was not asked.
        goal_localization: φ_C's reply on the goal image (boxes in pixels of G), asked for the
            goal-box term (``CostConfig.goal_box_weight`` > 0), else None.
    """

    action: np.ndarray
    chosen: int
    mu_vlm: np.ndarray
    mu_sub: np.ndarray
    mu: np.ndarray
    samples: np.ndarray
    pixel_cost: np.ndarray
    knowledge_cost: np.ndarray
    total_cost: np.ndarray
    w_pixel: float
    valid: np.ndarray
    tracked_boxes: np.ndarray | None = None
    box_names: tuple[str, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    done: bool = False
    cost_terms: dict[str, np.ndarray] = field(default_factory=dict)
    fallbacks: list[str] = field(default_factory=list)
    localization: Localization | None = None
    goal_localization: Localization | None = None
    direction: DirectionProposal | None = None
    weight: CostWeight | None = None
