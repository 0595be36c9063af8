"""The fixed-point export: instructions per step, flash, and error against double.

``python -m benchmarks fixed``. The ISMC and PID exports of the default robot and
gains with ``--real fixed`` (:mod:`omni_toolbox.codegen.fixed`):

* **max |dV|**: the bit-accurate model (equal to the C bit for bit, checked here on
  the same inputs through the compiled C) against the double law over 10,000 random
  inputs of the operating range; and ``max |ds| / Phi`` for the ISMC;
* **instructions per step** on the emulated Cortex-M0 (``microbit``) and Cortex-M4F
  (``mps2-an386``), exact (QEMU trace, two builds differenced over 20 inputs): on
  inputs of normal tracking (``s`` inside the boundary layer, no clamp: the costlier
  path) and on random inputs of the box (mostly saturated), with 300 back-to-back
  inputs on the target that must equal the host model;
* **flash**: ``text + data`` of the controller object (its sin/cos table included)
  and the libgcc 64-bit multiply it links on the M0;
* **closed loop on the target**: the circle scenario on the M0 with the plant of eq. (9)
  on the target (:mod:`omni_toolbox.codegen.fixed.pil_loop`) against the host loop.

Targets: Cortex-M0 at most 2,000 instructions per step and 4 KB of flash; max |dV|
at most 5 mV. Without the cross tools the target rows say so.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from benchmarks.harness import Row
from omni_toolbox import laws
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.codegen.fixed.harness import compile_fixed
from omni_toolbox.codegen.fixed.verify import layer_inputs, operating_inputs
from omni_toolbox.exceptions import ToolchainError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

M0_INSTRUCTIONS = 2000
FLASH_BYTES = 4096
VOLTAGE = 5e-3


def _kind(kind: str, scratch: Path) -> list[Row]:
    robot = RobotParams.default()
    gains = Gains.default(robot=robot)
    result = export_fixed(robot, gains, scratch / kind, kind=kind)
    law = result.law
    ints, real = operating_inputs(law, gains.column("kd"), 10_000, 0)
    model = law.evaluate_step(*ints)
    compiled = compile_fixed(
        result.directory, result.api, n_state=law.n_state, n_wheels=3, build=scratch
    )
    same = all(np.array_equal(a, b) for a, b in zip(model, compiled.step(*ints), strict=True))
    out = laws.law_function(kind, robot, gains)(*(a.T for a in real))
    dv = float(np.max(np.abs(model[1] / 2.0**law.voltage_frac - np.asarray(out[0]).T)))
    rows = [
        Row(
            f"{kind} fixed max |dV| vs double",
            dv * 1e3,
            "mV",
            f"target <= {VOLTAGE * 1e3:g}: {'met' if dv <= VOLTAGE else 'NOT met'};"
            f" C = model: {'yes' if same else 'NO'}",
        )
    ]
    if kind == "ismc":
        phi = np.asarray(gains.column("phi"))
        ds = np.abs(model[2] / 2.0 ** np.asarray(law.s_fracs) - np.asarray(out[1]).T) / phi
        rows.append(Row("ismc fixed max |ds|/Phi", float(ds.max()), "", "target <= 1e-4"))
    try:
        from omni_toolbox.codegen.fixed.pil import run_fixed_pil
        from omni_toolbox.firmware import require_tools

        require_tools()
    except ToolchainError as error:
        return [*rows, Row(f"{kind} fixed on target", float("nan"), "", f"skipped: {error}")]
    from omni_toolbox.codegen.fixed.pil_loop import closed_loop_pil

    loop = closed_loop_pil(law, result.directory, result.api, robot, gains, scenario="circle")
    rows.append(
        Row(
            f"{kind} fixed cortex-m0 closed loop (circle)",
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
                    f"{kind} fixed {target} step ({case.split()[0]})",
                    counted.instructions_per_step,
                    "instr",
                    note,
                )
            )
        rows.append(
            Row(
                f"{kind} fixed {target} flash",
                run.flash_bytes,
                "B",
                "text + data with the 520 B table"
                + (f"; + {run.helper_bytes} B libgcc 64-bit multiply" if run.helper_bytes else "")
                + (f"; target <= {FLASH_BYTES}" if target == "cortex-m0" else ""),
            )
        )
    return rows


def run() -> list[Row]:
    with tempfile.TemporaryDirectory(prefix="omni-bench-fixed-") as scratch:
        return [*_kind("ismc", Path(scratch)), *_kind("pid", Path(scratch))]
