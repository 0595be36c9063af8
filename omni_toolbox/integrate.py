"""The classical fourth-order Runge-Kutta step, written once for every integrator in the toolbox.

:func:`rk4_step` works on anything with ``+`` and scalar ``*``: CasADi SX
expressions (the compiled plant of :mod:`omni_toolbox.plant`) as well as NumPy
arrays. Over one step of length ``h`` its local error is ``O(h^5)`` and its
global error ``O(h^4)`` (Butcher, *Numerical Methods for Ordinary Differential
Equations*, 2016, sec. 23); for a linear system ``x' = A x`` one step multiplies
by the degree-4 Taylor polynomial of ``exp(A h)``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from omni_toolbox.exceptions import ParameterError

__all__ = ["rk4_step"]

State = TypeVar("State")


def rk4_step(
    derivative: Callable[[State, Any], State],
    state: State,
    t: Any,
    h: Any,
    *,
    substeps: int = 1,
) -> State:
    """Advance ``x' = derivative(x, t)`` from ``(state, t)`` over ``h`` by classical RK4.

    Parameters
    ----------
    derivative : callable
        ``derivative(x, t) -> x'``; inputs held over the step (ZOH) are closed over.
    state : SX or ndarray
        ``x(t)``.
    t : SX or float
        Start time, s.
    h : SX or float
        Step length, s.
    substeps : int
        Split ``h`` into this many equal RK4 steps (>= 1).

    Returns
    -------
    SX or ndarray
        ``x(t + h)`` to ``O(h^5 / substeps^4)``.
    """
    if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or substeps < 1:
        raise ParameterError(f"substeps must be a whole number >= 1, got {substeps!r}")
    substeps = int(substeps)
    step = h / substeps if substeps > 1 else h
    for i in range(substeps):
        start = t + i * step if i else t
        k_1 = derivative(state, start)
        k_2 = derivative(state + 0.5 * step * k_1, start + 0.5 * step)
        k_3 = derivative(state + 0.5 * step * k_2, start + 0.5 * step)
        k_4 = derivative(state + step * k_3, start + step)
        state = state + (step / 6.0) * (k_1 + 2.0 * k_2 + 2.0 * k_3 + k_4)  # type: ignore[operator]
    return state
