"""`vlmpc replay`: exact actions and state hashes in episode records, re-executed bitwise."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vlmpc.cli import main
from vlmpc.evaluation.compose import EpisodeConfig, build_episode
from vlmpc.evaluation.record import SUMMARY_VERSION, play, state_hash
from vlmpc.evaluation.replay import ReplayError, load_record, replay_file, replay_record


@pytest.fixture(scope="module")
def toy_record(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[np.ndarray], list]:
    """A toy episode written to disk, with the actions the env really got and its states."""
    episode = build_episode(
        EpisodeConfig(env="toy", task="reach", num_samples=6, horizon=2, max_steps=5)
    )
    executed: list[np.ndarray] = []
    states: list[np.ndarray] = []
    step = episode.env.step

    def logging_step(action: np.ndarray) -> Any:
        executed.append(np.array(action, copy=True))
        outcome = step(action)
        states.append(outcome.observation.state.copy())
        return outcome

    episode.env.step = logging_step  # type: ignore[method-assign]
    summary = play(episode, plans=False)
    episode.close()
    path = tmp_path_factory.mktemp("toy") / "episode.json"
    path.write_text(json.dumps(summary, indent=1), encoding="utf-8")
    return path, executed, states


def _rewrite(source: Path, target: Path, change: Any) -> Path:
    data = json.loads(source.read_text(encoding="utf-8"))
    change(data)
    target.write_text(json.dumps(data), encoding="utf-8")
    return target


def test_the_record_keeps_every_action_and_state_bitwise(toy_record) -> None:
    path, executed, states = toy_record
    data = json.loads(path.read_text(encoding="utf-8"))
    assert data["format_version"] == SUMMARY_VERSION == 2
    rows = data["records"]
    assert len(rows) == len(executed) == len(states) == 5
    for row, action, state in zip(rows, executed, states, strict=True):
        exact = np.asarray(row["action_exact"], dtype=row.get("action_dtype", "float64"))
        assert exact.dtype == action.dtype and exact.tobytes() == action.tobytes()
        assert row["action"] == np.round(action.astype(np.float64), 5).tolist()  # kept for reports
        assert row["state_sha256"] == state_hash(state) and len(row["state_sha256"]) == 16
    assert not np.any(executed[0])  # the zero-action step comes first
    assert data["world_request"]["task"] == "reach" and data["world_request"]["image_size"] == 32


def test_a_replay_of_the_exact_actions_is_identical_bitwise(toy_record) -> None:
    path, _, _ = toy_record
    result = replay_file(path)
    assert result.identical and result.hashed and not result.rounded
    assert result.steps == 5
    assert result.replayed_success == result.recorded_success
    assert result.line().startswith("identical over 5 steps")


def test_an_action_off_by_1e9_is_found_at_its_step(toy_record, tmp_path: Path) -> None:
    path, _, _ = toy_record

    def nudge(data: dict) -> None:
        action = data["records"][3]["action_exact"]
        k = int(np.argmin(np.abs(action)))  # inside the box: the env does not clip it away
        action[k] += 1e-9

    changed = _rewrite(path, tmp_path / "nudged.json", nudge)
    result = replay_file(changed)
    assert result.first_divergence == 3
    recorded = json.loads(path.read_text())["records"][3]["state_sha256"]
    assert result.recorded_hash == recorded != result.replayed_hash
    assert result.line().startswith(
        f"first diverges at step 3: state hash {recorded} != {result.replayed_hash}; "
        f"success recorded {result.recorded_success}, replayed {result.replayed_success}"
    )


def test_the_rounded_actions_replay_against_the_exact_hashes(toy_record) -> None:
    path, executed, _ = toy_record
    result = replay_file(path, rounded=True)
    rounding_moves = any(
        not np.array_equal(np.round(a, 5), a) for a in executed[1:]
    )  # the planner's actions have more than 5 decimals
    assert rounding_moves and result.rounded and result.first_divergence == 1


def _version_1(data: dict) -> None:
    data["format_version"] = 1
    data.pop("world_request")
    for row in data["records"]:
        row.pop("action_exact")
        row.pop("state_sha256")


def test_a_version_1_record_is_refused_in_one_line_unless_rounded(toy_record, tmp_path) -> None:
    old = _rewrite(toy_record[0], tmp_path / "v1.json", _version_1)
    with pytest.raises(ReplayError, match="version-1 record without exact actions") as err:
        replay_file(old)
    assert "--rounded" in str(err.value) and "\n" not in str(err.value)
    result = replay_file(old, rounded=True)  # rebuilt from the summary's own fields
    assert result.identical and not result.hashed
    assert "no state hashes recorded" in result.line()


def test_another_instance_than_the_recorded_one_is_refused(toy_record, tmp_path) -> None:
    def other(data: dict) -> None:
        data["instance_sha256"] = "0" * 16

    with pytest.raises(ReplayError, match="is not the recorded one"):
        replay_file(_rewrite(toy_record[0], tmp_path / "other.json", other))


def test_what_is_no_episode_record_is_named(tmp_path: Path) -> None:
    with pytest.raises(ReplayError, match="no such file"):
        load_record(tmp_path / "missing.json")
    (tmp_path / "torn.json").write_text('{"env": "toy", "rec', encoding="utf-8")
    with pytest.raises(ReplayError, match="not JSON"):
        load_record(tmp_path / "torn.json")
    (tmp_path / "run.json").write_text(json.dumps({"format_version": 1}), encoding="utf-8")
    with pytest.raises(ReplayError, match="not an episode record"):
        load_record(tmp_path / "run.json")
    future = {"env": "toy", "format_version": 99, "records": [{"step": 0, "action": [0, 0]}]}
    (tmp_path / "future.json").write_text(json.dumps(future), encoding="utf-8")
    with pytest.raises(ReplayError, match="format_version 99"):
        load_record(tmp_path / "future.json")
    with pytest.raises(ReplayError, match="the record's env"):
        replay_record({**future, "env": "nowhere", "format_version": 2}, rounded=True)


def test_cli_exit_codes(toy_record, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, _, _ = toy_record
    assert main(["replay", str(path)]) == 0
    assert capsys.readouterr().out.startswith("identical over 5 steps")
    assert main(["replay", str(path.parent)]) == 0  # a `vlmpc run --out` folder
    capsys.readouterr()

    def nudge(data: dict) -> None:
        data["records"][2]["action_exact"][1] += 1e-9

    nudged = _rewrite(path, tmp_path / "nudged.json", nudge)
    assert main(["replay", str(nudged)]) == 1
    assert capsys.readouterr().out.startswith("first diverges at step 2: state hash ")

    old = _rewrite(path, tmp_path / "v1.json", _version_1)
    for bad in (tmp_path / "missing.json", old):
        assert main(["replay", str(bad)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("vlmpc replay: error: EPISODE ") and err.count("\n") == 1
    assert main(["replay", str(old), "--rounded"]) == 0
    capsys.readouterr()

    assert main(["replay", str(path), str(nudged)]) == 1  # one line each, the worst status
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{path}: identical") and out[1].startswith(f"{nudged}: first")
    assert main(["replay", str(path), str(tmp_path / "missing.json")]) == 2


@pytest.mark.slow
def test_a_robodesk_run_replays_identically(tmp_path: Path, capsys) -> None:
    out = tmp_path / "push_green"
    code = main(
        ["run", "--task", "push_green", "--max-steps", "3", "--samples", "4", "--horizon", "2",
         "--out", str(out)]
    )  # fmt: skip
    assert code == 0
    capsys.readouterr()
    assert main(["replay", str(out / "episode.json")]) == 0
    assert capsys.readouterr().out.startswith("identical over 3 steps")
