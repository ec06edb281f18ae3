"""One way from flag to object: every option of `vlmpc run` is declared once (a config field),
gathered once (flags over ``--config``), converted by one validator (`vlmpc.values.parse_value`)
and composed by one function (`vlmpc.evaluation.compose.build_episode`), robot or simulation."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import typing
from pathlib import Path
from types import FrameType
from typing import Any

import pytest

from vlmpc.cli import build_parser, main
from vlmpc.commands.options import add_dataclass_flags, cli_fields, collect_options, flag_of
from vlmpc.commands.robot_flags import robot_flag
from vlmpc.commands.run import RunOutput, run_request
from vlmpc.config import planner_fields
from vlmpc.evaluation.options import EpisodeConfig, RobotOptions
from vlmpc.robots import registry
from vlmpc.robots.ur.config import URConfig

POINT_ARM = Path(__file__).resolve().parents[1] / "robots" / "point_arm.py"
WRONG: Any = [[["?"]]]  # no option takes a list of lists of lists
DEAD_VLM = "vllm:test-model@http://127.0.0.1:9/v1?timeout=0.5&retries=0"


def _options() -> list[tuple[str, str, dict[str, Any]]]:
    """(key, flag, the --config table that gives the key the value WRONG) for every option."""
    out: list[tuple[str, str, dict[str, Any]]] = []
    for f in [*cli_fields(EpisodeConfig), *cli_fields(RobotOptions), *cli_fields(RunOutput)]:
        out.append((f.name, flag_of(f), {f.name: WRONG}))
    for key in planner_fields():
        table: Any = WRONG
        for part in reversed(key.split(".")):
            table = {part: table}
        out.append((f"planner.{key}", f"--planner.{key}", {"planner": table}))
    for f in cli_fields(registry.get_robot("ur").config):
        robot: dict[str, Any] = {"name": "ur", "host": "h", f.name: WRONG}
        out.append((f"robot.{f.name}", robot_flag(f), {"robot": robot}))
    return out


def _configs(argv: list[str]) -> tuple[EpisodeConfig, RobotOptions | None]:
    request = run_request(build_parser().parse_args(["run", *argv]))
    return request.episode, request.robot


def test_every_option_from_the_file_or_a_flag_passes_the_one_validator(tmp_path: Path) -> None:
    options = _options()
    assert len(options) > 50  # run options, robot options, planner parameters, ur fields
    file = tmp_path / "run.json"
    for key, flag, table in options:
        file.write_text(json.dumps(table))
        with pytest.raises(ValueError) as from_file:
            _configs(["--config", str(file)])
        message = str(from_file.value)
        assert message.startswith(f"{flag} {WRONG!r}: expected "), (key, message)
        assert len(message.splitlines()) == 1
    hints = typing.get_type_hints(EpisodeConfig) | typing.get_type_hints(RobotOptions)
    hints |= typing.get_type_hints(RunOutput)
    hints |= {f"planner.{k}": hint for k, (hint, _) in planner_fields().items()}
    hints |= {f"robot.{k}": v for k, v in typing.get_type_hints(URConfig).items()}
    for key, flag, _ in options:  # text where the option takes no text: the same message
        if str in (hints.get(key), *typing.get_args(hints.get(key))):
            continue
        if tuple[str, ...] in typing.get_args(hints.get(key)):
            continue  # names ("a,b,c"): any text is one
        if key in ("dry_run", "no_figures"):
            continue  # a switch: it takes no text
        argv = [flag, "?"] if not key.startswith("robot.") else ["--robot", "ur", flag, "?"]
        file.write_text(json.dumps({"robot": {"name": "ur"}} if key.startswith("robot.") else {}))
        with pytest.raises(ValueError, match=rf"^{flag} '\?': expected "):
            _configs([*argv, "--config", str(file)])


def test_the_config_file_takes_the_robot_and_its_fields(tmp_path: Path) -> None:
    file = tmp_path / "arm.json"
    robot = {"name": "ur", "host": "10.0.0.2", "speed": 0.05, "workspace_min": [0.3, -0.2, 0.05]}
    file.write_text(json.dumps({"robot": robot, "camera": "opencv:0", "dry_run": True}))
    task = ["--instruction", "put the banana in the bowl"]
    config, by_file = _configs(["--config", str(file), *task])
    flags = [
        "--robot", "ur", "--robot-host", "10.0.0.2", "--robot-speed", "0.05",
        "--robot-workspace-min", "0.3,-0.2,0.05", "--camera", "opencv:0", "--dry-run",
    ]  # fmt: skip
    by_flags = _configs([*flags, *task])[1]
    want = URConfig(host="10.0.0.2", speed=0.05, workspace_min=(0.3, -0.2, 0.05))
    assert by_file == by_flags == RobotOptions("ur", "opencv:0", True, None, want)
    assert config.env == "ur5_table" and config.goal == "language"  # the robot's twin
    toml = tmp_path / "arm.toml"
    toml.write_text('robot = "ur"\ncamera = "opencv:1"\n')  # the name alone, TOML
    _, given = _configs(["--config", str(toml), "--robot-host", "h", "--robot-speed", "0.2"])
    assert given is not None and given.camera == "opencv:1"
    assert given.robot_config == URConfig(host="h", speed=0.2)  # flags beat the file
    file.write_text(json.dumps({"robot": {"name": "ur", "hots": "h"}}))
    with pytest.raises(ValueError, match=r"--robot-hots: not an option of robot 'ur'"):
        _configs(["--config", str(file)])
    file.write_text(json.dumps({"camera": "opencv:0"}))
    with pytest.raises(ValueError, match=r"^--camera needs --robot$"):
        _configs(["--config", str(file)])


def test_bad_values_end_the_run_in_one_line_naming_the_option_and_its_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = ["--env", "toy", "--out", str(tmp_path / "run")]
    cases = [
        (["--planner.sampling.w_vlm", "-1"], "--planner.sampling.w_vlm '-1': ", "finite and >= 0"),
        (["--max-steps", "x"], "--max-steps 'x': expected int", ""),
        (["--max-steps", "0"], "--max-steps must be >= 1", ""),
        (["--planner.tracker.method", "kcf"], "--planner.tracker.method 'kcf'", "'ncc', 'opencv'"),
    ]
    for argv, named, accepted in cases:
        assert main(["run", *argv, *out]) == 2
        err = capsys.readouterr().err.strip()
        assert named in err and accepted in err and len(err.splitlines()) == 1, err
        assert not (tmp_path / "run").exists()  # refused before anything was made


def test_a_field_added_to_a_declaration_is_a_flag_that_just_works(tmp_path: Path) -> None:
    @dataclasses.dataclass(frozen=True)
    class Added:
        view: bool = dataclasses.field(default=False, metadata={"help": "open a viewer"})
        port: int | None = dataclasses.field(default=None, metadata={"help": "its port"})
        tint: tuple[float, float, float] | None = None

    parser = argparse.ArgumentParser()
    parser.add_argument("--config")
    add_dataclass_flags(parser, Added)
    args = parser.parse_args(["--view", "--tint", "0.1,0.2,0.3"])
    assert collect_options(args, Added) == {"view": True, "tint": (0.1, 0.2, 0.3)}
    file = tmp_path / "added.toml"
    file.write_text("port = 9876\nview = false\n")
    args = parser.parse_args(["--config", str(file), "--view"])
    assert Added(**collect_options(args, Added)) == Added(view=True, port=9876)


def _compose_entries(argv: list[str]) -> tuple[int, list[str]]:
    """``main(argv)``'s exit status and the functions of the composition root entered from
    outside it, in order."""
    entered: list[str] = []

    def profile(frame: FrameType, event: str, arg: Any) -> None:
        if event != "call" or not frame.f_code.co_filename.endswith("evaluation/compose.py"):
            return
        caller = frame.f_back
        if caller is None or not caller.f_code.co_filename.endswith("evaluation/compose.py"):
            entered.append(frame.f_code.co_qualname)

    sys.setprofile(profile)
    try:
        code = main(argv)
    finally:
        sys.setprofile(None)
    return code, [e for e in entered if e != "<module>"]


def test_a_run_enters_the_composition_once_on_a_robot_as_in_simulation(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    tiny = ["--samples", "4", "--horizon", "2", "--max-steps", "3", "--no-figures"]
    code, entered = _compose_entries(["run", "--env", "toy", *tiny, "--out", str(tmp_path / "sim")])
    assert code == 0 and entered == ["build_episode", "Episode.rng", "Episode.close"]
    monkeypatch.setenv("VLMPC_ROBOTS", str(POINT_ARM))
    registry.load_robots()
    robot = ["--robot", "point", "--vlm", DEAD_VLM, "--checkpoint", "untrained"]
    robot += ["--instruction", "move the red square right"]
    code, entered = _compose_entries(["run", *robot, *tiny, "--out", str(tmp_path / "arm")])
    assert code == 0 and entered == ["build_episode", "Episode.rng", "Episode.close"]
    record = json.loads((tmp_path / "arm" / "episode.json").read_text())
    assert record["robot"] == "safe:point"  # behind the safety layer
    assert all("interventions" in r for r in record["records"])
