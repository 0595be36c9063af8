"""The firmware contract of the exported C: status codes, fail-safe step, parameters, linkage,
sanitizers, static analysis and builds with other compilers.

Everything is compiled with the system ``cc``; the ARM, cppcheck and CMake tests
skip with a reason when the tool is absent.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox import laws
from omni_toolbox.codegen import export_controller
from omni_toolbox.codegen.backtoback import random_inputs
from omni_toolbox.codegen.build import STRICT_FLAGS
from omni_toolbox.codegen.failsafe import fail_safe
from omni_toolbox.codegen.harness import compile_controller
from omni_toolbox.codegen.spec import (
    PARAMETER_LOWER_BOUNDS,
    SAMPLE_TIME_RANGE,
    STATUS_CODES,
    UNUSED_PARAMETERS,
)
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default()
CODE = {name: value for name, (value, _) in STATUS_CODES.items()}
VARIANTS = [
    (kind, real, parametric)
    for kind in ("ismc", "pid")
    for real in ("double", "float")
    for parametric in (False, True)
]


def _export(tmp_path: Path, kind: str, real: str, parametric: bool):
    return export_controller(
        ROBOT,
        GAINS,
        tmp_path / "export",
        kind=kind,
        real=real,
        parametric=parametric,  # type: ignore[arg-type]
    )


@pytest.mark.parametrize(("kind", "real", "parametric"), VARIANTS)
def test_every_fail_safe_check_passes(
    kind: str, real: str, parametric: bool, tmp_path: Path
) -> None:
    compiled = compile_controller(_export(tmp_path, kind, real, parametric), tmp_path / "build")
    checks = fail_safe(compiled, seed=4)
    assert all(c.passed for c in checks), "\n".join(c.line() for c in checks)
    assert len(checks) == (10 if parametric else 7)


def test_a_bad_sample_then_clean_steps_continue_as_if_it_never_happened(tmp_path: Path) -> None:
    """NaN in theta at step 5 of 20: that step returns ERR_INPUT with 0 V; all other steps
    equal, bit for bit, those of a controller that skipped step 5."""
    compiled = compile_controller(_export(tmp_path, "ismc", "double", False), tmp_path / "build")
    _, pose, velocity, ref = random_inputs(20, 6, seed=9)
    disturbed, twin = compiled.states(1), compiled.states(1)
    compiled.api_reset(disturbed, pose[:1], velocity[:1], ref[:1])
    compiled.api_reset(twin, pose[:1], velocity[:1], ref[:1])
    for k in range(20):
        args = (pose[k : k + 1], velocity[k : k + 1], ref[k : k + 1])
        if k == 5:
            bad = pose[k : k + 1].copy()
            bad[0, 2] = np.nan
            voltage, s, status = compiled.api_step_status(disturbed, bad, *args[1:])
            assert status[0] == CODE["ERR_INPUT"]
            assert np.all(voltage == 0.0) and np.all(s == 0.0)
            continue
        got = compiled.api_step_status(disturbed, *args)
        want = compiled.api_step_status(twin, *args)
        assert got[2][0] == want[2][0] == CODE["OK"]
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
    np.testing.assert_array_equal(compiled.state_x(disturbed, 1), compiled.state_x(twin, 1))


def test_the_fail_safe_checks_can_fail(tmp_path: Path) -> None:
    """A wrapper whose slow path accepts everything stores NaN and fails the checks."""
    result = _export(tmp_path, "ismc", "double", False)
    text = result.source.read_text()
    broken = text.replace(
        "    return OMNI_ISMC_ERR_INPUT;\n  }\n  if (!(x_next_0",
        "    return OMNI_ISMC_OK;\n  }\n  if (!(x_next_0",
    )
    assert broken != text
    result.source.write_text(broken)
    checks = fail_safe(compile_controller(result, tmp_path / "build"), seed=4)
    failed = {c.name for c in checks if not c.passed}
    assert "fail-safe: state elements changed by a rejected step" in failed


def test_finite_but_huge_inputs_return_err_numeric_and_keep_the_state(tmp_path: Path) -> None:
    compiled = compile_controller(_export(tmp_path, "ismc", "double", False), tmp_path / "build")
    _, pose, velocity, ref = random_inputs(3, 6, seed=2)
    states = compiled.states(3)
    compiled.api_reset(states, pose, velocity, ref)
    before = compiled.state_x(states, 3)
    huge = np.sign(velocity) * 1e308  # finite, but K_d e' overflows
    voltage, _, status = compiled.api_step_status(states, pose, huge, ref)
    assert np.all(status == CODE["ERR_NUMERIC"]) and np.all(voltage == 0.0)
    np.testing.assert_array_equal(compiled.state_x(states, 3), before)


@pytest.mark.parametrize("real", ["double", "float"])
def test_set_parameters_accepts_new_gains_and_the_law_follows_them(
    real: str, tmp_path: Path
) -> None:
    """A new K_p through the setter: the step equals that of an export baked with it."""
    import dataclasses

    compiled = compile_controller(_export(tmp_path, "ismc", real, True), tmp_path / "build")
    other = dataclasses.replace(
        GAINS, axes=tuple(dataclasses.replace(a, kp=64.0, phi=0.05) for a in GAINS.axes)
    )
    baked = export_controller(ROBOT, other, tmp_path / "baked", real=real)  # type: ignore[arg-type]
    reference = compile_controller(baked, tmp_path / "build-baked")
    _, pose, velocity, ref = random_inputs(50, 6, seed=3)
    states = compiled.states(50)
    p = np.tile(laws.law_parameters(ROBOT, other), (50, 1))
    assert np.all(compiled.set_parameters(states, p) == CODE["OK"])
    assert np.all(compiled.api_reset(states, pose, velocity, ref) == CODE["OK"])
    got = compiled.api_step(states, pose, velocity, ref)
    fresh = reference.states(50)
    reference.api_reset(fresh, pose, velocity, ref)
    want = reference.api_step(fresh, pose, velocity, ref)
    tolerance = 1e-12 if real == "double" else 1e-5
    np.testing.assert_allclose(got[0], want[0], atol=tolerance * ROBOT.voltage_limit)


def _defined_globals(obj: Path) -> set[str]:
    out = subprocess.run(
        ["nm", "-g", "--defined-only", str(obj)], capture_output=True, text=True, check=True
    ).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


@pytest.mark.skipif(shutil.which("nm") is None, reason="nm (binutils) not installed")
@pytest.mark.parametrize(("kind", "real", "parametric"), VARIANTS)
def test_only_the_declared_api_has_external_linkage(
    kind: str, real: str, parametric: bool, tmp_path: Path
) -> None:
    result = _export(tmp_path, kind, real, parametric)
    obj = tmp_path / "api.o"
    subprocess.run(["cc", *STRICT_FLAGS, "-c", str(result.source), "-o", str(obj)], check=True)
    api = result.api
    expected = {f"{api}_reset", f"{api}_step"} | (
        {f"{api}_set_parameters"} if parametric else set()
    )
    assert _defined_globals(obj) == expected
    header = result.header.read_text()
    for name in expected:
        assert f"int {name}(" in header


_UBSAN_MAIN = r"""
#include <stdio.h>
#include "{api}.h"
#include "vectors.h"

int main(void) {{
  long i, j;
  int accepted = 0;
  for (i = 0; i < N_VECTORS; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    {real} voltage[{macro}_N_WHEELS], s[3];
    if ({api}_set_parameters(&st, P[i]) != {macro}_OK) return 2;
    if ({api}_reset(&st, INPUT[0], INPUT[0] + 3, INPUT[0] + 6) != {macro}_OK) return 3;
    for (j = 0; j < N_INPUTS; ++j) (void) {api}_step(&st, INPUT[j], INPUT[j] + 3, INPUT[j] + 6,
        voltage, s);
    ++accepted;
  }}
  printf("%d\n", accepted);
  return 0;
}}
"""


def _accepted_vectors(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    """Parameter vectors the setter must accept: every value in range, zeros where allowed,
    the unused elements 0 or negative, all used values scaled by up to 1e3 either way."""
    names = list(laws.LAW_PARAMETERS)
    design = laws.law_parameters(ROBOT, GAINS)
    vectors = design * np.exp(rng.uniform(-3, 3, (n, len(design))))
    vectors[1] = design * 1e-3
    vectors[2] = design * 1e3
    for i, name in enumerate(names):
        if PARAMETER_LOWER_BOUNDS[name] == ">= 0":
            vectors[rng.random(n) < 0.3, i] = 0.0
        if name in UNUSED_PARAMETERS[kind]:
            vectors[:, i] = rng.choice([0.0, -5.0, 1e3], n)
    vectors[0] = design
    ts = names.index("sample_time")
    vectors[:, ts] = np.clip(vectors[:, ts], *SAMPLE_TIME_RANGE)
    for axis in ("x", "y", "theta"):
        rho, phi = names.index(f"rho_{axis}"), names.index(f"phi_{axis}")
        layer = 2 * vectors[:, ts] * vectors[:, rho]  # T_s rho / Phi <= 1/2
        vectors[:, phi] = np.where(vectors[:, phi] > 0, np.maximum(vectors[:, phi], layer), 0)
    return vectors


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "real"), [("ismc", "double"), ("ismc", "float"), ("pid", "float")]
)
def test_undefined_behaviour_sanitizer_is_clean_for_every_accepted_parameter_vector(
    kind: str, real: str, tmp_path: Path
) -> None:
    result = _export(tmp_path, kind, real, True)
    rng = np.random.default_rng(1)
    vectors = _accepted_vectors(rng, 60, kind)
    _, pose, velocity, ref = random_inputs(20, laws.state_size(kind), seed=8)  # type: ignore[arg-type]
    inputs = np.concatenate([pose, velocity, ref], axis=1)

    def table(name: str, values: np.ndarray) -> str:
        rows = ",\n".join("{" + ", ".join(repr(float(v)) for v in row) + "}" for row in values)
        return f"static const {real} {name}[{len(values)}][{values.shape[1]}] = {{\n{rows}}};\n"

    vectors_h = tmp_path / "vectors.h"
    vectors_h.write_text(
        f"#define N_VECTORS {len(vectors)}\n#define N_INPUTS {len(inputs)}\n"
        + table("P", vectors if real == "double" else vectors.astype(np.float32).astype(float))
        + table("INPUT", inputs)
    )
    main = tmp_path / "main.c"
    main.write_text(_UBSAN_MAIN.format(api=result.api, macro=result.spec.macro, real=real))
    program = tmp_path / "ubsan"
    flags = ["-fsanitize=undefined,float-divide-by-zero", "-fno-sanitize-recover=all", "-g"]
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-O1",
            *flags,
            f"-I{result.directory}",
            f"-I{tmp_path}",
            str(main),
            str(result.source),
            "-o",
            str(program),
            "-lm",
        ],
        check=True,
    )
    run = subprocess.run([str(program)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stderr == "" and run.stdout.strip() == str(len(vectors))


@pytest.mark.skipif(shutil.which("cppcheck") is None, reason="cppcheck not installed")
@pytest.mark.parametrize(("kind", "real", "parametric"), VARIANTS)
def test_cppcheck_reports_nothing(kind: str, real: str, parametric: bool, tmp_path: Path) -> None:
    result = _export(tmp_path, kind, real, parametric)
    run = subprocess.run(
        [
            "cppcheck",
            "--enable=warning,style",
            "--error-exitcode=1",
            "-q",
            str(result.source),
            str(result.directory / "example" / "main.c"),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0 and run.stderr == "", run.stderr


def test_make_lib_with_the_host_tools_and_make_check(tmp_path: Path) -> None:
    result = _export(tmp_path, "pid", "float", False)
    directory = result.directory
    makefile = (directory / "Makefile").read_text()
    assert "-ffunction-sections -fdata-sections" in makefile
    assert "-Werror" not in makefile.split("check:")[0]  # only make check uses it
    subprocess.run(["make", "-s", "lib", "CC=cc", "AR=ar"], cwd=directory, check=True)
    assert (directory / "libomni_pid.a").exists() and not (
        directory / "example" / "example"
    ).exists()
    run = subprocess.run(["make", "-s", "check"], cwd=directory, capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip().endswith(": ok"), run.stdout + run.stderr


def test_make_check_turns_warnings_into_errors(tmp_path: Path) -> None:
    result = _export(tmp_path, "ismc", "double", False)
    text = result.source.read_text()
    result.source.write_text(text + "\nstatic int unused_function(void) { return 0; }\n")
    subprocess.run(["make", "-s", "lib"], cwd=result.directory, check=True, capture_output=True)
    run = subprocess.run(["make", "-s", "check"], cwd=result.directory, capture_output=True)
    assert run.returncode != 0


@pytest.mark.skipif(
    shutil.which("arm-none-eabi-gcc") is None,
    reason="arm-none-eabi-gcc not installed (Debian: gcc-arm-none-eabi libnewlib-arm-none-eabi)",
)
@pytest.mark.parametrize("real", ["double", "float"])
def test_make_lib_cross_compiles_for_cortex_m(real: str, tmp_path: Path) -> None:
    result = _export(tmp_path, "ismc", real, True)
    run = subprocess.run(
        [
            "make",
            "-s",
            "lib",
            "CC=arm-none-eabi-gcc",
            "AR=arm-none-eabi-ar",
            "TARGET_FLAGS=-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Werror -Wall",
        ],
        cwd=result.directory,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    symbols = subprocess.run(
        ["arm-none-eabi-nm", "-g", "--defined-only", str(result.directory / "libomni_ismc.a")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    names = {line.split()[-1] for line in symbols.splitlines() if " T " in line}
    assert names == {"omni_ismc_reset", "omni_ismc_step", "omni_ismc_set_parameters"}
    # A plain host make afterwards rebuilds the object for the host compiler.
    host = subprocess.run(["make", "-s"], cwd=result.directory, capture_output=True, text=True)
    assert host.returncode == 0, host.stderr
    example = subprocess.run(
        [str(result.directory / "example" / "example")], capture_output=True, text=True
    )
    assert example.returncode == 0 and "ok" in example.stdout


def test_cmake_does_not_force_werror_on_consumers(tmp_path: Path) -> None:
    result = _export(tmp_path, "ismc", "float", False)
    text = (result.directory / "CMakeLists.txt").read_text()
    assert 'option(OMNI_ISMC_WERROR "Treat warnings in omni_ismc.c as errors" OFF)' in text
    assert text.count("-Werror") == 1 and "if(OMNI_ISMC_WERROR)" in text
    assert "-ffunction-sections -fdata-sections" in text


@pytest.mark.parametrize("kind", ["ismc", "pid"])
@pytest.mark.parametrize("real", ["double", "float"])
def test_heading_wrap_in_c_as_in_the_laws(kind: str, real: str, tmp_path: Path) -> None:
    """(theta, theta_des) = (pi - 0.01, -pi + 0.01) acts like (pi - 0.01, pi + 0.01), in the C
    as in the Python controller, for reset and step (and several turns away too)."""
    import math

    from omni_toolbox.control import make_controller

    compiled = compile_controller(_export(tmp_path, kind, real, False), tmp_path / "build")
    pose = np.array([[0.1, -0.2, math.pi - 0.01]] * 4)
    velocity = np.array([[0.05, 0.02, 0.3]] * 4)
    ref = np.zeros((4, 9))
    ref[:, 0:2] = [0.12, -0.18]
    ref[:, 2] = [math.pi + 0.01, -math.pi + 0.01, 5 * math.pi + 0.01, -7 * math.pi + 0.01]
    ref[:, 5] = 0.25
    states = compiled.states(4)
    assert np.all(compiled.api_reset(states, pose, velocity, ref) == CODE["OK"])
    voltage, s, status = compiled.api_step_status(states, pose, velocity, ref)
    assert np.all(status == CODE["OK"])
    tolerance = 1e-9 if real == "double" else 2e-4  # theta_des of 7 pi in float: ulp 2e-6
    np.testing.assert_allclose(voltage, np.repeat(voltage[:1], 4, axis=0), atol=tolerance * 24)
    np.testing.assert_allclose(s, np.repeat(s[:1], 4, axis=0), atol=tolerance)
    assert abs(voltage[0]).max() < 24.0  # not saturated: the error is 0.02 rad, not 2 pi
    controller = make_controller(kind, ROBOT, GAINS)  # type: ignore[arg-type]
    cast = (np.asarray(a, compiled.dtype).astype(float) for a in (pose, velocity, ref))
    pose_c, velocity_c, ref_c = cast
    controller.reset(pose_c, velocity_c, ref_c)
    out = controller.step(0.0, pose_c, velocity_c, ref_c[:, 0:3], ref_c[:, 3:6], ref_c[:, 6:9])
    np.testing.assert_allclose(voltage, out.voltage, atol=tolerance * 24)


@pytest.mark.parametrize("kind", ["ismc", "pid"])
@pytest.mark.parametrize("real", ["double", "float"])
def test_a_heading_beyond_the_valid_range_is_an_input_error(
    kind: str, real: str, tmp_path: Path
) -> None:
    """|theta| or |theta_des| beyond the header's range (FAST_RANGE, 8192 rad in float):
    ERR_INPUT, 0 V, state kept, from step and reset; at the range itself: OK, finite."""
    from omni_toolbox.codegen.trig import FAST_RANGE

    compiled = compile_controller(_export(tmp_path, kind, real, False), tmp_path / "build")
    limit = FAST_RANGE[real]
    dtype = compiled.dtype
    above = float(np.nextafter(dtype(limit), dtype(np.inf)))
    cases = [(1e9, 0.0), (0.0, 1e9), (1e30, -1e30), (above, 0.0), (0.0, -above)]
    n = len(cases)
    _, pose, velocity, ref = random_inputs(n, 6, seed=5)
    states = compiled.states(n)
    assert np.all(compiled.api_reset(states, pose, velocity, ref) == CODE["OK"])
    compiled.api_step_status(states, pose, velocity, ref)
    before = compiled.state_x(states, n)
    bad_pose, bad_ref = pose.copy(), ref.copy()
    bad_pose[:, 2] = [theta for theta, _ in cases]
    bad_ref[:, 2] = [theta_des for _, theta_des in cases]
    voltage, s, status = compiled.api_step_status(states, bad_pose, velocity, bad_ref)
    assert np.all(status == CODE["ERR_INPUT"])
    assert np.all(voltage == 0.0) and np.all(s == 0.0)
    np.testing.assert_array_equal(compiled.state_x(states, n), before)
    assert np.all(compiled.api_reset(states, bad_pose, velocity, bad_ref) == CODE["ERR_INPUT"])
    np.testing.assert_array_equal(compiled.state_x(states, n), before)
    edge_pose, edge_ref = pose.copy(), ref.copy()
    edge_pose[:, 2], edge_ref[:, 2] = limit, -limit
    assert np.all(compiled.api_reset(states, edge_pose, velocity, edge_ref) == CODE["OK"])
    voltage, s, status = compiled.api_step_status(states, edge_pose, velocity, edge_ref)
    assert np.all(status == CODE["OK"])
    assert np.all(np.isfinite(compiled.state_x(states, n))) and np.all(np.abs(voltage) <= 24.0)


def test_set_parameters_refuses_what_the_design_rules_forbid(tmp_path: Path) -> None:
    """Float ISMC: T_s rho / Phi >= 1, T_s = 1 s and mass = 1e-38 (1/M overflows) refused;
    Phi = 0 with rho > 0 (sgn) and unused PID/SMC gains at 0 or < 0 accepted."""
    compiled = compile_controller(_export(tmp_path, "ismc", "float", True), tmp_path / "build")
    names = list(laws.LAW_PARAMETERS)
    design = laws.law_parameters(ROBOT, GAINS)

    def with_(**values: float) -> np.ndarray:
        p = design.copy()
        for name, value in values.items():
            p[names.index(name)] = value
        return p

    refused = [
        with_(phi_x=1e-6, rho_x=66.0),  # T_s rho / Phi = 6.6e4
        with_(phi_y=design[names.index("sample_time")] * design[names.index("rho_y")]),  # = 1
        with_(sample_time=1.0),
        with_(mass=1e-38),
    ]
    accepted = [
        with_(phi_x=0.0, rho_x=2.0),
        with_(**{n: 0.0 for n in UNUSED_PARAMETERS["ismc"]}),
        with_(**{n: -3.0 for n in UNUSED_PARAMETERS["ismc"]}),
    ]
    status = compiled.set_parameters(compiled.states(len(refused)), np.array(refused))
    assert np.all(status == CODE["ERR_PARAMETER"])
    states = compiled.states(len(accepted))
    status = compiled.set_parameters(states, np.array(accepted))
    assert np.all(status == CODE["OK"])
    _, pose, velocity, ref = random_inputs(len(accepted), 6, seed=3)
    assert np.all(compiled.api_reset(states, pose, velocity, ref) == CODE["OK"])
    assert np.all(compiled.api_step_status(states, pose, velocity, ref)[2] == CODE["OK"])


_WRITTEN_P = r"""
#include <stdio.h>
#include "{api}.h"

int main(void) {{
  const {r} pose[3] = {{ 0, 0, 0 }}, velocity[3] = {{ 0, 0, 0 }}, bad[3] = {{ 0, 0, 1e9 }};
  const {r} ref[9] = {{ 0.1, -0.05, 0.2, 0, 0, 0, 0, 0, 0 }};
  {r} v1[{m}_N_WHEELS], v2[{m}_N_WHEELS], s[3];
  {api}_state a = {m}_STATE_INIT, b = {m}_STATE_INIT;
  int r1, r2, r3, r4, r5, j, zero = 1, same = 1;
  /* Written out of range (a negative voltage limit): reset refuses, so does every step. */
  a.p[{limit}] = -1;
  r1 = {api}_reset(&a, pose, velocity, ref);
  v1[0] = 1;
  r2 = {api}_step(&a, pose, velocity, ref, v1, s);
  for (j = 0; j < {m}_N_WHEELS; ++j) zero = zero && v1[j] == 0;
  a.p[{limit}] = b.p[{limit}];
  r3 = {api}_reset(&a, pose, velocity, ref);
  /* A good p written, then a reset refused for its input: q follows p all the same. */
  a.p[{mass}] = 7;
  r4 = {api}_reset(&a, bad, velocity, ref);
  b.p[{mass}] = 7;
  r5 = {api}_set_parameters(&b, b.p);
  (void) {api}_reset(&b, pose, velocity, ref);
  for (j = 0; j < {m}_N_STATE; ++j) a.x[j] = b.x[j];
  (void) {api}_step(&a, pose, velocity, ref, v1, s);
  (void) {api}_step(&b, pose, velocity, ref, v2, s);
  for (j = 0; j < {m}_N_WHEELS; ++j) same = same && v1[j] == v2[j];
  printf("%d %d %d %d %d %d %d\n", r1, r2, zero, r3, r4, r5, same);
  return 0;
}}
"""


@pytest.mark.parametrize(("kind", "real"), [("ismc", "double"), ("pid", "float")])
def test_a_written_p_that_reset_refuses_stops_the_step(
    kind: str, real: str, tmp_path: Path
) -> None:
    """A reset that refuses a written ``st->p`` marks the state: the step then writes 0 V
    and returns ERR_PARAMETER instead of running on it; a good written ``p`` is what ``q``
    follows even when the reset refuses its input (the step then equals one after
    set_parameters)."""
    result = _export(tmp_path, kind, real, True)
    api, m = result.spec.api, result.spec.macro
    names = laws.LAW_PARAMETERS
    main = tmp_path / "main.c"
    main.write_text(
        _WRITTEN_P.format(
            api=api,
            m=m,
            r=real,
            limit=names.index("voltage_limit"),
            mass=names.index("mass"),
        )
    )
    exe = tmp_path / "main"
    subprocess.run(
        [
            "cc",
            *STRICT_FLAGS,
            f"-I{result.directory}",
            str(main),
            str(result.source),
            "-o",
            str(exe),
            "-lm",
        ],
        check=True,
    )
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    refused, ok, error = (str(CODE[n]) for n in ("ERR_PARAMETER", "OK", "ERR_INPUT"))
    assert out == [refused, refused, "1", ok, error, ok, "1"]
