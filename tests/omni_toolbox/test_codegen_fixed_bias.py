"""The fixed-point model has no half-bit bias: its mean error per output is a fraction of an LSB.

Every right shift of the fixed-point program rounds half up (``(v + 2^(k-1)) >> k``,
:func:`omni_toolbox.codegen.fixed.lowering.ops.rounding_bias`, defined once). A floor (``v >> k``)
would keep every accuracy limit of the exports (its errors are as large, only one-sided) and
the C would still equal the model bit for bit; what it changes is the **mean** error: -1/2
LSB per shift instead of the ties' ``+2^-(k+1)``. This test measures the mean of
``model - exact`` over :data:`SAMPLES` random inputs of the default operating range, per
element of the voltages (rows inside the voltage clamp) and of ``s``, for the two default
laws (baked, the precise lowering that the default exports take), in LSB of the element's
own format (the coarser of the output's and of the value it is written from: Q20 for the
ISMC's voltages, written in Q25), and bounds it by :data:`BIAS_LIMIT`.

``exact`` is the same lowered program evaluated in real arithmetic
(:func:`omni_toolbox.codegen.fixed.lowering.model.exact`: the same constants, saturations and
sin/cos table, no rounding), so the difference is the rounding alone; a second test ties
that oracle to the double CasADi law (:func:`omni_toolbox.laws.law_function`).

Measured (seed 0, 100,000 inputs; LSB; voltages v0, v1, v2 then s0, s1, s2):

=====================  ==========================================  ==========================
rule                   ISMC                                        PID
=====================  ==========================================  ==========================
round half up (now)    +0.83 +0.15 +0.16 / +0.30 +0.30 +0.40        +0.84 +0.32 +0.30 / +0.01
floor (``return 0``)   -2.57 -1.78 -1.21 / -0.96 -0.96 -0.94        -3.37 -1.38 -0.76 / -0.49
=====================  ==========================================  ==========================

(PID ``s`` is its integral state narrowed by one rounding: +0.008 and -0.49 to -0.50.) Round
half up is not unbiased either: a tie (the bits shifted out exactly one half) always goes
up, and products by short constants make ties frequent, most on wheel 0 (+0.83 LSB). Round
half down (``2^(k-1) - 1``) mirrors every figure to within 0.03 LSB (-0.83 -0.16 -0.15 /
-0.30 -0.30 -0.40 and -0.81 -0.33 -0.30 / -0.01): the whole bias of the rule in use is its
ties. Hence a bound of 0.9 LSB rather than 1/2: the rule in use keeps within
it, a floor leaves it on eight elements (ISMC v0-v2 and s0-s2, PID v0 and v1). To see it:
``return 0`` in ``rounding_bias``, then ``python -m pytest -n 0 -q
tests/omni_toolbox/test_codegen_fixed_bias.py``. The next state (``x_next``) is not
bounded here: the accumulators' LSB (Q37, Q41) is far finer than the values they integrate,
whose roundings reach them multiplied (the theta accumulator's mean is +32 of its LSB under
round half up, +102 under a floor).
"""

from __future__ import annotations

import numpy as np
import pytest

from omni_toolbox import laws
from omni_toolbox.codegen.fixed import fixed_law, operating_range
from omni_toolbox.codegen.fixed.checks.inputs import operating_inputs
from omni_toolbox.codegen.fixed.lowering import model
from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

SAMPLES = 100_000
"""Random inputs of the operating range per law."""

BIAS_LIMIT = 0.9
"""Largest ``|mean(model - exact)|`` per element, in LSB of its format (module docstring)."""

_ARRAYS = ("x", "pose", "velocity", "ref")


def _setup(kind: str) -> tuple[FixedLaw, RobotParams, Gains, tuple[np.ndarray, ...], tuple]:
    robot = RobotParams.default()
    gains = Gains.default(1e-3, robot=robot)
    law = fixed_law(kind, robot, gains, operating_range(gains), precise=True)  # type: ignore[arg-type]
    ints, real = operating_inputs(law, gains.column("kd"), SAMPLES, 0)
    return law, robot, gains, ints, real


@pytest.fixture(scope="module", params=["ismc", "pid"])
def measured(request: pytest.FixtureRequest):
    return request.param, *_setup(request.param)


def mean_errors(law: FixedLaw, ints: tuple[np.ndarray, ...]) -> dict[str, float]:
    """``mean(model - exact)`` per voltage (inside the clamp) and ``s`` element, in LSB."""
    data = dict(zip(_ARRAYS, ints, strict=True))
    valid, got = model.run(law.step, data)
    exact = model.exact(law.step, data)
    limit = law.voltage_limit * 2.0**law.voltage_frac
    means = {}
    for name in ("voltage", "s"):
        for j, (index, frac) in enumerate(law.step.outputs[name]):
            node = law.step.nodes[index]
            per_lsb = 2.0 ** (frac - min(frac, node.frac))  # output counts per LSB
            rows = valid & (np.abs(exact[name][:, j]) < limit if name == "voltage" else True)
            assert np.count_nonzero(rows) > 2000  # enough rows inside the clamp to average
            error = (got[name][rows, j] - exact[name][rows, j]) / per_lsb
            means[f"{name}[{j}]"] = float(np.mean(error))
    return means


def test_mean_error_is_a_fraction_of_an_lsb(measured) -> None:
    """The rounding rule in use: every element's mean error within :data:`BIAS_LIMIT`."""
    kind, law, _, _, ints, _ = measured
    means = mean_errors(law, ints)
    assert len(means) == len(law.step.outputs["voltage"]) + 3
    worst = max(means, key=lambda k: abs(means[k]))
    text = ", ".join(f"{k} {v:+.3f}" for k, v in means.items())
    assert abs(means[worst]) <= BIAS_LIMIT, f"{kind}: mean error in LSB: {text}"


def test_exact_program_is_the_double_law(measured) -> None:
    """The oracle: the lowered program in real arithmetic is the double law to within the
    export's stated accuracy (0.02 mV ISMC, 0.04 mV PID, against the 5 mV target; only its
    constants, quantized to their formats, and the sin/cos table differ)."""
    kind, law, robot, gains, ints, real = measured
    exact = model.exact(law.step, dict(zip(_ARRAYS, ints, strict=True)))
    double = laws.law_function(kind, robot, gains)(*(a.T for a in real))
    valid = law.evaluate_step(*ints)[0] == 0
    dv = np.abs(exact["voltage"] / 2.0**law.voltage_frac - np.asarray(double[0]).T)[valid]
    ds = np.abs(exact["s"] / 2.0 ** np.asarray(law.s_fracs) - np.asarray(double[1]).T)[valid]
    assert 0.0 < np.max(dv) < 1e-4
    assert np.max(ds) < 1e-6
