"""Where the instructions of one step go: executed instructions by function.

The two count images of :func:`omni_toolbox.firmware.pil.build_images` are traced
instruction by instruction, each program counter mapped to the function that
contains it (``arm-none-eabi-nm -S``), and the counts of the one-step image are
subtracted from those of the two-step image.
"""

from __future__ import annotations

import tempfile
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from omni_toolbox.codegen import ExportResult
from omni_toolbox.firmware import emulator, harness, toolchain
from omni_toolbox.firmware.pil import build_images, prepare
from omni_toolbox.firmware.targets import get_target

__all__ = ["step_profile"]


def step_profile(
    result: ExportResult,
    target_name: str,
    *,
    optimization: str = "-O2",
    flags: Sequence[str] = (),
    count_samples: int = 64,
    seed: int = 0,
    timeout: float = 300.0,
) -> Counter[str]:
    """Instructions per step by function (the count images differenced, traced by address).

    Functions are named from ``arm-none-eabi-nm`` of the images; the options are those
    of :func:`run_pil` (the same ``count_samples`` and ``seed`` give the same builds).
    """
    target = get_target(target_name)
    toolchain.require_tools()
    table = harness.count_inputs(count_samples, result.spec.n_state, seed=seed)
    with tempfile.TemporaryDirectory(prefix="omni-pil-profile-") as scratch:
        directory = Path(scratch)
        prepare(directory, result, table, ())
        images = build_images(
            directory,
            result,
            target,
            table,
            optimization=optimization,
            flags=flags,
        )
        per_image = [
            emulator.profile(
                image, target, toolchain.symbol_table(image), cwd=directory, timeout=timeout
            )
            for image in (images.count1, images.count2)
        ]
    return Counter(
        {
            name: (per_image[1][name] - per_image[0][name]) / count_samples
            for name in set(per_image[0]) | set(per_image[1])
            if per_image[1][name] != per_image[0][name]
        }
    )
