"""Fixed-point export: integer-only C, C = model bit for bit, error against the double law."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox import laws
from omni_toolbox.codegen.fixed import DEFAULT_RANGE, OperatingRange, fixed_law
from omni_toolbox.codegen.fixed.checks.harness import compile_fixed
from omni_toolbox.codegen.fixed.checks.verify import (
    FLOAT_SYMBOL,
    FLOAT_WORD,
    operating_inputs,
    verify_fixed,
)
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.codegen.fixed.lowering import trig
from omni_toolbox.codegen.fixed.lowering.model import Events
from omni_toolbox.exceptions import FixedPointError, ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default(robot=ROBOT)


@pytest.fixture(scope="module")
def halves(exported, tmp_path_factory: pytest.TempPathFactory):
    """The same C built with the products of a Cortex-M0 (``fx_mul`` from 16-bit halves)."""
    result, _ = exported
    law = result.law
    build = tmp_path_factory.mktemp("fixed-halves")
    return compile_fixed(law, result.directory, result.api, build=build, flags=("-DFX_MUL_HALVES",))


def test_no_floating_type_in_the_c(exported) -> None:
    result, _ = exported
    for path in (result.header, result.source):
        text = re.sub(r"/\*.*?\*/", "", path.read_text(), flags=re.S)
        assert not FLOAT_WORD.search(text), path
        assert not re.search(r"\d\.\d|\d[eE][-+]?\d", text), path


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no arm-none-eabi-gcc")
def test_cortex_m0_object_has_no_float_helper(exported, tmp_path: Path) -> None:
    result, _ = exported
    obj = tmp_path / "m0.o"
    subprocess.run(
        [
            "arm-none-eabi-gcc",
            "-mcpu=cortex-m0",
            "-mthumb",
            "-mfloat-abi=soft",
            "-std=c99",
            "-O2",
            "-c",
            str(result.source),
            "-o",
            str(obj),
        ],
        check=True,
    )
    symbols = subprocess.run(
        ["arm-none-eabi-nm", str(obj)], capture_output=True, text=True, check=True
    ).stdout
    assert "__muldi3" in symbols or "__aeabi_lmul" in symbols  # the check can see helpers
    assert not FLOAT_SYMBOL.search(symbols), symbols


def test_float_symbol_pattern_catches_soft_float() -> None:
    for name in ("__aeabi_fmul", "__aeabi_dadd", "__addsf3", "__muldf3", "__aeabi_i2f", "sinf"):
        assert FLOAT_SYMBOL.search(f"         U {name}\n"), name
    assert not FLOAT_SYMBOL.search("         U __aeabi_lmul\n         U __muldi3\n")


@pytest.mark.parametrize("products", ["int64", "halves"])
def test_c_equals_the_model_bit_for_bit(exported, halves, products: str) -> None:
    result, compiled = exported
    if products == "halves":  # the Cortex-M0's fx_mul, on the host
        compiled = halves
        assert result.law.step.count("mul") > 0 and "fx_mul31_30(" in result.source.read_text()
    law = result.law
    (x, pose, velocity, ref), _ = operating_inputs(law, GAINS.column("kd"), 10_000, 3)
    # Also inputs outside the box: the rejection must agree too.
    velocity = velocity.copy()
    velocity[::97, 0] = 2**31 - 1
    model = law.evaluate_step(x, pose, velocity, ref)
    c = compiled.step(x, pose, velocity, ref)
    for a, b in zip(model, c, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.count_nonzero(model[0]) == len(range(0, 10_000, 97))
    np.testing.assert_array_equal(
        law.evaluate_reset(pose, velocity, ref, x)[1], compiled.reset(x, pose, velocity, ref)[1]
    )


_MUL_DRIVER = r"""
#include <stdint.h>
#include <stdio.h>
{helper}
int main(void) {{
  long a, b;
  int s;
  while (scanf("%ld %ld %d", &a, &b, &s) == 3) {{
    switch (s) {{
{cases}
      default: return 1;
    }}
  }}
  return 0;
}}
"""


def test_fx_mul_from_halves_is_the_rounded_product(tmp_path: Path) -> None:
    """Both ``fx_mul`` of a Cortex-M0 (the middle term in two words, and ``fx_mul31`` in
    one) against Python's exact integers, under UBSan, at every shift they are used for and
    at the ends of the largest operand ranges proven for each."""
    from omni_toolbox.codegen.fixed.c_text.helpers import mul_call, mul_helpers
    from omni_toolbox.codegen.fixed.lowering.products import (
        HALVES_SHIFTS,
        halves_fit,
        halves_variant,
    )

    shifts = range(HALVES_SHIFTS[0], HALVES_SHIFTS[1] + 1)
    variants = [(k, variant) for k in shifts for variant in (1, 2)]
    call = {(k, v): mul_call(k, v, "(int32_t) a", "(int32_t) b") for k, v in variants}
    cases = "\n".join(
        f'      case {100 * v + k}: printf("%d\\n", {call[k, v]}); break;' for k, v in variants
    )
    source = tmp_path / "mul.c"
    source.write_text(_MUL_DRIVER.format(helper=mul_helpers(variants), cases=cases))
    exe = tmp_path / "mul"
    flags = ["-std=c99", "-O1", "-fsanitize=undefined", "-fno-sanitize-recover=all"]
    subprocess.run(["cc", *flags, "-DFX_MUL_HALVES", str(source), "-o", str(exe)], check=True)
    rng = np.random.default_rng(7)
    rows = []
    for s, variant in variants:
        for a_max in (2**15, 2**24, 2**29, 2**30, 2**31 - 1):
            # The largest b the proof admits with this a (bisection on the bound).
            lo, hi = 0, 2**31 - 1
            while lo < hi:
                mid = (lo + hi + 1) // 2
                fits = halves_variant(a_max, mid, s) >= variant
                lo, hi = (mid, hi) if fits else (lo, mid - 1)
            if lo == 0:
                continue
            ends = [(sa * a_max, sb * lo) for sa in (-1, 1) for sb in (-1, 1)]
            a = rng.integers(-a_max, a_max + 1, 200)
            draws = zip(a, rng.integers(-lo, lo + 1, 200), strict=True)
            rows += [(int(u), int(v), s, variant) for u, v in [*ends, *draws]]
    assert len(rows) > 4000
    assert len({(s, v) for _, _, s, v in rows}) == len(variants)  # every helper is driven
    text = "".join(f"{a} {b} {100 * v + s}\n" for a, b, s, v in rows)
    run = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    got = [int(v) for v in run.stdout.split()]
    assert got == [(a * b + (1 << (s - 1))) >> s for a, b, s, _ in rows]
    assert not halves_fit(2**31 - 1, 2**31 - 1, 30) and not halves_fit(2**20, 2**20, 16)
    assert halves_variant(2**30, 2**30, 30) == 1 and halves_variant(2**29, 2**29, 30) == 2


_CLAMP_DRIVER = r"""
#include <stdint.h>
#include <stdio.h>
int main(void) {{
  long x, y;
  while (scanf("%ld %ld", &x, &y) == 2) {{
    const int32_t a = (int32_t) x, b = (int32_t) y;
    printf("%d %d\n", ({vmin}) ? 1 : 0, ({vmax}) ? 1 : 0);
  }}
  return 0;
}}
"""


@pytest.mark.parametrize("fracs", [(19, 25), (25, 19), (22, 22)])
def test_run_time_clamps_compare_in_32_bits_as_the_model_aligns(
    tmp_path: Path, fracs: tuple[int, int]
) -> None:
    """vmin/vmax of two run-time values: the C compares in int32 (the coarser operand with
    the finer floored); the model aligns both exactly in int64. Same choice, either order,
    at and around every tie."""
    from omni_toolbox.codegen.fixed.lowering.ops import picks_first as _picks_first

    fa, fb = fracs
    vmin, vmax = (_picks_first(op, ["a", "b"], [fa, fb]) for op in ("vmin", "vmax"))
    source = tmp_path / "clamp.c"
    source.write_text(_CLAMP_DRIVER.format(vmin=vmin, vmax=vmax))
    exe = tmp_path / "clamp"
    subprocess.run(
        ["cc", "-std=c99", "-O1", "-fsanitize=undefined", str(source), "-o", str(exe)], check=True
    )
    rng = np.random.default_rng(3)
    d = abs(fa - fb)
    a = rng.integers(-(2**29), 2**29, 3000)
    # Ties and their neighbours: b = a 2^d + {-1, 0, 1} (a coarser) or a = b 2^d + ...
    b = rng.integers(-(2**29), 2**29, 3000)
    near = a[:1000] * 2**d if fa < fb else a[:1000] // 2**d
    b[:1000] = np.clip(near + rng.integers(-1, 2, 1000), -(2**30), 2**30)
    text = "".join(f"{u} {v}\n" for u, v in zip(a, b, strict=True))
    run = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    got = np.array(run.stdout.split(), dtype=np.int64).reshape(-1, 2)
    top = max(fa, fb)
    wa, wb = a * 2 ** (top - fa), b * 2 ** (top - fb)  # the model's exact alignment
    np.testing.assert_array_equal(got[:, 0], (wa < wb).astype(np.int64))
    np.testing.assert_array_equal(got[:, 1], (wa > wb).astype(np.int64))


def test_error_against_the_double_law(exported) -> None:
    result, _ = exported
    law = result.law
    ints, real = operating_inputs(law, GAINS.column("kd"), 10_000, 5)
    events = Events()
    status, voltage, s, x_next = law.evaluate_step(*ints, events=events)
    assert not status.any() and events.unintended == 0
    out = laws.law_function(law.kind, ROBOT, GAINS)(*(a.T for a in real))
    dv = np.abs(voltage / 2.0**law.voltage_frac - np.asarray(out[0]).T)
    assert dv.max() <= 5e-3
    unclamped = np.abs(np.asarray(out[0]).T) < ROBOT.voltage_limit
    assert np.count_nonzero(unclamped) > 500  # not only clamped voltages are compared
    integral = x_next[:, :3] / 2.0 ** np.asarray(law.state_fracs[:3])
    expected = np.asarray(out[2]).T[:, :3]
    inside = np.abs(expected) < np.asarray(law.integral_bounds)  # else saturated, intended
    assert inside.mean() > 0.9
    # With a clamped wheel the anti-windup term is computed from 16-bit factors
    # (relative 2^-15), T_s times that in the increment; without one it is exactly 0.
    np.testing.assert_allclose(integral[inside], expected[inside], rtol=0, atol=1e-5)
    np.testing.assert_allclose(
        np.abs(integral[~inside]), np.broadcast_to(law.integral_bounds, inside.shape)[~inside]
    )
    x, pose, velocity, ref = real
    small = np.column_stack([pose + 0.02 * (ref[:, :3] - pose), 0.02 * ref[:, 3:]])
    ints = (
        law.to_int("x", 0.02 * x),
        law.to_int("pose", pose),
        law.to_int("velocity", 0.02 * velocity),
        law.to_int("ref", small),
    )
    real_small = [a / 2.0 ** np.asarray(law.state_fracs) for a in ints[:1]]
    _, _, _, x_next = law.evaluate_step(*ints)
    out_small = laws.law_function(law.kind, ROBOT, GAINS)(
        real_small[0].T,
        pose.T,
        (0.02 * velocity).T,
        np.column_stack([pose + _wrapped(ints[3], ints[1], law), small[:, 3:]]).T,
    )
    free = np.all(np.abs(np.asarray(out_small[0]).T) < ROBOT.voltage_limit, axis=1)
    assert free.sum() > 1000
    small_integral = x_next[:, :3] / 2.0 ** np.asarray(law.state_fracs[:3])
    np.testing.assert_allclose(
        small_integral[free], np.asarray(out_small[2]).T[free, :3], rtol=0, atol=1e-7
    )
    if law.kind == "ismc":
        phi = np.asarray(GAINS.column("phi"))
        ds = np.abs(s / 2.0 ** np.asarray(law.s_fracs) - np.asarray(out[1]).T) / phi
        assert ds.max() <= 1e-4


def _wrapped(ref, pose, law):
    """``P_des - P_w`` of the integer inputs in SI, the heading difference wrapped."""
    fracs = law.input_fracs["pose"]
    out = np.empty((len(ref), 3))
    for j, frac in enumerate(fracs):
        d = ref[:, j] - pose[:, j]
        if frac is None:
            d = ((d + 2**31) & 0xFFFFFFFF) - 2**31
            out[:, j] = d * 2 * math.pi / 2**32
        else:
            out[:, j] = d / 2.0**frac
    return out


def test_rejected_input_writes_zero_and_keeps_the_state(exported) -> None:
    result, compiled = exported
    law = result.law
    (x, pose, velocity, ref), _ = operating_inputs(law, GAINS.column("kd"), 4, 1)
    ref = ref.copy()
    ref[:, 0] = pose[:, 0] + law.to_int("pose", np.array([[0.6, 0.0, 0.0]]))[0, 0]  # |e| > 0.5
    for status, voltage, s, x_next in (
        compiled.step(x, pose, velocity, ref),
        law.evaluate_step(x, pose, velocity, ref),
    ):
        assert (status == 1).all()
        assert not voltage.any() and not s.any()
        np.testing.assert_array_equal(x_next, x)


def test_heading_wrap_is_free() -> None:
    law = fixed_law("ismc", ROBOT, GAINS, DEFAULT_RANGE)
    a = law.to_int("ref", np.array([[0, 0, -math.pi + 0.01, 0, 0, 0, 0, 0, 0]]))
    b = law.to_int("ref", np.array([[0, 0, math.pi + 0.01, 0, 0, 0, 0, 0, 0]]))
    np.testing.assert_array_equal(a, b)
    pose = law.to_int("pose", np.array([[0.0, 0.0, math.pi - 0.01]]))
    x = np.zeros((1, law.n_state), dtype=np.int64)
    velocity = np.zeros((1, 3), dtype=np.int64)
    status, voltage, _, _ = law.evaluate_step(x, pose, velocity, a)
    assert status[0] == 0
    expected = laws.law_function("ismc", ROBOT, GAINS)(
        np.zeros(6), [0, 0, math.pi - 0.01], np.zeros(3), [0, 0, math.pi + 0.01, *[0] * 6]
    )[0]
    expected = np.asarray(expected).ravel()
    np.testing.assert_allclose(voltage[0] / 2.0**law.voltage_frac, expected, atol=5e-3)


def test_no_integral_increment_is_lost() -> None:
    law = fixed_law("ismc", ROBOT, GAINS, DEFAULT_RANGE)
    e_frac = law.input_fracs["pose"][0]
    for axis in range(3):
        frac = e_frac if axis < 2 else 30
        # one LSB of the error times T_s is at least one LSB of the accumulator
        assert GAINS.sample_time * 2.0**-frac >= 2.0 ** -law.state_fracs[axis]
    x = np.zeros((1, law.n_state), dtype=np.int64)
    pose = np.zeros((1, 3), dtype=np.int64)
    ref = np.zeros((1, 9), dtype=np.int64)
    ref[0, 0] = 1  # the smallest nonzero position error
    _, _, _, x_next = law.evaluate_step(x, pose, np.zeros((1, 3), dtype=np.int64), ref)
    assert x_next[0, 0] >= 1
    assert x_next[0, 0] == round(GAINS.sample_time * 2.0 ** (law.state_fracs[0] - e_frac))


@pytest.mark.parametrize("bits", [trig.SEGMENT_BITS, trig.SEGMENT_BITS - 1])
def test_sin_cos_table_error_is_stated_and_near_its_bound(bits: int) -> None:
    """Both tables (128 segments, precise; 64, fast) against the error of cubic
    interpolation, ``h^4 / 24``, plus the cut of ``u`` in the linear term, which dominates,
    and of the weight ``w`` of the quadratic term (times ``D2 ~ h^2``)."""
    h = math.pi / 2 / 2**bits
    shifts = trig.interpolation(bits)
    cut = 2.0**-shifts.u_bits * h
    error = trig.max_error(bits)
    assert 0.25 * cut <= error <= h**4 / 24 + cut + 2.0**-shifts.w_frac * h**2 + 8 * 2.0**-30
    # Far below the quadratic term's own error, 0.0642 h^3, and linear interpolation's h^2/8.
    assert error < 2.0 / (9.0 * math.sqrt(3.0)) * h**3 / 2.0 * (1.0 if bits < 7 else 0.25)
    assert error < h**2 / 8 / 100
    counts = np.array([0, 2**30, -(2**31), -(2**30), 123456789])
    theta = counts * 2 * math.pi / 2**32
    cos, sin = trig.sincos(counts, bits)
    np.testing.assert_allclose(cos / 2**30, np.cos(theta), atol=error)
    np.testing.assert_allclose(sin / 2**30, np.sin(theta), atol=error)


def test_half_table_keeps_every_product_within_32_bits() -> None:
    """The 64-segment table has twice the differences: the position and the weight lose
    bits so that no product of fx_quarter reaches 2^31 (computed on the table itself)."""
    for bits in (trig.SEGMENT_BITS - 1, trig.SEGMENT_BITS):
        shifts = trig.interpolation(bits)
        values = np.asarray(trig.table(bits), dtype=np.int64)
        d1, d2, d3 = (np.abs(np.diff(values, k)).max() for k in (1, 2, 3))
        u = np.arange(1 << 16, dtype=np.int64)
        w = (u * ((1 << 16) - u)) >> (33 - shifts.w_frac)
        c = (((w * ((2 << 16) - u)) >> 16) * trig.THIRD) >> 16
        ul = (1 << shifts.u_bits) - 1
        products = [(d1 >> trig.SPLIT) * ul, ((1 << trig.SPLIT) - 1) * ul, w.max() * d2]
        products += [c.max() * d3, w.max() * (2 << 16)]
        assert max(products) < 2**31, (bits, products)
    with pytest.raises(ValueError, match="segment bits"):
        trig.interpolation(5)


def test_saturation_compares_s_with_phi_before_scaling() -> None:
    law = fixed_law("ismc", ROBOT, GAINS, DEFAULT_RANGE)
    saturations = [n for n in law.step.nodes if n.op == "satdiv"]
    assert len(saturations) == 3
    for node, phi in zip(saturations, GAINS.column("phi"), strict=True):
        s = law.step.node(node.args[0])
        assert node.value[0] == round(phi * 2.0**s.frac)  # +-Phi in s's own format
        assert s.magnitude / phi > 400  # s/Phi itself would need 9+ integer bits


def test_header_lists_formats_ranges_and_status(exported) -> None:
    result, _ = exported
    header = result.header.read_text()
    m = result.api.upper()
    for text in (
        f"#define {m}_OK 0",
        f"#define {m}_ERR_INPUT 1",
        f"{m}_VOLTAGE_FRAC",
        "|e| (x, y, theta)         <= 0.5, 0.5, 0.5",
        "binary angle",
        f"largest error {trig.max_error(result.law.trig_bits):.2e}",
        f"{m}_TO_FIXED",
        f"{m}_TO_ANGLE",
    ):
        assert text in header
    assert "Q26 [-0.5, 0.5]" in result.source.read_text()


def test_verify_passes(exported) -> None:
    result, _ = exported
    report = verify_fixed(result, samples=2000)
    assert report.passed, report.format()
    assert report.value("SIL line: |e_C - e_simulator| (position)") <= 2e-4


def test_bad_input_is_one_error() -> None:
    with pytest.raises(ParameterError, match="pose_range must be"):
        OperatingRange(pose=-1.0)
    with pytest.raises(ParameterError, match="error_range theta must be < pi"):
        OperatingRange(error=(0.5, 0.5, 4.0))
    with pytest.raises(FixedPointError, match="controller must be ismc or pid"):
        fixed_law("smc", ROBOT, GAINS, DEFAULT_RANGE)


def test_a_declared_error_range_is_what_the_step_accepts(tmp_path: Path) -> None:
    """A heading error of 0.8 rad: refused (ERR_INPUT) by the default box (0.5 rad),
    accepted by a box declared with 1 rad, and within the voltage target there."""
    wide = export_fixed(ROBOT, GAINS, tmp_path / "wide", error_range=(0.5, 0.5, 1.0)).law
    narrow = export_fixed(ROBOT, GAINS, tmp_path / "narrow").law
    assert wide.box.error == (0.5, 0.5, 1.0) and narrow.box.error == (0.5, 0.5, 0.5)
    _, (_, pose, velocity, ref) = operating_inputs(wide, GAINS.column("kd"), 2000, 8)
    ref = ref.copy()
    ref[:, 2] = pose[:, 2] + 0.8  # the heading error, rad
    for law, expected in ((narrow, 1), (wide, 0)):
        x = np.zeros((len(pose), law.n_state), dtype=np.int64)  # the step checks e, not x
        ints = (
            law.to_int(name, a)
            for name, a in zip(("pose", "velocity", "ref"), (pose, velocity, ref), strict=True)
        )
        status = law.evaluate_step(x, *ints)[0]
        assert np.all(status == expected)


def test_pose_range_sets_the_pose_format(tmp_path: Path) -> None:
    narrow = export_fixed(ROBOT, GAINS, tmp_path / "a", pose_range=2.0).law
    wide = export_fixed(ROBOT, GAINS, tmp_path / "b", pose_range=100.0).law
    assert narrow.input_fracs["pose"][0] == 28 and wide.input_fracs["pose"][0] == 23


@pytest.mark.slow
@pytest.mark.parametrize(
    "angles", [(0.0, math.pi / 2, math.pi, 3 * math.pi / 2), (0.1, 1.7, 3.3, 4.9)]
)
def test_four_wheel_robots_verify(tmp_path: Path, angles: tuple[float, ...]) -> None:
    import dataclasses

    robot = dataclasses.replace(ROBOT, wheel_angles=angles)
    gains = Gains.default(robot=robot)
    # Regular layouts have products by rounding residues (cos(pi/2) = 6e-17): sums of
    # values 40+ octaves apart must not overflow their int64 alignment.
    report = verify_fixed(export_fixed(robot, gains, tmp_path, kind="ismc"), samples=2000)
    assert report.passed, report.format()


@pytest.mark.slow
def test_precise_lowering_where_the_fast_one_misses_the_budget(tmp_path: Path) -> None:
    import dataclasses

    from omni_toolbox.codegen.fixed.checks.accuracy import VOLTAGE_TARGET, measure
    from omni_toolbox.codegen.fixed.export import FAST_SHARE

    # A 12 mm wheel at 60:1: the damping feed-forward cut to 15 bits alone costs ~4 mV (PID).
    robot = dataclasses.replace(ROBOT, wheel_radius=0.012, gear_ratio=60.0)
    gains = Gains.default(robot=robot)
    fast = fixed_law("pid", robot, gains, DEFAULT_RANGE)
    assert measure(fast, robot, gains).worst > FAST_SHARE * VOLTAGE_TARGET
    result = export_fixed(robot, gains, tmp_path / "export", kind="pid")
    law = result.law
    assert not fast.precise and law.precise and law.trig_bits == fast.trig_bits + 1
    assert fast.step.count("mulks") > law.step.count("mulks")  # no 15-bit constant products
    compiled = compile_fixed(law, result.directory, result.api, build=tmp_path)
    # Inputs of their own (seed 4), not those the export measured on (seed 0).
    ints, real = operating_inputs(law, gains.column("kd"), 20_000, 4)
    for a, b in zip(law.evaluate_step(*ints), compiled.step(*ints), strict=True):
        np.testing.assert_array_equal(a, b)
    double = np.asarray(laws.law_function("pid", robot, gains)(*(a.T for a in real))[0]).T
    dv = np.abs(law.evaluate_step(*ints)[1] / 2.0**law.voltage_frac - double).max()
    fast_dv = np.abs(fast.evaluate_step(*ints)[1] / 2.0**fast.voltage_frac - double).max()
    assert dv < 0.5e-3 and fast_dv > 2.5e-3


_UBSAN_DRIVER = r"""
#include <stdio.h>
#include "{api}.c"

static const int32_t POSE[][3] = {{ {pose} }};
static const int32_t VEL[][3] = {{ {vel} }};
static const int32_t REF[][9] = {{ {ref} }};
static const int64_t X[][{m}_N_STATE] = {{ {x} }};

int main(void) {{
  int32_t c, s, voltage[{m}_N_WHEELS], sv[3];
  uint32_t k;
  long i;
  int j;
  /* Every segment start and end of every quadrant, and a grid over the turn. */
  for (k = 0; k < (1u << {grid}); ++k) {{
    for (j = -3; j <= 3; ++j) fx_sincos((int32_t) ((k << (32 - {grid})) + (uint32_t) j), &c, &s);
  }}
  for (i = 0; i < (long) (sizeof POSE / sizeof POSE[0]); ++i) {{
    {api}_state st = {m}_STATE_INIT;
    for (j = 0; j < 3; ++j) st.acc[j] = X[i][j];
{load}
    (void) {api}_step(&st, POSE[i], VEL[i], REF[i], voltage, sv);
    (void) {api}_reset(&st, POSE[i], VEL[i], REF[i]);
  }}
  puts("ok");
  return 0;
}}
"""


def _rows(array: np.ndarray) -> str:
    return ", ".join("{ " + ", ".join(f"INT64_C({v})" for v in row) + " }" for row in array)


@pytest.mark.parametrize(
    "case", ["default", pytest.param("precise", marks=pytest.mark.slow), "vector"]
)
def test_no_undefined_behaviour_under_ubsan(tmp_path: Path, case: str) -> None:
    """Signed overflow is undefined in C (the model in int64 would hide it): the export's own
    sin/cos over every segment edge and the step over random inputs under UBSan."""
    import dataclasses

    robot = ROBOT
    if case == "precise":  # a 12 mm wheel at 60:1, the precise lowering (128-segment sin/cos)
        robot = dataclasses.replace(ROBOT, wheel_radius=0.012, gear_ratio=60.0)
    gains = Gains.default(robot=robot)
    parameters = "vector" if case == "vector" else "baked"
    lowering = "fast" if case == "default" else "precise"
    result = export_fixed(
        robot, gains, tmp_path / "export", kind="ismc", parameters=parameters, lowering=lowering
    )
    assert result.law.trig_bits == trig.SEGMENT_BITS - (case == "default")
    law, api, m = result.law, result.api, result.api.upper()
    (x, pose, vel, ref), _ = operating_inputs(law, gains.column("kd"), 400, 6)
    load = "\n".join(f"    st.s0[{j - 3}] = (int32_t) X[i][{j}];" for j in range(3, law.n_state))
    driver = tmp_path / "driver.c"
    driver.write_text(
        _UBSAN_DRIVER.format(
            api=api,
            m=m,
            pose=_rows(pose),
            vel=_rows(vel),
            ref=_rows(ref),
            x=_rows(x),
            load=load,
            grid=law.trig_bits + 2 + 4,
        )
    )
    exe = tmp_path / "driver"
    flags = ["-std=c99", "-O1", "-fsanitize=undefined", "-fno-sanitize-recover=all"]
    for products in ((), ("-DFX_MUL_HALVES",)):  # int64 products, and a Cortex-M0's
        subprocess.run(
            ["cc", *flags, *products, "-I", str(result.directory), str(driver), "-o", str(exe)],
            check=True,
        )
        run = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
        assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr


def test_a_declared_range_below_the_designs_record_warns() -> None:
    import dataclasses

    from omni_toolbox.codegen.fixed import operating_range

    gains = dataclasses.replace(GAINS, spec={**GAINS.spec, "error_bound": [0.8, 0.8, 0.9]})
    assert operating_range(gains).error == (0.8, 0.8, 0.9)  # the record widens the default
    with pytest.warns(UserWarning, match="declared error range 0.3, 0.3, 0.3 is below the"):
        box = operating_range(gains, error=(0.3, 0.3, 0.3))
    assert box.error == (0.3, 0.3, 0.3)  # declared: it replaces the record, with a warning
