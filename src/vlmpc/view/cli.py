"""What the commands share about ``--view``: opening the viewer, or one line saying how to
install it (the commands then exit 2)."""

from __future__ import annotations

import sys

from vlmpc.robots.extras import MissingExtra
from vlmpc.view import INSTALL_HINT
from vlmpc.view.target import parse_target
from vlmpc.view.viewer import Viewer

__all__ = ["open_viewer"]


def open_viewer(
    spec: str, command: str, *, several: bool = False, flag: str = "--view", figure: bool = False
) -> Viewer | None:
    """The `Viewer` of a ``--view`` value, or None after printing the install hint (no
    rerun-sdk).

    Args:
        spec: "native", "web" or a FILE.rrd path (checked by `parse_target`).
        command: the command's name, for the message ("vlmpc run").
        several: more than one episode will be shown (`Viewer`).
        flag: the option's name, for the message.
        figure: the layout shows recorded runs' per-step PNGs (`Viewer`).
    """
    target = parse_target(spec, flag)
    try:
        return Viewer(target, several=several, figure=figure)
    except MissingExtra:
        print(
            f"{command}: error: {flag} needs Rerun, an optional extra: {INSTALL_HINT}",
            file=sys.stderr,
        )
        return None
