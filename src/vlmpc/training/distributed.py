"""Data-parallel training across processes with torch.distributed (launched by torchrun).

``torchrun --nproc-per-node K -m vlmpc train ...`` starts K copies of the command with RANK,
WORLD_SIZE, LOCAL_RANK and the rendezvous address in the environment; `Distributed.from_env`
joins them into one process group (NCCL on CUDA, gloo on CPU) and the trainer wraps the model
in `DistributedDataParallel`. The design keeps a distributed run step-for-step equal to a
single-process run with the same ``--batch`` (the *global* batch):

- every rank draws the same global batch of window indices from the same seeded RNG and trains
  on its slice of ``batch / K`` windows; DDP averages the gradients, which is the gradient of
  the global batch's mean loss. The RNG state is therefore the same on every rank, and a run
  resumes under another world size from the same checkpoint;
- rank 0 alone writes checkpoints, logs and validates;
- rank 0 decides when to stop: each step one all-reduce carries rank 0's elapsed training time
  (the time budget every rank follows) and any rank's Ctrl-C / SIGTERM;
- every collective has a timeout (``VLMPC_DIST_TIMEOUT`` seconds, default 600), so a rank that
  dies cannot hang the others for ever; torchrun also ends the job when a worker dies.
"""

from __future__ import annotations

import contextlib
import datetime
import os
import signal
from dataclasses import dataclass
from types import FrameType
from typing import Any

import torch
import torch.distributed as dist

__all__ = ["Distributed", "StopFlag"]


@dataclass
class Distributed:
    """This process's place in a run (a single process is rank 0 of 1, with no group).

    Attributes:
        rank: global rank.
        world: number of processes.
        local_rank: rank on this machine (the GPU index on CUDA).
        active: whether a process group was initialised.
    """

    rank: int = 0
    world: int = 1
    local_rank: int = 0
    active: bool = False

    @classmethod
    def from_env(cls, device: torch.device) -> Distributed:
        """Joins the torchrun process group when WORLD_SIZE > 1, else a single process.

        Args:
            device: the device asked for; on CUDA each rank takes GPU LOCAL_RANK.
        """
        world = int(os.environ.get("WORLD_SIZE", "1"))
        if world <= 1:
            return cls()
        rank = int(os.environ["RANK"])
        local = int(os.environ.get("LOCAL_RANK", "0"))
        timeout = datetime.timedelta(seconds=float(os.environ.get("VLMPC_DIST_TIMEOUT", "600")))
        backend = "nccl" if device.type == "cuda" else "gloo"
        if device.type == "cuda":
            torch.cuda.set_device(local)
        if not dist.is_initialized():
            dist.init_process_group(backend=backend, timeout=timeout)
        return cls(rank, world, local, True)

    @property
    def main(self) -> bool:
        return self.rank == 0

    def device_for(self, device: torch.device) -> torch.device:
        """Each rank's own GPU on CUDA; the CPU stays the CPU."""
        if self.active and device.type == "cuda":
            return torch.device(f"cuda:{self.local_rank}")
        return device

    def local_slice(self, batch: int) -> slice:
        """This rank's part of a global batch of ``batch`` windows.

        Raises:
            ValueError: ``batch`` is not a multiple of the world size.
        """
        if batch % self.world:
            raise ValueError(f"--batch {batch} must be a multiple of the {self.world} processes")
        per = batch // self.world
        return slice(self.rank * per, (self.rank + 1) * per)

    def agree(self, elapsed_s: float, stop: bool, device: torch.device) -> tuple[float, bool]:
        """Rank 0's elapsed time and whether any rank was asked to stop (one all-reduce)."""
        if not self.active:
            return elapsed_s, stop
        t = torch.tensor(
            [elapsed_s if self.main else 0.0, 1.0 if stop else 0.0],
            dtype=torch.float64,
            device=device,
        )
        dist.all_reduce(t)
        return float(t[0]), bool(t[1] > 0)

    def mean(self, value: float, device: torch.device) -> float:
        """The mean of ``value`` over ranks (for logging the global batch's loss)."""
        if not self.active:
            return value
        t = torch.tensor([value], dtype=torch.float64, device=device)
        dist.all_reduce(t)
        return float(t[0]) / self.world

    def barrier(self) -> None:
        if self.active:
            dist.barrier()

    def close(self) -> None:
        if self.active and dist.is_initialized():
            dist.destroy_process_group()
        self.active = False


class StopFlag:
    """Turns SIGINT/SIGTERM into a flag checked between steps (a second SIGINT aborts)."""

    def __init__(self) -> None:
        self.set = False
        self._old: dict[int, Any] = {}

    def __enter__(self) -> StopFlag:
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(ValueError):  # not the main thread: no signal handling
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.set and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.set = True

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
