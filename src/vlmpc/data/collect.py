"""Training-data collection in any registered world with a mix of policies.

Episode ``i`` of a collection is fully determined by ``(seed, i)``: its task (uniform over the
world's tasks), its policy (the world's scripted one with probability ``scripted_fraction``, else
its random explorer: `vlmpc.worlds.World.collect_policy`), its start state and its noise.
Collection is resumable: finished episodes are files (written atomically), and a rerun skips every
index whose file exists. Workers take the indices ``i ≡ w (mod workers)``.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vlmpc.data.episodes import Episode, EpisodeStore
from vlmpc.interrupts import stop_on_sigterm
from vlmpc.types import ActionSpace, Observation
from vlmpc.worlds import CollectPolicy, default_world, get_world


@dataclass(frozen=True)
class CollectConfig:
    """What to collect.

    Attributes:
        episodes: total number of episodes (indices 0..episodes-1).
        world: a registered world that can collect (`World.can_collect`).
        length: actions per episode (frames = length + 1).
        scripted_fraction: share of episodes driven by the noisy scripted solver.
        seed: base seed; episode i uses seed (seed, i).
        image_size: observation side in pixels.
        quality: render quality preset of the env (RoboDesk only).
        policies: "standard" (the world's registered policy) or a mix of the world's
            `MIXES` (RoboDesk: "presses-pauses", `vlmpc.worlds.robodesk.collect`).
    """

    episodes: int = 400
    length: int = 20
    scripted_fraction: float = 0.6
    seed: int = 0
    image_size: int = 64
    quality: str = "fast"
    world: str = field(default_factory=default_world)
    policies: str = "standard"

    def __post_init__(self) -> None:
        spec = get_world(self.world, "--env")
        if not spec.can_collect:
            raise ValueError(f"the {self.world} world has no collection policies")
        if not 32 <= self.image_size <= 512:
            raise ValueError(f"image_size must be in [32, 512], got {self.image_size}")
        if self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")
        if not 2 <= self.length <= 500:
            raise ValueError(f"length must be in [2, 500], got {self.length}")
        if not 0.0 <= self.scripted_fraction <= 1.0:
            raise ValueError(f"scripted_fraction must be in [0, 1], got {self.scripted_fraction}")
        known = ("standard", *policy_mixes(self.world))
        if self.policies not in known:
            raise ValueError(
                f"policies must be one of {', '.join(known)} for {self.world}, "
                f"got {self.policies!r}"
            )


def policy_mixes(
    world: str,
) -> dict[str, Callable[[str, bool, np.random.Generator], CollectPolicy]]:
    """The named collection mixes of ``world`` (empty for most worlds)."""
    return dict(get_world(world).policy_mixes())


def collect_episode(env_for: Callable[[str], Any], cfg: CollectConfig, index: int) -> Episode:
    """Records episode ``index`` (deterministic in (cfg.seed, index))."""
    spec = get_world(cfg.world)
    rng = np.random.default_rng([cfg.seed, index])
    task = spec.tasks[int(rng.integers(len(spec.tasks)))]
    scripted = bool(rng.random() < cfg.scripted_fraction)
    env = env_for(task)
    obs = env.reset(seed=int(rng.integers(2**31)))
    if cfg.policies == "standard":
        policy = spec.collect_policy(task=task, scripted=scripted, rng=rng)
    else:
        policy = policy_mixes(cfg.world)[cfg.policies](task, scripted, rng)
    return _record(env, obs, policy.act, cfg.length, (task, index, policy.name), spec.action_space)


def _record(
    env: object,
    obs: Observation,
    act: Callable[[Observation], np.ndarray],
    length: int,
    meta: tuple[str, int, str],
    space: ActionSpace,
) -> Episode:
    """Steps ``env`` from ``obs`` with ``act`` for ``length`` steps; meta = (task, seed, policy)."""
    frames, actions, states = [obs.image], [], [obs.state]
    for _ in range(length):
        action = act(obs)
        out = env.step(action)  # type: ignore[attr-defined]
        obs = out.observation
        # the action the world applied (after clipping), where it reports one
        actions.append(out.info.get("action", space.clip(space.validate(action))[0]))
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
        action_names=space.names,
    )


def store_meta(cfg: CollectConfig) -> dict[str, object]:
    spec = get_world(cfg.world)
    space = spec.action_space
    return {
        "world": cfg.world,
        "image_size": cfg.image_size,
        **({"quality": cfg.quality} if spec.render_quality else {}),
        **({"policies": cfg.policies} if cfg.policies != "standard" else {}),
        "action_names": list(space.names),
        "action_low": list(space.low),
        "action_high": list(space.high),
    }


def _worker(
    root: str, cfg: CollectConfig, worker: int, workers: int, queue: object, parent: int
) -> None:
    store = EpisodeStore(root)
    spec = get_world(cfg.world)
    envs: dict[str, Any] = {}

    def env_for(task: str) -> Any:
        if task not in envs:
            envs[task] = spec.make_env(task=task, image_size=cfg.image_size, quality=cfg.quality)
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
    frames, running = 0, workers
    with stop_on_sigterm():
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
