"""Compile a CasADi step function and a batched time loop to C, and run it from NumPy.

:func:`compile_stepper` takes a CasADi ``Function`` ``step(x, u, p) -> (x_next, y)``
(one sample of a discrete-time system: state ``x``, per-sample input ``u``,
constant parameters ``p``, logged output ``y``), generates its C code with
:class:`casadi.CodeGenerator`, appends a small driver that loops over the time
samples and, with OpenMP, over a batch, and builds a shared library with the
system compiler (``cc -O2 -shared -fopenmp``). The library is loaded with
:mod:`ctypes`; no CasADi runtime is involved while it runs.

Caching: compiled libraries are kept in memory per process (keyed by the
generated source) and on disk under ``$OMNI_TOOLBOX_CACHE`` (default
``~/.cache/omni-toolbox``) in a file named by the SHA-256 of the generated
source and the compiler command, so a stale library can never be picked up.
If that directory cannot be created the library is compiled into a
temporary directory instead. Pass parameters as inputs (``p``) rather than
baking them in, so one library serves every run of a given structure.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import CompileError, ParameterError

if TYPE_CHECKING:
    import casadi

__all__ = ["CompileError", "Stepper", "cache_directory", "compile_stepper"]

Array = npt.NDArray[np.float64]

# -fvisibility=hidden lets the compiler inline CasADi's helpers (fmin, fmax, the step
# itself) into the loop; -fno-math-errno lets it merge sin/cos into sincos. Neither
# changes IEEE arithmetic.
_COMPILER = (
    "cc",
    "-O2",
    "-fPIC",
    "-shared",
    "-fopenmp",
    "-fvisibility=hidden",
    "-fno-semantic-interposition",
    "-fno-math-errno",
)
_LOCK = threading.Lock()
_PARALLEL_STEPS = 200_000
_MEMORY_SIZE = 64  # compiled libraries kept loaded per process (least recently used dropped)
_MEMORY: OrderedDict[str, Stepper] = OrderedDict()

_DRIVER = r"""
#include <stdlib.h>
#include <string.h>
#include <omp.h>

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


def cache_directory() -> Path:
    """Where compiled libraries are cached on disk (``$OMNI_TOOLBOX_CACHE`` or ``~/.cache``)."""
    root = os.environ.get("OMNI_TOOLBOX_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "omni-toolbox"


@dataclass(frozen=True)
class Stepper:
    """A compiled ``step(x, u, p) -> (x_next, y)`` with a batched time loop."""

    name: str
    n_state: int
    n_input: int
    n_param: int
    n_output: int
    library_path: Path
    compile_seconds: float
    """Wall time spent generating C and compiling it (0 when loaded from the disk cache)."""
    _library: ctypes.CDLL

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
        if isinstance(log_every, bool) or not isinstance(log_every, int) or log_every < 1:
            raise ParameterError(f"log_every must be a whole number >= 1, got {log_every!r}")
        steps = u.shape[-2]
        n_log = -(-steps // log_every)
        x_final = np.empty((batch, self.n_state))
        outputs = np.empty((batch, n_log, self.n_output))
        if threads is None:
            # Threads pay off only for large work: waking them costs more than a
            # small batch (and much more on a busy machine).
            threads = 1 if batch * steps < _PARALLEL_STEPS else os.cpu_count() or 1
        n_threads = threads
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


def _build(source: str, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as scratch:
        c_file = Path(scratch) / "step.c"
        c_file.write_text(source)
        partial = Path(scratch) / target.name
        command = [*_COMPILER, str(c_file), "-o", str(partial), "-lm"]
        try:
            result = subprocess.run(command, capture_output=True, text=True, check=False)
        except FileNotFoundError:
            raise CompileError("no C compiler: 'cc' was not found on PATH") from None
        if result.returncode != 0:
            first = (result.stderr.strip().splitlines() or ["(no output)"])[0]
            raise CompileError(f"cc failed to compile the step function: {first}")
        os.replace(partial, target)  # atomic: concurrent processes never see half a file


def compile_stepper(step: casadi.Function, *, cache: bool = True) -> Stepper:
    """Compile ``step(x, u, p) -> (x_next, y)`` (dense column vectors) to a batched C loop.

    ``cache=False`` always compiles afresh (into a new temporary directory) and
    keeps nothing: for measuring compile time.

    Raises
    ------
    ParameterError
        If ``step`` does not have three inputs and two outputs, or ``x_next`` and ``x``
        differ in size.
    CompileError
        If the C compiler is missing or fails.
    """
    if step.n_in() != 3 or step.n_out() != 2 or step.nnz_out(0) != step.nnz_in(0):
        raise ParameterError(
            f"step must map (x, u, p) to (x_next, y) with x_next the size of x, got {step}"
        )
    start = time.perf_counter()
    source = _source(step)
    key = hashlib.sha256((" ".join(_COMPILER) + "\n" + source).encode()).hexdigest()
    if cache:
        try:
            cache_directory().mkdir(parents=True, exist_ok=True)
        except OSError:
            cache = False  # an unwritable cache directory only costs a recompile
    if not cache:
        with tempfile.TemporaryDirectory(prefix="omni-toolbox-") as scratch:
            path = Path(scratch) / f"{step.name()}.so"
            _build(source, path)
            # Once loaded, the library stays mapped after its file is removed.
            return _make(step, path, time.perf_counter() - start)
    with _LOCK:
        if key in _MEMORY:
            _MEMORY.move_to_end(key)
            return _MEMORY[key]
        path = cache_directory() / f"{step.name()}-{key[:24]}.so"
        if not path.exists():
            _build(source, path)
            seconds = time.perf_counter() - start
        else:
            seconds = 0.0
        stepper = _make(step, path, seconds)
        _MEMORY[key] = stepper
        while len(_MEMORY) > _MEMORY_SIZE:
            _MEMORY.popitem(last=False)
        return stepper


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
