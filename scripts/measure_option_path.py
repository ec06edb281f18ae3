"""How `vlmpc run`'s options travel, measured by tracing one run: stops, places, climbs, the
composition root's entries and the objects a robot's control step crosses.

Usage (from the repository root, with the package importable)::

    python scripts/measure_option_path.py sim   -- vlmpc-run-args...
    python scripts/measure_option_path.py robot -- vlmpc-run-args...   # against FakeRTDE

Definitions (applied by this script, the same for any commit):

- a *stop* is a call of a function of the ``vlmpc`` package that receives, as an argument, an
  *option carrier*: the parsed ``argparse.Namespace``, a config dataclass instance that holds
  options (`EpisodeConfig`, `RunOptions`, `RobotOptions`, `EvalConfig`, `PlannerConfig` and its
  parts, `WorldRequest`, a registered robot's config) or a mapping whose keys include an option's
  key: a dotted planner parameter or ``robot.<field>``, or three or more fields of those configs
  (fewer would count a goal file's or a checkpoint's own keys); counted from
  ``main(argv)`` until the episode is built (``build_episode`` returns; on the commit before
  the one composition, the last builder of the robot's episode);
- a *place* is a distinct function (module + qualified name) among the stops;
- a *climb* is a stop whose callee sits in a higher layer than its caller (layers, low to high:
  config / values / types / plugins; stages, planner, control, worlds, robots; evaluation;
  commands and cli);
- *calls*: how often the run reads the ``--config`` file, checks the planner overrides, the
  episode's options and the robot's options (`read_config_file`, `apply_overrides`,
  `EpisodeConfig.__post_init__`, `check_robot_options`);
- *compose entries*: calls into a function defined in ``vlmpc/evaluation/compose.py`` from
  code outside that file, during the whole run;
- *objects on a control step*: when the arm's driver receives a planned motion (FakeRTDE's
  ``moveL``), the distinct objects on the call stack from ``play`` to the driver: a method's
  ``self``, or the function for a plain function; and when the predictor is called in the same
  step, the same from ``play`` to the predictor's ``rollout``.

Prints one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Mapping
from pathlib import Path
from types import FrameType
from typing import Any

import vlmpc

PACKAGE = str(Path(vlmpc.__file__).resolve().parent)  # the vlmpc being measured
ROOT = Path(PACKAGE).parents[1]  # its checkout (tests/robots holds FakeRTDE)
LAYERS = {"commands": 4, "cli.py": 4, "evaluation": 3}
LOW = ("config.py", "values.py", "types.py", "plugins.py")
COUNTED = (
    "read_config_file",
    "apply_overrides",
    "EpisodeConfig.__post_init__",
    "check_robot_options",
)


def _layer(filename: str) -> int:
    rel = filename[len(PACKAGE) + 1 :]
    head = rel.split("/")[0]
    if head in LAYERS:
        return LAYERS[head]
    return 1 if head in LOW else 2


def _carrier_classes() -> tuple[type, ...]:
    import vlmpc.config as config
    import vlmpc.evaluation.options as options
    from vlmpc.robots.registry import get_robot, robot_names
    from vlmpc.worlds import WorldRequest

    classes: list[type] = [
        options.RunOptions,
        config.PlannerConfig,
        config.SamplingConfig,
        config.TrackerConfig,
        config.CostConfig,
        WorldRequest,
    ]
    classes += [getattr(options, n) for n in ("RobotOptions",) if hasattr(options, n)]
    try:
        from vlmpc.evaluation.runner import EvalConfig

        classes.append(EvalConfig)
    except ImportError:
        pass
    classes += [get_robot(n).config for n in robot_names()]
    return tuple(classes)


def _option_keys(classes: tuple[type, ...]) -> set[str]:
    from vlmpc.config import planner_fields

    keys = {f.name for c in classes for f in dataclasses.fields(c)}
    keys |= set(planner_fields()) | {f"planner.{k}" for k in planner_fields()}
    keys |= {f"robot.{k}" for k in keys}
    return keys - {"method", "name", "task"}  # too generic to say a mapping holds options


class Tracer:
    def __init__(self, mode: str) -> None:
        self.classes = _carrier_classes()
        self.keys = _option_keys(self.classes)
        self.stops: list[tuple[str, str, int, int]] = []
        self.tracing_options = True
        self.compose_entries: list[str] = []
        self.stack_at_move: list[str] | None = None
        self.stack_at_rollout: list[str] | None = None
        self.planned = False
        self.mode = mode
        self.calls = dict.fromkeys(COUNTED, 0)

    def _carries(self, value: Any) -> bool:
        if isinstance(value, (argparse.Namespace, *self.classes)):
            return True
        if isinstance(value, Mapping):
            try:
                keys = {k for k in value if isinstance(k, str) and k in self.keys}
            except TypeError:
                return False
            return len(keys) >= 3 or any("." in k for k in keys)
        return False

    def __call__(self, frame: FrameType, event: str, arg: Any) -> None:
        if event == "return" and frame.f_code.co_name in ("build_episode", "build_robot_episode"):
            if frame.f_code.co_filename.startswith(PACKAGE):
                self.tracing_options = False
            return
        if event != "call":
            return
        code = frame.f_code
        name = code.co_filename
        if code.co_name == "moveL" and self.planned and self.stack_at_move is None:
            self.stack_at_move = _objects(frame)
        if not name.startswith(PACKAGE):
            return
        if code.co_qualname in self.calls:
            self.calls[code.co_qualname] += 1
        caller = frame.f_back
        caller_name = caller.f_code.co_filename if caller is not None else ""
        if name.endswith("evaluation/compose.py") and not caller_name.endswith(
            "evaluation/compose.py"
        ):
            self.compose_entries.append(code.co_qualname)
        if code.co_name == "plan" and "planner" in name:
            self.planned = True
        first_rollout = self.planned and self.stack_at_rollout is None
        if code.co_name == "rollout" and first_rollout and "prediction" in name:
            self.stack_at_rollout = _objects(frame)
        if not self.tracing_options:
            return
        args = [
            frame.f_locals[v]
            for v in code.co_varnames[: code.co_argcount + code.co_kwonlyargcount]
            if v in frame.f_locals
        ]
        if code.co_name != "__init__" and any(self._carries(a) for a in args):
            up = _layer(caller_name) if caller_name.startswith(PACKAGE) else 5
            self.stops.append((name[len(PACKAGE) + 1 :], code.co_qualname, _layer(name), up))


def _objects(frame: FrameType | None) -> list[str]:
    """The distinct objects on the stack from ``play`` down to ``frame``, outermost first."""
    seen: list[str] = []
    ids: set[int] = set()
    chain = []
    while frame is not None:
        chain.append(frame)
        if frame.f_code.co_name == "play":
            break
        frame = frame.f_back
    for f in reversed(chain):
        owner = f.f_locals.get("self")
        if owner is not None:
            key, label = id(owner), type(owner).__name__
        else:
            key, label = id(f.f_code), f.f_code.co_name + "()"
        if key not in ids:
            ids.add(key)
            seen.append(label)
    return seen


def main() -> int:
    mode = sys.argv[1]
    argv = sys.argv[sys.argv.index("--") + 1 :]
    from vlmpc.cli import main as vlmpc_main

    server = None
    if mode == "robot":
        sys.path.insert(0, str(ROOT / "tests" / "robots"))
        from fake_rtde import FakeRTDE
        from robot_helpers import DirectionServer

        from vlmpc.robots.ur import robot as ur_robot

        fake = FakeRTDE()
        ur_robot.default_backend = lambda: fake
        server = DirectionServer()
        argv = [a.replace("VLM_URL", server.url) for a in argv]
    tracer = Tracer(mode)
    sys.setprofile(tracer)
    try:
        rc = vlmpc_main(argv)
    finally:
        sys.setprofile(None)
        if server is not None:
            server.close()
    places = sorted({f"{m}:{q}" for m, q, _, _ in tracer.stops})
    climbs = [s for s in tracer.stops if s[2] > s[3]]
    print(
        json.dumps(
            {
                "rc": rc,
                "stops": len(tracer.stops),
                "places": len(places),
                "climbs": len(climbs),
                "calls": tracer.calls,
                "compose_entries": len(tracer.compose_entries),
                "compose_entered": tracer.compose_entries,
                "objects_at_move": tracer.stack_at_move,
                "objects_at_rollout": tracer.stack_at_rollout,
                "place_list": places,
                "climb_list": sorted({f"{m}:{q}" for m, q, _, _ in climbs}),
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
