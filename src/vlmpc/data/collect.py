"""Training-data collection on RoboDesk or the block board with a mix of policies.

Episode ``i`` of a collection is fully determined by ``(seed, i)``: its task, policy, start state
and noise. Collection is resumable: finished episodes are files (written atomically), and a rerun
skips every index whose file exists. Workers take the indices ``i ≡ w (mod workers)``.

Policies (RoboDesk, ``world="robodesk"``):
    scripted_noisy: the task's scripted solver with Gaussian action noise (std 0.1–0.4); it
        reaches and manipulates objects, and keeps moving after success.
    random_ar1: time-correlated random exploration a_t = β·a_{t-1} + sqrt(1-β²)·ε, ε ~ N(0, σ²),
        with a pull back toward the reachable workspace so the arm stays over the desk.

Policies (the block board, ``world="board"``; a task kind of `vlmpc.envs.board_tasks` per
episode, actions Δ(x, y) in metres within ±0.1):
    scripted_noisy: `vlmpc.envs.board_solvers.PushSolver` with Gaussian action noise of std
        0.1–0.4 × 0.1 m; it walks to a block and pushes it toward its sub-goal. Once the task is
        done the random walker below takes over: a solver at rest would record frozen frames
        (measured in a first 60-episode store: 65–83 % of the steps of scripted ``separate``
        episodes were still, so copy-last scored 61 dB on held-out windows).
    random_ar1: the same AR(1) exploration with σ ∈ [0.03, 0.08] m, pulled back toward the board
        when the effector comes within 5 cm of its edge (the env clips it to the board).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from vlmpc.data.episodes import Episode, EpisodeStore
from vlmpc.types import Observation

WORKSPACE_LOW = np.array([-0.55, 0.35, 0.70])
WORKSPACE_HIGH = np.array([0.55, 0.95, 1.20])
WORLDS = ("robodesk", "board")
BOARD_EDGE_MARGIN = 0.05  # metres: the board's random walker turns back this far from the rim


@dataclass(frozen=True)
class CollectConfig:
    """What to collect.

    Attributes:
        episodes: total number of episodes (indices 0..episodes-1).
        world: "robodesk" or "board".
        length: actions per episode (frames = length + 1).
        scripted_fraction: share of episodes driven by the noisy scripted solver.
        seed: base seed; episode i uses seed (seed, i).
        image_size: observation side in pixels.
        quality: render quality preset of the env (RoboDesk only).
    """

    episodes: int = 400
    length: int = 20
    scripted_fraction: float = 0.6
    seed: int = 0
    image_size: int = 64
    quality: str = "fast"
    world: str = "robodesk"

    def __post_init__(self) -> None:
        if self.world not in WORLDS:
            raise ValueError(f"world must be one of {WORLDS}, got {self.world!r}")
        if not 32 <= self.image_size <= 512:
            raise ValueError(f"image_size must be in [32, 512], got {self.image_size}")
        if self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")
        if not 2 <= self.length <= 500:
            raise ValueError(f"length must be in [2, 500], got {self.length}")
        if not 0.0 <= self.scripted_fraction <= 1.0:
            raise ValueError(f"scripted_fraction must be in [0, 1], got {self.scripted_fraction}")


class RandomAR1Policy:
    """Time-correlated random actions that stay within the desk workspace."""

    def __init__(self, rng: np.random.Generator, beta: float = 0.7, sigma: float = 0.7) -> None:
        self.rng, self.beta, self.sigma = rng, beta, sigma
        self.prev = np.zeros(5)
        self.grip = float(rng.choice([-1.0, 1.0]))

    def act(self, positions: dict[str, np.ndarray]) -> np.ndarray:
        eps = self.rng.normal(0.0, self.sigma, 5)
        a = self.beta * self.prev + np.sqrt(1 - self.beta**2) * eps
        ee = positions["end_effector"]
        outside = np.clip(ee, WORKSPACE_LOW, WORKSPACE_HIGH) - ee  # metres back inside
        a[:3] += outside / 0.04
        a[3] *= 0.3
        if self.rng.random() < 0.1:
            self.grip = -self.grip
        a[4] = self.grip
        a = np.clip(a, -1.0, 1.0)
        self.prev = a
        return a


class BoardRandomPolicy:
    """Time-correlated random Δ(x, y) in metres that turns back before the board's rim."""

    def __init__(self, rng: np.random.Generator, beta: float = 0.7, sigma: float = 0.05) -> None:
        from vlmpc.envs.board_scene import BOARD_X, BOARD_Y

        self.rng, self.beta, self.sigma = rng, beta, sigma
        self.prev = np.zeros(2)
        self.low = np.array([BOARD_X[0], BOARD_Y[0]]) + BOARD_EDGE_MARGIN
        self.high = np.array([BOARD_X[1], BOARD_Y[1]]) - BOARD_EDGE_MARGIN

    def act(self, positions: dict[str, np.ndarray]) -> np.ndarray:
        eps = self.rng.normal(0.0, self.sigma, 2)
        a = self.beta * self.prev + np.sqrt(1 - self.beta**2) * eps
        ee = np.asarray(positions["end_effector"], dtype=np.float64)[:2]
        a += np.clip(ee, self.low, self.high) - ee  # back toward the board's inside
        a = np.clip(a, -0.1, 0.1)
        self.prev = a
        return a


def collect_episode(env_for: Callable[[str], object], cfg: CollectConfig, index: int) -> Episode:
    """Records episode ``index`` (deterministic in (cfg.seed, index))."""
    if cfg.world == "board":
        return _collect_board_episode(env_for, cfg, index)
    from vlmpc.envs.robodesk import TASKS
    from vlmpc.envs.robodesk_solvers import ScriptedSolver

    rng = np.random.default_rng([cfg.seed, index])
    task = TASKS[int(rng.integers(len(TASKS)))]
    scripted = rng.random() < cfg.scripted_fraction
    env = env_for(task)
    obs = env.reset(seed=int(rng.integers(2**31)))  # type: ignore[attr-defined]
    if scripted:
        policy_name = "scripted_noisy"
        solver = ScriptedSolver(task, noise=float(rng.uniform(0.1, 0.4)), rng=rng)
        act: Callable[[Observation], np.ndarray] = solver.act
    else:
        policy_name = "random_ar1"
        random_policy = RandomAR1Policy(rng, sigma=float(rng.uniform(0.4, 1.0)))
        act = lambda o: random_policy.act(o.privileged["positions"])  # noqa: E731
    return _record(env, obs, act, cfg.length, (task, index, policy_name))


def _collect_board_episode(
    env_for: Callable[[str], object], cfg: CollectConfig, index: int
) -> Episode:
    from vlmpc.envs.board import ACTION_SPACE
    from vlmpc.envs.board_solvers import PushSolver, PushSolverConfig
    from vlmpc.envs.board_tasks import TASK_KINDS

    rng = np.random.default_rng([cfg.seed, index])
    task = TASK_KINDS[int(rng.integers(len(TASK_KINDS)))]
    scripted = rng.random() < cfg.scripted_fraction
    env = env_for(task)
    obs = env.reset(seed=int(rng.integers(2**31)))  # type: ignore[attr-defined]
    walker = BoardRandomPolicy(rng, sigma=float(rng.uniform(0.03, 0.08)))
    if scripted:
        policy_name = "scripted_noisy"
        solver = PushSolver(PushSolverConfig(noise=float(rng.uniform(0.1, 0.4))), rng=rng)

        def act(o: Observation) -> np.ndarray:
            action = solver.act(o)
            return walker.act(o.privileged["positions"]) if solver.done else action
    else:
        policy_name = "random_ar1"

        def act(o: Observation) -> np.ndarray:
            return walker.act(o.privileged["positions"])

    return _record(env, obs, act, cfg.length, (task, index, policy_name), ACTION_SPACE.names)


def _record(
    env: object,
    obs: Observation,
    act: Callable[[Observation], np.ndarray],
    length: int,
    meta: tuple[str, int, str],
    action_names: tuple[str, ...] = ("dx", "dy", "dz", "wrist", "grip"),
) -> Episode:
    """Steps ``env`` from ``obs`` with ``act`` for ``length`` steps; meta = (task, seed, policy)."""
    frames, actions, states = [obs.image], [], [obs.state]
    for _ in range(length):
        out = env.step(act(obs))  # type: ignore[attr-defined]
        obs = out.observation
        actions.append(out.info["action"])
        frames.append(obs.image)
        states.append(obs.state)
    task, seed, policy = meta
    return Episode(
        frames=np.stack(frames),
        actions=np.stack(actions).astype(np.float32),
        states=np.stack(states),
        task=task,
        seed=seed,
        policy=policy,
        action_names=tuple(action_names),
    )


def store_meta(cfg: CollectConfig) -> dict[str, object]:
    if cfg.world == "board":
        from vlmpc.envs.board import ACTION_SPACE

        return {
            "world": "board",
            "image_size": cfg.image_size,
            "action_names": list(ACTION_SPACE.names),
            "action_low": list(ACTION_SPACE.low),
            "action_high": list(ACTION_SPACE.high),
        }
    return {
        "world": "robodesk",
        "image_size": cfg.image_size,
        "quality": cfg.quality,
        "action_names": ["dx", "dy", "dz", "wrist", "grip"],
        "action_low": [-1.0] * 5,
        "action_high": [1.0] * 5,
    }


def _worker(
    root: str, cfg: CollectConfig, worker: int, workers: int, queue: object, parent: int
) -> None:
    store = EpisodeStore(root)
    envs: dict[str, Any] = {}

    def env_for(task: str) -> Any:
        if task not in envs:
            if cfg.world == "board":
                from vlmpc.envs.board import BoardEnv

                envs[task] = BoardEnv(task, image_size=cfg.image_size, boxes=False)
            else:
                from vlmpc.envs.robodesk import RoboDeskEnv

                envs[task] = RoboDeskEnv(task, image_size=cfg.image_size, quality=cfg.quality)
        return envs[task]

    for index in range(worker, cfg.episodes, workers):
        if os.getppid() != parent:  # the driver died (e.g. SIGKILL): stop, do not orphan
            break
        if store.path_for(index).exists():
            continue
        episode = collect_episode(env_for, cfg, index)
        store.write(index, episode)
        queue.put(episode.length + 1)  # type: ignore[attr-defined]
    for env in envs.values():
        env.close()
    queue.put(None)  # type: ignore[attr-defined]


def collect(root: str, cfg: CollectConfig, workers: int = 1, progress: bool = True) -> int:
    """Collects the missing episodes of ``cfg`` into the store at ``root``; returns frames."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    store = EpisodeStore(root, store_meta(cfg))
    for stale in store.episode_dir.glob(".ep-*.tmp-*"):  # a worker killed mid-write
        stale.unlink()
    todo = sum(1 for i in range(cfg.episodes) if not store.path_for(i).exists())
    ctx = mp.get_context("spawn")  # a fresh GL context per worker
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_worker, args=(root, cfg, w, workers, queue, os.getpid()))
        for w in range(workers)
    ]
    from rich.progress import Progress

    # SIGTERM ends the driver through `finally`, which stops the workers; a finished episode is
    # already on disk and an unfinished one is never written, so a rerun resumes cleanly.
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    frames, running = 0, workers
    try:
        for p in procs:
            p.start()
        # Without a terminal (a background job's log) the bar draws nothing: log lines instead.
        lines = progress and not sys.stderr.isatty()
        log = _ProgressLog(todo, LOG_EVERY_S if lines else None)
        with Progress(disable=not progress or lines) as bar:
            job = bar.add_task("collecting episodes", total=todo)
            while running:
                item = queue.get()
                if item is None:
                    running -= 1
                    continue
                frames += int(item)
                bar.advance(job)
                log.episode(frames)
        log.finish(frames)
        for p in procs:
            p.join()
            if p.exitcode != 0:
                raise RuntimeError(f"a collection worker failed with exit code {p.exitcode}")
    finally:
        signal.signal(signal.SIGTERM, previous)
        for p in procs:
            if p.is_alive():
                p.terminate()
                p.join(timeout=10)
    return frames


LOG_EVERY_S = 60.0


class _ProgressLog:
    """Progress as plain lines on stderr, at most one per ``every_s`` seconds (None: silent)."""

    def __init__(self, total: int, every_s: float | None) -> None:
        self.total, self.every_s = total, every_s
        self.done = 0
        self.t0 = self.last = time.monotonic()

    def episode(self, frames: int) -> None:
        self.done += 1
        if self.every_s is not None and time.monotonic() - self.last >= self.every_s:
            self._line(frames)

    def finish(self, frames: int) -> None:
        if self.every_s is not None:
            self._line(frames)

    def _line(self, frames: int) -> None:
        self.last = time.monotonic()
        minutes = (self.last - self.t0) / 60.0
        rate = self.done / max(minutes, 1e-9)
        print(
            f"collected {self.done}/{self.total} episodes ({frames} frames) in "
            f"{minutes:.1f} min, {rate:.1f} episodes/min",
            file=sys.stderr,
            flush=True,
        )


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")
