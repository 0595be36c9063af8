"""Verify an export: strict compilation, C against Python, C in the loop, the example build.

:func:`verify_export` runs, on one :class:`~omni_toolbox.codegen.export.ExportResult`:

1. **Compilation** of ``<api>.c`` with a small test harness under
   ``cc -std=c99 -Wall -Wextra -Werror -pedantic -O2`` into a shared library,
   loaded with :mod:`ctypes`; the work-array sizes the wrapper was generated
   with are checked against CasADi's ``<api>_law_work``/``<api>_init_work``.
2. **Back-to-back** on ``samples`` random inputs (10,000 by default; one
   batched C call): ``<api>_reset`` against
   :meth:`omni_toolbox.control.Controller.initial_state` and ``<api>_step``
   against :meth:`~omni_toolbox.control.Controller.advance` (the Python
   controller). The inputs mix small and large errors so that both the
   boundary layer and the voltage limit are exercised. For ``float`` the inputs
   are rounded to float first and Python gets the rounded values.
   Difference measure: voltages relative to the voltage limit,
   ``max |U_C - U_C,py| / V_max`` (the actuator's full scale); ``s`` and the
   controller state relative to ``max(1, |value|)`` (absolute below one unit).
   Limits: 1e-12 (double), 1e-5 (float).
3. **Software in the loop** on the paper's scenarios
   (:data:`omni_toolbox.scenarios.SCENARIOS`): the compiled ``<api>_reset``/
   ``<api>_step`` control the NumPy plant of eq. (9)
   (:func:`omni_toolbox.model.state_derivative`, RK4 over ``T_s``, voltage held)
   and the same loop is run with the Python controller; the largest difference
   of the position error ``P_des - P_w`` over the run must be at most 1e-9 m
   (double) or 1e-5 m (float, our choice: single precision cannot do 1e-9).
4. **Build files**: ``make check`` in a copy of the export directory (builds
   the library and ``example/main.c`` with the strict flags and runs it), and
   optionally CMake configure + build.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox import model
from omni_toolbox.codegen.build import compile_shared, run_tool
from omni_toolbox.codegen.export import ExportResult
from omni_toolbox.control import make_controller
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import SCENARIOS
from omni_toolbox.trajectories import reference_matrix

__all__ = [
    "B2B_LIMITS",
    "SIL_LIMITS",
    "Check",
    "CompiledController",
    "VerificationReport",
    "compile_controller",
    "verify_export",
    "verify_precisions",
]

Array = npt.NDArray[np.float64]

B2B_LIMITS = {"double": 1e-12, "float": 1e-5}
"""Largest allowed back-to-back difference (measure in the module docstring)."""
SIL_LIMITS = {"double": 1e-9, "float": 1e-5}
"""Largest allowed difference of the SIL position error from the all-Python run, m."""

_HARNESS = r"""
#include "{api}.h"

long {api}_test_state_bytes(void) {{ return (long) sizeof({api}_state); }}

/* n independent states: x (n x NX) in, voltage, s and x_next out. */
void {api}_test_step(long n, const {real} *x, const {real} *pose, const {real} *vel,
    const {real} *ref, {real} *voltage, {real} *s, {real} *x_next) {{
  long i;
  int j;
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    for (j = 0; j < {macro}_N_STATE; ++j) st.x[j] = x[i * {macro}_N_STATE + j];
    {api}_step(&st, pose + 3 * i, vel + 3 * i, ref + 9 * i, voltage + {macro}_N_WHEELS * i,
        s + 3 * i);
    for (j = 0; j < {macro}_N_STATE; ++j) x_next[i * {macro}_N_STATE + j] = st.x[j];
  }}
}}

void {api}_test_reset(long n, const {real} *pose, const {real} *vel, const {real} *ref,
    {real} *x0) {{
  long i;
  int j;
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    {api}_reset(&st, pose + 3 * i, vel + 3 * i, ref + 9 * i);
    for (j = 0; j < {macro}_N_STATE; ++j) x0[i * {macro}_N_STATE + j] = st.x[j];
  }}
}}

/* The real API on an array of n states (software in the loop). */
void {api}_test_init(long n, {api}_state *st) {{
  long i;
  {api}_state init = {macro}_STATE_INIT;
  for (i = 0; i < n; ++i) st[i] = init;
}}

void {api}_test_api_reset(long n, {api}_state *st, const {real} *pose, const {real} *vel,
    const {real} *ref) {{
  long i;
  for (i = 0; i < n; ++i) {api}_reset(&st[i], pose + 3 * i, vel + 3 * i, ref + 9 * i);
}}

void {api}_test_api_step(long n, {api}_state *st, const {real} *pose, const {real} *vel,
    const {real} *ref, {real} *voltage, {real} *s) {{
  long i;
  for (i = 0; i < n; ++i) {{
    {api}_step(&st[i], pose + 3 * i, vel + 3 * i, ref + 9 * i, voltage + {macro}_N_WHEELS * i,
        s + 3 * i);
  }}
}}
"""


@dataclass(frozen=True)
class Check:
    """One verified quantity: ``value`` must be ``<= limit`` (``limit`` None: information)."""

    name: str
    value: float
    limit: float | None
    unit: str = ""

    @property
    def passed(self) -> bool:
        """``value <= limit`` (always True for information rows); NaN fails."""
        return self.limit is None or (math.isfinite(self.value) and self.value <= self.limit)

    def line(self) -> str:
        """One line of the report."""
        if self.limit is None:
            return f"  info  {self.name:<44} {self.value:.3g} {self.unit}".rstrip()
        status = "ok  " if self.passed else "FAIL"
        return (
            f"  {status}  {self.name:<44} {self.value:.3e} <= {self.limit:.0e} {self.unit}".rstrip()
        )


@dataclass(frozen=True)
class VerificationReport:
    """The checks of one export, in order."""

    api: str
    real: str
    directory: Path
    checks: tuple[Check, ...]

    @property
    def passed(self) -> bool:
        """Every check passed."""
        return all(c.passed for c in self.checks)

    def value(self, name: str) -> float:
        """The value of the check called ``name``."""
        return next(c.value for c in self.checks if c.name == name)

    def format(self) -> str:
        """A short human-readable report."""
        head = f"verification of {self.api} ({self.real}) in {self.directory}:"
        tail = "PASSED" if self.passed else "FAILED"
        return "\n".join([head, *(c.line() for c in self.checks), f"  => {tail}"])


@dataclass(frozen=True)
class CompiledController:
    """The exported controller compiled with the test harness and loaded with ctypes."""

    result: ExportResult
    library: ctypes.CDLL
    path: Path

    @property
    def dtype(self) -> type[np.floating]:
        """NumPy type of the C ``real``."""
        return np.float32 if self.result.spec.real == "float" else np.float64

    def _pointer(self, array: npt.NDArray[np.floating]) -> ctypes._Pointer:
        ctype = ctypes.c_float if self.result.spec.real == "float" else ctypes.c_double
        return array.ctypes.data_as(ctypes.POINTER(ctype))

    def _cast(self, array: npt.ArrayLike) -> npt.NDArray[np.floating]:
        return np.ascontiguousarray(array, dtype=self.dtype)

    def step(
        self, x: npt.ArrayLike, pose: npt.ArrayLike, velocity: npt.ArrayLike, ref: npt.ArrayLike
    ) -> tuple[Array, ...]:
        """``(voltage, s, x_next)`` of ``<api>_step`` on ``B`` independent states (B, .)."""
        spec = self.result.spec
        x, pose, velocity, ref = (self._cast(a) for a in (x, pose, velocity, ref))
        n = len(pose)
        voltage = np.empty((n, spec.n_wheels), self.dtype)
        s = np.empty((n, 3), self.dtype)
        x_next = np.empty((n, spec.n_state), self.dtype)
        getattr(self.library, f"{spec.api}_test_step")(
            ctypes.c_long(n),
            *(self._pointer(a) for a in (x, pose, velocity, ref, voltage, s, x_next)),
        )
        return voltage.astype(float), s.astype(float), x_next.astype(float)

    def reset(self, pose: npt.ArrayLike, velocity: npt.ArrayLike, ref: npt.ArrayLike) -> Array:
        """``st->x`` after ``<api>_reset`` for ``B`` inputs, (B, n_state)."""
        spec = self.result.spec
        pose, velocity, ref = (self._cast(a) for a in (pose, velocity, ref))
        x0 = np.empty((len(pose), spec.n_state), self.dtype)
        getattr(self.library, f"{spec.api}_test_reset")(
            ctypes.c_long(len(pose)), *(self._pointer(a) for a in (pose, velocity, ref, x0))
        )
        return x0.astype(float)

    def states(self, n: int) -> ctypes.Array[ctypes.c_char]:
        """``n`` initialised ``<api>_state`` structs in one buffer."""
        size = getattr(self.library, f"{self.result.api}_test_state_bytes")()
        buffer = ctypes.create_string_buffer(size * n)
        getattr(self.library, f"{self.result.api}_test_init")(ctypes.c_long(n), buffer)
        return buffer

    def api_reset(
        self,
        states: ctypes.Array[ctypes.c_char],
        pose: npt.ArrayLike,
        velocity: npt.ArrayLike,
        ref: npt.ArrayLike,
    ) -> None:
        """The real ``<api>_reset`` on each struct of ``states``."""
        pose, velocity, ref = (self._cast(a) for a in (pose, velocity, ref))
        getattr(self.library, f"{self.result.api}_test_api_reset")(
            ctypes.c_long(len(pose)), states, *(self._pointer(a) for a in (pose, velocity, ref))
        )

    def api_step(
        self,
        states: ctypes.Array[ctypes.c_char],
        pose: npt.ArrayLike,
        velocity: npt.ArrayLike,
        ref: npt.ArrayLike,
    ) -> tuple[Array, Array]:
        """The real ``<api>_step`` on each struct: ``(voltage, s)``."""
        spec = self.result.spec
        pose, velocity, ref = (self._cast(a) for a in (pose, velocity, ref))
        voltage = np.empty((len(pose), spec.n_wheels), self.dtype)
        s = np.empty((len(pose), 3), self.dtype)
        getattr(self.library, f"{spec.api}_test_api_step")(
            ctypes.c_long(len(pose)),
            states,
            *(self._pointer(a) for a in (pose, velocity, ref, voltage, s)),
        )
        return voltage.astype(float), s.astype(float)

    def work_sizes(self, function: str) -> tuple[int, int, int, int]:
        """``(sz_arg, sz_res, sz_iw, sz_w)`` reported by CasADi's ``<function>_work``."""
        sizes = [ctypes.c_int() for _ in range(4)]
        getattr(self.library, f"{function}_work")(*(ctypes.byref(v) for v in sizes))
        return tuple(v.value for v in sizes)  # type: ignore[return-value]


def compile_controller(result: ExportResult, build_dir: str | Path) -> CompiledController:
    """Compile ``<api>.c`` and the test harness under the strict flags; load with ctypes."""
    spec = result.spec
    build = Path(build_dir)
    build.mkdir(parents=True, exist_ok=True)
    harness = build / f"{spec.api}_harness.c"
    harness.write_text(_HARNESS.format(api=spec.api, real=spec.real, macro=spec.macro))
    target = build / f"lib{spec.api}_{spec.real}_test.so"
    library = compile_shared([result.source, harness], target, include=[result.directory])
    return CompiledController(result=result, library=library, path=target)


# -- back to back ----------------------------------------------------------------------------


def random_inputs(n: int, n_state: int, seed: int) -> tuple[Array, Array, Array, Array]:
    """``(x, pose, velocity, ref)`` for ``n`` samples; errors of 1e-4, 1e-2 and 0.3 in turn."""
    rng = np.random.default_rng(seed)
    scale = np.array([1e-4, 1e-2, 0.3])[np.arange(n) % 3][:, None]
    pose = np.column_stack([rng.uniform(-2, 2, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    velocity = np.column_stack([rng.uniform(-1, 1, (n, 2)), rng.uniform(-3, 3, n)])
    ref = np.concatenate(
        [
            pose + scale * rng.normal(size=(n, 3)),
            velocity + scale * rng.normal(size=(n, 3)),
            rng.normal(size=(n, 3)),
        ],
        axis=1,
    )
    x = scale * rng.normal(size=(n, n_state))
    return x, pose, velocity, ref


def _relative(c: Array, py: Array) -> float:
    return float(np.max(np.abs(c - py) / np.maximum(1.0, np.abs(py)))) if c.size else 0.0


def _back_to_back(compiled: CompiledController, samples: int, seed: int) -> list[Check]:
    spec = compiled.result.spec
    limit = B2B_LIMITS[spec.real]
    inputs = random_inputs(samples, spec.n_state, seed)
    # Python sees exactly the values C sees (rounded to float for float exports).
    x, pose, velocity, ref = (np.asarray(a, compiled.dtype).astype(float) for a in inputs)
    controller = make_controller(spec.kind, spec.robot, spec.gains)
    output, x_next = controller.advance(x, pose, velocity, ref)
    x0 = controller.initial_state(pose, velocity, ref)
    c_voltage, c_s, c_next = compiled.step(x, pose, velocity, ref)
    c_x0 = compiled.reset(pose, velocity, ref)
    v_max = spec.robot.voltage_limit
    saturated = float(np.mean(np.abs(output.voltage) >= v_max * (1 - 1e-12)))
    checks = [
        Check(
            f"b2b step voltage / V_max ({samples} inputs)",
            float(np.max(np.abs(c_voltage - output.voltage))) / v_max,
            limit,
        ),
        Check("b2b step s, rel. to max(1,|s|)", _relative(c_s, output.s), limit),
        Check("b2b step x_next, rel. to max(1,|x|)", _relative(c_next, x_next), limit),
        Check("b2b reset x0, rel. to max(1,|x|)", _relative(c_x0, x0), limit),
        Check("b2b share of saturated voltages", saturated, None),
    ]
    if spec.kind == "ismc":
        phi = np.array(spec.gains.column("phi"))
        inside = float(np.mean(np.abs(output.s) < phi))
        checks.append(Check("b2b share of s inside the boundary layer", inside, None))
    return checks


# -- software in the loop ----------------------------------------------------------------------


def _rk4(robot: RobotParams, state: Array, voltage: Array, h: float) -> Array:
    k_1 = model.state_derivative(robot, state, voltage)
    k_2 = model.state_derivative(robot, state + 0.5 * h * k_1, voltage)
    k_3 = model.state_derivative(robot, state + 0.5 * h * k_2, voltage)
    k_4 = model.state_derivative(robot, state + h * k_3, voltage)
    return state + (h / 6.0) * (k_1 + 2.0 * k_2 + 2.0 * k_3 + k_4)


Law = Callable[[int, Array, Array, Array], Array]


def closed_loop(
    robot: RobotParams, t_s: float, references: Array, initial_poses: Array, law: Law
) -> Array:
    """Position errors ``(B, N, 2)`` of ``B`` loops on the NumPy plant of eq. (9).

    ``references`` is ``(B, N, 9)``; ``law(k, pose, velocity, ref)`` returns the
    voltages ``(B, n)`` at sample ``k`` (it resets itself at ``k = 0``). The
    voltage is clipped at the robot's limit and held over ``T_s`` (RK4).
    """
    batch, steps, _ = references.shape
    state = np.concatenate([initial_poses, np.zeros((batch, 3))], axis=1)
    errors = np.empty((batch, steps, 2))
    limit = robot.voltage_limit
    for k in range(steps):
        ref = references[:, k]
        errors[:, k] = ref[:, 0:2] - state[:, 0:2]
        voltage = np.clip(law(k, state[:, 0:3], state[:, 3:6], ref), -limit, limit)
        state = _rk4(robot, state, voltage, t_s)
    return errors


def _scenario_inputs(names: Sequence[str], t_s: float) -> tuple[Array, Array]:
    durations = {SCENARIOS[n].duration for n in names}
    steps = round(max(durations) / t_s) + 1
    t = np.arange(steps) * t_s
    references = np.stack([reference_matrix(SCENARIOS[n].trajectory, t) for n in names])
    poses = np.array([SCENARIOS[n].initial_pose for n in names], dtype=float)
    return references, poses


_PYTHON_RUNS: dict[tuple[str, RobotParams, str, tuple[str, ...]], Array] = {}


def _python_errors(kind: str, robot: RobotParams, gains: Gains, names: tuple[str, ...]) -> Array:
    """The all-Python loops (Python controller, NumPy plant); cached per process."""
    key = (kind, robot, repr(gains.to_dict()), names)
    if key not in _PYTHON_RUNS:
        controller = make_controller(kind, robot, gains)  # type: ignore[arg-type]
        references, poses = _scenario_inputs(names, gains.sample_time)

        def law(k: int, pose: Array, velocity: Array, ref: Array) -> Array:
            if k == 0:
                controller.reset(pose, velocity, ref)
            t = k * gains.sample_time
            return controller.step(t, pose, velocity, ref[:, 0:3], ref[:, 3:6], ref[:, 6:9]).voltage

        _PYTHON_RUNS[key] = closed_loop(robot, gains.sample_time, references, poses, law)
    return _PYTHON_RUNS[key]


def _software_in_the_loop(compiled: CompiledController, names: Sequence[str]) -> list[Check]:
    spec = compiled.result.spec
    python = _python_errors(spec.kind, spec.robot, spec.gains, tuple(names))
    references, poses = _scenario_inputs(names, spec.gains.sample_time)
    states = compiled.states(len(names))

    def law(k: int, pose: Array, velocity: Array, ref: Array) -> Array:
        if k == 0:
            compiled.api_reset(states, pose, velocity, ref)
        return compiled.api_step(states, pose, velocity, ref)[0]

    errors = closed_loop(spec.robot, spec.gains.sample_time, references, poses, law)
    checks = []
    for i, name in enumerate(names):
        diff = float(np.max(np.abs(errors[i] - python[i])))
        checks.append(
            Check(f"SIL {name}: |e_C - e_python| (position)", diff, SIL_LIMITS[spec.real], "m")
        )
        final = float(np.hypot(*errors[i, -1]))
        checks.append(Check(f"SIL {name}: final position error", final, None, "m"))
    return checks


# -- build files -----------------------------------------------------------------------------------


def _build_checks(result: ExportResult, scratch: Path, *, make: bool, cmake: bool) -> list[Check]:
    checks = []
    if make:
        copy = scratch / "make"
        shutil.copytree(result.directory, copy, dirs_exist_ok=True)
        run_tool(["make", "-s", "clean"], cwd=copy, what="make clean")
        output = run_tool(["make", "-s", "check"], cwd=copy, what="make check")
        final = float(output.strip().splitlines()[-1].split()[3])
        checks.append(Check("make check: example final position error", final, 1e-3, "m"))
    if cmake:
        build = scratch / "cmake-build"
        run_tool(["cmake", "-S", str(result.directory), "-B", str(build)], what="cmake configure")
        run_tool(["cmake", "--build", str(build)], what="cmake build")
        checks.append(Check("cmake configure + build (0 = ok)", 0.0, 0.0))
    return checks


def verify_export(
    result: ExportResult,
    *,
    samples: int = 10_000,
    seed: int = 0,
    scenarios: Sequence[str] = ("line", "circle"),
    make: bool = True,
    cmake: bool = False,
    build_dir: str | Path | None = None,
) -> VerificationReport:
    """Compile, back-to-back test and run in the loop one export (module docstring).

    Parameters
    ----------
    result : ExportResult
        From :func:`omni_toolbox.codegen.export_controller`.
    samples : int
        Random inputs of the back-to-back test.
    seed : int
        Seed of those inputs.
    scenarios : names in :data:`omni_toolbox.scenarios.SCENARIOS`
        Software-in-the-loop runs; empty to skip.
    make, cmake : bool
        Also run ``make check`` / CMake configure + build in a scratch copy.
    build_dir : path, optional
        Where to compile; default a temporary directory, removed afterwards.

    Raises
    ------
    CompileError
        If the compiler, ``make`` or ``cmake`` fails (a failed check, not an exception,
        for every numeric comparison).
    """
    with tempfile.TemporaryDirectory(prefix="omni-verify-") as scratch:
        build = Path(build_dir) if build_dir is not None else Path(scratch)
        compiled = compile_controller(result, build)
        spec = result.spec
        checks = [Check("cc -std=c99 -Wall -Wextra -Werror -pedantic -O2 (0 = ok)", 0.0, 0.0)]
        # Every size the C reports at run time must fit the wrapper's static arrays.
        mismatch = sum(
            any(
                got > have
                for got, have in zip(compiled.work_sizes(name), spec.code.work, strict=True)
            )
            for name in (spec.code.law_name, spec.code.init_name)
        )
        checks.append(Check("*_work sizes exceeding the static arrays (count)", mismatch, 0.0))
        checks += _back_to_back(compiled, samples, seed)
        if scenarios:
            checks += _software_in_the_loop(compiled, scenarios)
        if make or cmake:
            checks += _build_checks(result, Path(scratch), make=make, cmake=cmake)
        return VerificationReport(
            api=result.api, real=spec.real, directory=result.directory, checks=tuple(checks)
        )


def verify_precisions(
    result: ExportResult, *, reals: Sequence[str] = ("double", "float"), **options: object
) -> list[VerificationReport]:
    """Verify ``result`` and the same export in the other ``reals`` (scratch directories).

    The export itself is verified in its own directory; each other precision is
    exported to a temporary directory with the same inputs and verified there.
    ``options`` go to :func:`verify_export`.
    """
    from omni_toolbox.codegen.export import export_controller

    spec = result.spec
    reports = [verify_export(result, **options)]  # type: ignore[arg-type]
    for real in reals:
        if real == spec.real:
            continue
        with tempfile.TemporaryDirectory(prefix=f"omni-export-{real}-") as scratch:
            twin = export_controller(
                spec.robot,
                spec.gains,
                scratch,
                kind=spec.kind,
                prefix=spec.prefix,
                real=real,  # type: ignore[arg-type]
                parametric=spec.parametric,
                robot_source=spec.robot_source,
                gains_source=spec.gains_source,
            )
            reports.append(verify_export(twin, **options))  # type: ignore[arg-type]
    return reports
