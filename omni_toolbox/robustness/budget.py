"""How much a robustness campaign may ask of the machine: memory, chunk size and workers.

A campaign keeps about :data:`BYTES_PER_SAMPLE` per sample (the drawn plant,
load and pose and the recorded figures) for its whole run, and each chunk being
simulated holds its logged signals, about :data:`LOGGED_ARRAYS` arrays of
``runs x steps x 3`` doubles, in its worker. :func:`plan_campaign` sizes the
chunks so that one stays near :data:`CHUNK_BYTES`, caps the workers at the
useful number (no more than the cores this process may use, nor than there are
chunks), and refuses (:class:`~omni_toolbox.exceptions.WorkLimitError`) a
campaign whose estimate exceeds half of the memory available now, saying how
many samples would fit.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Final

from omni_toolbox.exceptions import WorkLimitError

__all__ = [
    "BYTES_PER_SAMPLE",
    "CHUNK_BYTES",
    "LOGGED_ARRAYS",
    "MAX_CHUNK",
    "CampaignPlan",
    "available_memory",
    "check_samples_fit",
    "plan_campaign",
    "usable_cores",
]

BYTES_PER_SAMPLE: Final = 400
"""Bytes a campaign keeps per sample: 11 drawn and 13 recorded doubles, and their copies."""
LOGGED_ARRAYS: Final = 10
"""Arrays of ``runs x steps x 3`` doubles a chunk holds at its peak (signals and metrics)."""
CHUNK_BYTES: Final = 128 * 2**20
"""Target peak memory of one chunk, bytes."""
MAX_CHUNK: Final = 100
"""Most runs per chunk (about 100 MB at the peak for a 4-s run at 1 kHz)."""
MEMORY_SHARE: Final = 0.5
"""Share of the memory available at the start that a campaign may plan to use."""


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def available_memory() -> int | None:
    """Bytes of memory available now (``MemAvailable``), or None where it cannot be read."""
    try:
        with open("/proc/meminfo", encoding="ascii") as stream:
            for line in stream:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


@dataclass(frozen=True, slots=True)
class CampaignPlan:
    """How a campaign runs: runs per chunk, chunks, processes and its memory estimate."""

    chunk: int
    """Runs simulated together in one task."""
    chunks: int
    workers: int
    """Processes working at once (1: in this process)."""
    estimated_bytes: int


def _chunk_bytes(runs: int, steps: int) -> int:
    return LOGGED_ARRAYS * runs * steps * 3 * 8


def plan_campaign(
    samples: int, *, steps: int, workers: int | None, memory: int | None = None
) -> CampaignPlan:
    """Chunk size, chunks, useful workers and the memory check (module docstring).

    Parameters
    ----------
    samples : int
        Runs in the campaign, >= 1.
    steps : int
        Logged samples per run (``duration / T_s + 1``).
    workers : int or None
        Processes asked for; None: every usable core.
    memory : int, optional
        Bytes available; default :func:`available_memory`.

    Raises
    ------
    WorkLimitError
        If the estimate exceeds :data:`MEMORY_SHARE` of ``memory``.
    """
    chunk = max(1, min(MAX_CHUNK, samples, CHUNK_BYTES // max(1, _chunk_bytes(1, steps))))
    chunks = math.ceil(samples / chunk)
    useful = max(1, min(usable_cores() if workers is None else workers, usable_cores(), chunks))
    per_chunk = _chunk_bytes(chunk, steps)
    estimate = samples * BYTES_PER_SAMPLE + useful * per_chunk
    memory = available_memory() if memory is None else memory
    if memory is not None and estimate > MEMORY_SHARE * memory:
        budget = MEMORY_SHARE * memory - useful * per_chunk
        fit = max(0, int(budget // BYTES_PER_SAMPLE))
        raise WorkLimitError(
            f"samples {samples}: the campaign would need about {estimate / 2**30:.1f} GiB, "
            f"more than half of the {memory / 2**30:.1f} GiB available; at most {fit} "
            "samples fit (or shorten the duration)"
        )
    return CampaignPlan(chunk=chunk, chunks=chunks, workers=useful, estimated_bytes=estimate)


def check_samples_fit(samples: int, *, memory: int | None = None) -> None:
    """Refuse, before anything is drawn, a sample count whose records alone exceed the budget.

    Raises
    ------
    WorkLimitError
        If ``samples * BYTES_PER_SAMPLE`` exceeds :data:`MEMORY_SHARE` of ``memory``.
    """
    memory = available_memory() if memory is None else memory
    if memory is not None and samples * BYTES_PER_SAMPLE > MEMORY_SHARE * memory:
        fit = int(MEMORY_SHARE * memory // BYTES_PER_SAMPLE)
        raise WorkLimitError(
            f"samples {samples}: the campaign would need about "
            f"{samples * BYTES_PER_SAMPLE / 2**30:.1f} GiB, more than half of the "
            f"{memory / 2**30:.1f} GiB available; at most {fit} samples fit"
        )
