"""On-disk episode format for predictor training data.

Layout of a store (format version 2; version 1 stores stay readable and writable)::

    ROOT/
      meta.json              {"format_version": 2, "world": "robodesk", "image_size": 64,
                              "action_names": [...], "action_low": [...], "action_high": [...]}
      episodes/
        ep-000000/           one episode (version 2), written atomically (tmp dir + rename)
          frames.npy  actions.npy  states.npy  info.json
        ep-000001.npz        one episode (version 1: ``np.savez_compressed``)
        ...

Arrays (both versions):

    frames   (L+1, H, W, 3) uint8    frames[0] is the frame before actions[0]
    actions  (L, A) float32          actions[i] takes frames[i] to frames[i+1]
    states   (L+1, S) float64        simulator state with each frame (S = 0 for imported data)
    task, policy, seed, action_names in info.json (version 2) or 0-d / 1-d arrays (version 1)

Version 2 keeps the arrays as plain uncompressed ``.npy`` so that ``EpisodeStore.load(...,
mmap=True)`` memory-maps them: a training set larger than RAM is read from disk page by page as
batches touch it (the page cache keeps what is hot), instead of being decompressed wholly into
RAM. It costs disk (64x64 frames compress about 2-3x in npz), not time: a batch reads ~100 KB.
A store is written in its own version, so an old collection resumes in the old format.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from vlmpc.atomic import atomic_write

FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)


@dataclass
class Episode:
    """One recorded episode (see module docstring for shapes)."""

    frames: np.ndarray
    actions: np.ndarray
    states: np.ndarray
    task: str
    seed: int
    policy: str
    action_names: tuple[str, ...]

    def __post_init__(self) -> None:
        if self.frames.dtype != np.uint8 or self.frames.ndim != 4 or self.frames.shape[-1] != 3:
            raise ValueError(
                f"Episode.frames must be uint8 (L+1, H, W, 3), got {self.frames.shape}"
            )
        length = self.actions.shape[0]
        if self.actions.ndim != 2 or self.frames.shape[0] != length + 1:
            raise ValueError(
                f"Episode needs L actions and L+1 frames, got {self.actions.shape} actions and "
                f"{self.frames.shape[0]} frames"
            )
        if self.states.shape[0] != length + 1:
            raise ValueError(f"Episode.states needs {length + 1} rows, got {self.states.shape[0]}")
        if self.actions.shape[1] != len(self.action_names):
            raise ValueError(
                f"Episode.actions has {self.actions.shape[1]} axes, "
                f"but {len(self.action_names)} names"
            )

    @property
    def length(self) -> int:
        return int(self.actions.shape[0])


def _atomic_write(path: Path, write: Any) -> None:
    """``write(file)`` into ``path`` atomically (`vlmpc.atomic`)."""

    def through_handle(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            write(f)

    atomic_write(path, through_handle)


class EpisodeStore:
    """A directory of episodes. Creating a store with ``meta`` writes (or checks) meta.json."""

    def __init__(self, root: Path | str, meta: dict[str, Any] | None = None) -> None:
        self.root = Path(root)
        self.episode_dir = self.root / "episodes"
        meta_path = self.root / "meta.json"
        if meta is not None:
            meta = {"format_version": FORMAT_VERSION, **meta}
            if meta_path.exists():
                existing = json.loads(meta_path.read_text())
                # an older store keeps its version (and file format) when appended to
                if {**existing, "format_version": FORMAT_VERSION} != meta:
                    raise ValueError(
                        f"store {self.root} already holds data with different metadata: "
                        f"{existing} != {meta}"
                    )
            else:
                self.episode_dir.mkdir(parents=True, exist_ok=True)
                payload = json.dumps(meta, indent=2).encode()
                _atomic_write(meta_path, lambda f: f.write(payload))
        if not meta_path.exists():
            raise FileNotFoundError(f"no episode store at {self.root} (missing meta.json)")
        self.meta: dict[str, Any] = json.loads(meta_path.read_text())
        self.version = self.meta.get("format_version")
        if self.version not in READABLE_VERSIONS:
            raise ValueError(
                f"store {self.root} has format_version {self.version}, "
                f"this vlmpc reads versions {READABLE_VERSIONS}"
            )

    def path_for(self, index: int) -> Path:
        suffix = ".npz" if self.version == 1 else ""
        return self.episode_dir / f"ep-{index:06d}{suffix}"

    def paths(self) -> list[Path]:
        """Every complete episode (npz files and npy directories; not half-written temps)."""
        found = [p for p in self.episode_dir.glob("ep-*") if p.suffix == ".npz" or p.is_dir()]
        return sorted(found, key=lambda p: p.stem)

    def write(self, index: int, episode: Episode) -> Path:
        """Writes episode ``index`` atomically; an interrupted write leaves no partial file."""
        path = self.path_for(index)
        if self.version != 1:
            _write_npy_dir(path, episode)
            return path
        arrays = {
            "frames": episode.frames,
            "actions": episode.actions.astype(np.float32),
            "states": episode.states.astype(np.float64),
            "task": np.array(episode.task),
            "policy": np.array(episode.policy),
            "seed": np.array(episode.seed, dtype=np.int64),
            "action_names": np.array(episode.action_names),
        }

        def save(f: Any) -> None:
            np.savez_compressed(f, **arrays)  # type: ignore[arg-type]

        _atomic_write(path, save)
        return path

    @staticmethod
    def load(path: Path | str, mmap: bool = False) -> Episode:
        """Reads one episode; with ``mmap`` the arrays of a version-2 episode are read-only
        memory maps (a version-1 npz is always decompressed into RAM)."""
        path = Path(path)
        if path.is_dir():
            return _load_npy_dir(path, mmap)
        try:
            with np.load(path, allow_pickle=False) as z:
                return Episode(
                    frames=z["frames"],
                    actions=z["actions"],
                    states=z["states"],
                    task=str(z["task"]),
                    seed=int(z["seed"]),
                    policy=str(z["policy"]),
                    action_names=tuple(str(n) for n in z["action_names"]),
                )
        except (OSError, KeyError, ValueError) as err:
            raise ValueError(f"corrupt or incompatible episode file {path}: {err}") from err

    def split(self, val_fraction: float = 0.1, seed: int = 0) -> tuple[list[Path], list[Path]]:
        """Deterministic train/validation split by a hash of the file name."""
        if not 0.0 <= val_fraction < 1.0:
            raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
        train: list[Path] = []
        val: list[Path] = []
        for path in self.paths():
            digest = hashlib.sha256(f"{seed}:{path.name}".encode()).digest()
            (val if digest[0] / 256.0 < val_fraction else train).append(path)
        return train, val


def _write_npy_dir(path: Path, episode: Episode) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    arrays: dict[str, np.ndarray] = {
        "frames": np.ascontiguousarray(episode.frames, dtype=np.uint8),
        "actions": np.ascontiguousarray(episode.actions, dtype=np.float32),
        "states": np.ascontiguousarray(episode.states, dtype=np.float64),
    }
    for name, arr in arrays.items():
        with open(tmp / f"{name}.npy", "wb") as f:
            np.save(f, arr, allow_pickle=False)
            f.flush()
            os.fsync(f.fileno())
    info = {
        "task": episode.task,
        "policy": episode.policy,
        "seed": int(episode.seed),
        "action_names": list(episode.action_names),
    }
    (tmp / "info.json").write_text(json.dumps(info))
    if path.exists():  # rewriting an episode: replace the old directory as a whole
        old = path.with_name(f".{path.name}.old-{os.getpid()}")
        os.replace(path, old)
        os.replace(tmp, path)
        shutil.rmtree(old)
    else:
        os.replace(tmp, path)


def _load_npy_dir(path: Path, mmap: bool) -> Episode:
    mode: Literal["r"] | None = "r" if mmap else None
    try:
        info = json.loads((path / "info.json").read_text())
        arrays = {
            name: np.load(path / f"{name}.npy", mmap_mode=mode, allow_pickle=False)
            for name in ("frames", "actions", "states")
        }
        return Episode(
            frames=arrays["frames"],
            actions=arrays["actions"],
            states=arrays["states"],
            task=str(info["task"]),
            seed=int(info["seed"]),
            policy=str(info["policy"]),
            action_names=tuple(str(n) for n in info["action_names"]),
        )
    except (OSError, KeyError, ValueError) as err:
        raise ValueError(f"corrupt or incompatible episode {path}: {err}") from err
