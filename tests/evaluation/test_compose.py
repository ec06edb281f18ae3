"""The composition root: configs, decorators, and a toy episode built and played end to end."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from vlmpc.evaluation.compose import EpisodeConfig, build_episode, planner_config
from vlmpc.evaluation.metering import MeteredVLM, RecordingPredictor
from vlmpc.evaluation.record import play
from vlmpc.planner import MPPIPlanner, VLMPCPlanner
from vlmpc.worlds import get_world
from vlmpc.worlds.toy import INSTRUCTIONS
from vlmpc.worlds.toy.env import ToyOracleVLM, ToyPointEnv


def tiny(**kw: object) -> EpisodeConfig:
    fields: dict[str, object] = {
        "env": "toy",
        "task": "avoid",
        "num_samples": 6,
        "horizon": 2,
        "max_steps": 4,
    }
    fields.update(kw)
    return EpisodeConfig(**fields)  # type: ignore[arg-type]


def test_every_registered_task_has_an_instruction() -> None:
    for name in ("robodesk", "board", "toy"):
        spec = get_world(name)
        assert set(spec.tasks) <= set(spec.instructions)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"method": "vlmpc-xx"}, "method"),
        ({"preset": "gpu"}, "preset"),
        ({"goal": "language", "method": "vlmpc-pd"}, "needs --goal image"),
        ({"goal": "language", "method": "vp2-mppi"}, "needs --goal image"),
        ({"max_steps": 0}, "--max-steps"),
        ({"num_samples": 0}, "--samples"),
        ({"instance": -1}, "--instance"),
        ({"task": "open_drawer"}, "--task must be one of the toy tasks reach, avoid"),
        ({"env": "kitchen"}, "--env must be one of the worlds"),
        ({"planner": {"sampling.sigmaa": 1}}, "names no planner parameter"),
        ({"planner": {"sampling.horizon": "x"}}, "sampling.horizon"),
    ],
)
def test_config_errors_name_the_field(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        tiny(**kwargs)


def test_the_direction_alone_and_random_sampling() -> None:
    direction = planner_config("cpu", "vlm-direction", num_samples=40)
    assert direction.method == "vlm-direction"
    assert direction.sampling.num_samples == 1 and direction.sampling.sigma == (0.0,)
    assert direction.sampling.w_sub == 0.0 and direction.sampling.w_vlm == 1.0  # a full step
    ur5 = get_world("ur5_table")
    rs = planner_config("ur5", "vlmpc-rs", world=ur5)
    assert rs.rs_drop_mu_sub and rs.cost.guide_weight == 0.0  # no pull toward μ_t
    assert planner_config("ur5", "vlmpc", world=ur5).cost.guide_weight == 1.0
    assert planner_config("ur5", "vlmpc", world=ur5).sampling.fixed_candidate == "still"
    alone = planner_config("ur5", "vlm-direction", world=ur5)  # its one sample is μ_VLM itself
    assert alone.sampling.num_samples == 1 and alone.sampling.fixed_candidate is None
    with pytest.raises(ValueError, match="with a fixed_candidate"):
        planner_config("ur5", "vlmpc", num_samples=1, world=ur5)
    back = planner_config("ur5", "vlmpc-rs", world=ur5, overrides={"rs_drop_mu_sub": "false"})
    assert not back.rs_drop_mu_sub  # an explicit override wins


def test_planner_config_presets_and_overrides() -> None:
    paper = planner_config("paper", "vlmpc")
    assert (paper.sampling.num_samples, paper.sampling.horizon) == (200, 10)
    cpu = planner_config("cpu", "vlmpc-vs", num_samples=7, horizon=3)
    assert (cpu.sampling.num_samples, cpu.sampling.horizon, cpu.method) == (7, 3, "vlmpc-vs")
    vp2 = planner_config("paper", "vp2-mppi", action_dim=5)
    assert vp2.sampling.sigma == (0.5, 0.5, 0.5, 0.1, 0.1) and vp2.sampling.ar_beta == 0.5
    assert planner_config("cpu", "vp2-mppi", action_dim=2).sampling.sigma == (0.5,)


def test_recording_predictor_keeps_the_last_rollout() -> None:
    env = ToyPointEnv()
    env.reset(seed=1)
    from vlmpc.worlds.toy.env import ToyPredictor

    rec = RecordingPredictor(ToyPredictor(env), keep=True)
    context = np.zeros((2, 32, 32, 3), np.uint8)
    out = rec.rollout(context, np.zeros((2, 2)), np.zeros((3, 2, 2)))
    assert rec.calls == 1 and rec.last_videos is not None
    assert torch.equal(rec.last_videos, out) and tuple(out.shape) == (3, 2, 3, 32, 32)
    # without a figure to draw, nothing is kept (no copy off the predictor's device)
    lean = RecordingPredictor(ToyPredictor(env))
    lean.rollout(context, np.zeros((2, 2)), np.zeros((3, 2, 2)))
    assert lean.calls == 1 and lean.last_videos is None


def test_metered_vlm_counts_and_holds_the_limiter() -> None:
    held: list[int] = []

    class Guard:
        def __enter__(self) -> None:
            held.append(1)

        def __exit__(self, *exc: object) -> None:
            held.append(-1)

    env = ToyPointEnv()
    obs = env.reset(seed=0)
    task = env.goal_task()
    vlm = MeteredVLM(ToyOracleVLM(), limiter=Guard)
    vlm.propose_direction(obs, task, env.action_space)
    vlm.localize(obs, task)
    vlm.choose_weight(obs, task)
    assert vlm.calls == 3 and vlm.snapshot()[0] == 3
    assert set(vlm.questions) == {"direction", "localize", "weight"}
    assert held == [1, -1] * 3


def test_build_episode_toy_wires_the_method() -> None:
    ep = build_episode(tiny())
    assert isinstance(ep.planner, VLMPCPlanner) and ep.vlm is not None
    assert ep.task.goal_image is not None and ep.task.instruction is None
    mppi = build_episode(tiny(method="vp2-mppi"))
    assert isinstance(mppi.planner, MPPIPlanner) and mppi.vlm is None
    lang = build_episode(tiny(goal="language"))
    assert lang.task.goal_image is None and lang.task.instruction == INSTRUCTIONS["avoid"]
    assert lang.goal_image is not None  # kept for the figures


def test_play_is_deterministic_in_seed_task_instance() -> None:
    a = play(build_episode(tiny(seed=3, instance=2)))
    b = play(build_episode(tiny(seed=3, instance=2)))
    c = play(build_episode(tiny(seed=4, instance=2)))
    actions = [[r["action"] for r in s["records"]] for s in (a, b, c)]
    assert actions[0] == actions[1]
    assert actions[0] != actions[2]
    assert a["steps"] == len(a["records"]) == 4 and a["planned_steps"] == 3
    # the oracle answers three questions per planned step: φ_s, φ_D, φ_C on O_t (w_D = 0.5 < 1),
    # and φ_C on the goal image once (the cpu preset's goal-box term: one sub-goal here)
    assert a["vlm_calls"] == 10 and sum(r["vlm_calls"] for r in a["records"]) == 10
    assert a["records"][0]["vlm_calls"] == 0


def test_toy_episode_can_succeed() -> None:
    summary = play(
        build_episode(tiny(task="reach", num_samples=24, horizon=3, max_steps=15, instance=1))
    )
    assert summary["success"] and summary["stop_reason"] == "success"
    assert summary["first_success_step"] == summary["planned_steps"]
    assert summary["time_to_success_s"] is not None


def test_plan_result_carries_the_localization_the_video_draws() -> None:
    summary = play(build_episode(tiny(max_steps=2)))
    plan = summary["records"][1]["plan"]
    assert plan["box_names"][0] == "end_effector"


def test_planner_overrides_reach_the_planner_and_the_record() -> None:
    ep = build_episode(tiny(planner={"sampling.sigma": "0.2", "cost.repulsion_radius": 0.3}))
    config = ep.planner.config  # type: ignore[attr-defined]
    assert config.sampling.sigma == (0.2,) and config.cost.repulsion_radius == 0.3
    assert ep.description["planner_overrides"] == {
        "sampling.sigma": [0.2],
        "cost.repulsion_radius": 0.3,
    }
