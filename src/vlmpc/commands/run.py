"""`vlmpc run`: one VLMPC episode, recorded for inspection.

Writes under ``--out``: ``episode.mp4`` (observations with the φ_C boxes and the executed action),
``episode.json`` (the summary and every step's PlanResult without videos) and
``steps/step_KK.png`` (O_t, the goal, the best and the worst predicted videos with their costs,
as the paper's Fig. 6). The episode follows the VP² protocol: reset to the instance's start state,
one zero-action step, then planned steps up to ``--max-steps`` env steps in all. On the block
board (``--env board``) a task is a language instruction (sampled per ``--instance``, or given
with ``--instruction``), there is no goal image (w_D = 0: the knowledge cost only), the planner
preset is "board" (2 cm sign steps in metres) and an episode has at most 200 env steps, as in
Language Table's evaluation. Every option of `vlmpc.evaluation.options.RunOptions` is a flag
here and in `vlmpc eval` with the same name and default; ``--planner.<dotted>`` sets one
parameter of the planner preset (see `vlmpc.config`); ``--config FILE`` gives any of them, and
the robot's (a ``[robot]`` table: ``name`` and its config's fields). All are checked before
anything is built (`vlmpc.commands.options`: one line naming the option, exit 2). Examples::

    vlmpc run --task push_red --out runs/push_red
    vlmpc run --task push_red --planner.sampling.sigma 0.3 --planner.cost.repulsion_radius 0.2
    vlmpc run --config my_run.toml --task push_blue     # options from a file, flags win
    vlmpc run --task push_red --goal language --vlm openai:gpt-4o --predictor dmvfn
    vlmpc run --task push_green --predictor simulator --preset cpu --max-steps 4
    vlmpc run --env toy --task avoid --samples 16 --horizon 3 --out runs/toy
    vlmpc run --env board --task block_to_area --seed 1 --predictor simulator --out runs/board
    vlmpc run --env board --instruction "push the red moon to the top left corner" \
        --predictor dmvfn --checkpoint checkpoints/board-adapt --out runs/board-moon
    vlmpc run --task push_red --table-rgb 0.1,0.15,0.4 --light-scale 0.3 --out runs/dark
    vlmpc run --task push_red --view                # watch each step in Rerun (vlmpc[view])
    vlmpc run --task push_red --view web            # the web viewer on localhost:9090
    vlmpc run --task push_red --view runs/push_red.rrd   # record for `rerun FILE.rrd` later

``--table-rgb R,G,B`` and ``--light-scale X`` set the look (`vlmpc.appearance`; RoboDesk's desk
and lights, the board's table around the board and its lights; other worlds refuse them). The
goal image is re-rendered from the instance's goal state in the episode's look unless
``--goal-look file`` keeps the goal file's image (then a look that differs is warned about, in
one line, and recorded); episode.json records ``appearance``, ``goal_appearance`` and
``goal_rerendered``.

``--view`` streams each step to Rerun (`vlmpc.view`): the camera frame and the goal, the VLM's
replies, the predicted frames of the cheapest candidates with their tracked boxes, the costs,
the chosen sequence, the action (logged before it is sent) and the latency per stage. Without
the ``view`` extra it prints how to install it and exits 2.

On a robot (``--robot ur --robot-host HOST --camera SPEC``) the ``--robot-*`` flags are the
fields of the chosen robot's config (`vlmpc.robots.ur.config.URConfig`: host, gripper wiring,
speed, the safety limits; a plugin robot's own), and the run connects the arm first
(a missing driver or a refused connection is one line, exit 2), installs the safety layer's
SIGINT / SIGTERM handlers, and always stops and disconnects at the end. A safety stop ends the
run with one line naming the check, exit 3; SIGINT / SIGTERM stop the arm at once and end the
run with exit 130 / 143. Either way episode.json is written, with every intervention and the
action actually sent at each step (``vlmpc report OUT`` shows them).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vlmpc.commands.options import (
    add_config_flag,
    add_dataclass_flags,
    add_planner_flags,
    cli_fields,
    collect_options,
    given_options,
    typed_options,
)
from vlmpc.commands.robot_flags import add_robot_flags, given_robot_flags, robot_config
from vlmpc.evaluation.options import EpisodeConfig, RobotOptions, RunOptions
from vlmpc.robots.registry import robot_names


@dataclass(frozen=True)
class RunOutput:
    """Where `vlmpc run` writes, and what (declared as the run options are: flags and
    ``--config`` keys from the fields).

    Attributes:
        out: the output directory.
        no_figures: skip the per-step PNGs.
    """

    out: str = field(default="runs/run", metadata={"help": "output directory"})
    no_figures: bool = field(default=False, metadata={"help": "skip the per-step PNGs"})


RUN_OUTPUT = tuple(RunOutput.__dataclass_fields__)


@dataclass(frozen=True)
class RunRequest:
    """What one `vlmpc run` does, validated: the episode, the robot (None: simulate), the
    output."""

    episode: EpisodeConfig
    robot: RobotOptions | None
    output: RunOutput


def add_episode_arguments(
    p: argparse.ArgumentParser, single: bool = True, robot: bool = False
) -> None:
    """The options that define an episode, derived from `EpisodeConfig` (shared by `vlmpc run`
    and `vlmpc bench planner`); without ``single`` the per-episode identity (task, instance,
    method, seed) is left to the caller; ``robot``: ``--config`` takes a robot's table."""
    add_config_flag(p, robot=robot)
    own = ("task", "instance", "method", "seed") if not single else ()
    add_dataclass_flags(p, EpisodeConfig, exclude=(*own, *RunOptions.__dataclass_fields__))
    add_dataclass_flags(p, RunOptions)
    add_planner_flags(p)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_episode_arguments(p, robot=True)
    add_dataclass_flags(p, RunOutput)
    robot = p.add_argument_group(
        f"a robot (vlmpc.robots: {' | '.join(robot_names())}): the same planner on hardware; "
        "--robot-* come from the robot's config (vlmpc.robots.registry)"
    )
    add_dataclass_flags(robot, RobotOptions)
    add_robot_flags(robot)


def episode_config(args: argparse.Namespace, **overrides: Any) -> EpisodeConfig:
    """The `EpisodeConfig` the parsed options (and ``--config``) describe."""
    fields = collect_options(args, EpisodeConfig)
    fields.update(overrides)
    return EpisodeConfig(**fields)


def run_request(args: argparse.Namespace) -> RunRequest:
    """What the parsed options describe: `vlmpc run`'s options gathered once (flags and
    ``--config``) and validated once, each by `vlmpc.values.parse_value` and its config
    (`vlmpc.commands.options`)."""
    from vlmpc.robots.registry import get_robot

    own = cli_fields(RobotOptions)
    names = [*EpisodeConfig.__dataclass_fields__, *(f.name for f in own), *RUN_OUTPUT]
    given = given_options(args, names, tables=("planner", "robot"))
    chosen = typed_options({f.name: given[f.name] for f in own if f.name in given}, RobotOptions)
    output = RunOutput(**typed_options({k: given[k] for k in RUN_OUTPUT if k in given}, RunOutput))
    fields = given_robot_flags(given)
    episode = typed_options(given, EpisodeConfig)
    if chosen.get("robot") is None:
        named = [f"--robot-{n.replace('_', '-')}" for n in fields]
        named += [f"--{f.replace('_', '-')}" for f in ("camera", "goal_image") if chosen.get(f)]
        if named:
            raise ValueError(f"{named[0]} needs --robot")
        return RunRequest(EpisodeConfig(**episode), None, output)
    spec = get_robot(chosen["robot"])
    robot = RobotOptions(**chosen, robot_config=robot_config(spec, fields))
    episode["goal"] = "image" if robot.goal_image else "language"
    if "env" not in given and spec.twin is not None:
        episode["env"] = spec.twin  # the robot's simulated twin
    return RunRequest(EpisodeConfig(**episode), robot, output)


SAFETY_STOP_EXIT = 3  # the exit status of a run that a safety stop ended


def _robot_env(episode: Any) -> Any:
    """The `RobotEnv` of a robot's episode."""
    from vlmpc.robots.env import RobotEnv

    env = episode.env
    if not isinstance(env, RobotEnv):
        raise TypeError(f"a robot's episode has a RobotEnv, not {type(env).__name__}")
    return env


def _play_robot(
    episode: Any, robot: RobotOptions, out: Path, figures: bool, viewer: Any = None
) -> Any:
    """The robot's episode played; an int is the exit status of a run that ended early."""
    from vlmpc.evaluation.record import play
    from vlmpc.robots.base import RobotError, SafetyStop

    try:
        summary = play(episode, out, figures=figures, observers=_observers(viewer, episode))
    except SafetyStop as stop:  # before the first step: nothing was sent, nothing to record
        print(f"vlmpc run: {stop}: the robot was stopped before its first step", file=sys.stderr)
        return SAFETY_STOP_EXIT
    except RobotError as err:  # a robot without the safety layer (a simulator) failed
        print(f"vlmpc run: error: --robot {robot.robot}: {err}", file=sys.stderr)
        return SAFETY_STOP_EXIT
    finally:
        episode.close()  # stops and disconnects
    reason = summary["stop_reason"]
    if reason in ("safety_stop", "interrupted"):
        stopped = "; the robot was stopped" if reason == "safety_stop" else ""
        print(
            f"vlmpc run: {summary['stop_detail']}{stopped} after {summary['steps']} steps; "
            f"wrote {out}/episode.json",
            file=sys.stderr,
        )
        tripped = getattr(_robot_env(episode).robot, "tripped", None)
        if reason == "safety_stop":
            return SAFETY_STOP_EXIT
        return 143 if tripped is not None and "SIGTERM" in str(tripped) else 130
    return summary


def _observers(viewer: Any, episode: Any) -> list[Any]:
    """The viewer's step observer of ``episode`` (``--view``), or none."""
    return [] if viewer is None else [viewer.logger(episode)]


def run(args: argparse.Namespace) -> int:
    from vlmpc.atomic import output_dir

    request = run_request(args)  # every option checked before anything is built
    viewer = None
    if request.episode.view is not None:  # before anything is built: a missing extra is one line
        from vlmpc.view.cli import open_viewer

        viewer = open_viewer(str(request.episode.view), "vlmpc run")
        if viewer is None:
            return 2
    try:
        # checked before the episode is built; removed again if the run fails before writing
        with output_dir(request.output.out, "--out") as out:
            status = _run(request, out, viewer)
    finally:
        if viewer is not None:
            viewer.close()
    if viewer is not None and status == 0:
        viewer.wait()
    return status


def _run(request: RunRequest, out: Path, viewer: Any = None) -> int:
    from vlmpc.evaluation.compose import build_episode
    from vlmpc.evaluation.record import play
    from vlmpc.robots.base import RobotError
    from vlmpc.robots.extras import MissingExtra

    config, robot = request.episode, request.robot
    figures = not request.output.no_figures
    if robot is not None:
        try:
            episode = build_episode(config, keep_videos=figures, robot=robot)
            _robot_env(episode).robot.connect()  # installs the safety layer's signal handlers
        except (RobotError, MissingExtra) as err:
            print(f"vlmpc run: error: --robot {robot.robot}: {err}", file=sys.stderr)
            return 2
        played = _play_robot(episode, robot, out, figures, viewer)
        if isinstance(played, int):
            return played
        summary = played
    else:
        episode = build_episode(config, keep_videos=figures)
        parsed = episode.description.get("parsed_goal")
        if parsed:  # a world that reads the instruction: say how, before acting on it
            fields = " ".join(f"{k}={v}" for k, v in parsed.items() if v is not None)
            print(f"--instruction {config.instruction!r} read as: {fields}")
        try:
            summary = play(episode, out, figures=figures, observers=_observers(viewer, episode))
        finally:
            episode.close()
    d = episode.description
    look = d.get("appearance", {}).get("label", "default")
    print(
        f"{config.task} instance {config.instance} ({config.method}, VLM {d['vlm']}, "
        f"predictor {d['predictor']}, N={d['num_samples']} T={d['horizon']}, look {look}): "
        f"success={summary['success']} after {summary['steps']} steps "
        f"({summary['stop_reason']}), {summary['wall_s']:.1f} s; wrote {out}/episode.mp4, "
        "episode.json" + (", steps/*.png" if figures else "")
    )
    return 0
