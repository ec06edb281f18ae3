"""The benchmark harness behind `vlmpc eval`: many episodes, resumable, parallel.

A run is a grid of jobs (method × task × seed × instance) under the VP² protocol (REFERENCE.md
§1): reset to the instance's start state, one zero-action step, 14 planned steps; success if any
recorded state succeeds. A suite is a registered world (`vlmpc.worlds`) and takes its defaults
(the block board, e.g., runs language instructions for at most 200 env steps). An episode stops
at its first successful state (the same success as running to the limit, in less time) or when
φ_s says the task is done.
Layout::

    RUN_DIR/run.json                                  config, exact commands, machine
    RUN_DIR/log.jsonl                                 one line per event (start, done, error)
    RUN_DIR/episodes/<method>/<task>/seed<S>-inst<J>.json   one summary per finished episode
    RUN_DIR/vlm_cache/                                shared VLM reply cache (network VLMs)
    RUN_DIR/vlm_slots/                                lock files of the VLM call cap

Resumption: an episode file is written only when its episode has finished, atomically (temporary
file in the same directory, fsync, rename), by the driver process. A rerun with the same
configuration skips every job whose file exists and parses, so an interrupted run loses no
finished episode and repeats none; ``run.json`` refuses a rerun whose episode-defining fields
differ, except a larger ``--instances`` (the run grows; its finished episodes stay valid). A
failed episode is logged and left without a file, so the next run retries it.

Parallelism (`vlmpc.evaluation.parallel`): ``workers`` local processes (spawned, each with
``threads`` torch threads) or a Ray cluster (``ray_address``, the optional extra ``vlmpc[ray]``;
"local" starts one on this machine). Workers return summaries and the driver writes them, so
only the VLM cache needs a shared filesystem. The cap on concurrent VLM calls is a set of
``vlm_concurrency`` lock files (``flock``) under RUN_DIR/vlm_slots: exact across the processes
of one machine, and across a cluster only if RUN_DIR is on a filesystem with working ``flock``
(else it caps per node).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import platform
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from vlmpc.atomic import write_json_atomic
from vlmpc.evaluation.options import (
    RunOptions,
    did_you_mean,
    options_of,
    resolve_options,
    run_appearance,
)
from vlmpc.evaluation.parallel import init_worker, run_pool, run_ray
from vlmpc.interrupts import stop_on_sigterm
from vlmpc.versions import environment_versions
from vlmpc.vlm.factory import is_local
from vlmpc.worlds import default_world, get_world

__all__ = [
    "EVAL_VERSION",
    "EvalConfig",
    "FileSemaphore",
    "Job",
    "episode_path",
    "machine_info",
    "pending_jobs",
    "plan_jobs",
    "read_episode",
    "run_eval",
    "suite_tasks",
    "write_json_atomic",
]

EVAL_VERSION = 1
# Fields that only say how a run executes; they may change between a run and its resumption.
EXECUTION_FIELDS = (
    "workers",
    "ray_address",
    "vlm_concurrency",
    "threads",
    "device",
    "vlm_log",
    "view",
)


@dataclass(frozen=True)
class EvalConfig(RunOptions):
    """A benchmark run: a grid of episodes sharing one set of `RunOptions`.

    Attributes:
        suite: the world (`vlmpc.worlds.world_names`).
        tasks: tasks of the suite to run.
        instances: goal instances per task, j = first_instance … first_instance + instances − 1
            (VP²: 30).
        first_instance: the first instance j (instances 0–9 are the tuning set: a report set
            starts at 10).
        seeds: planner seeds S (VP²: 1–4).
        methods: `vlmpc.config.METHODS` to compare.
        workers: local worker processes (1 = run in this process).
        ray_address: Ray cluster address ("local" for a local instance), or None.
        vlm_concurrency: at most this many VLM calls at once across all workers.
        threads: torch threads per worker.

    The `RunOptions` fields are those of every episode (None takes the suite's world default,
    resolved here so that run.json records it).
    """

    suite: str = field(default_factory=default_world)
    tasks: tuple[str, ...] = ()
    instances: int = 30
    first_instance: int = 0
    seeds: tuple[int, ...] = (1,)
    methods: tuple[str, ...] = ("vlmpc",)
    workers: int = 1
    ray_address: str | None = None
    vlm_concurrency: int = 4
    threads: int = 1

    def __post_init__(self) -> None:
        from vlmpc.config import METHODS

        spec = get_world(self.suite, "--suite")
        unknown = [t for t in self.tasks if t not in spec.tasks]
        if not self.tasks or unknown:
            hint = did_you_mean(unknown[0], spec.tasks) if unknown else ""
            raise ValueError(
                f"--tasks must be a non-empty subset of {spec.tasks}, got {self.tasks}{hint}"
            )
        odd = [m for m in self.methods if m not in METHODS]
        if not self.methods or odd:
            hint = did_you_mean(odd[0], METHODS) if odd else ""
            raise ValueError(f"--method must be among {METHODS}, got {self.methods}{hint}")
        resolve_options(self, spec, self.methods)
        if not self.seeds:
            raise ValueError("--seeds must name at least one seed")
        for name, low in (
            ("instances", 1),
            ("first_instance", 0),
            ("workers", 1),
            ("vlm_concurrency", 1),
            ("threads", 1),
        ):
            value = getattr(self, name)
            if value < low:
                raise ValueError(f"--{name.replace('_', '-')} must be >= {low}, got {value}")
        if self.view is not None and (self.workers > 1 or self.ray_address is not None):
            raise ValueError(
                "--view shows the episodes of one worker: use --workers 1 without "
                f"--ray-address (got --workers {self.workers}"
                + (f" --ray-address {self.ray_address})" if self.ray_address else ")")
            )

    def episode_fields(self) -> dict[str, Any]:
        """The fields that define the episodes (what a resumed run must share)."""
        return {k: v for k, v in asdict(self).items() if k not in EXECUTION_FIELDS}


def suite_tasks(suite: str) -> tuple[str, ...]:
    """Every task of a suite (a registered world)."""
    return get_world(suite, "--suite").tasks


@dataclass(frozen=True, order=True)
class Job:
    """One episode of the grid."""

    method: str
    task: str
    seed: int
    instance: int

    @property
    def name(self) -> str:
        return f"{self.method}/{self.task}/seed{self.seed}-inst{self.instance}"


def plan_jobs(config: EvalConfig) -> list[Job]:
    """Every job of the run, ordered by seed, instance, method, task.

    Instance-major, so that a run stopped early (or a report read while it runs) holds about the
    same number of episodes in every (method, task) cell.
    """
    return [
        Job(m, t, s, j)
        for s in config.seeds
        for j in range(config.first_instance, config.first_instance + config.instances)
        for m in config.methods
        for t in config.tasks
    ]


def episode_path(run_dir: Path, job: Job) -> Path:
    return run_dir / "episodes" / job.method / job.task / f"seed{job.seed}-inst{job.instance}.json"


def read_episode(path: Path) -> dict[str, Any] | None:
    """The summary in ``path``, or None if it is missing or unreadable (then the job reruns)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and "success" in data else None


def pending_jobs(run_dir: Path, jobs: Sequence[Job]) -> list[Job]:
    """The jobs without a finished episode file."""
    return [j for j in jobs if read_episode(episode_path(run_dir, j)) is None]


def machine_info() -> dict[str, Any]:
    """What ran the episodes: host, OS, CPU count, Python, torch and its devices."""
    import torch

    info: dict[str, Any] = {
        "host": platform.node(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
    }
    return info


class FileSemaphore:
    """At most ``slots`` holders at once across processes: one ``flock``ed file per slot.

    Use ``with semaphore():`` around each guarded call. A holder killed mid-call releases its
    slot with its file descriptor.
    """

    def __init__(self, directory: Path | str, slots: int, poll_s: float = 0.02) -> None:
        if slots < 1:
            raise ValueError(f"FileSemaphore.slots must be >= 1, got {slots}")
        self.directory = Path(directory)
        self.slots = slots
        self.poll_s = poll_s

    @contextlib.contextmanager
    def __call__(self) -> Iterator[int]:
        self.directory.mkdir(parents=True, exist_ok=True)
        while True:
            for k in range(self.slots):
                fd = os.open(self.directory / f"slot{k}.lock", os.O_CREAT | os.O_RDWR, 0o644)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    os.close(fd)
                    continue
                try:
                    yield k
                finally:
                    fcntl.flock(fd, fcntl.LOCK_UN)
                    os.close(fd)
                return
            time.sleep(self.poll_s)


@dataclass
class JobSpec:
    """What a worker needs to run one job (picklable)."""

    job: Job
    config: dict[str, Any]
    run_dir: str


def _episode_config(config: EvalConfig, job: Job, run_dir: Path) -> dict[str, Any]:
    network = not is_local(str(config.vlm))
    return {
        **options_of(config),
        "env": config.suite,
        "task": job.task,
        "method": job.method,
        "instance": job.instance,
        "seed": job.seed,
        "vlm_cache": str(run_dir / "vlm_cache") if network else None,
    }


def execute_job(
    spec: JobSpec, slots: int = 4, observe: Callable[[Any], Sequence[Any]] | None = None
) -> dict[str, Any]:
    """Runs one episode (in whatever process calls it) and returns its summary.

    Args:
        spec: the job.
        slots: the cap on concurrent VLM calls.
        observe: the `vlmpc.control.StepObserver`s of a built episode (the viewer of
            ``--view``, in the driver's process), or None.
    """
    from vlmpc.evaluation.compose import EpisodeConfig, build_episode
    from vlmpc.evaluation.record import play

    config = EpisodeConfig(**spec.config)
    network = not is_local(str(config.vlm))  # the oracle and the synthetic VLM: no cap needed
    limiter = FileSemaphore(Path(spec.run_dir) / "vlm_slots", slots) if network else None
    episode = build_episode(config, vlm_limiter=limiter)
    try:
        observers = observe(episode) if observe is not None else ()
        summary = play(episode, None, figures=False, plans=False, observers=observers)
    finally:
        episode.close()
    summary["worker"] = {"host": platform.node(), "pid": os.getpid()}
    return summary


class RunLog:
    """Appends one JSON line per event to RUN_DIR/log.jsonl."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def write(self, event: str, **data: Any) -> None:
        record = {"time": datetime.now(UTC).isoformat(timespec="seconds"), "event": event, **data}
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(json.dumps(record) + "\n")


def _prepare(run_dir: Path, config: EvalConfig, command: Sequence[str]) -> None:
    """Writes run.json, or checks that an existing one describes the same episodes."""
    path = run_dir / "run.json"
    now = datetime.now(UTC).isoformat(timespec="seconds")
    invocation = {
        "time": now,
        "command": list(command),
        "execution": {k: getattr(config, k) for k in EXECUTION_FIELDS},
    }
    if path.exists():
        meta = json.loads(path.read_text(encoding="utf-8"))
        old = meta.get("config", {})
        new = config.episode_fields()
        diff = [k for k in new if _jsonable(new[k]) != _old_value(old, k)]
        # more instances of the same episodes extend a run: the finished ones stay valid
        if diff == ["instances"] and int(new["instances"]) > int(old.get("instances", 0)):
            meta["config"]["instances"] = new["instances"]
            diff = []
        if diff:
            k = diff[0]
            raise ValueError(
                f"{run_dir} holds a run with {k}={old.get(k)!r}, not {new[k]!r}; resume it with "
                "the same options or choose another --out"
            )
        meta.setdefault("invocations", []).append(invocation)
    else:
        meta = {
            "format_version": EVAL_VERSION,
            "config": _jsonable(config.episode_fields()),
            "command": list(command),
            "machine": machine_info(),
            "versions": environment_versions(),
            "appearance": run_appearance(config),
            "created": now,
            "invocations": [invocation],
        }
    write_json_atomic(path, meta)
    for stale in run_dir.glob("episodes/*/*/.*.tmp-*"):
        stale.unlink(missing_ok=True)  # left by a run killed while writing


def _old_value(old: dict[str, Any], key: str) -> Any:
    """A recorded field, or its default when the run predates the field."""
    if key in old:
        return old[key]
    f = EvalConfig.__dataclass_fields__[key]
    default = f.default_factory() if callable(f.default_factory) else f.default
    return _jsonable(default)


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value))


@dataclass
class EvalProgress:
    """What ``run_eval`` did."""

    total: int
    skipped: int
    done: list[Job] = field(default_factory=list)
    failed: list[tuple[Job, str]] = field(default_factory=list)


def run_eval(
    run_dir: Path | str,
    config: EvalConfig,
    command: Sequence[str] | None = None,
    on_done: Callable[[Job, dict[str, Any]], None] | None = None,
    runner: Callable[[JobSpec, int], dict[str, Any]] = execute_job,
) -> EvalProgress:
    """Runs every job of ``config`` that has no episode file yet under ``run_dir``.

    Args:
        run_dir: the run directory (created).
        config: the run.
        command: the exact command line, recorded in run.json (default ``sys.argv``).
        on_done: called in the driver after each episode file is written.
        runner: runs one job and returns its summary (tests inject a fake one).
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    _prepare(run_dir, config, command if command is not None else sys.argv)
    log = RunLog(run_dir / "log.jsonl")
    jobs = plan_jobs(config)
    todo = pending_jobs(run_dir, jobs)
    progress = EvalProgress(len(jobs), len(jobs) - len(todo))
    log.write("run_start", total=len(jobs), pending=len(todo), pid=os.getpid())
    specs = [JobSpec(j, _episode_config(config, j, run_dir), str(run_dir)) for j in todo]

    def finish(job: Job, summary: dict[str, Any] | None, error: str | None) -> None:
        if summary is None:
            progress.failed.append((job, error or "unknown error"))
            log.write("episode_error", job=job.name, error=error)
            return
        write_json_atomic(episode_path(run_dir, job), summary)
        progress.done.append(job)
        log.write("episode_done", job=job.name, success=summary["success"])
        if on_done is not None:
            on_done(job, summary)

    try:
        with stop_on_sigterm():
            _dispatch(specs, config, runner, finish, log)
    except KeyboardInterrupt as stop:
        log.write("run_interrupted", done=len(progress.done), signal=str(stop) or "SIGINT")
        raise
    log.write("run_end", done=len(progress.done), failed=len(progress.failed))
    return progress


def _dispatch(
    specs: list[JobSpec],
    config: EvalConfig,
    runner: Callable[[JobSpec, int], dict[str, Any]],
    finish: Callable[[Job, dict[str, Any] | None, str | None], None],
    log: RunLog,
) -> None:
    if config.ray_address is not None:
        run_ray(specs, config, runner, finish, log)
    elif config.workers == 1:
        init_worker(config.threads)
        for spec in specs:
            log.write("episode_start", job=spec.job.name)
            try:
                summary = runner(spec, config.vlm_concurrency)
            except Exception as err:  # one bad episode must not end the run
                finish(spec.job, None, f"{type(err).__name__}: {err}")
            else:
                finish(spec.job, summary, None)
    else:
        run_pool(specs, config, runner, finish, log)
