"""torch.distributed set-up shared by training and pre-annotation: under ``torchrun`` (``WORLD_SIZE`` > 1) every
process joins one group (gloo on CPU, nccl on GPUs); alone, nothing is initialised."""

from __future__ import annotations

import datetime
import os

import torch
import torch.distributed as dist


def setup(timeout_minutes: float | None = None) -> tuple[int, int, torch.device]:
    """(rank, world size, device) of this process. ``timeout_minutes``: how long a collective may wait for the
    slowest process (torch's default, 30 minutes, when None)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        kwargs = {"timeout": datetime.timedelta(minutes=timeout_minutes)} if timeout_minutes else {}
        dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo", **kwargs)
    rank = dist.get_rank() if world > 1 else 0
    if torch.cuda.is_available():
        device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
        torch.cuda.set_device(device)
    else:
        device = torch.device("cpu")
    return rank, world, device


def barrier(world: int) -> None:
    if world > 1:
        dist.barrier()
