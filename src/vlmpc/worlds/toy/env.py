"""A toy world with known dynamics for tests and planner benchmarks.

A 2-D point in the unit square moves by ``step_size · action`` per step (clipped to the arena).
It is drawn as a small red square with a faint red halo on a dark image; a green square marks the
goal position and an optional blue square is an obstacle to avoid. The halo matters: with hard
squares only, the pixel distance to the goal image is flat once the squares stop overlapping
(the known weakness of pixel costs), and no planner could read a direction from it.

Parts (all implement the package's protocols):

- ``ToyPointEnv``: the ``Env``; observations carry privileged boxes and positions.
- ``ToyPredictor``: an exact ``Predictor`` that renders the moved square for every candidate
  (optionally blurred, to imitate a learned predictor's soft frames).
- ``ToyOracleVLM``: a privileged ``VLM`` that reads the positions attached to the observation:
  signs towards the goal, boxes of agent / goal / obstacle, a fixed w_D. Labelled privileged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import torch
import torch.nn.functional as F

from vlmpc.types import (
    ActionSpace,
    Box,
    CostWeight,
    DirectionProposal,
    Localization,
    Observation,
    Privileged,
    Task,
)
from vlmpc.worlds.env import StepOutcome

__all__ = ["ToyOracleVLM", "ToyPointEnv", "ToyPredictor", "ToyWorld", "render_toy"]

AGENT = (0.9, 0.15, 0.1)
GOAL = (0.15, 0.8, 0.2)
OBSTACLE = (0.2, 0.3, 0.95)
BACKGROUND = 0.15


@dataclass(frozen=True)
class ToyWorld:
    """Geometry of the toy world (positions in [0, 1]², sizes in pixels)."""

    image_size: int = 32
    square_px: float = 4.0
    halo_px: float = 6.0
    halo_strength: float = 0.35
    step_size: float = 0.06
    success_radius: float = 0.05
    margin: float = 0.05

    def box(self, xy: np.ndarray) -> Box:
        """Pixel box of a square centred at world position ``xy``."""
        cx, cy = float(xy[0]) * self.image_size, float(xy[1]) * self.image_size
        h = self.square_px / 2.0
        return Box(cx - h, cy - h, cx + h, cy + h)

    def move(self, xy: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Positions after each of T actions: xy (..., 2), actions (..., T, 2) -> (..., T, 2)."""
        out = np.empty(actions.shape, dtype=np.float64)
        pos = np.asarray(xy, dtype=np.float64)
        for t in range(actions.shape[-2]):
            pos = np.clip(pos + self.step_size * actions[..., t, :], self.margin, 1.0 - self.margin)
            out[..., t, :] = pos
        return out


def _coverage(centres: np.ndarray, half: float, size: int) -> np.ndarray:
    """Anti-aliased 1-D coverage of [c − half, c + half] per pixel: (B,) -> (B, size)."""
    edges = np.arange(size, dtype=np.float64)
    lo = np.maximum(edges[None], centres[:, None] - half)
    hi = np.minimum(edges[None] + 1.0, centres[:, None] + half)
    return np.clip(hi - lo, 0.0, 1.0)


def render_toy(
    world: ToyWorld, agent: np.ndarray, goal: np.ndarray, obstacle: np.ndarray | None
) -> np.ndarray:
    """Renders B frames: agent (B, 2), goal (2,), obstacle (2,) or None -> float (B, H, W, 3)."""
    s = world.image_size
    agent = np.asarray(agent, dtype=np.float64).reshape(-1, 2)
    b = agent.shape[0]
    img = np.full((b, s, s, 3), BACKGROUND)

    def paint(xy: np.ndarray, colour: tuple[float, float, float]) -> None:
        cov = (
            _coverage(xy[:, 1] * s, world.square_px / 2, s)[:, :, None]
            * _coverage(xy[:, 0] * s, world.square_px / 2, s)[:, None, :]
        )
        img[:] = img * (1 - cov[..., None]) + cov[..., None] * np.asarray(colour)

    paint(np.tile(goal, (b, 1)), GOAL)
    if obstacle is not None:
        paint(np.tile(obstacle, (b, 1)), OBSTACLE)
    centres = np.arange(s) + 0.5
    dy = centres[None, :] - agent[:, 1:2] * s  # (B, H)
    dx = centres[None, :] - agent[:, 0:1] * s  # (B, W)
    halo = np.exp(-(dy[:, :, None] ** 2 + dx[:, None, :] ** 2) / (2 * world.halo_px**2))
    img += world.halo_strength * halo[..., None] * (np.asarray(AGENT) - BACKGROUND)
    paint(agent, AGENT)
    return np.clip(img, 0.0, 1.0)


def _to_uint8(frames: np.ndarray) -> np.ndarray:
    return (np.clip(frames, 0.0, 1.0) * 255.0).round().astype(np.uint8)


@dataclass
class ToyPointEnv:
    """The toy world as an ``Env``: actions (dx, dy) in [-1, 1]².

    State vector: [agent x, agent y, goal x, goal y, obstacle x, obstacle y] (obstacle NaN if none).
    """

    world_name: ClassVar[str] = "toy"  # its registered world (`vlmpc.worlds.toy`)
    world: ToyWorld = field(default_factory=ToyWorld)
    with_obstacle: bool = False
    task: str = "reach"
    action_space: ActionSpace = field(
        default_factory=lambda: ActionSpace(
            ("dx", "dy"), (-1.0, -1.0), (1.0, 1.0), translation=(0, 1)
        )
    )

    image_size: int = field(init=False)

    def __post_init__(self) -> None:
        self.image_size = self.world.image_size
        self._state = np.array([0.2, 0.2, 0.8, 0.8, np.nan, np.nan])
        self._step = 0

    def reset(self, seed: int | None = None, state: np.ndarray | None = None) -> Observation:
        if state is not None:
            self.set_state(state)
        else:
            rng = np.random.default_rng(seed)
            while True:
                agent, goal = rng.uniform(0.15, 0.85, size=(2, 2))
                if np.linalg.norm(agent - goal) >= 0.4:
                    break
            obstacle = (
                (agent + goal) / 2 + rng.uniform(-0.05, 0.05, 2)
                if self.with_obstacle
                else [np.nan] * 2
            )
            self._state = np.concatenate([agent, goal, obstacle])
        self._step = 0
        return self.observe()

    def step(self, action: np.ndarray) -> StepOutcome:
        a = self.action_space.validate(action)
        clipped_a, clipped = self.action_space.clip(a)
        self._state[:2] = self.world.move(self._state[:2], clipped_a[None, :])[0]
        self._step += 1
        return StepOutcome(self.observe(), self.is_success(), {"clipped": clipped})

    def get_state(self) -> np.ndarray:
        return self._state.copy()

    def set_state(self, state: np.ndarray) -> None:
        s = np.asarray(state, dtype=np.float64)
        if s.shape != (6,):
            raise ValueError(f"state must have shape (6,), got {s.shape}")
        self._state = s.copy()

    def is_success(self) -> bool:
        return bool(np.linalg.norm(self._state[:2] - self._state[2:4]) < self.world.success_radius)

    @property
    def obstacle(self) -> np.ndarray | None:
        return None if np.isnan(self._state[4]) else self._state[4:6]

    def render(self, agent: np.ndarray) -> np.ndarray:
        """uint8 frames (B, H, W, 3) of the agent at (B, 2) world positions."""
        return _to_uint8(render_toy(self.world, agent, self._state[2:4], self.obstacle))

    def observe(self) -> Observation:
        w = self.world
        boxes = {"end_effector": w.box(self._state[:2]), "goal": w.box(self._state[2:4])}
        if self.obstacle is not None:
            boxes["obstacle"] = w.box(self.obstacle)
        privileged: dict[str, Any] = {
            "boxes": boxes,
            "agent": self._state[:2].copy(),
            "goal": self._state[2:4].copy(),
            "success_radius": w.success_radius,
            "success": self.is_success(),
        }
        return Observation(
            self.render(self._state[None, :2])[0],
            self.get_state(),
            self._step,
            Privileged.from_mapping(privileged),
        )

    def goal_task(self) -> Task:
        """The current episode's task with its goal image (the agent drawn at the goal)."""
        goal_image = self.render(self._state[None, 2:4])[0]
        return Task("reach", "move the red square onto the green square", goal_image)

    def close(self) -> None:
        return None


class ToyPredictor:
    """Exact predictor: replays each candidate from the env's true state and renders it.

    Args:
        env: the world whose current state the rollouts start from (the oracle pattern).
        blur_sigma: Gaussian blur of the predicted frames in pixels (0 = exact frames).
    """

    def __init__(self, env: ToyPointEnv, blur_sigma: float = 0.0) -> None:
        self.env = env
        self.blur_sigma = blur_sigma
        self.calls = 0

    def positions(self, candidates: np.ndarray) -> np.ndarray:
        """True agent positions (N, T, 2) after each candidate action."""
        return self.env.world.move(
            self.env.get_state()[:2], np.asarray(candidates, dtype=np.float64)
        )

    def rollout(
        self, context: np.ndarray, past_actions: np.ndarray, candidates: np.ndarray
    ) -> torch.Tensor:
        self.calls += 1
        cand = np.asarray(candidates, dtype=np.float64)
        n, t, _ = cand.shape
        pos = self.positions(cand).reshape(n * t, 2)
        goal = self.env.get_state()[2:4]
        frames = render_toy(self.env.world, pos, goal, self.env.obstacle)  # (N*T, H, W, 3)
        video = torch.from_numpy(frames).to(torch.float32).permute(0, 3, 1, 2)  # (N*T, 3, H, W)
        if self.blur_sigma > 0:
            video = _blur(video, self.blur_sigma)
        return video.reshape(n, t, 3, *video.shape[-2:]).contiguous()


def _blur(video: torch.Tensor, sigma: float) -> torch.Tensor:
    radius = max(1, int(np.ceil(3 * sigma)))
    x = torch.arange(-radius, radius + 1, dtype=torch.float32)
    k = torch.exp(-(x**2) / (2 * sigma**2))
    k = k / k.sum()
    c = video.shape[1]
    out = F.pad(video, (radius, radius, radius, radius), mode="replicate")
    out = F.conv2d(out, k.view(1, 1, 1, -1).repeat(c, 1, 1, 1), groups=c)
    return F.conv2d(out, k.view(1, 1, -1, 1).repeat(c, 1, 1, 1), groups=c)


@dataclass
class ToyOracleVLM:
    """Privileged VLM for the toy world: reads positions from ``Observation.privileged``.

    Attributes:
        w_pixel: the w_D it answers to φ_D.
        deadband: |Δ| (world units) below which a direction sign is 0.
        calls: number of questions asked, per question.
    """

    w_pixel: float = 0.5
    deadband: float = 0.02
    calls: dict[str, int] = field(
        default_factory=lambda: {"direction": 0, "localize": 0, "weight": 0}
    )

    def propose_direction(
        self, obs: Observation, task: Task, action_space: ActionSpace
    ) -> DirectionProposal:
        self.calls["direction"] += 1
        delta = obs.privileged["goal"] - obs.privileged["agent"]
        signs = {
            name: int(np.sign(d)) if abs(d) > self.deadband else 0
            for name, d in zip(action_space.names, delta, strict=True)
        }
        return DirectionProposal(signs, None, "goal", bool(obs.privileged["success"]), None, True)

    def localize(self, obs: Observation, task: Task) -> Localization:
        self.calls["localize"] += 1
        boxes = obs.privileged.boxes  # none on a goal image without its state
        obstacle = (boxes["obstacle"],) if "obstacle" in boxes else ()
        names = ("obstacle",) if obstacle else ()
        return Localization(
            boxes.get("end_effector"), boxes.get("goal"), obstacle, "goal", names, None, True
        )

    def choose_weight(self, obs: Observation, task: Task) -> CostWeight:
        self.calls["weight"] += 1
        return CostWeight(self.w_pixel, None, True)
