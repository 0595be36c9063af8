"""The fixed-point export: instructions per step, flash, and error against double.

``python -m benchmarks fixed``. The ISMC and PID exports of the default robot and
gains with ``--real fixed`` (:mod:`omni_toolbox.codegen.fixed`), with baked and with
run-time (``vector``) parameters:

* **max |dV|**: what the export measured (:mod:`omni_toolbox.codegen.fixed.checks.accuracy`):
  the bit-accurate model against the double law over 50,000 random inputs of the
  operating range (and of the parameter box); the state's error as a voltage; and
  ``max |ds| / Phi`` for the ISMC; the model equals the compiled C on 10,000 of them;
* **instructions per step** on the emulated Cortex-M0 (``microbit``) and Cortex-M4F
  (``mps2-an386``), exact (QEMU trace, two builds differenced over 20 inputs): on
  inputs of normal tracking (``s`` inside the boundary layer, no clamp: the costlier
  path) and on random inputs of the box (mostly saturated), with 300 back-to-back
  inputs on the target that must equal the host model;
* **flash**: ``text + data`` of the controller object (its sin/cos table included)
  and the libgcc 64-bit multiply it links on the M0;
* **closed loop on the target**: the circle scenario on the M0 with the plant of eq. (9)
  on the target (:mod:`omni_toolbox.firmware.fixed_pil_loop`) against the host loop.

Targets: Cortex-M0 at most 2,000 instructions per step and 4 KB of flash; max |dV|
at most 5 mV. Without the cross tools the target rows say so.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from benchmarks.harness import Row
from omni_toolbox.codegen.fixed.checks.harness import compile_fixed
from omni_toolbox.codegen.fixed.checks.inputs import layer_inputs, operating_inputs, parameter_rows
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.codegen.fixed.lowering import trig
from omni_toolbox.exceptions import ToolchainError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

M0_INSTRUCTIONS = 2000
FLASH_BYTES = 4096
VOLTAGE = 5e-3


def _kind(kind: str, scratch: Path, parameters: str = "baked") -> list[Row]:
    robot = RobotParams.default()
    gains = Gains.default(robot=robot)
    result = export_fixed(
        robot,
        gains,
        scratch / f"{kind}-{parameters}",
        kind=kind,
        parameters=parameters,  # type: ignore[arg-type]
    )
    law, accuracy = result.law, result.accuracy
    label = f"{kind} fixed" + (" vector" if parameters == "vector" else "")
    ints, _ = operating_inputs(law, gains.column("kd"), 10_000, 0)
    build = scratch / f"build-{kind}-{parameters}"  # one per export: ctypes caches by path
    build.mkdir()
    p = None if law.parameters is None else parameter_rows(law, 10_000, 0)[0]
    compiled = compile_fixed(law, result.directory, result.api, build=build)
    model, c = law.evaluate_step(*ints, p), compiled.step(*ints, p)
    same = all(np.array_equal(a, b) for a, b in zip(model, c, strict=True))
    lowering = "precise" if law.precise else "fast"
    rows = [
        Row(
            f"{label} max |dV| vs double",
            accuracy.voltage * 1e3,
            "mV",
            f"target <= {VOLTAGE * 1e3:g}: {'met' if accuracy.voltage <= VOLTAGE else 'NOT met'};"
            f" {accuracy.samples:,} inputs; C = model: {'yes' if same else 'NO'}; {lowering}",
        ),
        Row(
            f"{label} state error as voltage",
            accuracy.state_voltage * 1e3,
            "mV",
            "max |dV/dx (x_next - x_next_double)|, first order, V before the clamp",
        ),
        Row(
            f"{label} fixed drift, inputs held {accuracy.held_seconds:g} s",
            accuracy.held_voltage * 1e3,
            "mV",
            "worst |dV| against the double law over the declared hold (codegen.fixed.checks.hold)",
        ),
    ]
    if accuracy.s_over_phi is not None:
        rows.append(Row(f"{label} max |ds|/Phi", accuracy.s_over_phi, "", "target <= 1e-4"))
    try:
        from omni_toolbox.firmware import require_tools, run_fixed_pil

        require_tools()
    except ToolchainError as error:
        return [*rows, Row(f"{label} on target", float("nan"), "", f"skipped: {error}")]
    from omni_toolbox.firmware import closed_loop_pil

    loop = closed_loop_pil(law, result.directory, result.api, robot, gains, scenario="circle")
    rows.append(
        Row(
            f"{label} cortex-m0 closed loop (circle)",
            loop,
            "m",
            "max |P_target - P_host|, plant on the target; target <= 1e-5",
        )
    )
    few = tuple(a[:300] for a in ints)
    layer = layer_inputs(law, gains.column("kd"), 20, 1)
    for target in ("cortex-m0", "cortex-m4f"):
        run = run_fixed_pil(law, result.directory, result.api, few, target=target)  # type: ignore[arg-type]
        typical = run_fixed_pil(law, result.directory, result.api, layer, target=target)
        agree = "bit for bit" if run.mismatches + typical.mismatches == 0 else "MISMATCHES"
        for case, counted in (("inside the layer", typical), ("random box inputs", run)):
            note = f"{case}; target equals host model {agree}"
            if target == "cortex-m0":
                met = counted.instructions_per_step <= M0_INSTRUCTIONS
                note = f"target <= {M0_INSTRUCTIONS}: {'met' if met else 'NOT met'}; {note}"
            rows.append(
                Row(
                    f"{label} {target} step ({case.split()[0]})",
                    counted.instructions_per_step,
                    "instr",
                    note,
                )
            )
        rows.append(
            Row(
                f"{label} {target} flash",
                run.flash_bytes,
                "B",
                f"text + data with the {trig.table_bytes(law.trig_bits)} B table"
                + (f"; + {run.helper_bytes} B libgcc 64-bit multiply" if run.helper_bytes else "")
                + (f"; target <= {FLASH_BYTES}" if target == "cortex-m0" else ""),
            )
        )
    return rows


def run() -> list[Row]:
    with tempfile.TemporaryDirectory(prefix="omni-bench-fixed-") as scratch:
        return [
            *_kind("ismc", Path(scratch)),
            *_kind("pid", Path(scratch)),
            *_kind("ismc", Path(scratch), "vector"),
            *_kind("pid", Path(scratch), "vector"),
        ]
