"""Compile a CasADi step function and a batched time loop to C, and run it from NumPy.

:func:`compile_stepper` takes a CasADi ``Function`` ``step(x, u, p) -> (x_next, y)``
(one sample of a discrete-time system: state ``x``, per-sample input ``u``,
constant parameters ``p``, logged output ``y``), generates its C code with
:class:`casadi.CodeGenerator`, appends a small driver that loops over the time
samples and, with OpenMP, over a batch, and builds a shared library with the
C compiler (``$CC``, default ``cc``; :mod:`omni_toolbox.compile_cache`). The
library is loaded with :mod:`ctypes`; no CasADi runtime is involved while it runs.

Caching: compiled libraries are kept in memory per process (the 64 most
recently used, keyed by the generated source) and on disk in
:func:`~omni_toolbox.compile_cache.cache_directory` (``$OMNI_TOOLBOX_CACHE``),
each checked against its recorded size and SHA-256 before it is loaded and
rebuilt once if it fails the check or fails to load. An unwritable cache falls
back to a temporary one. Pass parameters as inputs (``p``) rather than baking
them in, so one library serves every run of a given structure.

Without any C compiler the step runs on CasADi's own evaluator instead (the same
numbers, much slower), with a one-line note on stderr.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import tempfile
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from omni_toolbox.compile_cache import (
    FLAGS,
    OPENMP,
    CompilerMissingError,
    Entry,
    build_library,
    cache_directory,
    compiler_command,
    fallback_directory,
    note,
    verified,
)
from omni_toolbox.exceptions import CompileError, ParameterError

if TYPE_CHECKING:
    import casadi

__all__ = ["CompileError", "Stepper", "cache_directory", "compile_stepper"]

Array = npt.NDArray[np.float64]

_LOCK = threading.Lock()
_PARALLEL_STEPS = 200_000
_MEMORY_SIZE = 64  # compiled libraries kept loaded per process (least recently used dropped)
_MEMORY: OrderedDict[str, Stepper] = OrderedDict()

_DRIVER = r"""
#include <stdlib.h>
#include <string.h>

/* Run n_batch independent copies of `step` for n_steps samples each.
   x0: n_batch x NX, u: n_steps x NU per run (u_stride doubles between runs, 0 = shared),
   p: n_batch x NP, x_final: n_batch x NX,
   y: n_batch x n_log x NY with sample k logged when k % log_every == 0. */
__attribute__((visibility("default")))
int omni_run(int n_batch, int n_steps, int log_every,
             const double* x0, const double* u, long u_stride, const double* p,
             double* x_final, double* y, int n_threads) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  STEP_WORK(&sz_arg, &sz_res, &sz_iw, &sz_w);
  long n_log = (n_steps + log_every - 1) / log_every;
  int failed = 0;
  #pragma omp parallel for num_threads(n_threads) schedule(static) reduction(|:failed)
  for (int b = 0; b < n_batch; ++b) {
    double x[NX > 0 ? NX : 1], xn[NX > 0 ? NX : 1], yk[NY > 0 ? NY : 1];
    casadi_int* iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
    double* w = (double*) malloc(sizeof(double) * (sz_w > 0 ? sz_w : 1));
    const double** arg = (const double**) malloc(sizeof(double*) * (sz_arg > 3 ? sz_arg : 3));
    double** res = (double**) malloc(sizeof(double*) * (sz_res > 2 ? sz_res : 2));
    memcpy(x, x0 + (long) b * NX, sizeof(double) * NX);
    const double* ub = u + (long) b * u_stride;
    double* yb = y + (long) b * n_log * NY;
    arg[2] = p + (long) b * NP;
    for (int k = 0; k < n_steps; ++k) {
      arg[0] = x;
      arg[1] = ub + (long) k * NU;
      res[0] = xn;
      res[1] = (k % log_every == 0) ? yb + (long) (k / log_every) * NY : yk;
      if (STEP(arg, res, iw, w, 0)) { failed = 1; break; }
      memcpy(x, xn, sizeof(double) * NX);
    }
    memcpy(x_final + (long) b * NX, x, sizeof(double) * NX);
    free(iw);
    free(w);
    free(arg);
    free(res);
  }
  return failed;
}
"""


@dataclass(frozen=True)
class Stepper:
    """A compiled ``step(x, u, p) -> (x_next, y)`` with a batched time loop.

    ``backend`` is ``"c"`` (a compiled library at ``library_path``) or
    ``"casadi"`` (CasADi's own evaluator, when no C compiler is available).
    """

    name: str
    n_state: int
    n_input: int
    n_param: int
    n_output: int
    library_path: Path | None
    compile_seconds: float
    """Wall time spent generating C and compiling it (0 when loaded from the disk cache)."""
    backend: str = "c"
    _library: ctypes.CDLL | None = field(default=None, repr=False)
    _function: Any = field(default=None, repr=False)

    def run(
        self,
        x0: npt.ArrayLike,
        inputs: npt.ArrayLike,
        params: npt.ArrayLike,
        *,
        log_every: int = 1,
        threads: int | None = None,
    ) -> tuple[Array, Array]:
        """Advance a batch of ``B`` systems over the ``N`` samples of ``inputs``.

        Parameters
        ----------
        x0 : array_like, shape (B, n_state)
        inputs : array_like, shape (N, n_input) shared by the batch, or (B, N, n_input)
        params : array_like, shape (B, n_param)
        log_every : int
            Keep the output of every ``log_every``-th sample (1 keeps all).
        threads : int, optional
            OpenMP threads; default ``os.cpu_count()`` for at least 200,000 steps in
            all (batch x samples), else 1.

        Returns
        -------
        x_final : ndarray, shape (B, n_state)
            The state after the last sample.
        outputs : ndarray, shape (B, ceil(N / log_every), n_output)
        """
        x0 = np.ascontiguousarray(x0, dtype=float)
        u = np.ascontiguousarray(inputs, dtype=float)
        p = np.ascontiguousarray(params, dtype=float)
        batch = x0.shape[0]
        if x0.shape != (batch, self.n_state):
            raise ParameterError(f"x0 must have shape (B, {self.n_state}), got {x0.shape}")
        if p.shape != (batch, self.n_param):
            raise ParameterError(f"params must have shape ({batch}, {self.n_param}), got {p.shape}")
        if u.ndim == 2 and u.shape[1] == self.n_input:
            stride = 0
        elif u.ndim == 3 and u.shape[0] == batch and u.shape[2] == self.n_input:
            stride = u.shape[1] * self.n_input
        else:
            raise ParameterError(
                f"inputs must have shape (N, {self.n_input}) or ({batch}, N, {self.n_input}), "
                f"got {u.shape}"
            )
        if isinstance(log_every, bool) or not isinstance(log_every, int | np.integer):
            raise ParameterError(f"log_every must be a whole number >= 1, got {log_every!r}")
        if log_every < 1:
            raise ParameterError(f"log_every must be a whole number >= 1, got {log_every!r}")
        log_every = int(log_every)
        steps = u.shape[-2]
        n_log = -(-steps // log_every)
        x_final = np.empty((batch, self.n_state))
        outputs = np.empty((batch, n_log, self.n_output))
        if threads is None:
            # Threads pay off only for large work: waking them costs more than a
            # small batch (and much more on a busy machine).
            threads = 1 if batch * steps < _PARALLEL_STEPS else os.cpu_count() or 1
        n_threads = threads
        if self._library is None:
            self._evaluate(x0, u, p, log_every, x_final, outputs)
            return x_final, outputs
        pointer = ctypes.POINTER(ctypes.c_double)
        status = self._library.omni_run(
            batch,
            steps,
            log_every,
            x0.ctypes.data_as(pointer),
            u.ctypes.data_as(pointer),
            ctypes.c_long(stride),
            p.ctypes.data_as(pointer),
            x_final.ctypes.data_as(pointer),
            outputs.ctypes.data_as(pointer),
            min(n_threads, max(batch, 1)),
        )
        if status:
            raise CompileError(f"{self.name}: the compiled step function reported an error")
        return x_final, outputs

    def _evaluate(
        self, x0: Array, u: Array, p: Array, log_every: int, x_final: Array, outputs: Array
    ) -> None:
        """The time loop on CasADi's evaluator: one ``mapaccum`` over the samples per run."""
        steps = u.shape[-2]
        horizon = self._function.mapaccum("horizon", steps)
        for b in range(x0.shape[0]):
            inputs = u if u.ndim == 2 else u[b]
            params = np.repeat(p[b][:, None], steps, axis=1)
            states, logged = horizon(x0[b], inputs.T, params)
            states = np.asarray(states, dtype=float).reshape(self.n_state, steps)
            x_final[b] = states[:, -1] if self.n_state else x_final[b]
            logged = np.asarray(logged, dtype=float).reshape(self.n_output, steps)
            outputs[b] = logged[:, ::log_every].T


def _source(step: casadi.Function) -> str:
    import casadi as ca

    generator = ca.CodeGenerator(f"{step.name()}.c", {"with_header": False})
    generator.add(step)
    sizes = {
        "NX": step.nnz_in(0),
        "NU": step.nnz_in(1),
        "NP": step.nnz_in(2),
        "NY": step.nnz_out(1),
    }
    defines = "".join(f"#define {k} {v}\n" for k, v in sizes.items())
    defines += f"#define STEP {step.name()}\n#define STEP_WORK {step.name()}_work\n"
    return generator.dump() + "\n" + defines + _DRIVER


def _load(path: Path) -> ctypes.CDLL:
    library = ctypes.CDLL(str(path))
    pointer = ctypes.POINTER(ctypes.c_double)
    library.omni_run.restype = ctypes.c_int
    library.omni_run.argtypes = [
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_int,
        pointer,
        pointer,
        ctypes.c_long,
        pointer,
        pointer,
        pointer,
        ctypes.c_int,
    ]
    return library


def _make(step: casadi.Function, path: Path, seconds: float) -> Stepper:
    return Stepper(
        name=step.name(),
        n_state=step.nnz_in(0),
        n_input=step.nnz_in(1),
        n_param=step.nnz_in(2),
        n_output=step.nnz_out(1),
        library_path=path,
        compile_seconds=seconds,
        _library=_load(path),
    )


def _evaluator(step: casadi.Function, reason: str) -> Stepper:
    note(
        f"no C compiler ({reason}); simulating with CasADi's own evaluator, "
        "which is much slower (set $CC to a C compiler)"
    )
    return Stepper(
        name=step.name(),
        n_state=step.nnz_in(0),
        n_input=step.nnz_in(1),
        n_param=step.nnz_in(2),
        n_output=step.nnz_out(1),
        library_path=None,
        compile_seconds=0.0,
        backend="casadi",
        _function=step,
    )


def _load_checked(step: casadi.Function, path: Path, seconds: float) -> Stepper | str:
    """The stepper, or the loader's first error line if the library does not load."""
    try:
        return _make(step, path, seconds)
    except OSError as error:
        return (str(error).splitlines() or [repr(error)])[0]


def _from_cache(step: casadi.Function, source: str, entry: Entry, start: float) -> Stepper:
    """Load ``entry`` if it passes its check, else build it; rebuild once if loading fails."""
    state = verified(entry)
    if state is False:
        note(
            f"the cached library {entry.path} failed its size/SHA-256 check; rebuilding it "
            f"(compile cache {entry.path.parent})"
        )
    if state is True:
        loaded = _load_checked(step, entry.path, 0.0)
        if isinstance(loaded, Stepper):
            return loaded
        note(
            f"the cached library {entry.path} failed to load ({loaded}); rebuilding it "
            f"(compile cache {entry.path.parent})"
        )
    build_library(source, entry)
    loaded = _load_checked(step, entry.path, time.perf_counter() - start)
    if isinstance(loaded, str):
        raise CompileError(f"the library just built at {entry.path} failed to load: {loaded}")
    return loaded


def compile_stepper(step: casadi.Function, *, cache: bool = True) -> Stepper:
    """Compile ``step(x, u, p) -> (x_next, y)`` (dense column vectors) to a batched C loop.

    ``cache=False`` always compiles afresh (into a new temporary directory) and
    keeps nothing: for measuring compile time. Without a C compiler the result
    runs on CasADi's evaluator (``backend == "casadi"``).

    Raises
    ------
    ParameterError
        If ``step`` does not have three inputs and two outputs, or ``x_next`` and ``x``
        differ in size.
    CompileError
        If the C compiler fails, or a library it built does not load.
    """
    if step.n_in() != 3 or step.n_out() != 2 or step.nnz_out(0) != step.nnz_in(0):
        raise ParameterError(
            f"step must map (x, u, p) to (x_next, y) with x_next the size of x, got {step}"
        )
    start = time.perf_counter()
    source = _source(step)
    command = (*compiler_command(), *FLAGS, OPENMP)
    key = hashlib.sha256((" ".join(command) + "\n" + source).encode()).hexdigest()
    try:
        if not cache:
            with tempfile.TemporaryDirectory(prefix="omni-toolbox-") as scratch:
                entry = Entry(Path(scratch) / f"{step.name()}.so")
                build_library(source, entry)
                # Once loaded, the library stays mapped after its file is removed.
                return _make(step, entry.path, time.perf_counter() - start)
        with _LOCK:
            if key in _MEMORY:
                _MEMORY.move_to_end(key)
                return _MEMORY[key]
            name = f"{step.name()}-{key[:24]}.so"
            try:
                stepper = _from_cache(step, source, Entry(cache_directory() / name), start)
            except OSError as error:
                note(
                    f"the compile cache {cache_directory()} cannot be written "
                    f"({error.strerror or error}); using a temporary cache until exit"
                )
                stepper = _from_cache(step, source, Entry(fallback_directory() / name), start)
            _MEMORY[key] = stepper
            while len(_MEMORY) > _MEMORY_SIZE:
                _MEMORY.popitem(last=False)
            return stepper
    except CompilerMissingError as error:
        return _evaluator(step, str(error).removeprefix("no C compiler: "))
