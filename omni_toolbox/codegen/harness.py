"""The exported C compiled with a small test harness and driven from NumPy through ctypes.

:func:`compile_controller` builds ``<api>.c`` and the harness of
:data:`HARNESS` under the strict flags into a shared library;
:class:`CompiledController` calls it: batched independent steps and resets
(for the back-to-back test) and the real API on an array of states (for
software in the loop).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.build import compile_shared
from omni_toolbox.codegen.export import ExportResult

__all__ = ["HARNESS", "CompiledController", "compile_controller"]

Array = npt.NDArray[np.float64]

HARNESS = r"""
#include "{api}.h"

long {api}_test_state_bytes(void) {{ return (long) sizeof({api}_state); }}

/* n independent states: x (n x NX) in, voltage, s, x_next and the status out. */
void {api}_test_step(long n, const {real} *x, const {real} *pose, const {real} *vel,
    const {real} *ref, {real} *voltage, {real} *s, {real} *x_next, int *status) {{
  long i;
  int j;
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    for (j = 0; j < {macro}_N_STATE; ++j) st.x[j] = x[i * {macro}_N_STATE + j];
    status[i] = {api}_step(&st, pose + 3 * i, vel + 3 * i, ref + 9 * i,
        voltage + {macro}_N_WHEELS * i, s + 3 * i);
    for (j = 0; j < {macro}_N_STATE; ++j) x_next[i * {macro}_N_STATE + j] = st.x[j];
  }}
}}

void {api}_test_reset(long n, const {real} *pose, const {real} *vel, const {real} *ref,
    {real} *x0, int *status) {{
  long i;
  int j;
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    status[i] = {api}_reset(&st, pose + 3 * i, vel + 3 * i, ref + 9 * i);
    for (j = 0; j < {macro}_N_STATE; ++j) x0[i * {macro}_N_STATE + j] = st.x[j];
  }}
}}

/* The real API on an array of n states (software in the loop, fail-safe tests). */
void {api}_test_init(long n, {api}_state *st) {{
  long i;
  {api}_state init = {macro}_STATE_INIT;
  for (i = 0; i < n; ++i) st[i] = init;
}}

void {api}_test_get_x(long n, const {api}_state *st, {real} *x) {{
  long i;
  int j;
  for (i = 0; i < n; ++i) {{
    for (j = 0; j < {macro}_N_STATE; ++j) x[i * {macro}_N_STATE + j] = st[i].x[j];
  }}
}}

void {api}_test_api_reset(long n, {api}_state *st, const {real} *pose, const {real} *vel,
    const {real} *ref, int *status) {{
  long i;
  for (i = 0; i < n; ++i) status[i] = {api}_reset(&st[i], pose + 3 * i, vel + 3 * i, ref + 9 * i);
}}

void {api}_test_api_step(long n, {api}_state *st, const {real} *pose, const {real} *vel,
    const {real} *ref, {real} *voltage, {real} *s, int *status) {{
  long i;
  for (i = 0; i < n; ++i) {{
    status[i] = {api}_step(&st[i], pose + 3 * i, vel + 3 * i, ref + 9 * i,
        voltage + {macro}_N_WHEELS * i, s + 3 * i);
  }}
}}
{parametric}"""

_PARAMETRIC_HARNESS = r"""
void {api}_test_set_parameters(long n, {api}_state *st, const {real} *p, int *status) {{
  long i;
  for (i = 0; i < n; ++i) status[i] = {api}_set_parameters(&st[i], p + {macro}_N_PARAMETERS * i);
}}
"""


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

    def _status(self, n: int) -> npt.NDArray[np.intc]:
        return np.zeros(n, dtype=np.intc)

    def _int_pointer(self, array: npt.NDArray[np.intc]) -> ctypes._Pointer:
        return array.ctypes.data_as(ctypes.POINTER(ctypes.c_int))

    def _call(self, name: str, *args: object) -> None:
        getattr(self.library, f"{self.result.api}_test_{name}")(*args)

    def step_status(
        self, x: npt.ArrayLike, pose: npt.ArrayLike, velocity: npt.ArrayLike, ref: npt.ArrayLike
    ) -> tuple[Array, Array, Array, npt.NDArray[np.intc]]:
        """``(voltage, s, x_next, status)`` of ``<api>_step`` on ``B`` independent states."""
        spec = self.result.spec
        x, pose, velocity, ref = (self._cast(a) for a in (x, pose, velocity, ref))
        n = len(pose)
        voltage = np.empty((n, spec.n_wheels), self.dtype)
        s = np.empty((n, 3), self.dtype)
        x_next = np.empty((n, spec.n_state), self.dtype)
        status = self._status(n)
        arrays = (x, pose, velocity, ref, voltage, s, x_next)
        self._call(
            "step", ctypes.c_long(n), *(self._pointer(a) for a in arrays), self._int_pointer(status)
        )
        return voltage.astype(float), s.astype(float), x_next.astype(float), status

    def step(
        self, x: npt.ArrayLike, pose: npt.ArrayLike, velocity: npt.ArrayLike, ref: npt.ArrayLike
    ) -> tuple[Array, Array, Array]:
        """``(voltage, s, x_next)`` of ``<api>_step`` on ``B`` independent states (B, .)."""
        voltage, s, x_next, _ = self.step_status(x, pose, velocity, ref)
        return voltage, s, x_next

    def reset_status(
        self, pose: npt.ArrayLike, velocity: npt.ArrayLike, ref: npt.ArrayLike
    ) -> tuple[Array, npt.NDArray[np.intc]]:
        """``(st->x, status)`` after ``<api>_reset`` from ``STATE_INIT`` for ``B`` inputs."""
        spec = self.result.spec
        pose, velocity, ref = (self._cast(a) for a in (pose, velocity, ref))
        x0 = np.empty((len(pose), spec.n_state), self.dtype)
        status = self._status(len(pose))
        arrays = (pose, velocity, ref, x0)
        self._call(
            "reset",
            ctypes.c_long(len(pose)),
            *(self._pointer(a) for a in arrays),
            self._int_pointer(status),
        )
        return x0.astype(float), status

    def reset(self, pose: npt.ArrayLike, velocity: npt.ArrayLike, ref: npt.ArrayLike) -> Array:
        """``st->x`` after ``<api>_reset`` for ``B`` inputs, (B, n_state)."""
        return self.reset_status(pose, velocity, ref)[0]

    def states(self, n: int) -> ctypes.Array[ctypes.c_char]:
        """``n`` ``<api>_state`` structs in one buffer, each ``STATE_INIT``."""
        size = getattr(self.library, f"{self.result.api}_test_state_bytes")()
        buffer = ctypes.create_string_buffer(size * n)
        self._call("init", ctypes.c_long(n), buffer)
        return buffer

    def state_x(self, states: ctypes.Array[ctypes.c_char], n: int) -> Array:
        """``st->x`` of the first ``n`` structs of ``states``, (n, n_state)."""
        x = np.empty((n, self.result.spec.n_state), self.dtype)
        self._call("get_x", ctypes.c_long(n), states, self._pointer(x))
        return x.astype(float)

    def api_reset(
        self,
        states: ctypes.Array[ctypes.c_char],
        pose: npt.ArrayLike,
        velocity: npt.ArrayLike,
        ref: npt.ArrayLike,
    ) -> npt.NDArray[np.intc]:
        """The real ``<api>_reset`` on each struct of ``states``; the statuses."""
        pose, velocity, ref = (self._cast(a) for a in (pose, velocity, ref))
        status = self._status(len(pose))
        self._call(
            "api_reset",
            ctypes.c_long(len(pose)),
            states,
            *(self._pointer(a) for a in (pose, velocity, ref)),
            self._int_pointer(status),
        )
        return status

    def api_step_status(
        self,
        states: ctypes.Array[ctypes.c_char],
        pose: npt.ArrayLike,
        velocity: npt.ArrayLike,
        ref: npt.ArrayLike,
    ) -> tuple[Array, Array, npt.NDArray[np.intc]]:
        """The real ``<api>_step`` on each struct: ``(voltage, s, status)``."""
        spec = self.result.spec
        pose, velocity, ref = (self._cast(a) for a in (pose, velocity, ref))
        voltage = np.empty((len(pose), spec.n_wheels), self.dtype)
        s = np.full((len(pose), 3), np.nan, self.dtype)
        status = self._status(len(pose))
        self._call(
            "api_step",
            ctypes.c_long(len(pose)),
            states,
            *(self._pointer(a) for a in (pose, velocity, ref, voltage)),
            self._pointer(s),
            self._int_pointer(status),
        )
        return voltage.astype(float), s.astype(float), status

    def api_step(
        self,
        states: ctypes.Array[ctypes.c_char],
        pose: npt.ArrayLike,
        velocity: npt.ArrayLike,
        ref: npt.ArrayLike,
    ) -> tuple[Array, Array]:
        """The real ``<api>_step`` on each struct: ``(voltage, s)``."""
        voltage, s, _ = self.api_step_status(states, pose, velocity, ref)
        return voltage, s

    def set_parameters(
        self, states: ctypes.Array[ctypes.c_char], p: npt.ArrayLike
    ) -> npt.NDArray[np.intc]:
        """``<api>_set_parameters`` on each struct with the rows of ``p``; the statuses."""
        p = self._cast(np.atleast_2d(p))
        status = self._status(len(p))
        self._call(
            "set_parameters",
            ctypes.c_long(len(p)),
            states,
            self._pointer(p),
            self._int_pointer(status),
        )
        return status


def compile_controller(result: ExportResult, build_dir: str | Path) -> CompiledController:
    """Compile ``<api>.c`` and the test harness under the strict flags; load with ctypes."""
    spec = result.spec
    build = Path(build_dir)
    build.mkdir(parents=True, exist_ok=True)
    harness = build / f"{spec.api}_harness.c"
    names = {"api": spec.api, "real": spec.real, "macro": spec.macro}
    parametric = _PARAMETRIC_HARNESS.format(**names) if spec.parametric else ""
    harness.write_text(HARNESS.format(**names, parametric=parametric))
    target = build / f"lib{spec.api}_{spec.real}_test.so"
    library = compile_shared([result.source, harness], target, include=[result.directory])
    return CompiledController(result=result, library=library, path=target)
