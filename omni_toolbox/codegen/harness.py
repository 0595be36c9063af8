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
    harness.write_text(HARNESS.format(api=spec.api, real=spec.real, macro=spec.macro))
    target = build / f"lib{spec.api}_{spec.real}_test.so"
    library = compile_shared([result.source, harness], target, include=[result.directory])
    return CompiledController(result=result, library=library, path=target)
