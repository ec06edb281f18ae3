"""The live viewer: each step of an episode streamed to Rerun (`vlmpc run --view`).

What a step shows (entity paths of `vlmpc.view.logger`): the camera frame with φ_C's boxes and
the goal image; φ_s's directions, φ_C's boxes and φ_D's weight as the VLM gave them; the
predicted frames of the ``top_k`` cheapest candidates over the horizon with the tracked boxes on
them; each candidate's cost terms and the chosen sequence; the action planned (logged before it
is sent), the action sent and, on a robot, the action applied and every safety intervention;
seconds per planning stage. Two timelines: ``step`` (the env step) and ``horizon`` (the
predicted frame t+1 .. t+T).

Rerun (``rerun-sdk``) is an optional extra, ``pip install 'vlmpc[view]'``; only
`vlmpc.view.target` (parsing ``--view``) imports without it. `require_rerun` is the guard that
names the extra.
"""

from __future__ import annotations

from types import ModuleType

from vlmpc.view.target import ViewTarget, parse_target

__all__ = ["INSTALL_HINT", "ViewTarget", "parse_target", "require_rerun"]

INSTALL_HINT = "pip install 'vlmpc[view]'"


def require_rerun(what: str = "--view") -> ModuleType:
    """The ``rerun`` module, or `vlmpc.robots.extras.MissingExtra` naming the ``view`` extra."""
    from vlmpc.robots.extras import import_extra

    return import_extra("rerun", "view", what)
