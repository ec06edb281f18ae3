"""Data-parallel training under torchrun (gloo, 2 CPU processes) against one process."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from square_world import square_episode

from vlmpc.cli import main
from vlmpc.data.episodes import EpisodeStore
from vlmpc.prediction.checkpoint import load_checkpoint
from vlmpc.training.distributed import Distributed

# constant lr (min = peak) so runs of different lengths follow the same schedule; no motion
# weighting, whose normaliser (the batch's moving pixels) differs between a slice and the batch
COMMON = [
    *("--batch", "4", "--width", "0.1", "--lr", "1e-3", "--min-lr", "1e-3", "--warmup", "1"),
    *("--motion-weight", "0", "--log-every", "1", "--val-every", "1000", "--ckpt-every", "1"),
    *("--no-progress", "--threads", "1", "--device", "cpu"),
]


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("dist") / "data"
    meta = {"world": "toy", "image_size": 16, "action_names": ["dx", "dy"]}
    st = EpisodeStore(root, {**meta, "action_low": [-1, -1], "action_high": [1, 1]})
    rng = np.random.default_rng(0)
    for k in range(8):
        st.write(k, square_episode(rng, length=6))
    return root


def _losses(out: Path) -> dict[int, float]:
    rows = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    return {r["step"]: r["loss"] for r in rows if "loss" in r}


def _torchrun(args: list[str], procs: int = 2, **kw) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "VLMPC_DIST_TIMEOUT": "60"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone"]
    cmd += ["--nproc-per-node", str(procs), "-m", "vlmpc", "train", *args]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, **kw)


def test_single_process_is_rank_0_of_1() -> None:
    d = Distributed.from_env(torch.device("cpu"))
    assert (d.rank, d.world, d.active, d.main) == (0, 1, False, True)
    assert d.agree(3.5, True, torch.device("cpu")) == (3.5, True)
    assert d.local_slice(6) == slice(0, 6)
    with pytest.raises(ValueError, match="multiple of the 2 processes"):
        Distributed(rank=1, world=2).local_slice(5)
    assert Distributed(rank=1, world=2).local_slice(4) == slice(2, 4)


@pytest.mark.slow
def test_two_processes_match_one_and_resume_under_another_world_size(store, tmp_path) -> None:
    single, multi = tmp_path / "single", tmp_path / "multi"
    assert main(["train", "--data", str(store), "--out", str(single), "--steps", "5", *COMMON]) == 0
    proc = _torchrun(["--data", str(store), "--out", str(multi), "--steps", "3", *COMMON])
    out, _ = proc.communicate(timeout=240)
    assert proc.returncode == 0, out.decode()[-3000:]
    assert out.decode().count("training episodes") == 1  # rank 0 alone prints
    a, b = _losses(single), _losses(multi)
    assert sorted(b) == [1, 2, 3]
    for step in (1, 2, 3):
        assert b[step] == pytest.approx(a[step], rel=1e-4, abs=1e-6)
    assert load_checkpoint(multi).meta["world_size"] == 2
    # the 2-process checkpoint resumes in one process and continues the single run's losses
    assert main(["train", "--data", str(store), "--out", str(multi), "--steps", "5", *COMMON]) == 0
    b = _losses(multi)
    for step in (4, 5):
        assert b[step] == pytest.approx(a[step], rel=1e-4, abs=1e-6)


@pytest.mark.slow
def test_time_budget_ends_every_rank_at_the_same_step(store, tmp_path) -> None:
    out = tmp_path / "timed"
    proc = _torchrun(["--data", str(store), "--out", str(out), "--minutes", "0.05", *COMMON])
    text = proc.communicate(timeout=240)[0].decode()
    # a rank that ran past rank 0's clock would block in the next all-reduce and time out
    assert proc.returncode == 0, text[-3000:]
    assert text.count("done: step") == 1
    rows = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    steps = [r for r in rows if "loss" in r]
    assert [r["step"] for r in steps] == list(range(1, len(steps) + 1)) and len(steps) >= 2
    # it stopped at the first step that reached the 3 s budget of training time
    assert steps[-2]["elapsed_s"] <= 3.0 <= steps[-1]["elapsed_s"]  # (logged to 0.01 s)
    ck = load_checkpoint(out)
    assert ck.step == len(steps) and ck.meta["world_size"] == 2


@pytest.mark.slow
def test_a_killed_rank_ends_the_job_with_an_error(store, tmp_path) -> None:
    out = tmp_path / "killed"
    proc = _torchrun(["--data", str(store), "--out", str(out), "--steps", "100000", *COMMON])
    deadline = time.time() + 180
    while time.time() < deadline and not (out / "metrics.jsonl").exists():
        assert proc.poll() is None, proc.stdout.read().decode()[-3000:]  # type: ignore[union-attr]
        time.sleep(0.5)
    assert (out / "metrics.jsonl").exists(), "training never started"
    workers = _children(proc.pid)
    assert len(workers) == 2
    os.kill(workers[-1], signal.SIGKILL)
    try:
        proc.wait(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the job hung after a rank died")
    assert proc.returncode != 0
    for pid in workers:  # no orphaned rank left running
        assert not Path(f"/proc/{pid}").exists() or _zombie(pid)


def _children(pid: int) -> list[int]:
    kids: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        kids += [int(x) for x in text]
    return sorted(kids)


def _zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"
    except OSError:
        return True
