"""The fixed-point C compiled with a batch harness and driven from NumPy (ctypes).

:func:`compile_fixed` builds ``<api>.c`` with :data:`HARNESS` under the strict
flags of :mod:`omni_toolbox.codegen.build` into a shared library;
:class:`CompiledFixed` runs independent steps and resets on integer arrays
(back to back against :mod:`.model`) and the real API on one state (the loop).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.build import compile_shared

__all__ = ["HARNESS", "CompiledFixed", "compile_fixed"]

IntArray = npt.NDArray[np.int64]

HARNESS = r"""
#include "{api}.h"

static void load({api}_state *st, const int64_t *x) {{
  int j;
  for (j = 0; j < 3; ++j) st->acc[j] = x[j];
{load_s0}
}}

static void save(const {api}_state *st, int64_t *x) {{
  int j;
  for (j = 0; j < 3; ++j) x[j] = st->acc[j];
{save_s0}
}}

void {api}_test_step(long n, const int64_t *x, const int32_t *pose, const int32_t *vel,
    const int32_t *ref, int32_t *status, int32_t *voltage, int32_t *s, int64_t *x_next) {{
  long i;
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    load(&st, x + {macro}_N_STATE * i);
    status[i] = {api}_step(&st, pose + 3 * i, vel + 3 * i, ref + 9 * i,
        voltage + {macro}_N_WHEELS * i, s + 3 * i);
    save(&st, x_next + {macro}_N_STATE * i);
  }}
}}

void {api}_test_reset(long n, const int64_t *x, const int32_t *pose, const int32_t *vel,
    const int32_t *ref, int32_t *status, int64_t *x0) {{
  long i;
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    load(&st, x + {macro}_N_STATE * i);
    status[i] = {api}_reset(&st, pose + 3 * i, vel + 3 * i, ref + 9 * i);
    save(&st, x0 + {macro}_N_STATE * i);
  }}
}}
"""


def _pointer(array: np.ndarray) -> ctypes.c_void_p:
    return ctypes.c_void_p(array.ctypes.data)


@dataclass(frozen=True)
class CompiledFixed:
    """The compiled fixed-point controller ``api`` with ``n_state`` state elements."""

    library: ctypes.CDLL
    api: str
    n_state: int
    n_wheels: int

    def step(
        self, x: IntArray, pose: IntArray, velocity: IntArray, ref: IntArray
    ) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        """Independent steps: ``(status, voltage, s, x_next)`` as int64 arrays."""
        n = len(pose)
        x64 = np.ascontiguousarray(x, dtype=np.int64)
        args = [np.ascontiguousarray(a, dtype=np.int32) for a in (pose, velocity, ref)]
        status = np.zeros(n, dtype=np.int32)
        voltage = np.zeros((n, self.n_wheels), dtype=np.int32)
        s = np.zeros((n, 3), dtype=np.int32)
        x_next = np.zeros((n, self.n_state), dtype=np.int64)
        getattr(self.library, f"{self.api}_test_step")(
            ctypes.c_long(n),
            _pointer(x64),
            *(_pointer(a) for a in args),
            _pointer(status),
            _pointer(voltage),
            _pointer(s),
            _pointer(x_next),
        )
        return (status.astype(np.int64), voltage.astype(np.int64), s.astype(np.int64), x_next)

    def reset(
        self, x: IntArray, pose: IntArray, velocity: IntArray, ref: IntArray
    ) -> tuple[IntArray, IntArray]:
        """Independent resets from states ``x``: ``(status, x0)``."""
        n = len(pose)
        x64 = np.ascontiguousarray(x, dtype=np.int64)
        args = [np.ascontiguousarray(a, dtype=np.int32) for a in (pose, velocity, ref)]
        status = np.zeros(n, dtype=np.int32)
        x0 = np.zeros((n, self.n_state), dtype=np.int64)
        getattr(self.library, f"{self.api}_test_reset")(
            ctypes.c_long(n),
            _pointer(x64),
            *(_pointer(a) for a in args),
            _pointer(status),
            _pointer(x0),
        )
        return status.astype(np.int64), x0


def compile_fixed(
    directory: Path, api: str, *, n_state: int, n_wheels: int, build: Path
) -> CompiledFixed:
    """Compile ``directory/<api>.c`` with :data:`HARNESS` into ``build``."""
    load = "\n".join(f"  st->s0[{j - 3}] = (int32_t) x[{j}];" for j in range(3, n_state))
    save = "\n".join(f"  x[{j}] = st->s0[{j - 3}];" for j in range(3, n_state))
    harness = build / f"{api}_fixed_harness.c"
    harness.write_text(HARNESS.format(api=api, macro=api.upper(), load_s0=load, save_s0=save))
    library = compile_shared(
        [Path(directory) / f"{api}.c", harness],
        build / f"lib{api}_fixed.so",
        include=[Path(directory)],
    )
    return CompiledFixed(library=library, api=api, n_state=n_state, n_wheels=n_wheels)
