"""The one validator of option values: text from a flag or a value from a config file, typed.

Every option that reaches an episode's composition — the run options (`vlmpc.evaluation.options`),
the dotted planner parameters (`vlmpc.config.apply_overrides`), a robot's config fields
(`vlmpc.commands.robot_flags`) — is converted here from what the user wrote to its field's type,
whether it came from the command line (text) or from ``--config FILE`` (JSON / TOML values).
Ranges are the configs' own (their ``__post_init__``); this module checks forms.

Accepted forms, by type hint:

- ``int``, ``float``: a number or its text ("3", "0.25", "1e-3"); an int field takes a float
  only when it is whole (3.0), never a bool.
- ``bool``: true / false, or the text "true", "false", "1", "0", "yes", "no", "on", "off".
- ``str``: text only.
- ``Literal[...]``: one of its values.
- ``tuple[X, ...]`` / ``tuple[X, Y, Z]``: a list, or text "a,b,c" (or JSON "[[1, 2], [3, 4]]"
  for a nested tuple); a fixed length is checked.
- ``X | None``: None, or the text "none" / "null" where ``X`` is not text (where it is, "none"
  stays the word).
- any other type: the value as given; the config that declares it checks it.

A value of the wrong form raises ``ValueError("OPTION 'RAW': expected FORM")``, one line naming
the option as the user wrote it (``--planner.sampling.sigma``, ``--robot-speed``, ...).
Standard library only: building ``--help`` imports it.
"""

from __future__ import annotations

import json
import types
import typing
from typing import Any

__all__ = ["parse_value", "type_name"]

_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


class _Wrong(Exception):
    """A value of the wrong form (the message says which form was expected)."""


def type_name(hint: Any) -> str:
    """A readable name of a type hint: "float", "tuple[float, ...]", "int | None"."""
    if isinstance(hint, type) and not typing.get_args(hint):
        return hint.__name__
    return str(hint).replace("typing.", "").replace("NoneType", "None")


def parse_value(hint: Any, raw: Any, option: str) -> Any:
    """``raw`` (text or a parsed file value) as a value of type ``hint``.

    Args:
        hint: the field's type hint (resolved, not a string).
        raw: what was given.
        option: the option as the user names it, for the error.

    Raises:
        ValueError: one line naming ``option``, ``raw`` and the accepted form.
    """
    try:
        return _convert(hint, raw)
    except _Wrong as wrong:
        detail = f" ({wrong})" if str(wrong) else ""
        raise ValueError(f"{option} {raw!r}: expected {type_name(hint)}{detail}") from None


def _is_union(hint: Any) -> bool:
    return typing.get_origin(hint) in (typing.Union, types.UnionType)


def _convert(hint: Any, raw: Any) -> Any:
    if hint is Any:
        return raw
    if _is_union(hint):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        optional = len(options) < len(typing.get_args(hint))
        if optional and raw is None:
            return None
        is_none = isinstance(raw, str) and raw.strip().lower() in ("none", "null")
        if optional and str not in options and is_none:
            return None
        for option in options:
            try:
                return _convert(option, raw)
            except _Wrong:
                continue
        raise _Wrong("")
    origin = typing.get_origin(hint)
    if origin is typing.Literal:
        choices = typing.get_args(hint)
        value = raw.strip() if isinstance(raw, str) else raw
        if value in choices:
            return value
        raise _Wrong("one of " + ", ".join(repr(c) for c in choices))
    if origin is tuple:
        return _tuple(hint, raw)
    if hint is bool:
        if isinstance(raw, bool):
            return raw
        if isinstance(raw, str) and raw.strip().lower() in _TRUE + _FALSE:
            return raw.strip().lower() in _TRUE
        raise _Wrong("true or false")
    if hint is int:
        return _int(raw)
    if hint is float:
        if isinstance(raw, bool):
            raise _Wrong("")
        try:
            return float(raw.strip() if isinstance(raw, str) else raw)
        except (TypeError, ValueError):
            raise _Wrong("") from None
    if hint is str:
        if isinstance(raw, str):
            return raw
        raise _Wrong("text")
    return raw  # a type of its own: the config that declares it checks it


def _int(raw: Any) -> int:
    if isinstance(raw, bool):
        raise _Wrong("")
    if isinstance(raw, int):
        return raw
    if isinstance(raw, float) and raw.is_integer():
        return int(raw)
    if isinstance(raw, str):
        try:
            return int(raw.strip())
        except ValueError:
            raise _Wrong("") from None
    raise _Wrong("")


def _tuple(hint: Any, raw: Any) -> tuple[Any, ...]:
    items = typing.get_args(hint)
    if isinstance(raw, str):
        text = raw.strip()
        if text.startswith(("[", "(")):
            try:
                raw = json.loads(text.replace("(", "[").replace(")", "]"))
            except ValueError:
                raise _Wrong("a JSON list") from None
        else:
            raw = [part.strip() for part in text.split(",") if part.strip()]
    if not isinstance(raw, (list, tuple)):
        raise _Wrong("a list, or comma-separated values")
    if len(items) == 2 and items[1] is Ellipsis:
        return tuple(_convert(items[0], v) for v in raw)
    if items and len(raw) != len(items):
        raise _Wrong(f"{len(items)} comma-separated values")
    if not items:
        return tuple(raw)
    return tuple(_convert(kind, v) for kind, v in zip(items, raw, strict=True))
