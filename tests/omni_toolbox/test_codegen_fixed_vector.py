"""Fixed-point export with run-time parameters (``--parameters vector``).

Oracles: the parametric double law of :mod:`omni_toolbox.laws` with each row's parameters,
the declared box (design values times ``[1/F, F]``), the rule ``T_s rho < Phi``, and the
C compiled from the header's own conversion macro.
"""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox import laws
from omni_toolbox.codegen.fixed.checks.accuracy import VOLTAGE_TARGET
from omni_toolbox.codegen.fixed.checks.harness import compile_fixed
from omni_toolbox.codegen.fixed.checks.inputs import (
    layer_inputs,
    operating_inputs,
    outside_rows,
    parameter_rows,
)
from omni_toolbox.codegen.fixed.checks.verify import FLOAT_WORD
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.codegen.fixed.lowering.parameters import DEFAULT_FACTOR, parameter_box
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default(robot=ROBOT)
NAMES = laws.LAW_PARAMETERS


FIXED_PARAMETERS = "vector"
"""The ``exported`` fixture (conftest) exports with run-time parameters."""


def test_default_box_is_the_design_values_times_the_factor() -> None:
    box = parameter_box("ismc", ROBOT, GAINS)
    values = laws.law_parameters(ROBOT, GAINS)
    for i, name in enumerate(NAMES):
        bounds = box.ranges[i]
        if name.startswith(("kp_pid", "ki_pid", "kd_pid", "lambda")):
            assert bounds is None, name  # the ISMC does not read them
        elif name == "sample_time":
            assert bounds == (values[i], values[i])  # baked in
        else:
            assert bounds == pytest.approx((values[i] / DEFAULT_FACTOR, values[i] * DEFAULT_FACTOR))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"factor": 0.5}, "factor F in [1, 16], got 0.5"),
        ({"ranges": {"mass_kg": (1.0, 2.0)}}, "unknown parameter 'mass_kg'"),
        ({"ranges": {"sample_time": (1e-4, 1e-2)}}, "sample_time is baked in"),
        ({"ranges": {"kp_pid_x": (1.0, 2.0)}}, "kp_pid_x is not read by the ismc law"),
        ({"ranges": {"mass": (7.0, 9.0)}}, "parameter range of mass must be finite with 0 <= lo"),
    ],
)
def test_bad_parameter_ranges_are_one_line_errors(kwargs: dict, message: str) -> None:
    with pytest.raises(ParameterError, match=re.escape(message)) as error:
        parameter_box("ismc", ROBOT, GAINS, **kwargs)
    assert "\n" not in str(error.value)


_THIRD = 2.0 * np.pi / 3.0


@pytest.mark.parametrize("offset", [0.0, 0.3])
@pytest.mark.parametrize("kind", ["ismc", "pid"])
def test_the_coefficient_form_is_the_parametric_law(kind: str, offset: float) -> None:
    import dataclasses

    from omni_toolbox.codegen.fixed.lowering.coefficients import coefficient_functions
    from omni_toolbox.codegen.fixed.lowering.parameters import hoisted_functions

    angles = (offset, offset + _THIRD, offset + 2 * _THIRD)
    robot = dataclasses.replace(ROBOT, wheel_angles=angles)
    law, setup, _ = coefficient_functions(kind, angles)  # type: ignore[misc]
    general = laws.parametric_law_function(kind, angles)
    rng = np.random.default_rng(5)
    n = 400
    p = np.asarray(laws.law_parameters(robot, GAINS)) * rng.uniform(0.8, 1.25, (n, len(NAMES)))
    size = laws.state_size(kind)  # type: ignore[arg-type]
    # Errors, velocities and accelerations large enough that wheels clamp (anti-windup).
    x, pose = rng.uniform(-0.002, 0.002, (n, size)), rng.uniform(-4.0, 4.0, (n, 3))
    velocity = rng.uniform(-0.5, 0.5, (n, 3))
    ref = np.hstack([pose + rng.uniform(-0.05, 0.05, (n, 3)), rng.uniform(-0.5, 0.5, (n, 6))])
    q = np.asarray(setup(p.T))
    got = law(x.T, pose.T, velocity.T, ref.T, p.T, q)
    want = general(x.T, pose.T, velocity.T, ref.T, p.T)[:3]
    clamped = np.abs(np.asarray(want[0])) >= p[:, NAMES.index("voltage_limit")] - 1e-9
    assert 0.1 < clamped.mean() < 0.9  # both branches of the clamp are exercised
    for a, b in zip(got, want, strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-11, atol=1e-11)
    # Each product of parameters alone is one coefficient. Per axis: K_d e, K_p int e and
    # s/Phi (ISMC); delta v, K_p e, K_d e', rho sat or K_i int e, sigma (...), beta (...),
    # T_s (...); then two rotations of 4. The general law hoisted has 14 more.
    hoisted = hoisted_functions(kind, angles).law  # type: ignore[arg-type]
    products = [_products(f) for f in (law, hoisted)]
    assert products == ([38, 52] if kind == "ismc" else [29, 43])


def _products(function) -> int:
    """Products of two run-time values (not by a constant) in an SX function."""
    import casadi as ca

    constant: set[int] = set()
    count = 0
    for k in range(function.n_instructions()):
        op, args = function.instruction_id(k), function.instruction_input(k)
        out = function.instruction_output(k)[0] if op != ca.OP_OUTPUT else None
        if op == ca.OP_MUL and not any(a in constant for a in args):
            count += 1
        if out is not None:
            constant.discard(out)
            if op == ca.OP_CONST:
                constant.add(out)
    return count


def test_an_asymmetric_layout_keeps_the_general_form() -> None:
    import dataclasses

    from omni_toolbox.codegen.fixed.lowering.coefficients import coefficient_functions
    from omni_toolbox.codegen.fixed.lowering.parameters import (
        hoisted_functions,
        parametric_functions,
    )

    angles = (0.0, 2.0, 4.0)
    assert coefficient_functions("ismc", angles) is None
    functions = parametric_functions("ismc", angles)
    # The hoisted general law: only reciprocals in q, and the law itself.
    assert functions.setup.size1_out(0) == hoisted_functions("ismc", angles).setup.size1_out(0)
    robot = dataclasses.replace(ROBOT, wheel_angles=angles)
    p = np.asarray(laws.law_parameters(robot, GAINS))
    rng = np.random.default_rng(2)
    x, pose, velocity = rng.normal(0, 0.01, 6), rng.normal(0, 1, 3), rng.normal(0, 0.5, 3)
    ref = np.concatenate([pose + rng.normal(0, 0.05, 3), rng.normal(0, 0.5, 6)])
    got = functions.law(x, pose, velocity, ref, p, functions.setup(p))
    want = laws.parametric_law_function("ismc", angles)(x, pose, velocity, ref, p)[:3]
    for a, b in zip(got, want, strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-11, atol=1e-11)


def test_no_floating_type_in_the_c(exported) -> None:
    result, _ = exported
    for path in (result.header, result.source):
        text = re.sub(r"/\*.*?\*/", "", path.read_text(), flags=re.S)
        assert not FLOAT_WORD.search(text), path
        assert not re.search(r"\d\.\d|\d[eE][-+]?\d", text), path


@pytest.mark.parametrize("products", ["int64", "halves"])
def test_c_equals_the_model_with_each_rows_parameters(
    exported, tmp_path: Path, products: str
) -> None:
    result, compiled = exported
    law = result.law
    if products == "halves":  # the Cortex-M0's fx_mul, on the host
        compiled = compile_fixed(
            law, result.directory, result.api, build=tmp_path, flags=("-DFX_MUL_HALVES",)
        )
    ints, _ = operating_inputs(law, GAINS.column("kd"), 3000, 5)
    p, _ = parameter_rows(law, 3000, 5)
    # Half the rows with one element pushed outside its range: refused by both.
    bad = np.resize(outside_rows(law), (1500, p.shape[1]))
    p = np.concatenate([p[:1500], bad])
    model, c = law.evaluate_step(*ints, p), compiled.step(*ints, p)
    for a, b in zip(model, c, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.all(model[0][:1500] == 0) and np.all(model[0][1500:] == 3)
    reset_model = law.evaluate_reset(*ints[1:], ints[0], p)
    for a, b in zip(reset_model, compiled.reset(*ints, p), strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(law.evaluate_setup(p), compiled.setup(p), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("products", ["int64", "halves"])
def test_a_wide_box_keeps_sat_in_int64_and_c_equals_the_model(
    tmp_path: Path, products: str
) -> None:
    """With F = 1.5, 1/Phi spans more than a factor 2: s q inside the layer would not fit 32
    bits, so sat(s q) keeps its int64 form (the default box's pre-compared form is the
    ``exported`` case)."""
    result = export_fixed(
        ROBOT, GAINS, tmp_path / "export", kind="ismc", parameters="vector", parameter_range=1.5
    )
    law = result.law
    forms = [len(n.value) for n in law.step.nodes if n.op == "satmul"]
    assert forms == [1, 1, 1]
    compiled = compile_fixed(
        law,
        result.directory,
        result.api,
        build=tmp_path,
        flags=("-DFX_MUL_HALVES",) if products == "halves" else (),
    )
    box = law.parameters
    assert box is not None
    # Random rows of the box and rows inside the boundary layer (design parameters).
    wide, _ = operating_inputs(law, GAINS.column("kd"), 1000, 8)
    layer = layer_inputs(law, GAINS.column("kd"), 1000, 8)
    ints = tuple(np.concatenate(pair) for pair in zip(wide, layer, strict=True))
    p = np.concatenate(
        [parameter_rows(law, 1000, 8)[0], np.tile(box.to_int(box.values), (1000, 1))]
    )
    model, c = law.evaluate_step(*ints, p), compiled.step(*ints, p)
    for a, b in zip(model, c, strict=True):
        np.testing.assert_array_equal(a, b)
    s_over_phi = model[2] / 2.0 ** np.asarray(law.s_fracs) / np.asarray(GAINS.column("phi"))
    assert np.any(np.abs(s_over_phi) > 1.0) and np.any(np.abs(s_over_phi) < 0.9)


@pytest.mark.parametrize("exported", ["ismc"], indirect=True)
def test_the_default_box_compares_s_before_the_product(exported) -> None:
    result, _ = exported
    law = result.law
    from omni_toolbox.codegen.fixed.lowering.runtime_ops import _Q_SLACK

    saturations = [n for n in law.step.nodes if n.op == "satmul"]
    assert len(saturations) == 3
    for node in saturations:
        shift, outside, m, variant = node.value
        q = law.step.node(node.args[1])
        # Outside: every integer q can take (its range less the slack) saturates s q;
        # inside, s 2^m still fits 32 bits.
        q_min = math.floor(q.lo * 2.0**q.frac) - _Q_SLACK
        assert outside * q_min >= 2 ** (shift + 30) > (outside - 1) * q_min
        assert (outside - 1) * 2**m < 2**31 and variant in (1, 2)


@pytest.mark.parametrize("exported", ["pid"], indirect=True)
def test_the_pid_has_no_saturation_of_s_and_its_s_is_the_integral(exported) -> None:
    """The PID's ``s`` is ``int e`` before the update (no ``sat(s/Phi)``, no 1/Phi in q)."""
    result, _ = exported
    law = result.law
    assert not [n for n in law.step.nodes if n.op == "satmul"]
    ints, _ = operating_inputs(law, GAINS.column("kd"), 2000, 4)
    p, _ = parameter_rows(law, 2000, 4)
    status, _, s, _ = law.evaluate_step(*ints, p)
    assert np.all(status == 0)
    lsb = 2.0 ** -np.asarray(law.s_fracs, dtype=float)
    integral = ints[0][:, :3] / 2.0 ** np.asarray(law.state_fracs[:3], dtype=float)
    # int e in its accumulator format, rounded to the format of s: within one LSB of s.
    assert np.all(np.abs(s * lsb - integral) < lsb)
    assert np.all(np.abs(integral).max(axis=0) > 100 * lsb)  # the integrals do vary


def test_error_against_the_parametric_double_law(exported) -> None:
    result, _ = exported
    law = result.law
    ints, real = operating_inputs(law, GAINS.column("kd"), 10_000, 2)
    p, p_si = parameter_rows(law, 10_000, 2)
    status, voltage, s, _ = law.evaluate_step(*ints, p)
    assert np.all(status == 0)
    out = laws.parametric_law_function(law.kind, ROBOT.wheel_angles)(*(a.T for a in real), p_si.T)
    dv = np.abs(voltage / 2.0**law.voltage_frac - np.asarray(out[0]).T)
    assert dv.max() <= 5e-3
    if law.kind == "ismc":
        phi = p_si[:, [NAMES.index(f"phi_{a}") for a in AXES]]
        ds = np.abs(s / 2.0 ** np.asarray(law.s_fracs) - np.asarray(out[1]).T) / phi
        assert ds.max() <= 1e-4
    # The parameters did vary over their box.
    mass = p_si[:, NAMES.index("mass")]
    assert mass.min() < ROBOT.mass / 1.2 and mass.max() > ROBOT.mass * 1.2


def test_state_init_holds_the_design_values(exported) -> None:
    result, compiled = exported
    law = result.law
    design = law.parameters.to_int(np.asarray(law.parameters.values))  # type: ignore[union-attr]
    ints, _ = operating_inputs(law, GAINS.column("kd"), 500, 3)
    # STATE_INIT (no set_parameters call) steps exactly as after set_parameters(design).
    for a, b in zip(compiled.step(*ints), compiled.step(*ints, design), strict=True):
        np.testing.assert_array_equal(a, b)
    header = result.header.read_text()
    block = re.search(r"DEFAULT_PARAMETERS \{ \\\n(.*?)\}", header, flags=re.S)
    assert block is not None
    listed = [int(v) for v in re.findall(r"-?\d+", block.group(1))]
    assert listed == design[0].tolist()


_MACRO_PROGRAM = r"""
#include <stdio.h>
#include "{api}.h"

static int set(double scale) {{
  {api}_state st = {m}_STATE_INIT;
  const double v[{m}_N_PARAMETERS] = {{ {values} }};
  int32_t p[{m}_N_PARAMETERS];
  p[0] = 0;
{assign}
  p[{m}_P_MASS] = {m}_TO_FIXED(v[{m}_P_MASS] * scale, {m}_P_MASS_FRAC);
  return {api}_set_parameters(&st, p);
}}

int main(void) {{
  printf("%d %d %d %d %d\n", set(1.0), set(1.2), set(1.25), set(1.0 / 1.25), set(1.3));
  return 0;
}}
"""


def test_parameters_converted_with_the_header_macro_are_accepted(exported, tmp_path) -> None:
    result, _ = exported
    api, m = result.api, result.api.upper()
    values = ", ".join(repr(float(v)) for v in laws.law_parameters(ROBOT, GAINS))
    assign = "\n".join(
        f"  p[{i}] = {m}_TO_FIXED(v[{i}], {m}_P_{name.upper()}_FRAC);"
        for i, name in enumerate(NAMES)
    )
    main = tmp_path / "main.c"
    main.write_text(_MACRO_PROGRAM.format(api=api, m=m, values=values, assign=assign))
    exe = tmp_path / "main"
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-O2",
            "-I",
            str(result.directory),
            str(main),
            str(result.source),
            "-o",
            str(exe),
        ],
        check=True,
    )
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    # Design values (T_s exactly), a mass 20 % up and both ends of its range (design value
    # times 1.25 and divided by it) are accepted; 30 % up is outside.
    assert out == ["0", "0", "0", "0", "3"]


def test_the_boundary_layer_rule_is_checked(tmp_path: Path) -> None:
    result = export_fixed(
        ROBOT,
        GAINS,
        tmp_path / "export",
        kind="ismc",
        parameters="vector",
        parameter_ranges={"rho_x": (0.5, 40.0)},
    )
    law = result.law
    box = law.parameters
    assert box is not None
    phi, t_s = GAINS.axes[0].phi, GAINS.sample_time
    values = np.tile(np.asarray(box.values), (4, 1))
    # T_s rho / Phi = 0.5, 0.999, 1.001, 1.5: the last two break the rule.
    values[:, NAMES.index("rho_x")] = np.array([0.5, 0.999, 1.001, 1.5]) * phi / t_s
    status, _ = law.evaluate_setup(box.to_int(values))
    assert status.tolist() == [0, 0, 3, 3]


def test_header_documents_every_parameter(exported) -> None:
    result, _ = exported
    header = result.header.read_text()
    m = result.api.upper()
    for i, name in enumerate(NAMES):
        assert f"#define {m}_P_{name.upper()} {i}\n" in header
        assert f"p[{i:2d}] {name}" in header
    assert f"int {result.api}_set_parameters({result.api}_state *st" in header
    assert "= 0.001 exactly (baked in)" in header
    assert "Accuracy (measured on random inputs, not proven)" in header


_SWEPT = ("heavy-48v", "small-wheel", "four-wheel-irregular", "heavy-100kg-12v", "tuned-wide")


@pytest.mark.slow
@pytest.mark.parametrize("key", _SWEPT)
@pytest.mark.parametrize("kind", ["ismc", "pid"])
def test_vector_export_over_the_sweep(tmp_path: Path, key: str, kind: str) -> None:
    from tests.omni_toolbox.fixed_sweep import BY_KEY

    case = BY_KEY[key]
    gains = case.gains()
    result = export_fixed(case.robot, gains, tmp_path / "export", kind=kind, parameters="vector")
    law = result.law
    # Per sample and over sequences the law meets the target; a drift over the declared
    # hold above it (an irregular 4-wheel layout, a 100 kg robot) is stated, not hidden.
    accuracy = result.accuracy
    assert max(accuracy.figures(held=False).values()) <= VOLTAGE_TARGET, accuracy.line()
    header = (result.directory / f"{result.api}.h").read_text()
    assert ("ABOVE" in header) == (not accuracy.meets_target), accuracy.line()
    compiled = compile_fixed(law, result.directory, result.api, build=tmp_path)
    ints, real = operating_inputs(law, gains.column("kd"), 2000, 9)
    p, p_si = parameter_rows(law, 2000, 9)
    model = law.evaluate_step(*ints, p)
    for a, b in zip(model, compiled.step(*ints, p), strict=True):
        np.testing.assert_array_equal(a, b)
    out = laws.parametric_law_function(kind, case.robot.wheel_angles)(*(a.T for a in real), p_si.T)
    assert np.abs(model[1] / 2.0**law.voltage_frac - np.asarray(out[0]).T).max() <= 5e-3


_WRITTEN_P = r"""
#include <stdio.h>
#include <stdint.h>
#include "{api}.h"

int main(void) {{
  const int32_t pose[3] = {{ 0, 0, 0 }}, velocity[3] = {{ 0, 0, 0 }};
  const int32_t fast[3] = {{ INT32_MAX, 0, 0 }};  /* a velocity outside the box */
  const int32_t ref[9] = {{ {ref} }};
  int32_t v1[{m}_N_WHEELS], v2[{m}_N_WHEELS], s[3];
  {api}_state a = {m}_STATE_INIT, b = {m}_STATE_INIT;
  int r1, r2, r3, r4, r5, j, zero = 1, same = 1;
  /* Written out of range: reset refuses, and so does every step until a good reset. */
  a.p[{m}_P_VOLTAGE_LIMIT] = INT32_MAX;
  r1 = {api}_reset(&a, pose, velocity, ref);
  v1[0] = 1;
  r2 = {api}_step(&a, pose, velocity, ref, v1, s);
  for (j = 0; j < {m}_N_WHEELS; ++j) zero = zero && v1[j] == 0;
  a.p[{m}_P_VOLTAGE_LIMIT] = b.p[{m}_P_VOLTAGE_LIMIT];
  r3 = {api}_reset(&a, pose, velocity, ref);
  /* A good p written, then a reset refused for its input: q follows p all the same. */
  a.p[{m}_P_MASS] = {m}_TO_FIXED(7.0, {m}_P_MASS_FRAC);
  r4 = {api}_reset(&a, pose, fast, ref);
  b.p[{m}_P_MASS] = a.p[{m}_P_MASS];
  r5 = {api}_set_parameters(&b, b.p);
  (void) {api}_reset(&b, pose, velocity, ref);
  for (j = 0; j < 3; ++j) {{ a.acc[j] = b.acc[j]; }}
  (void) {api}_step(&a, pose, velocity, ref, v1, s);
  (void) {api}_step(&b, pose, velocity, ref, v2, s);
  for (j = 0; j < {m}_N_WHEELS; ++j) same = same && v1[j] == v2[j];
  printf("%d %d %d %d %d %d %d\n", r1, r2, zero, r3, r4, r5, same);
  return 0;
}}
"""


def test_a_written_p_is_checked_by_reset(exported, tmp_path: Path) -> None:
    result, _ = exported
    law = result.law
    api, m = result.api, result.api.upper()
    ref = law.to_int("ref", np.array([[0.1, -0.05, 0.2, 0, 0, 0, 0, 0, 0]]))[0]
    main = tmp_path / "main.c"
    main.write_text(_WRITTEN_P.format(api=api, m=m, ref=", ".join(str(v) for v in ref)))
    exe = tmp_path / "main"
    sources = [str(main), str(result.source)]
    subprocess.run(
        ["cc", "-std=c99", "-I", str(result.directory), *sources, "-o", str(exe)], check=True
    )
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    # reset refused, step refused with 0 V; good reset; reset refused for its input (the
    # PID's reads none) with q following p: the step then equals one after set_parameters.
    input_status = "1" if law.kind == "ismc" else "0"
    assert out == ["3", "3", "1", "0", input_status, "0", "1"]


def test_verify_passes(exported) -> None:
    from omni_toolbox.codegen.fixed.checks.verify import verify_fixed

    result, _ = exported
    report = verify_fixed(result, samples=2000)
    assert report.passed, report.format()
    names = [check.name for check in report.checks]
    assert "C != model: set_parameters (statuses and q)" in names
