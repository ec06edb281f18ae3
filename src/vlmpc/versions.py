"""The versions of the software a result was measured with.

A success rate depends on more than the code of this package: the physics (MuJoCo, dm_control,
RoboDesk, gym), the numerics (NumPy, PyTorch) and the image pipeline (OpenCV) all change what an
episode does. Every run and every episode record stores :func:`environment_versions`, so that a
report can say what its numbers came from and warn when they come from more than one environment.

The versions are read from the installed distributions' metadata (``importlib.metadata``), never by
importing the packages: importing torch or MuJoCo costs seconds and, for MuJoCo, picks a GL
backend, neither of which recording a version should do. A run from a git checkout also records
the commit of the package's source (``vlmpc_commit``): the version number alone does not change
between the commits a result table is built from.
"""

from __future__ import annotations

import ctypes
import functools
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["DISTRIBUTIONS", "environment_versions", "source_commit", "version_of"]

# Recorded name -> the distributions that provide it, first installed one wins. OpenCV ships as
# four mutually exclusive wheels that all install the same `cv2` module.
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "vlmpc": ("vlmpc",),
    "torch": ("torch",),
    "numpy": ("numpy",),
    "mujoco": ("mujoco",),
    "dm_control": ("dm_control", "dm-control"),
    "robodesk": ("robodesk",),
    "gym": ("gym",),
    "opencv": (
        "opencv-python-headless",
        "opencv-python",
        "opencv-contrib-python-headless",
        "opencv-contrib-python",
    ),
    "openai": ("openai",),
}


def version_of(*distributions: str) -> str | None:
    """The version of the first of ``distributions`` that is installed, or None.

    Args:
        *distributions: distribution names as pip knows them (``"opencv-python-headless"``).

    Returns:
        The version string from the distribution's metadata, e.g. ``"2.13.0+cpu"``, or None when
        none of them is installed.
    """
    for name in distributions:
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return None


def environment_versions() -> dict[str, str | None]:
    """The versions of Python and of the packages that change what an episode does.

    Returns:
        ``{"python": "3.11.7", "vlmpc": "0.1.0", "torch": "2.13.0+cpu", "numpy": …, "mujoco": …,
        "dm_control": …, "robodesk": …, "gym": …, "opencv": …, "openai": …, "openblas_core": …,
        "vlmpc_commit": …}``, with None for a package that is not installed (e.g. openai without
        the ``openai`` extra) and for the commit outside a git checkout. Keys always appear, in
        this order, so that records of different environments compare key by key.
    """
    out: dict[str, str | None] = {"python": platform.python_version()}
    for key, names in DISTRIBUTIONS.items():
        out[key] = version_of(*names)
    out["openblas_core"] = openblas_core()
    out["vlmpc_commit"] = source_commit()
    return out


@functools.cache
def source_commit() -> str | None:
    """The git commit the running package's source was checked out at, ``"-dirty"`` if edited.

    Read once a process (the code a process runs is the code it imported). Only a checkout of this
    project counts: the package must sit at ``src/vlmpc`` below the repository's top level, so an
    installed wheel inside some other repository records None rather than that repository's commit.
    "Dirty" means tracked files under ``src/`` differ from the commit; edits elsewhere (docs,
    tests) do not change what an episode does.

    Returns:
        The full 40-hex commit, with ``"-dirty"`` appended when the source is modified; None when
        the package is not in a git checkout or git is not available.
    """
    src = Path(__file__).resolve().parent.parent
    root = src.parent
    if src.name != "src" or not (root / ".git").exists():
        return None
    try:
        head = _git(root, "rev-parse", "HEAD")
        changed = _git(root, "status", "--porcelain", "--untracked-files=no", "--", "src")
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("-dirty" if changed else "")


def _git(root: Path, *args: str) -> str:
    done = subprocess.run(
        ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10, check=True
    )
    return done.stdout.strip()


def openblas_core() -> str | None:
    """The kernel family numpy's OpenBLAS runs on this CPU (e.g. "Haswell", "Prescott").

    It changes trajectories: RoboDesk's IK (dm_control) solves with numpy's BLAS, and the rollouts
    are chaotic, so the same code and packages on two CPUs whose OpenBLAS picks different kernels
    diverge after a few steps (measured: the main job succeeds after 15 env steps with Haswell
    kernels, after 9 with ``OPENBLAS_CORETYPE=Prescott``; `docs/results/registry/`). Set
    ``OPENBLAS_CORETYPE`` before Python starts to pin it; None when it cannot be read.
    """
    if os.environ.get("OPENBLAS_CORETYPE"):
        return os.environ["OPENBLAS_CORETYPE"]
    try:
        import numpy as np
    except ImportError:
        return None
    libs = Path(np.__file__).resolve().parent.parent / "numpy.libs"
    for lib in sorted(libs.glob("libscipy_openblas*.so*")):
        try:
            dll = ctypes.CDLL(str(lib))
        except OSError:
            continue
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename"):
            fn = getattr(dll, name, None)
            if fn is not None:
                fn.restype = ctypes.c_char_p
                return str(fn().decode())
    return None
