"""The export's cos/sin of the heading (one argument reduction) against NumPy."""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox.codegen.build import compile_shared
from omni_toolbox.codegen.trig import FAST_RANGE, sincos_text

_DRIVER = """
#include <float.h>
#include <math.h>
{helper}
void run(long n, const {real} *theta, {real} *out, int *ok) {{
  long i;
  for (i = 0; i < n; ++i) ok[i] = t_sincos(theta[i], out + 2 * i);
}}
"""


def _library(real: str, tmp_path: Path) -> ctypes.CDLL:
    source = tmp_path / f"trig_{real}.c"
    source.write_text(_DRIVER.format(helper=sincos_text("t", real), real=real))  # type: ignore[arg-type]
    return compile_shared([source], tmp_path / f"libtrig_{real}.so")


def _evaluate(
    library: ctypes.CDLL, theta: np.ndarray, dtype: type
) -> tuple[np.ndarray, np.ndarray]:
    """``[cos, sin]`` per angle (NaN where not written) and the helper's return values."""
    theta = np.ascontiguousarray(theta, dtype=dtype)
    out = np.full((len(theta), 2), np.nan, dtype=dtype)
    ok = np.zeros(len(theta), dtype=np.intc)
    pointer = ctypes.POINTER(ctypes.c_float if dtype == np.float32 else ctypes.c_double)
    library.run(
        ctypes.c_long(len(theta)),
        theta.ctypes.data_as(pointer),
        out.ctypes.data_as(pointer),
        ok.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
    )
    return out.astype(float), ok


@pytest.mark.parametrize(
    ("real", "dtype", "tolerance"), [("double", np.float64, 2.3e-16), ("float", np.float32, 1.2e-7)]
)
def test_cos_and_sin_match_numpy_over_the_fast_range(
    real: str, dtype: type, tolerance: float, tmp_path: Path
) -> None:
    library = _library(real, tmp_path)
    rng = np.random.default_rng(0)
    limit = FAST_RANGE[real]
    theta = np.concatenate(
        [
            rng.uniform(-math.pi, math.pi, 100_000),
            rng.uniform(-limit, limit, 100_000),
            np.arange(-8, 9) * math.pi / 4,  # quadrant boundaries
            [0.0, -0.0, limit, -limit],
        ]
    ).astype(dtype)
    got, ok = _evaluate(library, theta, dtype)
    assert np.all(ok == 1)
    exact = theta.astype(float)
    # Absolute error; the reference is the exact value of the rounded angle.
    assert np.max(np.abs(got[:, 0] - np.cos(exact))) <= tolerance
    assert np.max(np.abs(got[:, 1] - np.sin(exact))) <= tolerance


@pytest.mark.parametrize(("real", "dtype"), [("double", np.float64), ("float", np.float32)])
def test_angles_beyond_the_range_or_non_finite_are_refused(
    real: str, dtype: type, tmp_path: Path
) -> None:
    library = _library(real, tmp_path)
    limit = FAST_RANGE[real]
    above = float(np.nextafter(dtype(limit), dtype(np.inf)))
    theta = np.array([above, -above, 2.0 * limit, -1e30, np.nan, np.inf, -np.inf])
    got, ok = _evaluate(library, theta, dtype)
    assert np.all(ok == 0)
    assert np.all(np.isnan(got))  # trig not written
