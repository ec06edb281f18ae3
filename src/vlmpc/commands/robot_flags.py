"""The robot flags of `vlmpc run`, derived from the registered robots' config dataclasses.

Every field of every registered robot's config (`vlmpc.robots.registry.RobotSpec.config`) is
one flag ``--robot-<field-with-dashes>`` (or the field's ``flag`` metadata), its help from the
field's ``help`` metadata, the robots that take it and its default (a field name that several
robots share is one flag). `robot_config` builds the chosen robot's config from the values given
(``robot.<field>`` keys, from flags or from ``--config``'s ``[robot]`` table): each is converted
by `vlmpc.values.parse_value`, the converter of every option (int, float, str, bool, a tuple
written ``x,y,z``), and a field of another robot is refused with the chosen robot's own. The
config's ``__post_init__`` validates the values. This is the same derivation as the run options'
(`vlmpc.commands.options`), one level down: flags come from fields, never written by hand.
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from typing import Any

from vlmpc.commands.options import ROBOT_PREFIX, cli_fields
from vlmpc.robots.registry import RobotSpec, get_robot, robot_names
from vlmpc.values import parse_value

__all__ = ["DEST_PREFIX", "add_robot_flags", "given_robot_flags", "robot_config", "robot_flag"]

DEST_PREFIX = ROBOT_PREFIX  # the argparse dest of field f is "robot.f"


def robot_flag(f: dataclasses.Field[Any]) -> str:
    """The flag of a robot config field."""
    return str(f.metadata.get("flag") or "--robot-" + f.name.replace("_", "-"))


def add_robot_flags(group: argparse._ArgumentGroup | argparse.ArgumentParser) -> None:
    """One flag per field of the registered robots' configs (see the module docstring)."""
    fields: dict[str, tuple[dataclasses.Field[Any], list[str]]] = {}
    for name in robot_names():
        for f in cli_fields(get_robot(name).config):
            fields.setdefault(robot_flag(f), (f, []))[1].append(name)
    for flag, (f, robots) in fields.items():
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        default = "required" if required else f"default {_shown(f.default)}"
        group.add_argument(
            flag,
            dest=DEST_PREFIX + f.name,
            default=argparse.SUPPRESS,  # absent unless given: the config's default applies
            metavar="VALUE",
            help=f"{f.metadata.get('help', '')} (robot {', '.join(robots)}; {default})",
        )


def _shown(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(str(v) for v in value)
    return repr(value)


def given_robot_flags(given: argparse.Namespace | dict[str, Any]) -> dict[str, Any]:
    """field name -> the value given, for the robot fields on the command line (a Namespace)
    or among the keys `vlmpc.commands.options.given_options` gathered (a dict)."""
    items = vars(given).items() if isinstance(given, argparse.Namespace) else given.items()
    return {key[len(DEST_PREFIX) :]: value for key, value in items if key.startswith(DEST_PREFIX)}


def robot_config(spec: RobotSpec, given: dict[str, Any]) -> Any:
    """``spec``'s config from the robot fields ``given`` (field name -> text or file value)."""
    own = {f.name: f for f in cli_fields(spec.config)}
    foreign = [name for name in given if name not in own]
    if foreign:
        flags = ", ".join("--robot-" + n.replace("_", "-") for n in foreign)
        options = ", ".join(robot_flag(f) for f in own.values()) or "none"
        raise ValueError(f"{flags}: not an option of robot {spec.name!r} (its options: {options})")
    hints = typing.get_type_hints(spec.config)
    values = {n: parse_value(hints[n], raw, robot_flag(own[n])) for n, raw in given.items()}
    return spec.make_config(**values)
