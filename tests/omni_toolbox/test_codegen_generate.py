"""CasADi code of the laws: trig calls, reciprocal divisions, post-processing, flop count."""

from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pytest

from omni_toolbox import laws
from omni_toolbox.codegen.generate import (
    LawFunctions,
    casadi_source,
    count_operations,
    export_functions,
)
from omni_toolbox.codegen.postprocess import (
    float_literal,
    single_precision,
    ternary_min_max,
    void_unused_parameters,
)
from omni_toolbox.codegen.rewrite import hoist_parameter_divisions, reciprocal_divisions
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default()


def _calls(source: str, name: str) -> int:
    return len(re.findall(rf"(?<![\w.]){name}\(", source))


@pytest.mark.parametrize("kind", ["ismc", "pid"])
@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("parametric", [False, True])
def test_the_law_reads_cos_and_sin_of_theta_from_one_input(
    kind: str, real: str, parametric: bool
) -> None:
    functions = export_functions(kind, ROBOT, GAINS, api=f"omni_{kind}", parametric=parametric)  # type: ignore[arg-type]
    assert functions.law.name_in()[-1] == "trig" and functions.law.size1_in("trig") == 2
    assert count_operations(functions.law)["trig"] == 0
    source = casadi_source(functions, api=f"omni_{kind}", real=real).source  # type: ignore[arg-type]
    for name in ("sin", "cos", "tan", "atan2", "sinf", "cosf"):
        assert _calls(source, name) == 0, name
    if real == "float":  # single precision throughout: no double math calls left
        assert _calls(source, "fmax") == _calls(source, "sqrt") == 0


def test_four_wheel_layout_also_needs_only_cos_and_sin_of_theta() -> None:
    angles = tuple(k * math.pi / 2 for k in range(4))
    robot = RobotParams(**{**ROBOT.to_dict(), "wheel_angles": angles})
    functions = export_functions("ismc", robot, GAINS, api="omni_ismc")
    assert count_operations(functions.law)["trig"] == 0
    assert functions.law.size1_out(0) == 4


@pytest.mark.parametrize("parametric", [False, True])
def test_export_functions_equal_the_law_of_the_python_controller(parametric: bool) -> None:
    """The exported (rewritten) law against laws.parametric_law_function, the Python law."""
    functions = export_functions("ismc", ROBOT, GAINS, api="omni_ismc", parametric=parametric)
    law, init, setup = functions.law, functions.init, functions.setup
    reference = laws.parametric_law_function("ismc", ROBOT.wheel_angles)
    reset = laws.parametric_initial_state_function("ismc")
    p = laws.law_parameters(ROBOT, GAINS)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x, pose, vel = rng.normal(size=6) * 0.1, rng.normal(size=3), rng.normal(size=3)
        ref = np.concatenate([pose + 0.1 * rng.normal(size=3), rng.normal(size=6)])
        trig = [math.cos(pose[2]), math.sin(pose[2])]
        extra = [p, setup(p)] if setup is not None else []
        assert functions.wrap is not None  # the law reads the wrapped heading error
        heading = functions.wrap(ref[2], pose[2])
        got = law(x, pose, vel, ref, *extra, heading, trig)
        want = reference(x, pose, vel, ref, p)[:3]
        for a, b in zip(got[:3], want, strict=True):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(
            np.asarray(init(pose, vel, ref, *extra[:1])),
            np.asarray(reset(pose, vel, ref, p)),
            atol=1e-15,
        )
        assert math.isfinite(float(got[3]))  # check: finite for finite values
    # ... and NaN when any of pose, velocity, ref is NaN (the wrapper's one test).
    x, pose, vel = np.zeros(6), np.zeros(3), np.zeros(3)
    ref = np.zeros(9)
    extra = [p, setup(p)] if setup is not None else []
    for name, vector in (("pose", pose), ("velocity", vel), ("ref", ref)):
        for k in range(len(vector)):
            saved = vector[k]
            vector[k] = np.nan
            heading = functions.wrap(ref[2], pose[2])
            trig = [math.cos(pose[2]), math.sin(pose[2])]
            check = float(law(x, pose, vel, ref, *extra, heading, trig)[3])
            assert math.isnan(check), (name, k)
            vector[k] = saved


@pytest.mark.parametrize("kind", ["ismc", "pid"])
def test_run_time_parameters_leave_no_division_in_the_law(kind: str) -> None:
    """Every division by p moves into setup(p) -> q: reciprocals of the denominators."""
    functions = export_functions(kind, ROBOT, GAINS, api=f"omni_{kind}", parametric=True)  # type: ignore[arg-type]
    assert functions.setup is not None
    assert count_operations(functions.law)["div"] == 0
    assert count_operations(functions.init)["div"] == 0
    p = laws.law_parameters(ROBOT, GAINS)
    q = np.asarray(functions.setup(p)).ravel()
    assert 1.0 / ROBOT.mass in q.tolist() or pytest.approx(1.0 / ROBOT.mass) in q.tolist()
    if kind == "pid":  # the anti-windup gain K_i sqrt(K_d / K_i) (laws), per axis
        k_aw = GAINS.axes[0].ki_pid * math.sqrt(GAINS.axes[0].kd_pid / GAINS.axes[0].ki_pid)
        assert np.any(np.isclose(q, 1.0 / k_aw, rtol=1e-15))
    else:  # 1 / max(Phi, DBL_MIN) of eq. (52)
        assert np.any(np.isclose(q, 1.0 / GAINS.axes[2].phi, rtol=1e-15))


def test_hoisting_shares_equal_denominators() -> None:
    x, p = ca.SX.sym("x"), ca.SX.sym("p", 2)
    f = ca.Function(
        "f", [x, p], [x / p[0] + ca.sin(x) / p[0] + x / (p[0] * p[1])], ["x", "p"], ["y"]
    )
    law, setup = hoist_parameter_divisions(f, parameter="p", name="setup")
    assert setup.size1_out(0) == 2 and count_operations(law)["div"] == 0
    q = setup([2.0, 5.0])
    np.testing.assert_allclose(np.asarray(q).ravel(), [0.5, 0.1])
    np.testing.assert_allclose(
        float(law(0.3, [2.0, 5.0], q)), float(f(0.3, [2.0, 5.0])), rtol=1e-15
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
    assert count_operations(export_functions("ismc", ROBOT, GAINS, api="omni_ismc").law)["div"] == 0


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
    functions = export_functions("ismc", ROBOT, GAINS, api="omni_ismc")
    source = casadi_source(functions, api="omni_ismc", real="double").source
    assert _calls(source, "fmax") == _calls(source, "fmin") == 0
    assert "return x > y ? x : y;" in source and "return x < y ? x : y;" in source
    assert ternary_min_max("nothing to do") == "nothing to do"


def test_work_sizes_come_from_the_generated_work_function() -> None:
    functions = export_functions("ismc", ROBOT, GAINS, api="omni_ismc")
    code = casadi_source(functions, api="omni_ismc", real="double")
    assert code.work[:2] == (6, 4)  # law: x, pose, velocity, ref, heading, trig -> 4 outputs
    assert code.work[3] <= functions.law.sz_w()  # generated code keeps temporaries in locals


@pytest.mark.parametrize("parametric", [False, True])
def test_only_static_functions_remain_of_casadi_output(parametric: bool) -> None:
    functions = export_functions("pid", ROBOT, GAINS, api="omni_pid", parametric=parametric)
    code = casadi_source(functions, api="omni_pid", real="float")
    definitions = re.findall(r"^(\w[^(;=]*)\(", code.source, flags=re.MULTILINE)
    assert definitions and all(d.startswith("static ") for d in definitions), definitions
    assert set(code.symbols) == {f.name() for f in functions.functions}
    assert "casadi_s0" not in code.source  # the sparsity tables went with the entry points
    assert code.symbol("law") == code.symbols["omni_pid_law"]


@pytest.mark.parametrize(("real", "dtype"), [("double", np.float64), ("float", np.float32)])
def test_ceil_becomes_a_helper_equal_to_c99_ceil(real: str, dtype: type, tmp_path) -> None:
    import ctypes

    from omni_toolbox.codegen.build import compile_shared

    a = ca.SX.sym("a")
    f = ca.Function("c", [a], [ca.ceil(a)], ["a"], ["y"])
    functions = LawFunctions(law=f, init=f, setup=None)
    code = casadi_source(functions, api="t", real=real)  # type: ignore[arg-type]
    assert _calls(code.source, "ceil") == _calls(code.source, "ceilf") == 0
    driver = tmp_path / "ceil.c"
    driver.write_text(
        f"#include <math.h>\n#define casadi_real {real}\n#define casadi_int int\n{code.source}\n"
        f"void run(long n, const {real} *x, {real} *y) {{\n  long i;\n"
        f"  for (i = 0; i < n; ++i) {code.symbols['c']}(x + i, y + i);\n}}\n"
    )
    library = compile_shared([driver], tmp_path / "libceil.so")
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [rng.uniform(-5, 5, 1000), np.arange(-4, 5), [0.5, -0.5, 1e30, -1e30, 2.0**60, np.nan]]
    ).astype(dtype)
    y = np.empty_like(x)
    pointer = ctypes.POINTER(ctypes.c_float if dtype == np.float32 else ctypes.c_double)
    library.run(ctypes.c_long(len(x)), x.ctypes.data_as(pointer), y.ctypes.data_as(pointer))
    np.testing.assert_array_equal(y, np.ceil(x))  # NaN compares equal to NaN here


def test_law_bodies_take_one_pointer_per_input_and_output() -> None:
    functions = export_functions("ismc", ROBOT, GAINS, api="omni_ismc", parametric=False)
    code = casadi_source(functions, api="omni_ismc", real="float")
    law = functions.law
    parameters = [f"const casadi_real *in_{n}" for n in law.name_in()]
    parameters += [f"casadi_real *out_{n}" for n in law.name_out()]
    assert f"static void {code.symbol('law')}({', '.join(parameters)}) {{" in code.source
    assert re.search(r"\b(arg|res|iw|mem)\b", code.source) is None
