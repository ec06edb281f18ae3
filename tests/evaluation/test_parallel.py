"""Distributed evaluation: a two-node local Ray cluster writes the episodes the process pool writes.

Part of the fast suite (the README's test command, hence CI): 1-2 min on 2 busy cores, most of
it Ray's start. Ray is in the ``[all]`` extra the README installs; ``.ci/run`` checks it imports,
so the skip below only spares a user who installed without it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

# Timing and placement differ between any two runs; everything else must not.
_RUN_DEPENDENT = {"wall_s", "time_to_success_s", "vlm_seconds", "vlm_questions", "worker"}
_RECORD_RUN_DEPENDENT = {"timings", "wall_s", "vlm_seconds"}

EVAL_ARGS = [
    "eval", "--suite", "toy", "--tasks", "reach,avoid", "--instances", "2",
    "--samples", "8", "--horizon", "3", "--max-steps", "12", "--threads", "1",
]  # fmt: skip


def _eval(out: Path, *extra: str) -> None:
    cmd = [sys.executable, "-m", "vlmpc", *EVAL_ARGS, *extra, "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "4 episodes run, 0 already done, 0 failed, of 4" in done.stdout


def _episodes(run_dir: Path) -> dict[str, dict[str, Any]]:
    root = run_dir / "episodes"
    return {str(p.relative_to(root)): json.loads(p.read_text()) for p in root.glob("*/*/*.json")}


def _comparable(episode: dict[str, Any]) -> dict[str, Any]:
    kept = {k: v for k, v in episode.items() if k not in _RUN_DEPENDENT}
    kept["records"] = [
        {k: v for k, v in r.items() if k not in _RECORD_RUN_DEPENDENT} for r in episode["records"]
    ]
    return kept


def test_two_node_ray_cluster_matches_process_pool(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    # A head that runs nothing and two one-CPU worker nodes (each its own raylet and object
    # store): what `ray start --head` plus `ray start --address` on two machines gives.
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    try:
        for _ in range(2):
            cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        _eval(tmp_path / "ray", "--ray-address", cluster.address)
        # "local" starts its own instance, not joining the cluster already on this machine
        _eval(tmp_path / "local", "--ray-address", "local", "--workers", "2")
    finally:
        cluster.shutdown()
    _eval(tmp_path / "pool", "--workers", "2")

    ray_eps, pool_eps = _episodes(tmp_path / "ray"), _episodes(tmp_path / "pool")
    local_eps = _episodes(tmp_path / "local")
    assert len(ray_eps) == 4 and sorted(ray_eps) == sorted(pool_eps) == sorted(local_eps)
    for name, episode in ray_eps.items():
        assert _comparable(episode) == _comparable(pool_eps[name]), name
        assert _comparable(local_eps[name]) == _comparable(pool_eps[name]), name
    # These settings succeed, so equal files compare whole trajectories, not only failures.
    assert all(e["success"] for e in ray_eps.values())
    assert all(len(e["records"]) >= 5 for e in ray_eps.values())
    # Both worker nodes ran episodes, and none ran in the driver.
    ray_pids = {e["worker"]["pid"] for e in ray_eps.values()}
    pool_pids = {e["worker"]["pid"] for e in pool_eps.values()}
    assert len(ray_pids) == 2 and not ray_pids & pool_pids


_STOPPED_DRIVER = """
import os, sys, time
from pathlib import Path
from types import SimpleNamespace

from vlmpc.evaluation.parallel import run_pool
from vlmpc.interrupts import stop_on_sigterm

MARKS = Path(sys.argv[1])


def slow_episode(spec, slots):
    (MARKS / str(os.getpid())).write_text(spec.job.name)
    time.sleep(300)
    return {}


class Log:
    def write(self, event, **data):
        pass


if __name__ == "__main__":
    specs = [SimpleNamespace(job=SimpleNamespace(name=f"job{i}")) for i in range(4)]
    config = SimpleNamespace(workers=2, threads=1, vlm_concurrency=1)
    with stop_on_sigterm():
        run_pool(specs, config, slow_episode, lambda *a: None, Log())
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_sigterm_on_the_driver_stops_its_workers(tmp_path: Path) -> None:
    """A stopped `vlmpc eval` leaves no worker running its episode (they ran on for minutes)."""
    script, marks = tmp_path / "driver.py", tmp_path / "marks"
    script.write_text(_STOPPED_DRIVER)
    marks.mkdir()
    driver = subprocess.Popen([sys.executable, str(script), str(marks)], cwd=tmp_path)
    deadline = time.monotonic() + 120
    while len(list(marks.iterdir())) < 2:
        assert driver.poll() is None and time.monotonic() < deadline, "workers never started"
        time.sleep(0.2)
    workers = [int(p.name) for p in marks.iterdir()]
    driver.send_signal(signal.SIGTERM)
    assert driver.wait(timeout=60) != 0  # interrupted, not finished
    deadline = time.monotonic() + 20
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(_alive(pid) for pid in workers)
    assert len(list(marks.iterdir())) == 2  # the queued jobs never started
