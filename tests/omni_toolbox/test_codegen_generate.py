"""CasADi code of the laws: trig calls, reciprocal divisions, post-processing, flop count."""

from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pytest

from omni_toolbox import laws
from omni_toolbox.codegen.generate import (
    casadi_source,
    count_operations,
    export_functions,
    reciprocal_divisions,
)
from omni_toolbox.codegen.postprocess import (
    float_literal,
    single_precision,
    ternary_min_max,
    void_unused_parameters,
)
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default()


def _calls(source: str, name: str) -> int:
    return len(re.findall(rf"(?<![\w.]){name}\(", source))


@pytest.mark.parametrize("kind", ["ismc", "pid"])
@pytest.mark.parametrize("real", ["double", "float"])
def test_symmetric_layout_calls_sin_and_cos_once(kind: str, real: str) -> None:
    law, init = export_functions(kind, ROBOT, GAINS, api=f"omni_{kind}")  # type: ignore[arg-type]
    source = casadi_source(law, init, api=f"omni_{kind}", real=real).source  # type: ignore[arg-type]
    suffix = "f" if real == "float" else ""
    trig = {n: _calls(source, n + suffix) for n in ("sin", "cos", "tan", "atan2")}
    assert trig == {"sin": 1, "cos": 1, "tan": 0, "atan2": 0}  # two calls, not six
    if real == "float":  # single precision throughout: no double math calls left
        assert _calls(source, "sin") == _calls(source, "cos") == _calls(source, "fmax") == 0


def test_four_wheel_layout_also_needs_two_trig_calls() -> None:
    angles = tuple(k * math.pi / 2 for k in range(4))
    robot = RobotParams(**{**ROBOT.to_dict(), "wheel_angles": angles})
    law, init = export_functions("ismc", robot, GAINS, api="omni_ismc")
    source = casadi_source(law, init, api="omni_ismc", real="double").source
    assert _calls(source, "sin") == 1 and _calls(source, "cos") == 1
    assert law.size1_out(0) == 4


@pytest.mark.parametrize("parametric", [False, True])
def test_export_functions_equal_the_law_of_the_python_controller(parametric: bool) -> None:
    """The exported (rewritten) law against laws.parametric_law_function, the Python law."""
    law, init = export_functions("ismc", ROBOT, GAINS, api="omni_ismc", parametric=parametric)
    reference = laws.parametric_law_function("ismc", ROBOT.wheel_angles)
    reset = laws.parametric_initial_state_function("ismc")
    p = laws.law_parameters(ROBOT, GAINS)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x, pose, vel = rng.normal(size=6) * 0.1, rng.normal(size=3), rng.normal(size=3)
        ref = np.concatenate([pose + 0.1 * rng.normal(size=3), rng.normal(size=6)])
        extra = [p] if parametric else []
        got = law(x, pose, vel, ref, *extra)
        want = reference(x, pose, vel, ref, p)[:3]
        for a, b in zip(got, want, strict=True):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(
            np.asarray(init(pose, vel, ref, *extra)),
            np.asarray(reset(pose, vel, ref, p)),
            atol=1e-15,
        )


def test_reciprocal_divisions_removes_divisions_by_constants_only() -> None:
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("f", [x, y], [x / 4.0 + y / x, ca.vertcat(x / 3.0, ca.sin(y) / 7.0)])
    g = reciprocal_divisions(f)
    assert count_operations(f)["div"] == 4
    assert count_operations(g)["div"] == 1  # y / x stays
    for values in ([1.5, -2.0], [0.3, 7.0]):
        for a, b in zip(f(*values), g(*values), strict=True):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-15)
    law, _ = export_functions("ismc", ROBOT, GAINS, api="omni_ismc")
    assert count_operations(law)["div"] == 0


def test_count_operations_classifies_each_instruction() -> None:
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("f", [x, y], [x * y + ca.sin(x) - ca.fmax(y, 1.0) / x + ca.sqrt(y)])
    assert count_operations(f) == {
        "add": 3,
        "mul": 1,
        "div": 1,
        "compare": 1,
        "trig": 1,
        "sqrt": 1,
        "other": 0,
        "total": 8,
    }


def test_unused_parameters_get_void_casts() -> None:
    source = "static int f(const double** arg, double* w, int mem) {\n  return arg[0][0] > 0;\n}\n"
    out = void_unused_parameters(source)
    assert "(void) w; (void) mem;" in out and "(void) arg" not in out


def test_single_precision_suffixes_literals_and_math_only() -> None:
    text = "/* CasADi 3.8.2 */ a=2.5e-02; b=(2.*c); d=sin(a)+fmax(b,1.); e=s[3]; n=10;"
    out = single_precision(text)
    assert out == "/* CasADi 3.8.2 */ a=2.5e-02f; b=(2.f*c); d=sinf(a)+fmaxf(b,1.f); e=s[3]; n=10;"
    assert float_literal(re.match(r"(.*)", "2.2250738585072014e-308")) == "1.17549435e-38f"  # type: ignore[arg-type]


def test_min_max_helpers_become_comparisons() -> None:
    law, init = export_functions("ismc", ROBOT, GAINS, api="omni_ismc")
    source = casadi_source(law, init, api="omni_ismc", real="double").source
    assert _calls(source, "fmax") == _calls(source, "fmin") == 0
    assert "return x > y ? x : y;" in source and "return x < y ? x : y;" in source
    assert ternary_min_max("nothing to do") == "nothing to do"


def test_work_sizes_come_from_the_generated_work_function() -> None:
    law, init = export_functions("ismc", ROBOT, GAINS, api="omni_ismc")
    code = casadi_source(law, init, api="omni_ismc", real="double")
    assert code.work[:2] == (4, 3)  # law: 4 inputs, 3 outputs
    assert code.work[3] <= law.sz_w()  # generated code keeps temporaries in locals
