"""The live viewer's recording of a toy episode, read back with Rerun's own reader."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun")

from rrd_readback import read_rrd

from vlmpc.cli import main
from vlmpc.view.logger import top_candidates

SAMPLES, HORIZON, STEPS = 6, 3, 4  # STEPS env steps: the zero step + 3 planned


@pytest.fixture(scope="module")
def toy_rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    where = tmp_path_factory.mktemp("toy")
    rrd = where / "toy.rrd"
    code = main(
        ["run", "--env", "toy", "--task", "avoid", "--samples", str(SAMPLES),
         "--horizon", str(HORIZON), "--max-steps", str(STEPS), "--out", str(where / "run"),
         "--view", str(rrd)]
    )  # fmt: skip
    assert code == 0
    return rrd


def test_the_recording_holds_every_entity_of_a_step(toy_rrd: Path) -> None:
    data = read_rrd(toy_rrd)
    expected = {
        "task", "goal", "camera", "camera/boxes", "plan/summary", "cost/candidates",
        "cost/total", "cost/knowledge", "vlm/weight", "latency/prediction", "latency/env",
        "plan/top0/frame", "plan/top0/boxes", "plan/top2/frame", "plan/chosen/dx",
        "action/planned/dx", "action/sent/dx", "action/sent/dy",
    }  # fmt: skip
    assert expected <= set(data)
    assert "plan/top3/frame" not in data  # only the top-k (k = 3) candidates' frames
    assert data["goal"] == {"static": [1]}


def test_frame_counts_follow_the_step_and_horizon_timelines(toy_rrd: Path) -> None:
    data = read_rrd(toy_rrd)
    planned = STEPS - 1
    # one camera frame per observation: step k shows the frame step k acts from, plus the last
    assert data["camera"]["step"] == list(range(STEPS + 1))
    assert "horizon" not in data["camera"]
    for rank in range(3):
        frames = data[f"plan/top{rank}/frame"]
        assert len(frames["step"]) == planned * HORIZON
        assert frames["step"] == [s for s in range(1, STEPS) for _ in range(HORIZON)]
        assert frames["horizon"] == list(range(1, HORIZON + 1)) * planned
        assert data[f"plan/top{rank}/boxes"]["horizon"] == frames["horizon"]
    assert data["action/sent/dx"]["step"] == list(range(STEPS))  # the zero step included
    assert data["action/planned/dx"]["step"] == list(range(1, STEPS))
    assert "horizon" not in data["action/planned/dx"]  # the horizon is cleared after a plan
    assert data["cost/candidates"]["step"] == list(range(1, STEPS))


def test_the_top_candidates_are_the_chosen_then_the_cheapest() -> None:
    from vlmpc.types import PlanResult

    total = np.array([3.0, np.inf, 1.0, 2.0, 0.5])
    valid = np.array([True, False, True, True, False])
    zeros = np.zeros(5)
    plan = PlanResult(
        action=np.zeros(2), chosen=2, mu_vlm=np.zeros(2), mu_sub=np.zeros(2), mu=np.zeros(2),
        samples=np.zeros((5, 2, 2)), pixel_cost=zeros, knowledge_cost=zeros, total_cost=total,
        w_pixel=0.0, valid=valid,
    )  # fmt: skip
    assert top_candidates(plan, 3) == [2, 3, 0]  # the invalid cheap one (n = 4) is left out
    assert top_candidates(plan, 1) == [2]


def test_the_step_summary_quotes_the_models_reply_text() -> None:
    from vlmpc.types import CostWeight, DirectionProposal, PlanResult
    from vlmpc.view.logger import step_summary

    zeros = np.zeros(3)
    said = '{"dx": "+", "dy": "0", "target": "red button"}'
    plan = PlanResult(
        action=np.zeros(2), chosen=0, mu_vlm=np.zeros(2), mu_sub=np.zeros(2), mu=np.zeros(2),
        samples=np.zeros((3, 2, 2)), pixel_cost=zeros, knowledge_cost=zeros, total_cost=zeros,
        w_pixel=1.0, valid=np.ones(3, bool),
        direction=DirectionProposal(signs={"dx": 1, "dy": 0}, target="red button", text=said),
        weight=CostWeight(w_pixel=1.0, text="w_pixel: 1\none stage"),
    )  # fmt: skip
    text = step_summary(plan, [0], [])
    assert f"> {said}" in text  # φ_s's raw reply, quoted
    assert "> w_pixel: 1\n> one stage" in text  # φ_D's, line by line
    offline = step_summary(replace(plan, direction=replace(plan.direction, text="")), [0], [])
    assert said not in offline and offline.count(">") == 2  # nothing to quote but φ_D's lines


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_web_target_serves_the_viewer_page_and_the_recording() -> None:
    import urllib.request

    from vlmpc.evaluation.compose import EpisodeConfig, build_episode
    from vlmpc.evaluation.record import play
    from vlmpc.view.target import ViewTarget
    from vlmpc.view.viewer import Viewer

    said: list[str] = []
    viewer = Viewer(
        ViewTarget("web"), echo=said.append, web_port=_free_port(), grpc_port=_free_port()
    )
    config = EpisodeConfig(env="toy", task="avoid", num_samples=4, horizon=2, max_steps=2)
    episode = build_episode(config)
    try:
        play(episode, None, figures=False, observers=[viewer.logger(episode)])
    finally:
        episode.close()
        viewer.close()
    assert viewer.url is not None and viewer.url.startswith("rerun+http://")
    assert said == [f"--view web: the viewer is at {viewer.page}"]
    with urllib.request.urlopen(viewer.page, timeout=10) as page:
        assert page.status == 200 and b"rerun" in page.read().lower()
