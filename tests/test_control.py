"""The episode loop: VP² protocol, stopping rules, carried μ_sub, callbacks."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vlmpc.control import StepRecord, run_episode
from vlmpc.types import Observation, PlanResult, Task
from vlmpc.worlds.toy.env import ToyPointEnv

TASK = Task("reach", "go")


@dataclass
class _Planner:
    """Returns a fixed action; records its inputs; carries a counter as μ_sub."""

    action: np.ndarray
    done_at: int | None = None
    queries_direction: bool = True
    calls: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)

    def initial_mu_sub(self) -> np.ndarray:
        return np.zeros(2)

    def plan(self, obs, prev_image, past, task, mu_sub, rng) -> tuple[PlanResult, np.ndarray]:  # type: ignore[no-untyped-def]
        self.calls.append((obs.image, prev_image, past.copy(), mu_sub.copy()))
        z = np.zeros(1)
        res = PlanResult(
            self.action,
            0,
            np.zeros(2),
            mu_sub,
            mu_sub,
            self.action[None, None],
            z,
            z,
            np.array([0.5]),
            1.0,
            np.ones(1, bool),
            timings={"vlm": 0.0},
            done=self.done_at is not None and len(self.calls) >= self.done_at,
        )
        return res, mu_sub + 1.0


def _env(dist: float = 0.5) -> tuple[ToyPointEnv, np.ndarray]:
    env = ToyPointEnv()
    return env, np.array([0.2, 0.5, 0.2 + dist, 0.5, np.nan, np.nan])


def test_vp2_protocol_zero_step_context_and_carried_mu_sub() -> None:
    env, state = _env()
    planner = _Planner(np.array([1.0, 0.0]))
    seen: list[StepRecord] = []
    result = run_episode(
        env, planner, TASK, None, 4, state=state, on_step=seen.append, rng=np.random.default_rng(0)
    )
    assert result.steps == 4 and len(planner.calls) == 3 and seen == result.records
    assert result.records[0].action.tolist() == [0.0, 0.0] and np.isnan(
        result.records[0].chosen_cost
    )
    image, prev, past, mu_sub = planner.calls[0]
    np.testing.assert_array_equal(image, prev)  # the zero-step frame twice
    np.testing.assert_array_equal(past, np.zeros((2, 2)))
    _, prev2, past2, mu2 = planner.calls[1]
    np.testing.assert_array_equal(prev2, image)
    np.testing.assert_array_equal(past2, [[0.0, 0.0], [1.0, 0.0]])
    np.testing.assert_array_equal(planner.calls[2][2], [[1.0, 0.0], [1.0, 0.0]])
    assert (
        mu_sub.tolist() == [0, 0]
        and mu2.tolist() == [1, 1]
        and planner.calls[2][3].tolist() == [2, 2]
    )
    assert result.stop_reason == "max_steps" and not result.success
    assert result.records[1].chosen_cost == 0.5 and "env" in result.records[1].timings


def test_stops_on_success_or_runs_to_the_limit() -> None:
    env, state = _env(0.12)  # two steps of +1 reach the goal
    result = run_episode(env, _Planner(np.array([1.0, 0.0])), TASK, None, 10, state=state)
    assert result.success and result.stop_reason == "success" and result.first_success_step == 2
    assert result.steps == 3
    env, state = _env(0.12)
    result = run_episode(
        env, _Planner(np.array([1.0, 0.0])), TASK, None, 6, state=state, stop_on_success=False
    )
    assert result.steps == 6 and result.success  # ANY recorded state counts: it overshoots later
    assert not result.records[-1].success and result.first_success_step == 2


def test_stops_when_the_vlm_says_done_and_without_zero_step() -> None:
    env, state = _env()
    planner = _Planner(np.array([1.0, 0.0]), done_at=2)
    result = run_episode(env, planner, TASK, None, 10, state=state, first_zero_action=False)
    assert result.stop_reason == "vlm_done" and result.steps == 1 and len(planner.calls) == 2
    assert result.records[0].step == 0 and result.records[0].action.tolist() == [1.0, 0.0]


@dataclass
class _DoneVLM:
    asked: int = 0

    def propose_direction(self, obs: Observation, task: Task, space: object) -> object:
        self.asked += 1

        @dataclass
        class _Reply:
            done: bool

        return _Reply(done=self.asked >= 2)


def test_vlm_is_asked_for_done_only_when_the_planner_does_not_ask() -> None:
    env, state = _env()
    vlm = _DoneVLM()
    mppi_like = _Planner(np.array([0.5, 0.0]), queries_direction=False)
    result = run_episode(env, mppi_like, TASK, vlm, 10, state=state)  # type: ignore[arg-type]
    assert vlm.asked == 2 and result.stop_reason == "vlm_done"
    vlm2 = _DoneVLM()
    run_episode(env, _Planner(np.array([0.5, 0.0])), TASK, vlm2, 3, state=state)  # type: ignore[arg-type]
    assert vlm2.asked == 0


def test_the_world_can_end_an_episode_and_the_record_says_why() -> None:
    from vlmpc.worlds.env import StepOutcome
    from vlmpc.worlds.toy.env import ToyPointEnv

    class Unstable(ToyPointEnv):
        def step(self, action: np.ndarray) -> StepOutcome:
            out = super().step(action)
            if self._step >= 2:
                out.info.update(unstable=True, done=True)
            return out

    env = Unstable()
    env.reset(seed=0)
    task = env.goal_task()
    from vlmpc.config import PlannerConfig, SamplingConfig
    from vlmpc.planner import build_planner
    from vlmpc.worlds.toy.env import ToyOracleVLM, ToyPredictor

    config = PlannerConfig(sampling=SamplingConfig(num_samples=4, horizon=2))
    planner = build_planner(config, ToyOracleVLM(), ToyPredictor(env), env.action_space)
    result = run_episode(env, planner, task, max_steps=10, rng=np.random.default_rng(0))
    assert result.stop_reason == "world_done" and result.steps == 2 and not result.success
    assert "the world went unstable" in result.records[-1].notes


class _OrderedEnv(ToyPointEnv):
    """The toy env that writes each step into a shared event list."""

    def __init__(self, events: list[tuple]) -> None:  # type: ignore[type-arg]
        super().__init__()
        self.events = events

    def step(self, action: np.ndarray):  # type: ignore[no-untyped-def]
        self.events.append(("env.step", action.tolist()))
        return super().step(action)


@dataclass
class _Observer:
    """A StepObserver that writes what it is told into the shared event list."""

    events: list[tuple]  # type: ignore[type-arg]

    def on_reset(self, obs: Observation, task: Task) -> None:
        self.events.append(("reset", obs.step))

    def on_plan(self, step: int, obs: Observation, plan: PlanResult) -> None:
        self.events.append(("plan", step, plan.action.tolist()))

    def on_step(self, record: StepRecord, obs: Observation) -> None:
        self.events.append(("step", record.step, obs.step))


def test_observers_see_each_plan_before_its_action_is_sent() -> None:
    events: list[tuple] = []  # type: ignore[type-arg]
    env = _OrderedEnv(events)
    _, state = _env()
    planner = _Planner(np.array([1.0, 0.0]))
    run_episode(env, planner, TASK, None, 3, state=state, observers=[_Observer(events)])
    assert events == [
        ("reset", 0),
        ("env.step", [0.0, 0.0]),
        ("step", 0, 1),
        ("plan", 1, [1.0, 0.0]),  # before env.step: a dry run's viewer shows it first
        ("env.step", [1.0, 0.0]),
        ("step", 1, 2),
        ("plan", 2, [1.0, 0.0]),
        ("env.step", [1.0, 0.0]),
        ("step", 2, 3),
    ]
