import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from vlmpc.data.collect import CollectConfig, collect
from vlmpc.data.episodes import EpisodeStore


def test_collect_writes_resumes_and_is_deterministic(tmp_path):
    cfg = CollectConfig(episodes=2, length=2, seed=3)
    frames = collect(str(tmp_path / "a"), cfg, workers=1, progress=False)
    assert frames == 6
    store = EpisodeStore(tmp_path / "a")
    paths = store.paths()
    assert len(paths) == 2
    first = store.load(paths[0])
    assert first.frames.shape == (3, 64, 64, 3) and first.actions.shape == (2, 5)
    assert first.policy in ("scripted_noisy", "random_ar1")
    mtimes = [p.stat().st_mtime_ns for p in paths]
    assert collect(str(tmp_path / "a"), cfg, workers=1, progress=False) == 0  # nothing left to do
    assert [p.stat().st_mtime_ns for p in paths] == mtimes
    # episode 1 alone, in another store, is the same episode
    (tmp_path / "b").mkdir()
    collect(str(tmp_path / "b"), cfg, workers=2, progress=False)
    again = EpisodeStore(tmp_path / "b").load(EpisodeStore(tmp_path / "b").paths()[1])
    np.testing.assert_array_equal(again.actions, store.load(paths[1]).actions)


def test_bad_config():
    with pytest.raises(ValueError, match="length"):
        CollectConfig(length=1)
    with pytest.raises(ValueError, match="workers"):
        collect("unused", CollectConfig(), workers=0)


def test_sigterm_stops_the_workers(tmp_path):
    out = tmp_path / "store"
    cmd = [
        sys.executable,
        "-m",
        "vlmpc.cli",
        "collect",
        "--out",
        str(out),
        "--episodes",
        "40",
        "--length",
        "2",
        "--workers",
        "2",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600  # a loaded 2-core machine needs minutes to start two envs
    while time.time() < deadline and not list((out / "episodes").glob("ep-*")):
        time.sleep(0.5)
    assert list((out / "episodes").glob("ep-*")), "no episode written within 600 s"
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=120)
    count = len(list((out / "episodes").glob("ep-*")))
    assert 1 <= count < 40
    time.sleep(4)  # orphaned workers would keep writing
    assert len(list((out / "episodes").glob("ep-*"))) == count


def test_progress_lines_for_logs_without_a_terminal(capsys):
    from vlmpc.data.collect import _ProgressLog

    log = _ProgressLog(total=3, every_s=0.0)
    log.episode(21)
    log.episode(42)
    log.finish(42)
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3 and lines[-1].startswith("collected 2/3 episodes (42 frames) in ")
    silent = _ProgressLog(total=3, every_s=None)
    silent.episode(21)
    silent.finish(21)
    assert capsys.readouterr().err == ""
