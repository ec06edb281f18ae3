"""The versions of the software a result was measured with.

A success rate depends on more than the code of this package: the physics (MuJoCo, dm_control,
RoboDesk, gym), the numerics (NumPy, PyTorch) and the image pipeline (OpenCV) all change what an
episode does. Every run and every episode record stores :func:`environment_versions`, so that a
report can say what its numbers came from and warn when they come from more than one environment.

The versions are read from the installed distributions' metadata (``importlib.metadata``), never by
importing the packages: importing torch or MuJoCo costs seconds and, for MuJoCo, picks a GL
backend, neither of which recording a version should do.
"""

from __future__ import annotations

import ctypes
import os
import platform
from importlib import metadata
from pathlib import Path

__all__ = ["DISTRIBUTIONS", "environment_versions", "version_of"]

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
        "dm_control": …, "robodesk": …, "gym": …, "opencv": …, "openai": …}``, with None for a
        package that is not installed (e.g. openai without the ``openai`` extra). Keys always
        appear, in this order, so that records of different environments compare key by key.
    """
    out: dict[str, str | None] = {"python": platform.python_version()}
    for key, names in DISTRIBUTIONS.items():
        out[key] = version_of(*names)
    out["openblas_core"] = openblas_core()
    return out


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
