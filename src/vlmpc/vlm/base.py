"""The `VLM` protocol (paper eqs. 1, 10, 14); its typed replies are in `vlmpc.types`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from vlmpc.types import ActionSpace, CostWeight, DirectionProposal, Localization, Observation, Task

# The typed replies live in `vlmpc.types` (the stages read them); re-exported here.
__all__ = ["VLM", "CostWeight", "DirectionProposal", "Localization", "VLMStats"]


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
