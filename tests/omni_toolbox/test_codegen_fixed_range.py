"""The fixed-point C at the edges of its declared operating range (issue 24, item 2).

Every input (positions, rates, accelerations) and every derived error (``ref - pose`` per
axis, the wrapped heading error) one LSB outside its declared range gives the input-error
status and 0 V, in the C compiled with the system ``cc`` and in the bit-accurate model; at
the range's edge the C gives status 0 and the model's integers bit for bit, within the
voltage target of the double law. The position error must not wrap: a pose x of 31.9 m and
a reference x of -31.8 m (true error -63.7 m, +0.3 m after an int32 wrap) are refused, and
so are positions near +-32768 m with ``--pose-range 10000``.

Oracles: the declared range in SI and the formats of the header's macros (not the lowered
program's limits), the header's ``ERR_INPUT``, the double CasADi law, and a C ``main`` that
converts SI values with the header's own ``TO_FIXED`` and ``TO_ANGLE``.

Declared ranges that make no sense (:mod:`omni_toolbox.codegen.fixed.checks.limits`: an error
range below 256 LSBs, a velocity range beyond ten times what the drives reach, a parameter
box whose measured error is gross) are refused in one line naming the range, the value and
what was expected; oracles: the formats' LSBs by hand, the no-load rim speed
``V R_w / (g K_b)`` and the wheel geometry.
"""

from __future__ import annotations

import math
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from omni_toolbox import laws
from omni_toolbox.codegen.build import compile_executable
from omni_toolbox.codegen.fixed.checks.accuracy import SEQUENCE_ROWS, SEQUENCE_STEPS, VOLTAGE_TARGET
from omni_toolbox.codegen.fixed.checks.harness import CompiledFixed, compile_fixed
from omni_toolbox.codegen.fixed.checks.inputs import operating_inputs, parameter_rows
from omni_toolbox.codegen.fixed.checks.limits import (
    GROSS_SHARE,
    RANGE_OPTIONS,
    SPEED_MARGIN,
    check_accuracy,
    check_resolution,
    check_speeds,
    fastest,
)
from omni_toolbox.codegen.fixed.export import FixedExportResult, export_fixed
from omni_toolbox.codegen.fixed.lowering.ranges import OperatingRange
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default(robot=ROBOT)
IntArray = npt.NDArray[np.int64]

ERROR = (0.5, 0.5, 0.5)
VELOCITY = (1.5, 1.5, 6.0)
ACCELERATION = (2.0, 2.0, 20.0)
INT32_MAX = 2**31 - 1

CASES = [
    pytest.param(("ismc", "baked", 10.0), id="ismc-baked"),
    pytest.param(("pid", "baked", 10000.0), id="pid-baked-pose10000"),
    pytest.param(("ismc", "baked", 10000.0), id="ismc-baked-pose10000", marks=pytest.mark.slow),
    pytest.param(("pid", "baked", 10.0), id="pid-baked", marks=pytest.mark.slow),
    pytest.param(("ismc", "vector", 10000.0), id="ismc-vector-pose10000", marks=pytest.mark.slow),
    pytest.param(("pid", "vector", 10.0), id="pid-vector", marks=pytest.mark.slow),
]


@dataclass(frozen=True)
class Export:
    """One export, its C built with the batch harness, and what its header declares."""

    result: FixedExportResult
    compiled: CompiledFixed
    pose_range: float
    macros: dict[str, int]

    @property
    def law(self):  # a FixedLaw
        return self.result.law

    def frac(self, array: str, element: int) -> int:
        return self.macros[f"{array.upper()}_FRAC_{element}"]


def _macros(header: str, api: str) -> dict[str, int]:
    prefix = api.upper() + "_"
    return {
        name[len(prefix) :]: int(value)
        for name, value in re.findall(r"^#define (\w+) (-?\d+)\b", header, flags=re.M)
        if name.startswith(prefix)
    }


@pytest.fixture(scope="module", params=CASES)
def export(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Export:
    kind, parameters, pose_range = request.param
    directory = tmp_path_factory.mktemp(f"fixed-range-{kind}-{parameters}")
    result = export_fixed(
        ROBOT,
        GAINS,
        directory / "export",
        kind=kind,
        parameters=parameters,
        pose_range=pose_range,
    )
    compiled = compile_fixed(result.law, result.directory, result.api, build=directory)
    macros = _macros(result.header.read_text(), result.api)
    return Export(result, compiled, pose_range, macros)


# -- the rows ------------------------------------------------------------------------------


@dataclass
class Rows:
    """Integer input rows, each labelled and marked inside (True) or outside the range."""

    pose: list[list[int]]
    velocity: list[list[int]]
    ref: list[list[int]]
    labels: list[str]
    inside: list[bool]

    def add(self, label: str, inside: bool, base: tuple[IntArray, IntArray, IntArray], **set_):
        pose, velocity, ref = (list(map(int, a)) for a in base)
        for key, value in set_.items():
            array, element = key.rsplit("_", 1)
            {"pose": pose, "velocity": velocity, "ref": ref}[array][int(element)] = int(value)
        for row in (pose, velocity, ref):
            assert all(-(2**31) <= v <= INT32_MAX for v in row), (label, row)
        self.pose.append(pose)
        self.velocity.append(velocity)
        self.ref.append(ref)
        self.labels.append(label)
        self.inside.append(inside)

    def arrays(self) -> tuple[IntArray, IntArray, IntArray]:
        pose, velocity, ref = (
            np.asarray(a, dtype=np.int64) for a in (self.pose, self.velocity, self.ref)
        )
        return pose, velocity, ref


def _wrap(counts: int) -> int:
    return (counts + 2**31) % 2**32 - 2**31


def _fixed(value: float, frac: int) -> int:
    """``TO_FIXED``: nearest, halves away from zero."""
    scaled = abs(value) * 2.0**frac
    return int(math.copysign(math.floor(scaled + 0.5), value))


def _base(e: Export) -> tuple[IntArray, IntArray, IntArray]:
    """A moderate tracking row: every value well inside the range."""
    centre = 0.3 * e.pose_range
    pose_si = (centre, -centre, 0.3)
    error_si = (0.05, -0.03, 0.02)
    pose = [_fixed(pose_si[0], e.frac("pose", 0)), _fixed(pose_si[1], e.frac("pose", 1))]
    pose.append(_wrap(round(pose_si[2] / (2 * math.pi) * 2**32)))
    ref = [pose[j] + _fixed(error_si[j], e.frac("ref", j)) for j in (0, 1)]
    ref.append(_wrap(pose[2] + round(error_si[2] / (2 * math.pi) * 2**32)))
    ref_rates = (0.25, -0.05, 0.4, 0.1, 0.2, 1.0)
    ref += [_fixed(v, e.frac("ref", 3 + j)) for j, v in enumerate(ref_rates)]
    velocity = [_fixed(v, e.frac("velocity", j)) for j, v in enumerate((0.2, -0.1, 0.5))]
    return (
        np.asarray(pose, dtype=np.int64),
        np.asarray(velocity, dtype=np.int64),
        np.asarray(ref, dtype=np.int64),
    )


def edge_rows(e: Export) -> Rows:
    """One LSB inside and outside every declared bound, and the issue's cases."""
    rows = Rows([], [], [], [], [])
    base = _base(e)
    # The positions: each at +-L (inside) and +-(L + 1) (outside), with the other position
    # of its axis such that the error is inside (only the position is outside).
    for j in (0, 1):
        f = e.frac("pose", j)
        assert e.frac("ref", j) == f
        big, err = _fixed(e.pose_range, f), math.floor(ERROR[j] * 2.0**f)
        for sign in (1, -1):
            for tested, other in (("pose", "ref"), ("ref", "pose")):
                edge = sign * big
                rows.add(
                    f"{tested}[{j}] = {sign:+d} L",
                    True,
                    base,
                    **{f"{tested}_{j}": edge, f"{other}_{j}": edge - sign * (err // 2)},
                )
                rows.add(
                    f"{tested}[{j}] = {sign:+d} (L + 1)",
                    False,
                    base,
                    **{f"{tested}_{j}": edge + sign, f"{other}_{j}": edge},
                )
        # The position error: centred, and at the edge of the positions.
        for sign in (1, -1):
            for centre in (0, sign * big):
                at = f"pose[{j}] = {centre}"
                inner = centre - sign * err  # ref - pose = -sign err: inside
                rows.add(
                    f"e[{j}] = {-sign:+d} E, {at}",
                    True,
                    base,
                    **{f"pose_{j}": centre, f"ref_{j}": inner},
                )
                rows.add(
                    f"e[{j}] = {-sign:+d} (E + 1), {at}",
                    False,
                    base,
                    **{f"pose_{j}": centre, f"ref_{j}": inner - sign},
                )
        # Positions whose int32 difference wraps: the 31.9 m / -31.8 m (Q26), and
        # the same at +-32768 m (Q16, --pose-range 10000); and both far out, error 0.
        for p_si, r_si in ((31.9, -31.8), (-31.8, 31.9), (32767.9, -32767.8), (32767.5, 32767.5)):
            p, r = _fixed(p_si, f), _fixed(r_si, f)
            if max(abs(p), abs(r)) <= INT32_MAX:
                rows.add(
                    f"pose[{j}] = {p_si} m, ref[{j}] = {r_si} m",
                    False,
                    base,
                    **{f"pose_{j}": p, f"ref_{j}": r},
                )
        # In range, error far out: ref - pose = -2 L is exact in int32.
        rows.add(
            f"pose[{j}] = L, ref[{j}] = -L", False, base, **{f"pose_{j}": big, f"ref_{j}": -big}
        )
    # The heading error (binary angles: any heading; the wrapped difference is checked),
    # across the wrap at +-pi as well.
    limit = math.floor(ERROR[2] / (2 * math.pi) * 2.0**32)
    for heading in (int(base[0][2]), INT32_MAX - 1000, -(2**31)):
        for sign in (1, -1):
            for beyond, inside in ((0, True), (1, False)):
                rows.add(
                    f"e[2] = {sign:+d} (H + {beyond}), theta = {heading}",
                    inside,
                    base,
                    pose_2=heading,
                    ref_2=_wrap(heading + sign * (limit + beyond)),
                )
    # The rates and accelerations.
    rates = [("velocity", j, VELOCITY[j]) for j in range(3)]
    rates += [("ref", 3 + j, VELOCITY[j]) for j in range(3)]
    rates += [("ref", 6 + j, ACCELERATION[j]) for j in range(3)]
    for array, j, bound in rates:
        big = _fixed(bound, e.frac(array, j))
        for sign in (1, -1):
            rows.add(f"{array}[{j}] = {sign:+d} L", True, base, **{f"{array}_{j}": sign * big})
            rows.add(
                f"{array}[{j}] = {sign:+d} (L + 1)",
                False,
                base,
                **{f"{array}_{j}": sign * (big + 1)},
            )
    return rows


def _double_voltage(e: Export, x: IntArray, pose, velocity, ref) -> npt.NDArray[np.float64]:
    """The double law's voltages on the SI values of the integer rows."""
    law = e.law
    x_si = law.from_int("x", x)
    pose_si, velocity_si, ref_si = (
        law.from_int(name, a) for name, a in (("pose", pose), ("velocity", velocity), ("ref", ref))
    )
    ref_si[:, 2] = pose_si[:, 2] + np.angle(np.exp(1j * (ref_si[:, 2] - pose_si[:, 2])))
    args = [a.T for a in (x_si, pose_si, velocity_si, ref_si)]
    if law.parameters is None:
        function = laws.law_function(law.kind, ROBOT, GAINS)
        out = function(*args)
    else:
        function = laws.parametric_law_function(law.kind, ROBOT.wheel_angles)
        p = np.tile(np.asarray(law.parameters.values), (len(pose), 1))
        out = function(*args, p.T)
    return np.asarray(out[0]).T


# -- the tests -----------------------------------------------------------------------------


def test_the_header_declares_the_range_and_the_formats(export: Export) -> None:
    law = export.law
    assert law.box.pose == export.pose_range
    assert law.box.error == ERROR and law.box.velocity == VELOCITY
    assert law.box.acceleration == ACCELERATION
    assert export.macros["ERR_INPUT"] == 1 and export.macros["OK"] == 0
    # Q26 for +-10 m, Q16 for +-10000 m (one bit of headroom): +-32 m and +-32768 m fit.
    assert export.frac("pose", 0) == (26 if export.pose_range == 10.0 else 16)


def test_edges_of_every_input_and_error(export: Export) -> None:
    law, compiled = export.law, export.compiled
    rows = edge_rows(export)
    pose, velocity, ref = rows.arrays()
    n = len(pose)
    inside = np.asarray(rows.inside)
    assert n >= 60 and 0 < inside.sum() < n
    x = np.zeros((n, law.n_state), dtype=np.int64)
    x[:, :3] = 12345  # a state that must survive a refused step
    c = compiled.step(x, pose, velocity, ref)
    model = law.evaluate_step(x, pose, velocity, ref)
    status = c[0]
    err_input = export.macros["ERR_INPUT"]
    for i, label in enumerate(rows.labels):
        expected = 0 if inside[i] else err_input
        assert status[i] == expected, (label, status[i], c[1][i])
    # Outside: 0 V, s = 0, the state unchanged, in the C and in the model.
    for out in (c, model):
        np.testing.assert_array_equal(out[0], np.where(inside, 0, err_input))
        assert not out[1][~inside].any() and not out[2][~inside].any()
        np.testing.assert_array_equal(out[3][~inside], x[~inside])
    # Inside: the model's integers bit for bit, near the double law.
    for a, b in zip(c, model, strict=True):
        np.testing.assert_array_equal(a, b)
    volts = c[1][inside] / 2.0**law.voltage_frac
    assert np.abs(volts).max() > 1.0  # not a row of zeros
    double = _double_voltage(export, x[inside], pose[inside], velocity[inside], ref[inside])
    worst = np.abs(volts - double).max()
    assert worst <= VOLTAGE_TARGET, worst
    # The reset refuses what it reads outside the range: the ISMC's reads all but the
    # accelerations, the PID's no input (int e = 0).
    reset = compiled.reset(x, pose, velocity, ref)
    for a, b in zip(reset, law.evaluate_reset(pose, velocity, ref, x), strict=True):
        np.testing.assert_array_equal(a, b)
    read = ~np.array([label.startswith(("ref[6]", "ref[7]", "ref[8]")) for label in rows.labels])
    if law.kind == "pid":
        assert not reset[0].any() and not reset[1].any()
    else:
        refused = ~inside & read
        np.testing.assert_array_equal(reset[0], np.where(refused, err_input, 0))
        np.testing.assert_array_equal(reset[1][refused], x[refused])


def test_random_rows_of_the_range_are_accepted_and_c_equals_the_model(export: Export) -> None:
    law = export.law
    (x, pose, velocity, ref), _ = operating_inputs(law, GAINS.column("kd"), 5000, 11)
    bound = _fixed(export.pose_range, export.frac("pose", 0))
    assert np.abs(pose[:, :2]).max() > 0.9 * bound and np.abs(ref[:, :2]).max() > 0.9 * bound
    model = law.evaluate_step(x, pose, velocity, ref)
    c = export.compiled.step(x, pose, velocity, ref)
    assert not model[0].any()
    for a, b in zip(model, c, strict=True):
        np.testing.assert_array_equal(a, b)


_MAIN = r"""
#include <stdio.h>
#include "{api}.h"

/* pose x, ref x (m), each case on x and on y; then the heading of pose and ref (turns). */
static const double cases[][4] = {{
{cases}
}};

int main(void) {{
  unsigned i;
  int axis, j;
  for (i = 0; i < sizeof cases / sizeof cases[0]; ++i) {{
    for (axis = 0; axis < 2; ++axis) {{
      {api}_state st = {m}_STATE_INIT;
      int32_t pose[3], velocity[3], ref[9], voltage[{m}_N_WHEELS], s[3];
      int status;
      pose[axis] = {m}_TO_FIXED(cases[i][0], {m}_POSE_FRAC_0);
      pose[1 - axis] = {m}_TO_FIXED(1.0, {m}_POSE_FRAC_0);
      pose[2] = {m}_TO_ANGLE(cases[i][2]);
      ref[axis] = {m}_TO_FIXED(cases[i][1], {m}_REF_FRAC_0);
      ref[1 - axis] = {m}_TO_FIXED(1.05, {m}_REF_FRAC_0);
      ref[2] = {m}_TO_ANGLE(cases[i][3]);
      velocity[0] = {m}_TO_FIXED(0.2, {m}_VELOCITY_FRAC_0);
      velocity[1] = {m}_TO_FIXED(-0.1, {m}_VELOCITY_FRAC_1);
      velocity[2] = {m}_TO_FIXED(0.5, {m}_VELOCITY_FRAC_2);
      ref[3] = {m}_TO_FIXED(0.25, {m}_REF_FRAC_3);
      ref[4] = {m}_TO_FIXED(-0.05, {m}_REF_FRAC_4);
      ref[5] = {m}_TO_FIXED(0.4, {m}_REF_FRAC_5);
      ref[6] = {m}_TO_FIXED(0.1, {m}_REF_FRAC_6);
      ref[7] = {m}_TO_FIXED(0.2, {m}_REF_FRAC_7);
      ref[8] = {m}_TO_FIXED(1.0, {m}_REF_FRAC_8);
      for (j = 0; j < {m}_N_WHEELS; ++j) voltage[j] = 12345;
      status = {api}_step(&st, pose, velocity, ref, voltage, s);
      printf("%d", status);
      for (j = 0; j < {m}_N_WHEELS; ++j) printf(" %ld", (long) voltage[j]);
      printf("\n");
    }}
  }}
  return 0;
}}
"""


def test_c_main_refuses_wrapping_positions(export: Export, tmp_path: Path) -> None:
    """A plain C program, SI values through the header's macros: the issue's positions."""
    result, m = export.result, export.result.api.upper()
    far = 31.9 if export.pose_range == 10.0 else 32767.9
    cases = [
        (far, -far + 0.1, 0.0, 0.0, False),  # true error -2 far: wraps to ~ +0.3 m in int32
        (-far + 0.1, far, 0.0, 0.0, False),
        (far, far, 0.0, 0.0, False),  # error 0, both positions outside
        (export.pose_range, export.pose_range - 0.4, 0.0, 0.0, True),
        # Headings in turns: an error of 0.02 turn (0.126 rad) across the wrap at pi, and
        # one of 0.5005 rad (past the 0.5 rad range) across it.
        (-export.pose_range, -export.pose_range + 0.4, 0.49, -0.49, True),
        (0.0, 0.0, 0.49, 0.49 + 0.5005 / (2 * math.pi), False),
    ]
    text = ",\n".join(f"  {{{p!r}, {r!r}, {a!r}, {b!r}}}" for p, r, a, b, _ in cases)
    source = tmp_path / "main.c"
    source.write_text(_MAIN.format(api=result.api, m=m, cases=text))
    program = compile_executable(
        [source, result.source], tmp_path / "main", include=[result.directory]
    )
    lines = subprocess.run(
        [str(program)], capture_output=True, text=True, check=True
    ).stdout.splitlines()
    assert len(lines) == 2 * len(cases)
    wheels = export.macros["N_WHEELS"]
    for k, line in enumerate(lines):
        status, *volts = (int(v) for v in line.split())
        assert len(volts) == wheels
        if cases[k // 2][4]:
            assert status == 0 and any(volts), (cases[k // 2], line)
        else:
            assert status == export.macros["ERR_INPUT"] and volts == [0] * wheels, (
                cases[k // 2],
                line,
            )


# -- declared ranges that make no sense ------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"error_range": (1e-300, 0.5, 0.5)},
            r"^error_range x 1e-300 m is below 256 LSBs of the position format \(Q26, pose range"
            r" 10 m\); expected >= 3\.81e-06 m$",
        ),
        (
            {"error_range": (0.5, 0.5, 1e-300)},
            r"^error_range theta 1e-300 rad is below 256 counts .*; expected >= 3\.75e-07 rad$",
        ),
        (
            {"pose_range": 1e4, "error_range": (1e-3, 0.5, 0.5)},
            r"^error_range x 0\.001 m is below 256 LSBs .*Q16.*; expected >= 0\.00391 m$",
        ),
        (
            {"velocity_range": (1e6, 1.5, 6.0)},
            r"^velocity_range x 1e\+06 m/s is above 10 times the fastest the drives move the"
            r" robot \(2\.28 m/s at no load and 24 V\); expected <= 22\.8 m/s$",
        ),
        (
            {"velocity_range": (1.5, 1.5, 1e6)},
            r"^velocity_range theta 1e\+06 rad/s is above .*\(13\.2 rad/s.*<= 132 rad/s$",
        ),
        (
            {"velocity_range": (1e-300, 1.5, 6.0)},
            r"^velocity_range x 1e-300 m/s is below 256 LSBs .*; expected >= 2\.22e-16 m/s$",
        ),
        (
            {"acceleration_range": (2.0, 1e-300, 20.0)},
            r"^acceleration_range y 1e-300 m/s\^2 is below 256 LSBs",
        ),
    ],
)
def test_nonsense_ranges_are_refused_in_one_line(
    tmp_path: Path, kwargs: dict, message: str
) -> None:
    with pytest.raises(ParameterError, match=message) as caught:
        export_fixed(ROBOT, GAINS, tmp_path / "out", kind="pid", **kwargs)
    assert "\n" not in str(caught.value)
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_fastest_is_the_no_load_rim_speed_over_the_wheel_geometry() -> None:
    """Oracle: the rim speed ``V R_w / (g K_b)``; three wheels 120 degrees apart leave a
    direction 30 degrees off every wheel's, so ``rim / cos 30``; a turn ``rim / L``."""
    k_b = float(ROBOT.back_emf_constant or ROBOT.torque_constant)
    rim = ROBOT.voltage_limit * ROBOT.wheel_radius / (ROBOT.gear_ratio * k_b)
    spacing = np.diff(np.sort(np.mod(ROBOT.wheel_angles, 2 * np.pi)))
    assert np.allclose(spacing, 2 * np.pi / 3)
    vx, vy, w = fastest(ROBOT)
    assert vx == pytest.approx(rim / math.cos(math.pi / 6), rel=1e-6) and vy == vx
    assert w == pytest.approx(rim / ROBOT.body_radius, rel=1e-12)


def test_ranges_at_the_limits_are_accepted() -> None:
    top = fastest(ROBOT)
    at = OperatingRange(
        pose=10.0,
        error=(3.82e-6, 3.82e-6, 3.76e-7),
        velocity=(
            0.999 * SPEED_MARGIN * top[0],
            0.999 * SPEED_MARGIN * top[1],
            0.999 * SPEED_MARGIN * top[2],
        ),
    )
    given = ("pose_range", "error_range", "velocity_range", "acceleration_range")
    check_resolution(at, given)
    check_speeds(at, ROBOT, given)
    # A default range is never refused here: only the ones given.
    tiny = OperatingRange(error=(1e-300, 0.5, 0.5))
    check_resolution(tiny, ("velocity_range",))


def test_gross_measured_error_is_refused_naming_the_range() -> None:
    limit = GROSS_SHARE * 24.0
    check_accuracy(limit, 24.0, {"parameter_range": 4.0}, what="state error")
    with pytest.raises(
        ParameterError,
        match=r"^parameter_range 4: state error of the export measured"
        r" 0\.2401 V, above 0\.24 V \(1% of the 24 V voltage"
        r" limit\); expected a narrower range$",
    ):
        check_accuracy(
            0.2401, 24.0, {"parameter_range": 4.0, "pose_range": 5.0}, what="state error"
        )
    with pytest.raises(
        ParameterError, match=r"^fixed-point export: max \|dV\| of the export measured"
    ):
        check_accuracy(1.0, 24.0, {}, what="max |dV|")
    assert set(RANGE_OPTIONS) == {
        "pose_range",
        "error_range",
        "velocity_range",
        "acceleration_range",
        "parameter_range",
        "hold_seconds",
    }


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["ismc", "pid"])
def test_parameter_range_16_is_refused_for_its_measured_error(tmp_path: Path, kind: str) -> None:
    """The issue's ``--parameter-range 16``: a state error of hundreds of volts, exit 0."""
    with pytest.raises(
        ParameterError,
        match=r"^parameter_range 16: (the state error|max \|dV\|.*) of the export"
        r" measured [\d.e+]+ V, above 0\.24 V",
    ):
        export_fixed(
            ROBOT, GAINS, tmp_path / "out", kind=kind, parameters="vector", parameter_range=16.0
        )


# -- the stated accuracy over sequences ---------------------------------------------------------


@pytest.mark.slow
def test_stated_sequence_error_is_what_the_c_shows_over_30_samples(tmp_path: Path) -> None:
    """The fast PID with run-time parameters: 0.25 mV per sample, but its state errors
    accumulate to about 10 mV over 30 samples. The header states the sequence figure (and
    ABOVE the target); the C, run over the same sequences against the parametric double
    law, shows the same figure; the automatic lowering takes the precise one instead."""
    fast = export_fixed(
        ROBOT, GAINS, tmp_path / "fast", kind="pid", parameters="vector", lowering="fast"
    )
    law, accuracy = fast.law, fast.accuracy
    assert accuracy.sequence_voltage > max(5 * accuracy.voltage, VOLTAGE_TARGET)
    # Of the per-sample figures the sequence is the worst (the drift over the 10 s hold,
    # larger still for the fast lowering, is the header's other figure).
    assert max(accuracy.figures(held=False).values()) == accuracy.sequence_voltage
    assert not accuracy.meets_target
    header = fast.header.read_text()
    stated = f"over {SEQUENCE_ROWS} sequences of {SEQUENCE_STEPS} samples:"
    assert f"{stated} {accuracy.sequence_voltage * 1e3:.2f} mV" in " ".join(
        line.lstrip(" *") for line in header.splitlines()
    )
    assert "ABOVE" in header
    compiled = compile_fixed(law, fast.directory, fast.api, build=tmp_path)
    kd = GAINS.column("kd")
    p_int, p_si = parameter_rows(law, SEQUENCE_ROWS, 5)
    ints, real = operating_inputs(law, kd, SEQUENCE_ROWS, 4)
    x_c, x_d = ints[0], real[0]
    double = laws.parametric_law_function("pid", ROBOT.wheel_angles)
    bounds = np.asarray(law.integral_bounds)
    worst = 0.0
    for k in range(SEQUENCE_STEPS):
        ints, real = operating_inputs(law, kd, SEQUENCE_ROWS, 100 + k)
        status, voltage, _, x_c = compiled.step(x_c, *ints[1:], p_int)
        assert not status.any()
        out = double(*(a.T for a in (x_d, *real[1:], p_si)))
        worst = max(worst, np.abs(voltage / 2.0**law.voltage_frac - np.asarray(out[0]).T).max())
        x_d = np.array(out[2]).T
        x_d[:, :3] = np.clip(x_d[:, :3], -bounds, bounds)
    assert worst == pytest.approx(accuracy.sequence_voltage, rel=1e-9, abs=1e-12)
    auto = export_fixed(ROBOT, GAINS, tmp_path / "auto", kind="pid", parameters="vector")
    assert auto.law.precise and auto.accuracy.meets_target
    assert auto.accuracy.sequence_voltage < 0.1 * accuracy.sequence_voltage
