"""The fixed-point export on emulated Cortex-M: back to back, instructions, flash.

Reuses :mod:`omni_toolbox.firmware` (start-up, linker script, semihosting,
``arm-none-eabi-gcc``, ``qemu-system-arm``). :func:`run_fixed_pil` builds
``<api>.c`` with a harness that reads integer inputs through semihosting, runs
the step on each and writes the outputs back; they must equal the host model's
bit for bit. The instructions of one step are counted exactly as in
:mod:`omni_toolbox.firmware.emulator`: an image that calls the step twice per
input minus one that calls it once, divided by the inputs. Flash is
``text + data`` of the controller's object alone (its table included), plus the
bytes of the 64-bit multiply helper the compiler links for it (``helper_bytes``).
"""

from __future__ import annotations

import re
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.firmware.emulator import instructions, profile, run_image
from omni_toolbox.firmware.harness import copy_sources, write_linker_script
from omni_toolbox.firmware.targets import get_target
from omni_toolbox.firmware.toolchain import (
    compile_object,
    link,
    object_size,
    require_tools,
    symbol_table,
)

if TYPE_CHECKING:
    from omni_toolbox.codegen.fixed.export import FixedExportResult

__all__ = [
    "FIXED_PIL_LIMITS",
    "FixedPilResult",
    "FixedPilRow",
    "fixed_pil_json",
    "fixed_pil_lines",
    "fixed_pil_rows",
    "run_fixed_pil",
]

FIXED_PIL_LIMITS = {"loop": 1e-5}
"""Largest closed-loop position difference target - host, m (as for float)."""

IntArray = npt.NDArray[np.int64]

_MAIN = r"""
#include <stdint.h>
#include "semihost.h"
#include "{api}.h"

#define N_IN {n}
static int32_t in_pose[3], in_vel[3], in_ref[9];
static int64_t in_x[{macro}_N_STATE];
static int32_t out[1 + {macro}_N_WHEELS + 3];
static int64_t out_x[{macro}_N_STATE];

int main(void) {{
  int in = pil_open("inputs.bin", 1);
  int result = pil_open("outputs.bin", 5);
  long k;
  int j;
  if (in < 0 || result < 0) return 1;
  for (k = 0; k < N_IN; ++k) {{
    {api}_state st = {macro}_STATE_INIT;
    (void) pil_read(in, in_x, sizeof in_x);
    (void) pil_read(in, in_pose, sizeof in_pose);
    (void) pil_read(in, in_vel, sizeof in_vel);
    (void) pil_read(in, in_ref, sizeof in_ref);
    for (j = 0; j < 3; ++j) st.acc[j] = in_x[j];
{load}
    out[0] = {api}_step(&st, in_pose, in_vel, in_ref, out + 1, out + 1 + {macro}_N_WHEELS);
#if REPEAT > 1
    /* Counting image only (its outputs are not compared): a second step, no copies. */
    (void) {api}_step(&st, in_pose, in_vel, in_ref, out + 1, out + 1 + {macro}_N_WHEELS);
#endif
    for (j = 0; j < 3; ++j) out_x[j] = st.acc[j];
{save}
    (void) pil_write(result, out, sizeof out);
    (void) pil_write(result, out_x, sizeof out_x);
  }}
  pil_close(in);
  pil_close(result);
  return 0;
}}
"""


@dataclass(frozen=True)
class FixedPilResult:
    """One target: agreement with the host model, instructions per step, flash bytes."""

    target: str
    mismatches: int
    instructions_per_step: float
    text_bytes: int
    data_bytes: int
    by_function: dict[str, float]
    helper_bytes: int
    """Bytes of the compiler's run-time helpers the image links for it (``__muldi3``)."""

    @property
    def flash_bytes(self) -> int:
        """``text + data`` of the controller object."""
        return self.text_bytes + self.data_bytes


def _inputs_blob(x: IntArray, pose: IntArray, velocity: IntArray, ref: IntArray) -> bytes:
    parts = []
    for i in range(len(pose)):
        parts.append(np.asarray(x[i], dtype="<i8").tobytes())
        for array in (pose, velocity, ref):
            parts.append(np.asarray(array[i], dtype="<i4").tobytes())
    return b"".join(parts)


def run_fixed_pil(
    law: FixedLaw,
    directory: Path,
    api: str,
    inputs: tuple[IntArray, IntArray, IntArray, IntArray],
    *,
    target: str = "cortex-m0",
    count_inputs: int = 20,
    by_function: bool = False,
) -> FixedPilResult:
    """Build ``directory/<api>.c`` for ``target``, run ``inputs`` on QEMU, count a step.

    ``inputs`` are ``(x, pose, velocity, ref)`` integer arrays; the target's outputs
    are compared with :meth:`FixedLaw.evaluate_step`. ``by_function``: also trace
    where the instructions of a step go (slower).
    """
    require_tools()
    directory = Path(directory).resolve()  # the compiler runs in the scratch directory
    board = get_target(target)
    x, pose, velocity, ref = inputs
    n_state = law.n_state
    load = "\n".join(f"    st.s0[{j - 3}] = (int32_t) in_x[{j}];" for j in range(3, n_state))
    save = "\n".join(f"    out_x[{j}] = st.s0[{j - 3}];" for j in range(3, n_state))
    n_wheels = len(law.step.outputs["voltage"])
    with tempfile.TemporaryDirectory(prefix="omni-fixed-pil-") as scratch:
        build = Path(scratch)
        copy_sources(build)
        script = write_linker_script(build, board)
        include = [Path(directory), build]
        controller = compile_object(
            Path(directory) / f"{api}.c", board, build / f"{api}.o", include=include
        )
        size = object_size(controller)
        startup = compile_object(build / "startup.c", board, build / "startup.o", include=include)

        def image(n: int, repeat: int) -> Path:
            main = build / f"main_{n}_{repeat}.c"
            main.write_text(_MAIN.format(api=api, macro=api.upper(), n=n, load=load, save=save))
            obj = compile_object(
                main, board, main.with_suffix(".o"), include=include, flags=(f"-DREPEAT={repeat}",)
            )
            return link([controller, startup, obj], board, script, main.with_suffix(".elf"))

        (build / "inputs.bin").write_bytes(_inputs_blob(x, pose, velocity, ref))
        run_image(image(len(pose), 1), board, cwd=build, timeout=600.0, expect=("outputs.bin",))
        raw = (build / "outputs.bin").read_bytes()
        record = np.dtype([("out", "<i4", (1 + n_wheels + 3,)), ("x", "<i8", (n_state,))])
        got = np.frombuffer(raw, dtype=record)
        status, voltage, s, x_next = law.evaluate_step(x, pose, velocity, ref)
        expected = np.concatenate([status[:, None], voltage, s], axis=1)
        mismatches = int(
            np.count_nonzero(
                np.any(got["out"] != expected, axis=1) | np.any(got["x"] != x_next, axis=1)
            )
        )
        m = count_inputs
        (build / "inputs.bin").write_bytes(_inputs_blob(x[:m], pose[:m], velocity[:m], ref[:m]))
        images = (image(m, 1), image(m, 2))
        helpers = sum(
            size
            for _, size, name in symbol_table(images[0])
            if re.fullmatch(r"__aeabi_l\w+|__\w+di3", name)
        )
        once = instructions(images[0], board, cwd=build)
        twice = instructions(images[1], board, cwd=build)
        functions: dict[str, float] = {}
        if by_function:
            counts: list[Counter[str]] = [
                profile(e, board, symbol_table(e), cwd=build, timeout=600.0) for e in images
            ]
            functions = {
                k: (counts[1][k] - counts[0][k]) / m
                for k in set(counts[0]) | set(counts[1])
                if counts[1][k] != counts[0][k]
            }
    return FixedPilResult(
        target=target,
        mismatches=mismatches,
        instructions_per_step=(twice - once) / m,
        text_bytes=size.text,
        data_bytes=size.data,
        by_function=functions,
        helper_bytes=helpers,
    )


@dataclass(frozen=True)
class FixedPilRow:
    """One target of a fixed-point export's ``--pil`` run (:func:`fixed_pil_rows`)."""

    target: str
    random: FixedPilResult
    tracking: FixedPilResult
    loop: float

    @property
    def passed(self) -> bool:
        """Bit for bit on both input sets, the loop within :data:`FIXED_PIL_LIMITS`."""
        same = self.random.mismatches == 0 and self.tracking.mismatches == 0
        return same and self.loop <= FIXED_PIL_LIMITS["loop"]

    def to_dict(self) -> dict[str, object]:
        """The JSON record of this target."""
        return {
            "target": self.target,
            "board": get_target(self.target).board,
            "real": "fixed",
            "instructions_per_step_tracking": self.tracking.instructions_per_step,
            "instructions_per_step_random": self.random.instructions_per_step,
            "text_bytes": self.random.text_bytes,
            "data_bytes": self.random.data_bytes,
            "helper_bytes": self.random.helper_bytes,
            "status_mismatches": self.random.mismatches + self.tracking.mismatches,
            "closed_loop_max_difference_m": self.loop,
            "passed": self.passed,
        }


def fixed_pil_rows(result: FixedExportResult, targets: tuple[str, ...]) -> list[FixedPilRow]:
    """Run the ``--pil`` checks of a fixed-point export on each target.

    Per target: 300 random inputs of the box back to back (must be bit for bit),
    instructions per step on tracking inputs (``s`` inside the layer) and on the
    random ones, flash, and the circle scenario in closed loop with the plant on the
    target (:mod:`.fixed_pil_loop`), within :data:`FIXED_PIL_LIMITS` of the host loop.
    """
    from omni_toolbox.codegen.fixed.checks.verify import layer_inputs, operating_inputs
    from omni_toolbox.firmware.fixed_pil_loop import closed_loop_pil

    law = result.law
    gains = result.gains
    ints = operating_inputs(law, gains.column("kd"), 300, 0)[0]
    layer = layer_inputs(law, gains.column("kd"), 20, 1)
    rows = []
    for target in targets:
        box = run_fixed_pil(law, result.directory, result.api, ints, target=target)
        track = run_fixed_pil(law, result.directory, result.api, layer, target=target)
        loop = closed_loop_pil(
            law,
            result.directory,
            result.api,
            result.robot,
            gains,
            scenario="circle",
            target=target,
        )
        rows.append(FixedPilRow(target=target, random=box, tracking=track, loop=loop))
    return rows


def fixed_pil_json(
    result: FixedExportResult, targets: tuple[str, ...]
) -> tuple[dict[str, object], bool]:
    """The ``--pil --json`` document of a fixed-point export and whether it passed
    (:func:`fixed_pil_rows`; the form of :meth:`omni_toolbox.firmware.PilReport.to_dict`)."""
    rows = fixed_pil_rows(result, targets)
    passed = all(row.passed for row in rows)
    document = {
        "api": result.api,
        "real": "fixed",
        "optimization": "-O2",
        "limits": dict(FIXED_PIL_LIMITS),
        "passed": passed,
        "targets": [row.to_dict() for row in rows],
    }
    return document, passed


def fixed_pil_lines(result: FixedExportResult, targets: tuple[str, ...]) -> tuple[list[str], bool]:
    """The ``--pil`` table of a fixed-point export and whether it passed
    (:func:`fixed_pil_rows`)."""
    lines = [
        f"processor in the loop: {result.api} (fixed, arm-none-eabi-gcc -O2) against the host"
        " model",
        "  target      instr/step (tracking, random)  flash+helper  b2b    loop max  result",
    ]
    rows = fixed_pil_rows(result, targets)
    for row in rows:
        box, track = row.random, row.tracking
        lines.append(
            f"  {row.target:<11} {track.instructions_per_step:>9.1f}"
            f" {box.instructions_per_step:>9.1f}"
            f"            {box.flash_bytes:>5}+{box.helper_bytes:<4}  "
            f"{'same' if box.mismatches == 0 else 'DIFF':<6} {row.loop:8.1e}"
            f"  {'ok' if row.passed else 'FAIL'}"
        )
    passed = all(row.passed for row in rows)
    lines.append(f"  => {'PASSED' if passed else 'FAILED'}")
    return lines, passed
