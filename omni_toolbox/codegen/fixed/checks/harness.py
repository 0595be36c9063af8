"""The fixed-point C compiled with a batch harness and driven from NumPy (ctypes).

:func:`compile_fixed` builds ``<api>.c`` with :data:`HARNESS` under the strict
flags of :mod:`omni_toolbox.codegen.build` into a shared library;
:class:`CompiledFixed` runs independent steps and resets on integer arrays
(back to back against :mod:`.model`) and the real API on one state (the loop).
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.build import compile_shared

if TYPE_CHECKING:
    from omni_toolbox.codegen.fixed.lowering.lowered import FixedLaw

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

/* p: one parameter row per call (run-time parameters), or 0. */
void {api}_test_step(long n, const int64_t *x, const int32_t *pose, const int32_t *vel,
    const int32_t *ref, const int32_t *p, int32_t *status, int32_t *voltage, int32_t *s,
    int64_t *x_next) {{
  long i;
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    load(&st, x + {macro}_N_STATE * i);
    status[i] = {set_p}
    if (status[i] == {macro}_OK) {{
      status[i] = {api}_step(&st, pose + 3 * i, vel + 3 * i, ref + 9 * i,
          voltage + {macro}_N_WHEELS * i, s + 3 * i);
    }}
    save(&st, x_next + {macro}_N_STATE * i);
  }}
}}

void {api}_test_reset(long n, const int64_t *x, const int32_t *pose, const int32_t *vel,
    const int32_t *ref, const int32_t *p, int32_t *status, int64_t *x0) {{
  long i;
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    load(&st, x + {macro}_N_STATE * i);
    status[i] = {set_p}
    if (status[i] == {macro}_OK) {{
      status[i] = {api}_reset(&st, pose + 3 * i, vel + 3 * i, ref + 9 * i);
    }}
    save(&st, x0 + {macro}_N_STATE * i);
  }}
}}

/* Held inputs: each row from its state x for `checks` x `every` steps, the state saved
   after every `every` steps into x_out (row-major: row, checkpoint, element). */
void {api}_test_held(long n, long checks, long every, const int64_t *x, const int32_t *pose,
    const int32_t *vel, const int32_t *ref, const int32_t *p, int32_t *status,
    int64_t *x_out) {{
  long i, c, k;
  int32_t voltage[{macro}_N_WHEELS], s[3];
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    load(&st, x + {macro}_N_STATE * i);
    status[i] = {set_p}
    for (c = 0; c < checks; ++c) {{
      for (k = 0; k < every && status[i] == {macro}_OK; ++k) {{
        status[i] = {api}_step(&st, pose + 3 * i, vel + 3 * i, ref + 9 * i, voltage, s);
      }}
      save(&st, x_out + {macro}_N_STATE * (i * checks + c));
    }}
  }}
}}
{setup}"""

_SET_P = "p != 0 ? {api}_set_parameters(&st, p + {macro}_N_PARAMETERS * i) : {macro}_OK;"
_NO_P = "{macro}_OK; (void) p;"
_SETUP = """
void {api}_test_setup(long n, const int32_t *p, int32_t *status, int32_t *q) {{
  long i;
  int j;
  for (i = 0; i < n; ++i) {{
    {api}_state st = {macro}_STATE_INIT;
    status[i] = {api}_set_parameters(&st, p + {macro}_N_PARAMETERS * i);
    for (j = 0; j < {macro}_N_DERIVED; ++j) {{
      q[{macro}_N_DERIVED * i + j] = status[i] == {macro}_OK ? st.q[j] : 0;
    }}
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
    n_derived: int = 0

    def _parameters(self, p: IntArray | None, n: int) -> np.ndarray | None:
        if p is None:
            return None
        rows = np.atleast_2d(np.asarray(p, dtype=np.int32))
        return np.ascontiguousarray(np.broadcast_to(rows, (n, rows.shape[1])))

    def setup(self, p: IntArray) -> tuple[IntArray, IntArray]:
        """``set_parameters`` on fresh states: ``(status, q)``."""
        rows = np.ascontiguousarray(np.atleast_2d(p), dtype=np.int32)
        status = np.zeros(len(rows), dtype=np.int32)
        q = np.zeros((len(rows), self.n_derived), dtype=np.int32)
        getattr(self.library, f"{self.api}_test_setup")(
            ctypes.c_long(len(rows)), _pointer(rows), _pointer(status), _pointer(q)
        )
        return status.astype(np.int64), q.astype(np.int64)

    def step(
        self,
        x: IntArray,
        pose: IntArray,
        velocity: IntArray,
        ref: IntArray,
        p: IntArray | None = None,
    ) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        """Independent steps: ``(status, voltage, s, x_next)`` as int64 arrays.

        With run-time parameters each call first sets ``p`` (one row, or one per input).
        """
        n = len(pose)
        rows = self._parameters(p, n)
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
            _null_or(rows),
            _pointer(status),
            _pointer(voltage),
            _pointer(s),
            _pointer(x_next),
        )
        return (status.astype(np.int64), voltage.astype(np.int64), s.astype(np.int64), x_next)

    def held(
        self,
        x: IntArray,
        pose: IntArray,
        velocity: IntArray,
        ref: IntArray,
        p: IntArray | None,
        *,
        checks: int,
        every: int,
    ) -> tuple[IntArray, IntArray]:
        """Each row's inputs held for ``checks * every`` steps from its state ``x``:
        ``(status, states)``, ``states[i, c]`` the state after ``(c + 1) every`` steps (the
        last status of the row; a row whose step refused stops there)."""
        n = len(pose)
        rows = self._parameters(p, n)
        x64 = np.ascontiguousarray(x, dtype=np.int64)
        args = [np.ascontiguousarray(a, dtype=np.int32) for a in (pose, velocity, ref)]
        status = np.zeros(n, dtype=np.int32)
        states = np.zeros((n, checks, self.n_state), dtype=np.int64)
        getattr(self.library, f"{self.api}_test_held")(
            ctypes.c_long(n),
            ctypes.c_long(checks),
            ctypes.c_long(every),
            _pointer(x64),
            *(_pointer(a) for a in args),
            _null_or(rows),
            _pointer(status),
            _pointer(states),
        )
        return status.astype(np.int64), states

    def reset(
        self,
        x: IntArray,
        pose: IntArray,
        velocity: IntArray,
        ref: IntArray,
        p: IntArray | None = None,
    ) -> tuple[IntArray, IntArray]:
        """Independent resets from states ``x``: ``(status, x0)``."""
        n = len(pose)
        rows = self._parameters(p, n)
        x64 = np.ascontiguousarray(x, dtype=np.int64)
        args = [np.ascontiguousarray(a, dtype=np.int32) for a in (pose, velocity, ref)]
        status = np.zeros(n, dtype=np.int32)
        x0 = np.zeros((n, self.n_state), dtype=np.int64)
        getattr(self.library, f"{self.api}_test_reset")(
            ctypes.c_long(n),
            _pointer(x64),
            *(_pointer(a) for a in args),
            _null_or(rows),
            _pointer(status),
            _pointer(x0),
        )
        return status.astype(np.int64), x0


def _null_or(array: np.ndarray | None) -> ctypes.c_void_p:
    return ctypes.c_void_p(None) if array is None else _pointer(array)


def compile_fixed(
    law: FixedLaw,
    directory: Path,
    api: str,
    *,
    build: Path,
    flags: Sequence[str] = (),
) -> CompiledFixed:
    """Compile ``directory/<api>.c``, the export of ``law``, with :data:`HARNESS` into
    ``build`` (the state, wheel and ``q`` sizes are the law's).

    ``flags``: further compiler flags (``-DFX_MUL_HALVES``: the products of a Cortex-M0).
    """
    n_state, n_derived = law.n_state, law.n_derived
    n_wheels = len(law.step.outputs["voltage"])
    load = "\n".join(f"  st->s0[{j - 3}] = (int32_t) x[{j}];" for j in range(3, n_state))
    save = "\n".join(f"  x[{j}] = st->s0[{j - 3}];" for j in range(3, n_state))
    harness = build / f"{api}_fixed_harness.c"
    macro = api.upper()
    parametric = n_derived > 0
    harness.write_text(
        HARNESS.format(
            api=api,
            macro=macro,
            load_s0=load,
            save_s0=save,
            set_p=(_SET_P if parametric else _NO_P).format(api=api, macro=macro),
            setup=_SETUP.format(api=api, macro=macro) if parametric else "",
        )
    )
    library = compile_shared(
        [Path(directory) / f"{api}.c", harness],
        build / f"lib{api}_fixed.so",
        include=[Path(directory)],
        flags=flags,
    )
    return CompiledFixed(
        library=library, api=api, n_state=n_state, n_wheels=n_wheels, n_derived=n_derived
    )
