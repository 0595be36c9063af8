"""The per-axis plant of eq. (46) and its loops, as python-control systems.

Each axis of the error dynamics is the double integrator of eqs. (34), (46),
``d/dt [e; e'] = [[0, 1], [0, 0]] [e; e'] + [0; 1] (U + d)``. The controller
runs on a DSP at period ``T_s``: it samples ``e`` and ``e'`` at ``t_k``,
computes ``U_k`` during the sample and applies it, held (zero-order hold), from
``t_{k+1}``: one sample of computation delay. The sampled plant is the ZOH
discretisation augmented with one delay state ``U_{k-1}``.

The loops are broken at the plant input, with the feedback sign of eq. (36):
``U = -(K_p e + K_d e' + K_i int e)``, so the loop gain ``L`` is
``(K_d s + K_p)/s^2`` for the PD of eq. (47) and
``(K_d s^2 + K_p s + K_i)/s^3`` for a PID, and python-control's
``feedback(L, 1)`` is the closed loop. In discrete time the integral is the
rectangle rule ``z_{k+1} = z_k + T_s e_k``, as a DSP accumulates it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    import control

__all__ = [
    "continuous_loop",
    "discrete_loop",
    "double_integrator",
    "sampled_double_integrator",
]

Array = npt.NDArray[np.float64]


def double_integrator() -> control.StateSpace:
    """Eq. (46) as ``control.StateSpace``: input ``U``, states and outputs ``[e, e']``."""
    import control

    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    return control.ss(a, b, np.eye(2), np.zeros((2, 1)))


def sampled_double_integrator(sample_time: float) -> control.StateSpace:
    """Eq. (46) sampled with ZOH at ``T_s`` plus one sample of computation delay.

    States ``[e_k, e'_k, U_{k-1}]``, input ``U_k``, outputs ``[e_k, e'_k]``:
    ``x_{k+1} = A_d x_k + B_d U_{k-1}``, where ``(A_d, B_d)`` come from
    ``control.sample_system(..., method="zoh")``.
    """
    import control

    zoh = control.sample_system(double_integrator(), sample_time, method="zoh")
    a = np.zeros((3, 3))
    a[:2, :2] = zoh.A
    a[:2, 2:] = zoh.B
    b = np.array([[0.0], [0.0], [1.0]])
    c = np.hstack([np.eye(2), np.zeros((2, 1))])
    return control.ss(a, b, c, np.zeros((2, 1)), sample_time)


def continuous_loop(kp: float, kd: float, ki: float = 0.0) -> control.TransferFunction:
    """The loop gain at the plant input: ``(K_d s + K_p)/s^2``, or with ``K_i`` a PID's."""
    import control

    if ki == 0.0:
        return control.tf([kd, kp], [1.0, 0.0, 0.0])
    return control.tf([kd, kp, ki], [1.0, 0.0, 0.0, 0.0])


def discrete_loop(kp: float, kd: float, ki: float, sample_time: float) -> control.StateSpace:
    """The sampled loop gain with the delay: controller times :func:`sampled_double_integrator`.

    The controller maps ``[e_k, e'_k]`` to ``K_p e_k + K_d e'_k + K_i z_k`` with
    the accumulator ``z_{k+1} = z_k + T_s e_k`` (omitted when ``K_i = 0``).
    """
    import control

    plant = sampled_double_integrator(sample_time)
    if ki == 0.0:
        controller = control.ss([], [], [], [[kp, kd]], sample_time)
    else:
        controller = control.ss([[1.0]], [[sample_time, 0.0]], [[ki]], [[kp, kd]], sample_time)
    return controller * plant
