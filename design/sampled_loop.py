"""The sampled closed loop of one axis over the plant cells, and its kernels (design.sampled).

For each cell's centre plant ``(r_0, a_0)``: the ZOH discretisation of
``e'' = -a_0 e' + r_0 v`` (Van Loan), closed with the law inside the boundary layer,
``v_k = L x_k + g s_0`` on ``x = [z, e, e']`` with the controller's rectangle-rule
integral (:func:`sampled_loop`); the output rows ``C F^m`` of ``[s, e, e', v]``; and
their convolution kernels with the held input (``C F^m b``) and with a bounded
disturbance (``|C F^m| b``), kept as FFT spectra (:class:`Spectrum`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.fft import irfft, next_fast_len, rfft

from design.plant_cells import Cells
from design.transient import expm_small
from omni_toolbox.exceptions import SpecError

__all__ = ["ROUNDOFF", "Loop", "Spectrum", "sampled_loop"]

Array = npt.NDArray[np.float64]

ROUNDOFF = 1e-9
"""Relative slack on every FFT convolution (its round-off is ~1e-15 of the largest term)."""


class Spectrum:
    """A kernel ``(C, N, m)`` with its FFT kept, for many :meth:`delayed` convolutions.

    ``delayed(signal)_k = sum_{j<k} kernel[k-1-j] signal_j`` (the state at ``k`` sees the
    inputs before it), by FFT along axis 1.
    """

    def __init__(self, kernel: Array) -> None:
        self.count = kernel.shape[1]
        self.size = next_fast_len(2 * self.count)
        self.spectrum = rfft(kernel, n=self.size, axis=1)
        self.total = np.sum(np.abs(kernel), axis=1)  # (C, m)

    def delayed(self, signal: Array, outputs: slice = slice(None)) -> Array:
        """The convolution of ``signal`` (C, n), ``n <= N``, for the kernel's ``outputs``."""
        count = signal.shape[1]
        spectrum = rfft(signal, n=self.size, axis=1)[:, :, None] * self.spectrum[:, :, outputs]
        full = irfft(spectrum, n=self.size, axis=1)[:, : count - 1]
        out = np.zeros((signal.shape[0], count, full.shape[2]))
        out[:, 1:] = full
        return out

    def deviation(self, bound: Array, outputs: slice = slice(None)) -> Array:
        """:meth:`delayed` of a nonnegative bound, rounded up (:mod:`design.sampled`)."""
        raw = self.delayed(bound, outputs)
        scale = self.total[:, outputs] * np.max(bound, axis=1)[:, None]  # covers any n <= N
        return np.maximum(raw, 0.0) + ROUNDOFF * scale[:, None, :]


@dataclass(frozen=True, slots=True, eq=False)
class Loop:
    """The sampled closed loop of one axis for every cell (:mod:`design.sampled`)."""

    cells: Cells
    gain: float
    """``g = kappa / T_s``, 1/s."""
    kd: float
    rows: Array
    """``C F^m`` for m = 0 .. N - 1, shape (C, N, 4, 3)."""
    into: Array
    """``b``, shape (C, 3)."""
    signed: Spectrum
    """``C F^m b``: the response to the held input."""
    magnitude: Spectrum
    """``|C F^m| b``: the disturbance's kernel (:mod:`design.sampled`)."""


def sampled_loop(
    cells: Cells, kp: float, kd: float, sample_time: float, kappa: float, count: int
) -> Loop:
    """``F``, ``b`` and the output rows ``C F^m`` (:mod:`design.sampled`)."""
    g = kappa / sample_time
    a_hat = cells.nominal_damping
    size = cells.count
    block = np.zeros((size, 3, 3))
    block[:, 0, 1] = 1.0
    block[:, 1, 1] = -cells.damping
    block[:, 1, 2] = 1.0
    phi = expm_small(block * sample_time)
    a_d, b_d = phi[:, :2, :2], phi[:, :2, 2]
    law = np.array([-g * kp, -kp - g * kd, -kd - g + a_hat])  # v = L x + g s_0
    step = np.zeros((size, 3, 3))
    step[:, 0, 0], step[:, 0, 1] = 1.0, sample_time
    step[:, 1:, 1:] = a_d
    step[:, 1:, :] += cells.ratio[:, None, None] * b_d[:, :, None] * law[None, None, :]
    radius = np.max(np.abs(np.linalg.eigvals(step)), axis=-1)
    if np.any(radius >= 1.0):
        raise SpecError(
            f"a plant of the uncertainty box makes the sampled boundary layer unstable "
            f"(|z| = {np.max(radius):.4g}); use a smaller kappa, less uncertainty or a higher "
            "sample rate"
        )
    outputs = np.array([[kp, kd, 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], law])
    rows = np.broadcast_to(outputs, (size, 1, 4, 3)).copy()
    power = step
    while rows.shape[1] < count:
        rows = np.concatenate([rows, rows @ power[:, None]], axis=1)
        power = power @ power
    into = np.zeros((size, 3))
    into[:, 1:] = b_d
    rows = rows[:, :count]
    signed = Spectrum(np.einsum("cnoi,ci->cno", rows, into))
    magnitude = Spectrum(np.einsum("cnoi,ci->cno", np.abs(rows), into))
    return Loop(cells, g, kd, rows, into, signed, magnitude)
