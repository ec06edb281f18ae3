"""The viewer's own time per step: RoboDesk push_red at the cpu preset, DMVFN-Act, 10 env steps,
logged to an .rrd file; each observer call timed inside the loop.

    python docs/results/view/logger_time.py OUT.rrd
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from vlmpc.evaluation.compose import EpisodeConfig, build_episode
from vlmpc.evaluation.record import play
from vlmpc.view.target import ViewTarget
from vlmpc.view.viewer import Viewer


class Timed:
    """Forwards to a StepObserver and adds up the seconds of its calls."""

    def __init__(self, inner: object) -> None:
        self.inner = inner
        self.seconds = 0.0

    def _call(self, name: str, *args: object) -> None:
        start = time.perf_counter()
        getattr(self.inner, name)(*args)
        self.seconds += time.perf_counter() - start

    def on_reset(self, *args: object) -> None:
        self._call("on_reset", *args)

    def on_plan(self, *args: object) -> None:
        self._call("on_plan", *args)

    def on_step(self, *args: object) -> None:
        self._call("on_step", *args)


def main() -> None:
    config = EpisodeConfig(task="push_red", predictor="dmvfn", preset="cpu", max_steps=10)
    episode = build_episode(config)
    viewer = Viewer(ViewTarget("file", Path(sys.argv[1])))
    timed = Timed(viewer.logger(episode))
    start = time.perf_counter()
    summary = play(episode, None, figures=False, observers=[timed])
    close = time.perf_counter()
    viewer.close()
    flush = time.perf_counter() - close
    wall = time.perf_counter() - start
    planned = summary["planned_steps"]
    planning = sum(sum(r["timings"].values()) for r in summary["records"][1:])
    print(
        f"{planned} planned steps, N={summary['num_samples']} T={summary['horizon']}: "
        f"planning {planning / planned:.3f} s/step; the viewer's calls "
        f"{1000 * timed.seconds / planned:.1f} ms/step "
        f"({100 * timed.seconds / planning:.2f} % of planning); final flush {flush:.2f} s; "
        f"wall {wall:.1f} s"
    )


if __name__ == "__main__":
    main()
