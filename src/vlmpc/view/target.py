"""Where ``--view`` sends an episode: the native viewer, the web viewer, or an .rrd file.

Light on purpose (no rerun import): `vlmpc.evaluation.options` checks ``--view`` with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

__all__ = ["ViewTarget", "parse_target"]

ViewKind = Literal["native", "web", "file"]


@dataclass(frozen=True)
class ViewTarget:
    """A parsed ``--view`` value.

    Attributes:
        kind: "native" (spawn the Rerun viewer), "web" (serve the web viewer on localhost) or
            "file" (record to ``path``, open nothing).
        path: the .rrd file of a "file" target, else None.
    """

    kind: ViewKind
    path: Path | None = None

    def for_episode(self, name: str) -> ViewTarget:
        """The target of one of several episodes: a file target gets the episode's name
        (``FILE.rrd`` -> ``FILE-<name>.rrd``); a viewer shows every episode as a recording."""
        if self.path is None:
            return self
        safe = name.replace("/", "-")
        return ViewTarget("file", self.path.with_name(f"{self.path.stem}-{safe}.rrd"))


def parse_target(text: str, flag: str = "--view") -> ViewTarget:
    """``native`` | ``web`` | ``FILE.rrd`` -> a `ViewTarget`; ValueError naming ``flag``."""
    value = text.strip()
    if value in ("native", "web"):
        return ViewTarget(value)  # type: ignore[arg-type]
    if value.endswith(".rrd") and len(value) > len(".rrd"):
        return ViewTarget("file", Path(value))
    if flag != "--view":  # an option that takes only a file (`vlmpc view --out`)
        raise ValueError(f"{flag} must be a FILE.rrd path, got {text!r}")
    raise ValueError(
        f"{flag} must be 'native' (the default when given alone), 'web' or a FILE.rrd path, "
        f"got {text!r}"
    )
