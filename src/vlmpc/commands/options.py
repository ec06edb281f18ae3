"""One way from flag to config: the options are declared once, parsed once, validated once.

Declared: the options are the fields of typed configs, and each has one key, its path:

- a field of `EpisodeConfig` (with `RunOptions`) or `RobotOptions`: its name, e.g.
  ``num_samples``; flag ``--name-with-dashes`` or the field's ``flag`` metadata (``--samples``);
- a leaf parameter of `vlmpc.config.PlannerConfig`: ``planner.<dotted>``, flag the same
  (``--planner.sampling.sigma``);
- a field of a registered robot's config: ``robot.<field>``, flag ``--robot-<field-with-dashes>``
  (`vlmpc.commands.robot_flags`).

`add_dataclass_flags` and `add_planner_flags` derive the flags (adding a field to a config
adds its flag); they keep what was typed as text and convert nothing.

Parsed: `given_options` gathers every key given, from the command line and from ``--config FILE``
(JSON or TOML; tables nest into dotted keys: ``[planner.sampling]``; the robot's table
``[robot]`` holds its ``name`` and its config's fields). A flag given beats the file, the file
beats the default; a key the command does not know is refused, naming the file.

Validated: every value, text from a flag or a value from the file, is converted by
`vlmpc.values.parse_value` with its field's type (a one-line error naming the flag and the
accepted form, exit 2), and each config checks its ranges in ``__post_init__``. `collect_options`
does both for the fields of config classes; the planner's overrides and a robot's fields go
through the same converter in `vlmpc.config.apply_overrides` and
`vlmpc.commands.robot_flags.robot_config`.

This module imports no torch: building ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tomllib
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from vlmpc.values import parse_value

__all__ = [
    "PLANNER_PREFIX",
    "ROBOT_PREFIX",
    "add_config_flag",
    "add_dataclass_flags",
    "add_planner_flags",
    "cli_fields",
    "collect_options",
    "flag_of",
    "given_options",
    "typed_options",
]

PLANNER_PREFIX = "planner."
ROBOT_PREFIX = "robot."  # the key of a robot config's field f is "robot.f"
_UNSET = object()  # argparse default: tells "not given" from "given the default value"


def flag_of(f: dataclasses.Field[Any]) -> str:
    """The CLI flag of a config field."""
    return str(f.metadata.get("flag") or "--" + f.name.replace("_", "-"))


def cli_fields(cls: type, exclude: Iterable[str] = ()) -> list[dataclasses.Field[Any]]:
    """The fields of ``cls`` that have flags (``cli=False`` metadata opts out)."""
    skip = set(exclude)
    return [
        f
        for f in dataclasses.fields(cls)
        if f.name not in skip and f.metadata.get("cli", True) is not False
    ]


def add_dataclass_flags(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    cls: type,
    exclude: Iterable[str] = (),
) -> None:
    """One flag per field of ``cls`` (see the module docstring); a bool field that defaults to
    False is a switch (``--dry-run``). The text is kept as typed: `collect_options` converts."""
    hints = typing.get_type_hints(cls)
    for f in cli_fields(cls, exclude):
        default = f.default if f.default is not dataclasses.MISSING else None
        kwargs: dict[str, Any] = {"dest": f.name, "default": _UNSET}
        if hints[f.name] is bool and default is False:
            kwargs.update(action="store_const", const="true", help=f.metadata.get("help", ""))
        else:
            shown = f.metadata.get("shown") or (
                "world default" if default is None else repr(default)
            )
            kwargs["help"] = f"{f.metadata.get('help', '')} (default: {shown})"
            if "choices" in f.metadata:  # shown in --help; `cls` itself checks the value
                kwargs["metavar"] = "{" + ",".join(f.metadata["choices"]) + "}"
            for key in ("nargs", "const", "metavar"):  # a flag that may stand alone (--view)
                if key in f.metadata:
                    kwargs[key] = f.metadata[key]
        parser.add_argument(flag_of(f), **kwargs)


def add_planner_flags(parser: argparse.ArgumentParser) -> None:
    """``--planner.<dotted>`` for every planner parameter (default: the preset's value)."""
    from vlmpc.config import planner_fields

    group = parser.add_argument_group(
        "planner parameters",
        "override one parameter of the preset (dotted names; see vlmpc.config)",
    )
    for name, (hint, default) in planner_fields().items():
        type_name = getattr(hint, "__name__", str(hint)).replace("typing.", "")
        group.add_argument(
            f"--{PLANNER_PREFIX}{name}",
            dest=f"{PLANNER_PREFIX}{name}",
            default=_UNSET,
            metavar="VALUE",
            help=f"{type_name}; default: the preset's (paper preset: {default!r})",
        )


def add_config_flag(parser: argparse.ArgumentParser, robot: bool = False) -> None:
    """``--config FILE``; with ``robot`` the file may hold the robot's table too."""
    tables = "a [planner] table for dotted planner parameters"
    if robot:
        tables += ", a [robot] table for the robot's name and config fields"
    parser.add_argument(
        "--config", default=None, metavar="FILE", help=f"JSON or TOML file of options ({tables})"
    )


def read_config_file(path: str) -> dict[str, Any]:
    """The options in a JSON or TOML file; errors name the file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ValueError(f"--config {path}: cannot read it ({err.strerror})") from None
    try:
        data = tomllib.loads(text) if p.suffix == ".toml" else json.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as err:
        raise ValueError(f"--config {path}: not valid {p.suffix[1:] or 'JSON'} ({err})") from None
    if not isinstance(data, dict):
        raise ValueError(
            f"--config {path}: must hold a table of options, got {type(data).__name__}"
        )
    return data


def given_options(
    args: argparse.Namespace, names: Iterable[str], tables: Iterable[str] = ("planner",)
) -> dict[str, Any]:
    """Every option given, by key (see the module docstring), as the user wrote it.

    Args:
        args: the parsed command line (its ``config`` names the file, if any).
        names: the plain keys the command takes (its config classes' field names).
        tables: the dotted tables it takes: "planner", and "robot" for `vlmpc run`.

    Raises:
        ValueError: the file cannot be read, or holds a key the command does not take.
    """
    known = set(names)
    prefixes = tuple(f"{t}." for t in tables)
    path = getattr(args, "config", None)
    given: dict[str, Any] = {}
    if path:
        data = read_config_file(path)
        for table in ("planner", "robot"):
            if table in tables and table in data and not isinstance(data[table], dict):
                if table == "robot" and "robot" in known:  # `robot = "ur"`: just the name
                    continue
                raise ValueError(f"--config {path}: [{table}] must be a table")
        given = dict(_flatten(data))
        if "robot" in tables and "robot.name" in given:
            given["robot"] = given.pop("robot.name")
        unknown = [k for k in given if k not in known and not k.startswith(prefixes)]
        if unknown:
            raise ValueError(
                f"--config {path}: unknown options {unknown}; known: {sorted(known)}"
                + "".join(f" and [{t}]" for t in tables)
            )
    for key, value in vars(args).items():
        if value is not _UNSET and (key in known or key.startswith(prefixes)):
            given[key] = value
    return given


def collect_options(args: argparse.Namespace, *classes: type) -> dict[str, Any]:
    """Field values for ``classes`` from the parsed flags, ``--config`` and the defaults: the
    options given (`given_options`), typed (`typed_options`)."""
    names = [f.name for cls in classes for f in dataclasses.fields(cls)]
    return typed_options(given_options(args, names), *classes)


def typed_options(given: Mapping[str, Any], *classes: type) -> dict[str, Any]:
    """The fields of ``classes`` among the options ``given``, each converted to its field's
    type by `vlmpc.values.parse_value`, plus "planner": the dotted overrides as given (the
    planner's config converts them with the same function, `vlmpc.config.apply_overrides`)."""
    hints: dict[str, Any] = {}
    flags: dict[str, str] = {}
    for cls in classes:
        hints.update(typing.get_type_hints(cls))
        flags.update({f.name: flag_of(f) for f in dataclasses.fields(cls)})
    out = {
        key: parse_value(hints[key], value, flags[key])
        for key, value in given.items()
        if key in flags and key != "planner"
    }
    planner = {
        k[len(PLANNER_PREFIX) :]: v for k, v in given.items() if k.startswith(PLANNER_PREFIX)
    }
    if planner:
        out["planner"] = planner
    return out


def _flatten(table: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    for key, value in table.items():
        if isinstance(value, Mapping):
            yield from _flatten(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value
