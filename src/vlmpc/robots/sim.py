"""A simulated world wrapped as a `Robot`: the stand-in for hardware in fault tests and dry runs.

``observe`` renders the world, ``act`` steps it, timestamps come from ``time.monotonic()`` at
render time. The tool position is read from the world's observation by a callable (default: the
privileged ``positions["end_effector"]``, padded with zeros to 3-D), so any vlmpc world works.
The world's full `vlmpc.types.Observation` travels in ``RobotObservation.extras["observation"]``
for the oracle VLM and success scoring.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from vlmpc.robots.base import RobotError, RobotObservation
from vlmpc.types import ActionSpace, Observation

__all__ = ["SimulatedRobot", "end_effector_position"]


class _World(Protocol):
    """What `SimulatedRobot` needs of a vlmpc world (a subset of `vlmpc.worlds.env.Env`)."""

    action_space: ActionSpace

    def reset(self, seed: int | None = None, state: np.ndarray | None = None) -> Observation: ...

    def step(self, action: np.ndarray) -> object: ...

    def observe(self) -> Observation: ...

    def close(self) -> None: ...


def end_effector_position(obs: Observation) -> np.ndarray:
    """(3,) ``obs.privileged["positions"]["end_effector"]`` padded with zeros (2-D worlds)."""
    positions = obs.privileged.get("positions")
    if not isinstance(positions, dict) or "end_effector" not in positions:
        raise RobotError(
            "SimulatedRobot: the world's observation has no privileged['positions']"
            "['end_effector']; pass tool_position=<callable(Observation) -> (3,) metres>"
        )
    return _pad3(positions["end_effector"])


def _pad3(position: object) -> np.ndarray:
    p = np.asarray(position, dtype=np.float64).reshape(-1)
    if p.size > 3:
        raise ValueError(f"tool position must have at most 3 coordinates, got {p.size}")
    return np.concatenate([p, np.zeros(3 - p.size)])


class SimulatedRobot:
    """A vlmpc world (`vlmpc.worlds.env.Env`) as a `Robot`.

    Args:
        env: the world; ``reset`` is called in ``connect``.
        name: robot name for logs ("sim" by default).
        tool_position: Observation -> tool position (3,) (or fewer coordinates, padded).
        metres_per_unit: world units of tool motion per action unit on a translation axis, read
            by `SafeRobot` (e.g. the toy world's ``step_size``).
        seed: passed to ``env.reset`` on connect.
        step_seconds: sleep this long in each ``act``, to imitate an arm's motion time (keeps
            measured speeds finite in tests of the speed limit).
    """

    def __init__(
        self,
        env: _World,
        *,
        name: str = "sim",
        tool_position: Callable[[Observation], np.ndarray] = end_effector_position,
        metres_per_unit: float | None = None,
        seed: int | None = None,
        step_seconds: float = 0.0,
    ) -> None:
        self.env = env
        self.name = name
        self.action_space: ActionSpace = env.action_space
        self.metres_per_unit = metres_per_unit
        self._tool_position = tool_position
        self._seed = seed
        self._step_seconds = step_seconds
        self._connected = False
        self._features: dict[str, tuple[int, ...]] | None = None
        self.stops = 0  # how many times stop() was called (the fault tests read it)

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def observation_features(self) -> dict[str, tuple[int, ...]]:
        if self._features is None:  # before connect: the world's declared (square) image size
            size = int(getattr(self.env, "image_size", 0))
            return {"image": (size, size, 3), "tool_position": (3,)}
        return self._features

    def connect(self) -> None:
        obs = self.env.reset(seed=self._seed)
        self._features = {"image": tuple(obs.image.shape), "tool_position": (3,)}
        self._connected = True

    def observe(self) -> RobotObservation:
        self._require()
        obs = self.env.observe()
        stamp = time.monotonic()
        proprio = {"tool_position": _pad3(self._tool_position(obs))}
        return RobotObservation(
            obs.image, proprio, stamp, {"observation": obs}, vlm_image=obs.vlm_image
        )

    def act(self, action: np.ndarray) -> np.ndarray:
        self._require()
        a = self.action_space.validate(action)
        applied, _ = self.action_space.clip(a)
        self.env.step(applied)
        if self._step_seconds > 0:
            time.sleep(self._step_seconds)
        return applied

    def stop(self) -> None:
        # a simulated world moves only inside step(): nothing to halt, but count the request
        self.stops += 1

    def disconnect(self) -> None:
        if self._connected:
            self._connected = False
            self.env.close()

    # -- what a simulator adds (forwarded to the world): state save/restore, the success test --
    def get_state(self) -> np.ndarray:
        """The world's full state, flat float64 (see `vlmpc.worlds.env.Env.get_state`)."""
        return np.asarray(self._world_method("get_state")(), dtype=np.float64)

    def set_state(self, state: np.ndarray) -> None:
        self._world_method("set_state")(state)

    def is_success(self) -> bool:
        return bool(self._world_method("is_success")())

    def _world_method(self, name: str) -> Callable[..., object]:
        method = getattr(self.env, name, None)
        if method is None:
            raise RobotError(f"{self.name}: the world {type(self.env).__name__} has no {name}()")
        return method

    def _require(self) -> None:
        if not self._connected:
            raise RobotError(f"{self.name}: not connected; call connect() first")
