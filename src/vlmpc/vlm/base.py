"""The `VLM` protocol and its typed replies (paper eqs. 1, 10, 14)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from vlmpc.types import ActionSpace, Box, Observation, Task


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
    """

    signs: dict[str, int]
    gripper: int | None = None
    target: str = ""
    done: bool = False
    fallback: str | None = None
    privileged: bool = False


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
    """

    end_effector: Box | None
    subgoal: Box | None
    interference: tuple[Box, ...] = ()
    subgoal_name: str = ""
    interference_names: tuple[str, ...] = ()
    fallback: str | None = None
    privileged: bool = False
    subgoal_fixed: bool = False


@dataclass(frozen=True)
class CostWeight:
    """φ_D reply (eq. 14): w_D ∈ {0, 0.5, 1}, the weight of the pixel cost."""

    w_pixel: float
    fallback: str | None = None
    privileged: bool = False

    def __post_init__(self) -> None:
        if self.w_pixel not in (0.0, 0.5, 1.0):
            raise ValueError(f"w_pixel must be one of 0, 0.5, 1, got {self.w_pixel}")


@dataclass
class VLMStats:
    """Counters a backend keeps for reports."""

    calls: int = 0
    cache_hits: int = 0
    fallbacks: int = 0
    latency_s: list[float] = field(default_factory=list)


@runtime_checkable
class VLM(Protocol):
    """The three questions VLMPC asks each step.

    Implementations never raise on a bad or late reply: they return the documented fallback
    with ``fallback`` set (see vlmpc.vlm docs).
    """

    def propose_direction(
        self, obs: Observation, task: Task, action_space: ActionSpace
    ) -> DirectionProposal:
        """φ_s: coarse direction signs for the world's translation and rotation axes."""
        ...

    def localize(self, obs: Observation, task: Task) -> Localization:
        """φ_C: boxes of the end effector, the next sub-goal and the interference objects."""
        ...

    def choose_weight(self, obs: Observation, task: Task) -> CostWeight:
        """φ_D: weight w_D of the pixel cost against the knowledge cost."""
        ...
