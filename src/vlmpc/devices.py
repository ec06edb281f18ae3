"""Where the network runs: the ``--device`` flag, and the process's allocator setup.

``resolve_device("auto" | "cpu" | "cuda" | "cuda:k")`` turns the flag every network-running
command takes into a `torch.device`, with a one-line error naming the flag when it cannot be
honoured (CUDA asked for but absent, a GPU index past the last one, a typo).

``keep_freed_memory()`` tells glibc's allocator to keep the memory it frees. By default glibc
serves every block over a (dynamic) threshold with its own ``mmap`` and returns it with
``munmap`` when freed, and trims the heap top back to the OS: a rollout that allocates and frees
the same 100 MB activations every step then page-faults all of them back each step. Measured on
a 2-core machine, `vlmpc bench predictor --samples 200 --threads 1` spent 37 % of its CPU time in
the kernel that way and ran 1.9x slower than with the memory kept (docs/results/
predictor-speed.md). The cost: the process's resident size stays at its peak instead of shrinking
between steps. ``VLMPC_MALLOC=system`` in the environment opts out.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import re
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

__all__ = ["DEVICE_CHOICES", "keep_freed_memory", "resolve_device"]

DEVICE_CHOICES = "auto, cpu, cuda, cuda:K"
_SPEC = re.compile(r"^(auto|cpu|cuda)(?::(\d+))?$")

# glibc's mallopt parameters (malloc.h); values are C ints, so 2**31 - 1 is the largest.
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_INT_MAX = 2**31 - 1
_allocator_state: bool | None = None


def resolve_device(spec: str | None = "auto") -> torch.device:
    """The `torch.device` a ``--device`` value names.

    Args:
        spec: "auto" (CUDA when present, else CPU), "cpu", "cuda" (GPU 0) or "cuda:K";
            None means "auto".

    Returns:
        The device.

    Raises:
        ValueError: the value is not one of the accepted forms, or names a GPU this machine
            does not have; the message names ``--device`` and the accepted values.
    """
    import torch

    text = "auto" if spec is None else str(spec).strip().lower()
    match = _SPEC.match(text)
    if match is None or (match.group(2) is not None and match.group(1) != "cuda"):
        raise ValueError(f"--device must be one of {DEVICE_CHOICES}, got {spec!r}")
    kind, index = match.group(1), match.group(2)
    if kind == "auto":
        return torch.device("cuda:0" if torch.cuda.is_available() else "cpu")
    if kind == "cpu":
        return torch.device("cpu")
    if not torch.cuda.is_available():
        raise ValueError(
            f"--device {spec}: no CUDA device is available here (torch {torch.__version__}); "
            "use --device cpu or auto"
        )
    k = 0 if index is None else int(index)
    count = torch.cuda.device_count()
    if k >= count:
        raise ValueError(
            f"--device {spec}: this machine has {count} CUDA device(s), 0..{count - 1}"
        )
    return torch.device(f"cuda:{k}")


def keep_freed_memory() -> bool:
    """Makes glibc keep freed memory for reuse instead of unmapping / trimming it (idempotent).

    Sets ``M_MMAP_THRESHOLD`` and ``M_TRIM_THRESHOLD`` to their maximum (2 GiB - 1) with
    ``mallopt``, so blocks up to 2 GiB come from the heap and freed memory stays mapped. A
    no-op (returning False) on non-glibc platforms, when ``GLIBC_TUNABLES`` already sets either
    threshold (the user's choice wins), or with ``VLMPC_MALLOC=system``.

    Returns:
        Whether the thresholds are now set by this function.
    """
    global _allocator_state
    if _allocator_state is not None:
        return _allocator_state
    _allocator_state = False
    tunables = os.environ.get("GLIBC_TUNABLES", "")
    if os.environ.get("VLMPC_MALLOC", "").lower() == "system" or "_threshold" in tunables:
        return False
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
        version = libc.gnu_get_libc_version  # absent on musl: not glibc
    except (OSError, AttributeError):
        return False
    del version
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    ok = mallopt(_M_MMAP_THRESHOLD, _INT_MAX) == 1
    ok = mallopt(_M_TRIM_THRESHOLD, _INT_MAX) == 1 and ok
    _allocator_state = ok
    return ok
