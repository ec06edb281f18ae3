"""CLI flags derived from the typed configs: one declaration for `vlmpc run` and `vlmpc eval`.

`add_dataclass_flags` turns the fields of a config dataclass (`RunOptions`, the fields of
`EpisodeConfig` of its own) into flags: ``--name-with-dashes`` (or the field's ``flag``
metadata), the field's help and default; `add_planner_flags` adds one ``--planner.<dotted>``
flag for every leaf parameter of `vlmpc.config.PlannerConfig` (σ, w_VLM, ρ, N, T, γ, tracker
settings); ``--config FILE`` reads any of these from a JSON or TOML file (a ``planner`` table for
the dotted ones). A flag given on the command line beats the file, the file beats the default.
Values are validated by the configs themselves (pydantic checks the planner's types).

This module imports no torch: building ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tomllib
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Any

__all__ = [
    "PLANNER_PREFIX",
    "add_config_flag",
    "add_dataclass_flags",
    "add_planner_flags",
    "collect_options",
    "flag_of",
]

PLANNER_PREFIX = "planner."
_UNSET = object()  # argparse default: tells "not given" from "given the default value"


def flag_of(f: dataclasses.Field[Any]) -> str:
    """The CLI flag of a config field."""
    return str(f.metadata.get("flag") or "--" + f.name.replace("_", "-"))


def _scalar_type(hint: Any) -> Any:
    """int for ``int | None``, str for ``str | None``, ..."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    base = args[0] if args else hint
    return base if base in (int, float, str) else str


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
    """One flag per field of ``cls`` (see the module docstring)."""
    hints = typing.get_type_hints(cls)
    for f in cli_fields(cls, exclude):
        default = f.default if f.default is not dataclasses.MISSING else None
        shown = f.metadata.get("shown") or ("world default" if default is None else repr(default))
        kwargs: dict[str, Any] = {
            "dest": f.name,
            "type": _scalar_type(hints[f.name]),
            "default": _UNSET,
            "help": f"{f.metadata.get('help', '')} (default: {shown})",
        }
        for key in ("choices", "nargs", "const", "metavar"):  # a flag that may stand alone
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


def add_config_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config",
        default=None,
        metavar="FILE",
        help="JSON or TOML file of options (a [planner] table for dotted planner parameters)",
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


def collect_options(args: argparse.Namespace, *classes: type) -> dict[str, Any]:
    """Field values for ``classes`` from the parsed flags, ``--config`` and the defaults.

    Returns only the fields given (by flag or file), plus "planner": the dotted overrides.
    """
    names = {f.name for cls in classes for f in dataclasses.fields(cls)}
    from_file = read_config_file(args.config) if getattr(args, "config", None) else {}
    unknown = [k for k in from_file if k not in names and k != "planner"]
    if unknown:
        raise ValueError(
            f"--config {args.config}: unknown options {unknown}; known: {sorted(names)}"
        )
    out: dict[str, Any] = {k: v for k, v in from_file.items() if k != "planner"}
    planner = from_file.get("planner", {})
    if not isinstance(planner, dict):
        raise ValueError(f"--config {args.config}: [planner] must be a table")
    planner = dict(_flatten(planner))
    for key, value in vars(args).items():
        if value is _UNSET:
            continue
        if key.startswith(PLANNER_PREFIX):
            planner[key[len(PLANNER_PREFIX) :]] = value
        elif key in names:
            out[key] = value
    if planner:
        out["planner"] = planner
    return out


def _flatten(table: dict[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    for key, value in table.items():
        if isinstance(value, dict):
            yield from _flatten(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value
