"""Fixed-point export over a sweep of robots: a one-line refusal, or C = model within bounds.

The cases (``tests/data/fixed_sweep.toml``, read by :mod:`tests.omni_toolbox.fixed_sweep`;
``benchmarks/bench_fixed_sweep.py`` prints the same figures): the default robot and its TOML file,
light, heavy, large-body, small-wheel, direct-drive, weak-motor, 4- and 5-wheel robots,
sample times of 5 ms and 0.5 ms, gains from ``design.tune.tune`` (one with a recorded
velocity envelope and error bound that widen the operating range) and a 1 mm pose range,
each with the ISMC and the PID. For each, :func:`export_fixed` (baked parameters) either
refuses with a :class:`FixedPointError` or :class:`ParameterError` of one line naming what
failed (only the cases of :data:`REFUSED`, with their reason: the sweep cannot pass by
refusing), or writes C that equals the bit-accurate model bit for bit (step and reset, on
50,000 random inputs of the operating range and 2,000 of normal tracking) and is within
5 mV of the double law (and ``s`` within 1e-4 ``Phi``) on the operating-range inputs.
The export measures its own accuracy (:mod:`omni_toolbox.codegen.fixed.checks.accuracy`) and
takes the precise lowering where the fast one misses 60 % of the target: before it did, ten
of these cases were 5.3 to 133 mV off (linear sin/cos interpolation, 15-bit constants).
The error the next state causes to the voltages (first order) is within 5 mV too.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox import laws
from omni_toolbox.codegen.fixed.checks.harness import compile_fixed
from omni_toolbox.codegen.fixed.checks.verify import layer_inputs, operating_inputs
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.codegen.fixed.lowering.model import Events
from omni_toolbox.exceptions import FixedPointError, ParameterError
from omni_toolbox.laws import LawKind
from tests.omni_toolbox.fixed_sweep import BY_KEY, CASES, KINDS

pytestmark = pytest.mark.slow

SAMPLES = 50_000
TRACKING = 2000
SEED = 0
VOLTAGE = 5e-3
S_OVER_PHI = 1e-4

REFUSED: dict[tuple[str, LawKind], str] = {
    (key, kind): "pose_range 0.001 m is below the x, y error range 0.5 m the positions must hold"
    for key in ("pose-1mm",)
    for kind in KINDS
}
"""The exports the sweep expects refused, and the start of their one-line reason: a 1 mm pose
range cannot hold the error range. Every other case must export."""
MAX_REFUSED = 2
"""At most this many of the 42 exports refused."""


@dataclass(frozen=True)
class Outcome:
    """What one export did: its refusal, or the comparisons."""

    refusal: str | None
    formats: str = ""
    differ: int = 0
    rejected: int = 0
    unintended: int = 0
    dv: float = float("nan")
    ds: float = float("nan")
    state: float = float("nan")


def _si(law: FixedLaw, ints: tuple[np.ndarray, ...]) -> list[np.ndarray]:
    """The SI values the integer inputs encode; the heading reference as pose + wrapped error."""
    out = [law.from_int(a, v) for a, v in zip(("x", "pose", "velocity", "ref"), ints, strict=True)]
    out[3][:, 2] = out[1][:, 2] + np.angle(np.exp(1j * (out[3][:, 2] - out[1][:, 2])))
    return out


def _formats(law: FixedLaw) -> str:
    """``V25 s(24, 24, 23) acc(37, 37, 41, ...)``: the Q formats, for the messages."""
    return f"V{law.voltage_frac} s{law.s_fracs} acc{law.state_fracs}"


def _sweep(key: str, kind: LawKind, scratch: Path) -> Outcome:
    case = BY_KEY[key]
    robot = case.robot
    gains = case.gains()
    try:
        result = export_fixed(
            robot, gains, scratch / "export", kind=kind, pose_range=case.pose_range
        )
    except (FixedPointError, ParameterError) as error:
        return Outcome(refusal=str(error))
    law = result.law
    compiled = compile_fixed(law, result.directory, result.api, build=scratch)
    box, _ = operating_inputs(law, gains.column("kd"), SAMPLES, SEED)
    tracking = layer_inputs(law, gains.column("kd"), TRACKING, SEED + 1)
    events = Events()
    differ = rejected = 0
    steps = []
    for inputs, counted in ((box, events), (tracking, None)):
        model = law.evaluate_step(*inputs, events=counted)
        steps.append(model)
        for a, b in zip(model, compiled.step(*inputs), strict=True):
            differ += int(np.count_nonzero(a != b))
        reset = law.evaluate_reset(*inputs[1:], inputs[0])
        for a, b in zip(reset, compiled.reset(*inputs), strict=True):
            differ += int(np.count_nonzero(a != b))
        rejected += int(np.sum(model[0]))
    _, voltage, s, _ = steps[0]
    double = laws.law_function(kind, robot, gains)(*(a.T for a in _si(law, box)))
    dv = float(np.max(np.abs(voltage / 2.0**law.voltage_frac - np.asarray(double[0]).T)))
    fixed_s = s / 2.0 ** np.asarray(law.s_fracs)
    phi = np.asarray(gains.column("phi"))
    ds = float(np.max(np.abs(fixed_s - np.asarray(double[1]).T) / phi))
    return Outcome(
        refusal=None,
        formats=_formats(law),
        differ=differ,
        rejected=rejected,
        unintended=int(events.unintended),
        dv=dv,
        ds=ds,
        state=result.accuracy.state_voltage,
    )


@pytest.fixture(scope="module")
def outcome(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str, LawKind], Outcome]:
    """``outcome(key, kind)``: one export, compile and comparison per case, shared by the tests."""
    done: dict[tuple[str, LawKind], Outcome] = {}

    def get(key: str, kind: LawKind) -> Outcome:
        if (key, kind) not in done:
            done[key, kind] = _sweep(key, kind, tmp_path_factory.mktemp(f"sweep-{key}-{kind}"))
        return done[key, kind]

    return get


def _params(kinds: tuple[LawKind, ...], *, refused: bool = True) -> list:
    """``(key, kind)`` of every case, or (``refused=False``) of those expected to export."""
    return [
        pytest.param(case.key, kind, id=f"{case.key}-{kind}")
        for case in CASES
        for kind in kinds
        if refused or (case.key, kind) not in REFUSED
    ]


_ONE_LINE = re.compile(
    r"^(fixed-point export: |[a-z_ ]+ must |[a-z_]+ [0-9.e+-]+ \S+ is )\S[^\n]{5,200}$"
)
"""One line that names what it refuses: the export, a field that must be something, or a
field with the value given (``pose_range 0.001 m is below ...``)."""


@pytest.mark.parametrize(("key", "kind"), _params(KINDS))
def test_refused_in_one_line_or_c_equals_model(outcome, key: str, kind: LawKind) -> None:
    result = outcome(key, kind)
    if (key, kind) in REFUSED:
        assert result.refusal is not None, f"exported, expected refused ({result.formats})"
        assert _ONE_LINE.match(result.refusal), result.refusal
        assert result.refusal.startswith(REFUSED[key, kind]), result.refusal
        return
    assert result.refusal is None, f"refused: {result.refusal}"
    assert result.differ == 0, f"C != model in {result.differ} values ({result.formats})"
    assert result.rejected == 0, f"{result.rejected} inputs of the box rejected"
    assert result.unintended == 0, f"{result.unintended} values outside their range or int32"


def test_the_refusals_are_bounded() -> None:
    """Each export refuses iff it is in REFUSED (the test above); REFUSED stays small."""
    assert len(REFUSED) <= MAX_REFUSED
    assert set(REFUSED) <= {(case.key, kind) for case in CASES for kind in KINDS}


def _exported(outcome, key: str, kind: LawKind) -> Outcome:
    result = outcome(key, kind)
    assert result.refusal is None, f"refused: {result.refusal}"
    return result


@pytest.mark.parametrize(("key", "kind"), _params(KINDS, refused=False))
def test_voltage_within_5_mV_of_double(outcome, key: str, kind: LawKind) -> None:
    result = _exported(outcome, key, kind)
    assert result.dv <= VOLTAGE, f"max |dV| {result.dv * 1e3:.3f} mV ({result.formats})"


@pytest.mark.parametrize(("key", "kind"), _params(KINDS, refused=False))
def test_state_error_within_5_mV_of_double(outcome, key: str, kind: LawKind) -> None:
    result = _exported(outcome, key, kind)
    assert result.state <= VOLTAGE, f"state error {result.state * 1e3:.3f} mV ({result.formats})"


@pytest.mark.parametrize(("key", "kind"), _params(("ismc",), refused=False))
def test_s_within_1e_4_phi_of_double(outcome, key: str, kind: LawKind) -> None:
    result = _exported(outcome, key, kind)
    assert result.ds <= S_OVER_PHI, f"max |ds|/Phi {result.ds:.3g} ({result.formats})"


def test_the_sweep_spans_the_parameter_space() -> None:
    robots = [case.robot for case in CASES]
    masses = [r.mass for r in robots]
    assert min(masses) <= 2.0 and max(masses) >= 30.0
    assert {r.n_wheels for r in robots} >= {3, 4, 5}
    assert max(r.body_radius for r in robots) >= 0.4
    assert min(r.wheel_radius for r in robots) <= 0.015
    assert {r.voltage_limit for r in robots} >= {12.0, 24.0, 48.0}
    # A tuned design that widens the operating range is part of the sweep.
    assert BY_KEY["tuned-wide"].gains().spec["velocity_envelope"] == [3.0, 3.0, 10.0]
