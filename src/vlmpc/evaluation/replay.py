"""Re-executing a recorded episode without its planner: what `vlmpc replay` runs.

An episode summary (`vlmpc.evaluation.record`, version 2) keeps each executed action exactly
(``action_exact``), the SHA-256 of the state after each step (``state_sha256``) and the
``world_request`` its world was built from. `replay_record` rebuilds that world (no predictor,
no VLM, no planner), checks that the rebuilt instance is the recorded one (``instance_sha256``),
resets to the instance's start, executes the recorded actions in order (the zero-action step
first, as `vlmpc.control.run_episode` does) and compares the state hash after every step. All
recorded steps are executed even after a divergence, so the replayed outcome can be compared
with the recorded one.

Version-1 summaries hold only actions rounded to 5 decimals and no state hashes: they are
refused unless ``rounded`` is set, and then only the success of each step can be compared.
``rounded`` on a version-2 summary replays the rounded actions against the exact run's hashes
(how far rounding alone moves an episode).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from vlmpc.evaluation.record import SUMMARY_VERSION, state_hash
from vlmpc.vlm.factory import reads_boxes

__all__ = [
    "ReplayError",
    "ReplayResult",
    "load_record",
    "replay_file",
    "replay_observations",
    "replay_record",
]


class ReplayError(ValueError):
    """A file that cannot be replayed (missing, not an episode record, no exact actions, ...)."""


@dataclass(frozen=True)
class ReplayResult:
    """How a replay compared with its record.

    Attributes:
        steps: env steps replayed (the zero-action step included).
        rounded: the rounded actions were replayed, not the exact ones.
        hashed: states were compared by hash (False: a version-1 record, success only).
        first_divergence: the first step whose state (or, unhashed, success) differs, or None.
        recorded_hash, replayed_hash: the state hashes at ``first_divergence``.
        recorded_success, replayed_success: the episode's success (any step) in each.
    """

    steps: int
    rounded: bool
    hashed: bool
    first_divergence: int | None
    recorded_hash: str | None
    replayed_hash: str | None
    recorded_success: bool
    replayed_success: bool

    @property
    def identical(self) -> bool:
        return self.first_divergence is None

    def line(self) -> str:
        """The one-line verdict `vlmpc replay` prints."""
        what = "rounded" if self.rounded else "exact"
        compared = "state hash" if self.hashed else "each step's success: no state hashes recorded"
        outcome = f"success recorded {self.recorded_success}, replayed {self.replayed_success}"
        if self.identical:
            return (
                f"identical over {self.steps} steps ({what} actions; compared by {compared}); "
                f"{outcome}"
            )
        if self.hashed:
            detail = f"state hash {self.recorded_hash} != {self.replayed_hash}"
        else:
            detail = "the step's success differs (no state hashes in the record)"
        return (
            f"first diverges at step {self.first_divergence}: {detail}; {outcome} ({what} actions)"
        )


def load_record(path: Path | str) -> tuple[Path, dict[str, Any]]:
    """The episode summary in ``path`` (a file, or a `vlmpc run --out` folder holding
    ``episode.json``) and the file it came from; ReplayError when it is none."""
    where = Path(path)
    if where.is_dir():
        where = where / "episode.json"
    if not where.is_file():
        raise ReplayError(f"EPISODE {path}: no such file")
    try:
        data = json.loads(where.read_text(encoding="utf-8"))
    except OSError as err:
        raise ReplayError(f"EPISODE {where}: unreadable ({err.strerror or err})") from None
    except ValueError as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ReplayError(f"EPISODE {where}: not an episode record (not JSON: {first})") from None
    records = data.get("records") if isinstance(data, dict) else None
    if (
        not isinstance(data, dict)
        or "env" not in data
        or not isinstance(records, list)
        or not records
        or not all(isinstance(r, dict) and "action" in r for r in records)
    ):
        raise ReplayError(
            f"EPISODE {where}: not an episode record (no 'env' and per-step 'records' with "
            "actions; `vlmpc run --out` writes episode.json, `vlmpc eval` "
            "episodes/<method>/<task>/seed<S>-inst<J>.json)"
        )
    version = data.get("format_version", 1)
    if not isinstance(version, int) or version > SUMMARY_VERSION:
        raise ReplayError(
            f"EPISODE {where}: format_version {version!r}; this vlmpc reads versions 1 to "
            f"{SUMMARY_VERSION}"
        )
    if [r.get("step") for r in records] != list(range(len(records))):
        raise ReplayError(f"EPISODE {where}: its records are not steps 0, 1, 2, ... in order")
    return where, data


def _actions(record: dict[str, Any], rounded: bool, where: Path) -> list[np.ndarray]:
    rows = record["records"]
    if not rounded:
        if not all("action_exact" in r for r in rows):
            version = record.get("format_version", 1)
            raise ReplayError(
                f"EPISODE {where}: a version-{version} record without exact actions (only "
                "actions rounded to 5 decimals, which can diverge where the run did not); "
                "replay the rounded actions with --rounded"
            )
        return [np.asarray(r["action_exact"], dtype=r.get("action_dtype", "float64")) for r in rows]
    actions = []
    for r in rows:
        if any(v is None for v in r["action"]):
            raise ReplayError(f"EPISODE {where}: step {r['step']} has a non-finite action")
        actions.append(np.asarray(r["action"], dtype=np.float64))
    return actions


def _requests(record: dict[str, Any], goals_dir: str | None) -> list[Any]:
    """The WorldRequests that may rebuild the record's world, most likely first."""
    from vlmpc.worlds import WorldRequest

    known = {f.name for f in fields(WorldRequest)}
    given = record.get("world_request")
    if isinstance(given, dict):
        unknown = sorted(set(given) - known)
        if unknown:
            raise ReplayError(
                f"the record's world_request has fields this vlmpc does not know: {unknown}"
            )
        candidates = [dict(given)]
    else:  # version 1: what the summary says, the instance's own instruction first
        base = {
            "task": record.get("task"),
            "instance": record.get("instance", 0),
            "goals_dir": record.get("goals_dir"),
            "oracle": reads_boxes(str(record.get("vlm", "oracle"))),
            "quality": record.get("quality", "fast"),
            "image_size": record.get("image_size"),
            "predictor": record.get("predictor")
            if record.get("predictor") in ("dmvfn", "simulator")
            else "dmvfn",
        }
        candidates = [{**base, "instruction": None}]
        if record.get("instruction") is not None:
            candidates.append({**base, "instruction": record["instruction"]})
    if goals_dir is not None:
        candidates = [{**c, "goals_dir": goals_dir} for c in candidates]
    return [WorldRequest(**c) for c in candidates]


def _build(record: dict[str, Any], goals_dir: str | None, where: Path) -> Any:
    """The rebuilt world of the record, checked against its ``instance_sha256``."""
    from vlmpc.evaluation.describe import instance_identity
    from vlmpc.worlds import get_world

    try:
        spec = get_world(str(record["env"]), "the record's env")
    except ValueError as err:
        raise ReplayError(f"EPISODE {where}: {err}") from None
    recorded = record.get("instance_sha256")
    found = None
    for request in _requests(record, goals_dir):
        try:
            built = spec.build(request)
        except Exception as err:  # the world's own errors (missing goal file, ...): one line
            text = str(err).splitlines()[0] if str(err) else ""
            raise ReplayError(
                f"cannot rebuild the world of {where}: {type(err).__name__}: {text}"
            ) from None
        found = instance_identity(built.start, built.task)
        if recorded is None or found == recorded:
            return built
        built.env.close()
    raise ReplayError(
        f"the instance rebuilt for {where} is not the recorded one (instance_sha256 {recorded} "
        f"recorded, {found} rebuilt): pass --goals with the goal folder the episode ran on"
    )


def replay_record(
    record: dict[str, Any],
    goals_dir: str | None = None,
    *,
    rounded: bool = False,
    where: Path | str = "the record",
) -> ReplayResult:
    """Re-executes ``record`` (an episode summary) and compares it step by step.

    Args:
        record: the summary, as `load_record` returns it.
        goals_dir: the goal folder instead of the recorded one.
        rounded: replay the rounded actions (required for version-1 records).
        where: the record's file, for messages.
    """
    where = Path(where)
    actions = _actions(record, rounded, where)
    rows = record["records"]
    hashed = all("state_sha256" in r for r in rows)
    built = _build(record, goals_dir, where)
    env = built.env
    first: int | None = None
    mine: str | None = None
    successes: list[bool] = []
    try:
        env.reset(state=built.start)
        for row, action in zip(rows, actions, strict=True):
            outcome = env.step(action)
            successes.append(bool(outcome.success))
            if first is not None:
                continue
            if hashed:
                now = state_hash(outcome.observation.state)
                if now != row["state_sha256"]:
                    first, mine = row["step"], now
            elif bool(row.get("success")) != successes[-1]:
                first = row["step"]
    finally:
        env.close()
    return ReplayResult(
        steps=len(rows),
        rounded=rounded,
        hashed=hashed,
        first_divergence=first,
        recorded_hash=rows[first]["state_sha256"] if hashed and first is not None else None,
        replayed_hash=mine,
        recorded_success=bool(record.get("success")),
        replayed_success=any(successes),
    )


def replay_file(
    path: Path | str, goals_dir: str | None = None, *, rounded: bool = False
) -> ReplayResult:
    """`replay_record` of the episode summary in ``path`` (see `load_record`)."""
    where, record = load_record(path)
    return replay_record(record, goals_dir, rounded=rounded, where=where)


def replay_observations(
    record: dict[str, Any], goals_dir: str | None = None, *, where: Path | str = "the record"
) -> tuple[list[Any], Any]:
    """The observations of a recorded episode, re-executed in its rebuilt world (what
    `vlmpc view` shows): the reset observation, then one per recorded step.

    The exact actions where the record has them, else the rounded ones.

    Returns:
        the `vlmpc.types.Observation`s (steps + 1) and the rebuilt instance's `Task`.
    """
    where = Path(where)
    rounded = not all("action_exact" in r for r in record["records"])
    actions = _actions(record, rounded, where)
    built = _build(record, goals_dir, where)
    env = built.env
    try:
        observations = [env.reset(state=built.start)]
        observations += [env.step(action).observation for action in actions]
    finally:
        env.close()
    return observations, built.task
