"""The fixed-point export over a sweep of robots: error against double, or the refusal.

``python -m benchmarks fixed_sweep``. For every case of :data:`CASES` (robot, gains and
operating range) and both laws, :func:`~omni_toolbox.codegen.fixed.export.export_fixed`
with baked parameters, then:

* **C = model**: the compiled C (step and reset) against the bit-accurate NumPy model on
  :data:`SAMPLES` random inputs of the operating range
  (:func:`~omni_toolbox.codegen.fixed.verify.operating_inputs`, seed :data:`SEED`) and
  2,000 inputs of normal tracking (:func:`~omni_toolbox.codegen.fixed.verify.layer_inputs`);
* **max |dV|**: the model against the double CasADi law
  (:func:`omni_toolbox.laws.law_function`) on the operating-range inputs (the claim, at
  most 5 mV) and, in the note, on the tracking inputs; ``max |ds| / Phi`` for the ISMC
  (at most 1e-4);
* or the export's refusal (:class:`~omni_toolbox.exceptions.FixedPointError` or
  :class:`~omni_toolbox.exceptions.ParameterError`) and its message.

The note gives the formats: ``V`` the voltage fraction bits, ``s`` those of ``s`` per axis,
``acc`` those of the three integral accumulators (and ``s0`` for the ISMC's stored state).
``tests/omni_toolbox/test_codegen_fixed_sweep.py`` asserts the same figures on the same
cases and inputs.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.harness import Row
from omni_toolbox import laws
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.codegen.fixed.harness import compile_fixed
from omni_toolbox.codegen.fixed.law import FixedLaw
from omni_toolbox.codegen.fixed.verify import FIXED_LIMITS, layer_inputs, operating_inputs
from omni_toolbox.exceptions import FixedPointError, ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.laws import LawKind
from omni_toolbox.params import RobotParams

__all__ = ["CASES", "KINDS", "SAMPLES", "SEED", "SweepCase", "formats_summary", "run"]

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


@dataclass(frozen=True)
class SweepCase:
    """One case: ``key`` (a test id), the robot, its gains and the pose range.

    ``gains`` builds them on demand (``tune`` takes a second).
    """

    key: str
    name: str
    robot: RobotParams
    gains: Callable[[RobotParams], Gains]
    pose_range: float | None = None


def _default(sample_time: float = 1e-3) -> Callable[[RobotParams], Gains]:
    def build(robot: RobotParams) -> Gains:
        return Gains.default(sample_time, robot=robot)

    return build


@functools.cache
def _tune(
    robot: RobotParams,
    sample_time: float,
    velocity_envelope: tuple[float, float, float] | None,
    error_bound: tuple[float, float, float] | None,
) -> Gains:
    from design.tune import tune

    # The default spec does not certify these robots (the drives saturate at the start of
    # the paper's scenarios): the gains are what `tune --allow-saturation` writes.
    design = tune(
        robot,
        sample_time=sample_time,
        velocity_envelope=velocity_envelope,
        error_bound=error_bound,
        allow_saturation=True,
    )
    return design.gains


def _tuned(
    sample_time: float = 1e-3,
    velocity_envelope: tuple[float, float, float] | None = None,
    error_bound: tuple[float, float, float] | None = None,
) -> Callable[[RobotParams], Gains]:
    def build(robot: RobotParams) -> Gains:
        return _tune(robot, sample_time, velocity_envelope, error_bound)

    return build


_D = RobotParams.default()
_HEAVY = dataclasses.replace(
    _D,
    mass=30.0,
    inertia=0.9,
    body_radius=0.25,
    wheel_radius=0.05,
    torque_constant=0.06,
    armature_resistance=1.2,
    gear_ratio=20.0,
    voltage_limit=48.0,
)
_LARGE = dataclasses.replace(_D, mass=10.0, inertia=0.6, body_radius=0.45)

CASES: tuple[SweepCase, ...] = (
    SweepCase("default", "default", _D, _default()),
    SweepCase(
        "toml",
        "default_robot.toml",
        RobotParams.from_toml(_ROOT / "examples/default_robot.toml"),
        _default(),
    ),
    SweepCase(
        "light-48v",
        "light 2 kg, 48 V",
        dataclasses.replace(_D, mass=2.0, inertia=0.015, voltage_limit=48.0),
        _default(),
    ),
    SweepCase("heavy-48v", "heavy 30 kg, 48 V", _HEAVY, _default()),
    SweepCase("large-body", "large body L 0.45 m", _LARGE, _default()),
    SweepCase(
        "small-wheel",
        "small wheel 12 mm, 60:1",
        dataclasses.replace(_D, wheel_radius=0.012, gear_ratio=60.0),
        _default(),
    ),
    SweepCase(
        "four-wheel-45",
        "4 wheels at 45 deg",
        dataclasses.replace(_D, wheel_angles=tuple(math.pi / 4 * k for k in (1, 3, 5, 7))),
        _default(),
    ),
    SweepCase(
        "four-wheel-irregular",
        "4 wheels irregular, 8 kg",
        dataclasses.replace(_D, mass=8.0, wheel_angles=(0.1, 1.7, 3.3, 4.9)),
        _default(),
    ),
    SweepCase(
        "five-wheel",
        "5 wheels",
        dataclasses.replace(_D, wheel_angles=tuple(2.0 * math.pi * k / 5 for k in range(5))),
        _default(),
    ),
    SweepCase(
        "direct-drive",
        "direct drive R_w 50 mm",
        dataclasses.replace(
            _D, gear_ratio=1.0, torque_constant=0.3, armature_resistance=1.5, wheel_radius=0.05
        ),
        _default(),
    ),
    SweepCase(
        "weak-motor",
        "weak motor K_t 5 mNm/A, 3:1",
        dataclasses.replace(_D, torque_constant=0.005, armature_resistance=20.0, gear_ratio=3.0),
        _default(),
    ),
    SweepCase(
        "heavy-100kg-12v",
        "heavy 100 kg, 12 V",
        dataclasses.replace(_D, mass=100.0, inertia=5.0, body_radius=0.4, voltage_limit=12.0),
        _default(),
    ),
    SweepCase("ts-5ms", "default, T_s 5 ms", _D, _default(5e-3)),
    SweepCase("ts-0.5ms", "default, T_s 0.5 ms", _D, _default(5e-4)),
    SweepCase("heavy-ts-5ms", "heavy 30 kg, T_s 5 ms", _HEAVY, _default(5e-3)),
    SweepCase("tuned", "default, tuned", _D, _tuned()),
    SweepCase("heavy-tuned", "heavy 30 kg, tuned", _HEAVY, _tuned()),
    SweepCase("large-body-tuned", "large body, tuned", _LARGE, _tuned()),
    SweepCase("tuned-ts-0.5ms", "default, tuned T_s 0.5 ms", _D, _tuned(5e-4)),
    SweepCase(
        "tuned-wide",
        "default, tuned wide (3 m/s, 1 m)",
        _D,
        _tuned(velocity_envelope=(3.0, 3.0, 10.0), error_bound=(1.0, 1.0, 1.0)),
    ),
    SweepCase("pose-1mm", "default, pose range 1 mm", _D, _default(), pose_range=1e-3),
)
"""The sweep: robots across the parameter space, sample times, tuned gains, a tiny pose range.

Tuned gains come from :func:`design.tune.tune` with ``allow_saturation=True``; the wide
design records a velocity envelope of 3, 3, 10 and an error bound of 1, 1, 1, which widen
the operating range (:func:`~omni_toolbox.codegen.fixed.ranges.operating_range`).
"""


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
