"""The fixed-point export over a sweep of robots: error against double, or the refusal.

``python -m benchmarks fixed_sweep``. For every case of :data:`CASES` (robot, gains and
operating range) and both laws, :func:`~omni_toolbox.codegen.fixed.export.export_fixed`
with baked parameters, then:

* **C = model**: the compiled C (step and reset) against the bit-accurate NumPy model on
  :data:`SAMPLES` random inputs of the operating range
  (:func:`~omni_toolbox.codegen.fixed.checks.inputs.operating_inputs`, seed :data:`SEED`) and
  2,000 inputs of normal tracking (:func:`~omni_toolbox.codegen.fixed.checks.inputs.layer_inputs`);
* **max |dV|**: the model against the double CasADi law
  (:func:`omni_toolbox.laws.law_function`) on the operating-range inputs (the claim, at
  most 5 mV) and, in the note, on the tracking inputs; ``max |ds| / Phi`` for the ISMC
  (at most 1e-4);
* or the export's refusal (:class:`~omni_toolbox.exceptions.FixedPointError` or
  :class:`~omni_toolbox.exceptions.ParameterError`) and its message.

The cases are data, :data:`DATA` (``tests/data/fixed_sweep.toml``), read here and by the
tests. The note gives the formats: ``V`` the voltage fraction bits, ``s`` those of ``s`` per axis,
``acc`` those of the three integral accumulators (and ``s0`` for the ISMC's stored state).
``tests/omni_toolbox/test_codegen_fixed_sweep.py`` asserts the same figures on the same
cases and inputs.
"""

from __future__ import annotations

import functools
import tempfile
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.harness import Row
from omni_toolbox import laws
from omni_toolbox.codegen.fixed.checks.harness import compile_fixed
from omni_toolbox.codegen.fixed.checks.verify import FIXED_LIMITS, layer_inputs, operating_inputs
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.exceptions import FixedPointError, ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.laws import LawKind
from omni_toolbox.params import RobotParams

__all__ = ["CASES", "DATA", "KINDS", "SAMPLES", "SEED", "SweepCase", "formats_summary", "run"]

SAMPLES = 50_000
"""Random operating-range inputs per case: the largest errors sit in thin corners of the box
(fewer inputs miss some cases above 5 mV, e.g. the wide design at 10,000 with seed 0)."""
TRACKING_SAMPLES = 2000
"""Inputs of normal tracking per case."""
SEED = 0
"""Seed of the operating-range inputs (the tracking inputs use ``SEED + 1``)."""
KINDS: tuple[LawKind, ...] = ("ismc", "pid")

_ROOT = Path(__file__).resolve().parents[1]
_ARRAYS = ("x", "pose", "velocity", "ref")


DATA = _ROOT / "tests" / "data" / "fixed_sweep.toml"
"""The cases: data the tests read too (``tests/omni_toolbox/fixed_sweep.py``); its
comments state the fields."""


@dataclass(frozen=True)
class SweepCase:
    """One ``[[case]]`` of :data:`DATA`: ``key`` (a test id), the robot, its gains, the pose range.

    ``gains`` builds them on demand (``tune`` takes a second).
    """

    key: str
    name: str
    robot: RobotParams
    gains: Callable[[RobotParams], Gains]
    pose_range: float | None = None


@functools.cache
def _tune(robot: RobotParams, sample_time: float, options: tuple[tuple[str, Any], ...]) -> Gains:
    from design.tune import tune

    # The default spec does not certify these robots (the drives saturate at the start of
    # the paper's scenarios): the gains are what `tune --allow-saturation` writes.
    return tune(robot, sample_time=sample_time, allow_saturation=True, **dict(options)).gains


def _case(table: dict[str, Any]) -> SweepCase:
    if "robot_file" in table:
        robot = RobotParams.from_toml(_ROOT / table["robot_file"])
    else:
        values = {**RobotParams.default().to_dict(), **table.get("robot", {})}
        robot = RobotParams.from_mapping(values, source=f"{DATA}: {table['key']}")
    sample_time = table.get("sample_time", 1e-3)
    tune = table.get("tune")

    def gains(robot: RobotParams) -> Gains:
        if tune is None:
            return Gains.default(sample_time, robot=robot)
        options = tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in tune.items())
        return _tune(robot, sample_time, tuple(sorted(options)))

    return SweepCase(table["key"], table["name"], robot, gains, table.get("pose_range"))


CASES: tuple[SweepCase, ...] = tuple(_case(t) for t in tomllib.loads(DATA.read_text())["case"])
"""The sweep (:data:`DATA`): robots across the parameter space, sample times, tuned gains,
a tiny pose range."""


def formats_summary(law: FixedLaw) -> str:
    """``V25 s24/24/23 acc37/37/41 s0 26/26/25``: the Q formats of the API."""
    join = "/".join
    text = (
        f"V{law.voltage_frac} s{join(map(str, law.s_fracs))}"
        f" acc{join(map(str, law.state_fracs[:3]))}"
    )
    if law.n_state > 3:
        text += f" s0 {join(map(str, law.state_fracs[3:]))}"
    return text


def _si(law: FixedLaw, array: str, values: np.ndarray) -> np.ndarray:
    fracs = law.state_fracs if array == "x" else law.input_fracs[array]
    out = np.empty(values.shape)
    for j, frac in enumerate(fracs):
        out[:, j] = (
            values[:, j] * (2.0 * np.pi / 2**32) if frac is None else values[:, j] / 2.0**frac
        )
    return out


def _row(case: SweepCase, kind: LawKind, scratch: Path) -> Row:
    label = f"{case.name} / {kind}"
    robot = case.robot
    gains = case.gains(robot)
    try:
        result = export_fixed(
            robot, gains, scratch / "export", kind=kind, pose_range=case.pose_range
        )
    except (FixedPointError, ParameterError) as error:
        return Row(label, float("nan"), "mV", f"refused: {error}")
    law = result.law
    compiled = compile_fixed(law, result.directory, result.api, build=scratch)
    ints, _ = operating_inputs(law, gains.column("kd"), SAMPLES, SEED)
    tracking = layer_inputs(law, gains.column("kd"), TRACKING_SAMPLES, SEED + 1)
    function = laws.law_function(kind, robot, gains)
    same, dvs, dss = True, [], []
    for inputs in (ints, tracking):
        step = law.evaluate_step(*inputs)
        same &= all(np.array_equal(a, b) for a, b in zip(step, compiled.step(*inputs), strict=True))
        reset = law.evaluate_reset(*inputs[1:], inputs[0])
        same &= all(
            np.array_equal(a, b) for a, b in zip(reset, compiled.reset(*inputs), strict=True)
        )
        si = [_si(law, name, a) for name, a in zip(_ARRAYS, inputs, strict=True)]
        # The double law does not wrap the heading error: give it the wrapped one.
        si[3][:, 2] = si[1][:, 2] + np.angle(np.exp(1j * (si[3][:, 2] - si[1][:, 2])))
        out = function(*(a.T for a in si))
        dvs.append(float(np.max(np.abs(step[1] / 2.0**law.voltage_frac - np.asarray(out[0]).T))))
        s = step[2] / 2.0 ** np.asarray(law.s_fracs)
        phi = np.asarray(gains.column("phi"))
        dss.append(float(np.max(np.abs(s - np.asarray(out[1]).T) / phi)))
    dv, dv_tracking = dvs
    note = [formats_summary(law)]
    ok = same and dv <= FIXED_LIMITS["voltage"]
    if kind == "ismc":
        note.append(f"|ds|/Phi {dss[0]:.2g}")
        ok &= dss[0] <= FIXED_LIMITS["s_over_phi"]
    note.append(f"tracking {dv_tracking * 1e3:.2f} mV")
    note.append(f"C = model: {'yes' if same else 'NO'}")
    note.append("met" if ok else "NOT met")
    return Row(label, dv * 1e3, "mV", "; ".join(note))


def run() -> list[Row]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="omni-bench-fixed-sweep-") as scratch:
        for i, case in enumerate(CASES):
            for kind in KINDS:
                folder = Path(scratch) / f"{i}-{kind}"
                folder.mkdir()
                rows.append(_row(case, kind, folder))
    return rows
