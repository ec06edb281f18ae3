"""The numbers of a report, from an eval run's episode files alone (`vlmpc.evaluation.report`).

Reads every ``RUN_DIR/episodes/<method>/<task>/seed*-inst*.json`` (the layout of
`vlmpc.evaluation.runner`), keeping note of the files that cannot be read
(`scan_episodes`, `load_episodes`); says which software versions the episodes ran on
(`version_lines`); and pools them into one `Row` per (method, task) and one "all" row per method
(`summarise`), with a 95 % Wilson interval on each success rate (`wilson_interval`); and says
which looks the episodes ran in (`appearance_lines`), with success per look (`look_rows`). The
report's tables, plots and files are written by `vlmpc.evaluation.report`, which re-exports
these names.
"""

from __future__ import annotations

import json
import math
import statistics
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "Z95",
    "CorruptEpisodeWarning",
    "EpisodeScan",
    "Row",
    "SeedSpread",
    "appearance_lines",
    "load_episodes",
    "look_label",
    "look_rows",
    "scan_episodes",
    "seed_spread",
    "summarise",
    "version_lines",
    "wilson_interval",
]

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; (0, 1) when n = 0."""
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, {n}], got {successes}")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the bounds
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


@dataclass
class Row:
    """The numbers of one (method, task) cell; task "all" pools a method's tasks."""

    method: str
    task: str
    episodes: int
    successes: int
    success_rate: float
    ci_low: float
    ci_high: float
    mean_time_to_success_s: float | None
    mean_steps_to_success: float | None
    planned_steps: int
    vlm_calls_per_step: float | None
    vlm_seconds_per_step: float | None
    vlm_seconds_per_call: float | None
    mean_reward: float | None = None


class CorruptEpisodeWarning(UserWarning):
    """Episode files of a run that could not be read and so count in no number."""


@dataclass
class EpisodeScan:
    """The episodes of a run and the episode files that could not be read.

    Attributes:
        episodes: every readable episode summary, in path order.
        corrupt: (path, what is wrong) for each file named like an episode (``seed*-inst*.json``)
            that is not valid JSON or holds no episode summary (no ``"success"`` key).
    """

    episodes: list[dict[str, Any]]
    corrupt: list[tuple[Path, str]]

    def corrupt_note(self) -> str | None:
        """One line naming how many files were left out and the first few; None when none."""
        if not self.corrupt:
            return None
        shown = "; ".join(f"{p.parent.name}/{p.name}: {why}" for p, why in self.corrupt[:3])
        more = f"; and {len(self.corrupt) - 3} more" if len(self.corrupt) > 3 else ""
        return (
            f"{len(self.corrupt)} corrupt episode file(s) left out of every number ({shown}{more})"
        )


def scan_episodes(run_dir: Path | str) -> EpisodeScan:
    """Reads every episode file of the run, keeping note of those that cannot be read."""
    episodes: list[dict[str, Any]] = []
    corrupt: list[tuple[Path, str]] = []
    for path in sorted(Path(run_dir).glob("episodes/*/*/seed*-inst*.json")):
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except OSError as err:
            corrupt.append((path, f"unreadable ({err.strerror or err})"))
            continue
        except ValueError as err:  # JSONDecodeError and UnicodeDecodeError: a torn or foreign file
            corrupt.append((path, f"not JSON ({str(err).splitlines()[0]})"))
            continue
        if isinstance(data, dict) and "success" in data:
            episodes.append(data)
        else:
            corrupt.append((path, "no episode summary (no 'success' key)"))
    return EpisodeScan(episodes, corrupt)


def load_episodes(run_dir: Path | str) -> list[dict[str, Any]]:
    """Every readable episode summary of the run, in path order.

    Files that cannot be read are left out with a :class:`CorruptEpisodeWarning` that counts them
    (:func:`scan_episodes` returns them instead).
    """
    scan = scan_episodes(run_dir)
    note = scan.corrupt_note()
    if note is not None:
        warnings.warn(f"{run_dir}: {note}", CorruptEpisodeWarning, stacklevel=2)
    return scan.episodes


def _versions_key(versions: dict[str, Any]) -> str:
    return ", ".join(f"{k} {v if v is not None else '(none)'}" for k, v in versions.items())


def version_lines(meta: dict[str, Any], episodes: Sequence[dict[str, Any]]) -> list[str]:
    """The report lines that say which software versions the episodes ran on.

    Episodes record ``"versions"`` (``vlmpc.versions.environment_versions()``); run.json holds
    the run's. One line when all episodes agree; a warning with one line per distinct set (and
    how many episodes ran on it) when they do not, since such numbers mix environments. Episodes
    and runs from before versions were recorded are said to record none.

    Args:
        meta: the run's run.json.
        episodes: the episode summaries of the report.

    Returns:
        Markdown list items.
    """
    groups: dict[str, int] = {}
    missing = 0
    for e in episodes:
        v = e.get("versions")
        if isinstance(v, dict) and v:
            key = _versions_key(v)
            groups[key] = groups.get(key, 0) + 1
        else:
            missing += 1
    run_versions = meta.get("versions")
    if not groups:
        if isinstance(run_versions, dict) and run_versions:
            return [f"- **Versions** (run.json): {_versions_key(run_versions)}"]
        return ["- **Versions**: not recorded (a run from before versions were recorded)"]
    tail = f"; {missing} older episode(s) record none" if missing else ""
    if len(groups) == 1:
        return [f"- **Versions**: {next(iter(groups))}{tail}"]
    lines = [
        f"- **Warning: the episodes ran on {len(groups)} different software versions**; "
        f"their numbers mix environments{tail}:"
    ]
    lines += [f"  - {n} episode(s): {key}" for key, n in groups.items()]
    return lines


def _mean(values: Sequence[float]) -> float | None:
    return sum(values) / len(values) if values else None


def _row(method: str, task: str, eps: Sequence[dict[str, Any]]) -> Row:
    n = len(eps)
    wins = [e for e in eps if e["success"]]
    k = len(wins)
    lo, hi = wilson_interval(k, n)
    steps = sum(int(e.get("planned_steps", 0)) for e in eps)
    calls = sum(int(e.get("vlm_calls", 0)) for e in eps)
    seconds = sum(float(e.get("vlm_seconds", 0.0)) for e in eps)
    return Row(
        method=method,
        task=task,
        episodes=n,
        successes=k,
        success_rate=k / n if n else 0.0,
        ci_low=lo,
        ci_high=hi,
        mean_time_to_success_s=_mean(
            [float(e["time_to_success_s"]) for e in wins if e.get("time_to_success_s") is not None]
        ),
        mean_steps_to_success=_mean(
            [
                float(e["first_success_step"])
                for e in wins
                if e.get("first_success_step") is not None
            ]
        ),
        planned_steps=steps,
        vlm_calls_per_step=calls / steps if steps else None,
        vlm_seconds_per_step=seconds / steps if steps else None,
        vlm_seconds_per_call=seconds / calls if calls else None,
        mean_reward=_mean([float(e["reward"]) for e in eps if e.get("reward") is not None]),
    )


def summarise(
    episodes: Sequence[dict[str, Any]],
    methods: Sequence[str] = (),
    tasks: Sequence[str] = (),
) -> list[Row]:
    """One row per (method, task), then one "all" row per method.

    Rows follow the order of ``methods`` and ``tasks`` (e.g. the run's config); methods or tasks
    not listed follow in first-seen order.
    """
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for e in episodes:
        groups.setdefault((e["method"], e["task"]), []).append(e)
    method_order = list(dict.fromkeys([*methods, *(m for m, _ in groups)]))
    task_order = list(dict.fromkeys([*tasks, *(t for _, t in groups)]))
    rows = [
        _row(m, t, groups[(m, t)]) for m in method_order for t in task_order if (m, t) in groups
    ]
    for m in method_order:
        mine = [e for e in episodes if e["method"] == m]
        if mine:
            rows.append(_row(m, "all", mine))
    return rows


def look_label(episode: dict[str, Any]) -> str:
    """The label of an episode's look ("default" for records from before looks were kept); a
    world whose instances carry their own tablecloth (ur5_table) is labelled by it."""
    look = episode.get("appearance")
    label = str(look.get("label") or "default") if isinstance(look, dict) else "default"
    if label == "default" and episode.get("tablecloth"):
        return f"tablecloth {episode['tablecloth']}"
    return label


def appearance_lines(episodes: Sequence[dict[str, Any]]) -> list[str]:
    """The report lines on the episodes' looks: which looks (and how many episodes each), how
    many goal images were re-rendered in the episode's look, how many episodes ran in another
    look than their goal images (warned), and how many goal images were resized."""
    counts: dict[str, int] = {}
    for e in episodes:
        counts[look_label(e)] = counts.get(look_label(e), 0) + 1
    looks = "; ".join(f"{label} ({n})" for label, n in counts.items())
    suites = list(
        dict.fromkeys(str(e["appearance_suite"]) for e in episodes if e.get("appearance_suite"))
    )
    lines = [f"- **Appearance**: {looks}" + (f" (suite {', '.join(suites)})" if suites else "")]
    rerendered = sum(1 for e in episodes if e.get("goal_rerendered"))
    if rerendered:
        lines.append(
            f"- Goal images re-rendered in the episode's look from the goal states: {rerendered} "
            "episode(s)"
        )
    warned = [e for e in episodes if e.get("appearance_warning")]
    if warned:
        lines.append(
            f"- **Warning: {len(warned)} episode(s) ran in another look than their goal images** "
            f"(e.g. {warned[0]['appearance_warning']})"
        )
    resized = [e for e in episodes if e.get("goal_resized_from")]
    if resized:
        e = resized[0]
        lines.append(
            f"- **Warning: {len(resized)} episode(s) had their goal image resized** for the pixel "
            f"cost (e.g. {e['goal_resized_from']} -> {e.get('goal_resized_to')})"
        )
    return lines


def look_rows(
    episodes: Sequence[dict[str, Any]],
    methods: Sequence[str] = (),
    tasks: Sequence[str] = (),
) -> list[tuple[str, Row]]:
    """(look label, row) for every look of the episodes: `summarise` within each look."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for e in episodes:
        groups.setdefault(look_label(e), []).append(e)
    return [(label, r) for label, eps in groups.items() for r in summarise(eps, methods, tasks)]


@dataclass(frozen=True)
class SeedSpread:
    """Success of one (method, task) cell under each planner seed (task "all" pools tasks).

    Attributes:
        seeds: the planner seeds, sorted.
        successes / episodes: per seed, in the order of ``seeds``.
        mean / std: mean and sample standard deviation (n − 1) of the per-seed success rates;
            ``std`` is None for a single seed.
    """

    method: str
    task: str
    seeds: tuple[int, ...]
    successes: tuple[int, ...]
    episodes: tuple[int, ...]
    mean: float
    std: float | None


def _spread(method: str, task: str, eps: Sequence[dict[str, Any]]) -> SeedSpread:
    seeds = tuple(sorted({int(e["seed"]) for e in eps}))
    wins = tuple(sum(bool(e["success"]) for e in eps if int(e["seed"]) == s) for s in seeds)
    counts = tuple(sum(int(e["seed"]) == s for e in eps) for s in seeds)
    rates = [k / n for k, n in zip(wins, counts, strict=True)]
    std = statistics.stdev(rates) if len(rates) > 1 else None
    return SeedSpread(method, task, seeds, wins, counts, statistics.fmean(rates), std)


def seed_spread(
    episodes: Sequence[dict[str, Any]],
    methods: Sequence[str] = (),
    tasks: Sequence[str] = (),
) -> list[SeedSpread]:
    """Per-seed success of every (method, task) and of each method's "all", in `summarise`'s
    order: how much the planner seed alone moves a success rate (VP² runs several)."""
    return [
        _spread(r.method, r.task, [e for e in episodes if _in_cell(e, r.method, r.task)])
        for r in summarise(episodes, methods, tasks)
    ]


def _in_cell(episode: dict[str, Any], method: str, task: str) -> bool:
    return episode["method"] == method and (task == "all" or episode["task"] == task)
