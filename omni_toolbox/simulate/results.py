"""Simulation results: one run (:class:`Results`), a batch (:class:`BatchResults`), CSV files.

CSV format: one header line, then one row per sample and run, SI units, theta in
rad; columns :data:`CSV_COLUMNS`, then ``u_1 .. u_n`` (V), then
``x_meas, y_meas, theta_meas`` with encoder sensing only.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt

from omni_toolbox.conventions import wheel_names
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.signals import REFERENCE_LAYOUT, closed_loop_output_layout

__all__ = ["CSV_COLUMNS", "BatchResults", "Results", "write_csv"]

Array = npt.NDArray[np.float64]

_POSITION: Final = REFERENCE_LAYOUT.slice("position")  # P_des within the reference

CSV_COLUMNS: Final = (
    "controller",
    "t",
    "x",
    "y",
    "theta",
    "x_des",
    "y_des",
    "theta_des",
    "e_x",
    "e_y",
    "e_theta",
    "s_x",
    "s_y",
    "s_theta",
)
"""The first CSV columns; ``u_1, ..., u_n`` follow, then ``x_meas, y_meas, theta_meas``
with encoder sensing."""


@dataclass(frozen=True)
class Results:
    """One simulated run, sampled at the controller's instants ``t_k``.

    Attributes
    ----------
    controller : str
    t : ndarray, shape (N,)
        s.
    pose : ndarray, shape (N, 3)
        True ``[x, y, theta]`` (m, m, rad).
    measured_pose : ndarray, shape (N, 3)
        What the controller saw (equal to ``pose`` with ideal sensing).
    reference : ndarray, shape (N, 9)
        ``[P_des, P_des', P_des'']`` (``conventions.REFERENCE``).
    error : ndarray, shape (N, 3)
        True tracking error ``P_des - P_w`` (eq. (30)).
    s : ndarray, shape (N, 3)
        Sliding variable (ISMC, SMC) or ``int e`` (PID).
    u : ndarray, shape (N, 3)
        Outer-loop acceleration ``U`` of eq. (33) as commanded.
    voltage : ndarray, shape (N, n)
        Wheel voltages ``U_C`` (V) as commanded by the controller (after its saturation).
    voltage_limit : float
        The controller's voltage limit, V.
    sensing : str
        ``"ideal"`` or ``"encoder"``.
    """

    controller: str
    t: Array
    pose: Array
    measured_pose: Array
    reference: Array
    error: Array
    s: Array
    u: Array
    voltage: Array
    voltage_limit: float
    sensing: str

    @property
    def sample_time(self) -> float:
        """Spacing of ``t``, s."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else math.nan

    def columns(self) -> tuple[str, ...]:
        """CSV header: :data:`CSV_COLUMNS`, ``u_1..u_n``, and measured pose with encoders."""
        layout = closed_loop_output_layout(self.sensing, self.voltage.shape[1])
        extra = layout.elements_of("measured_pose") if "measured_pose" in layout.names else ()
        return CSV_COLUMNS + wheel_names(self.voltage.shape[1]) + extra

    def table(self) -> Array:
        """The numeric CSV columns (all but ``controller``) as one array, shape (N, columns - 1)."""
        parts = [
            self.t[:, None],
            self.pose,
            self.reference[:, _POSITION],
            self.error,
            self.s,
            self.voltage,
        ]
        layout = closed_loop_output_layout(self.sensing, self.voltage.shape[1])
        if "measured_pose" in layout.names:  # logged with encoder sensing only
            parts.append(self.measured_pose)
        return np.concatenate(parts, axis=1)

    def to_csv(self, path: str | Path | None = None, *, header: bool = True) -> str:
        """Write the run as CSV (columns :meth:`columns`, SI units, theta in rad).

        Returns the text; also writes it to ``path`` when given.
        """
        stream = io.StringIO()
        if header:
            stream.write(",".join(self.columns()) + "\n")
        rows = self.table()
        np.savetxt(stream, rows, delimiter=",", fmt="%.10g")
        body = stream.getvalue()
        lines = body.splitlines(keepends=True)
        start = 1 if header else 0
        text = "".join(lines[:start]) + "".join(
            f"{self.controller},{line}" for line in lines[start:]
        )
        if path is not None:
            Path(path).write_text(text)
        return text


def write_csv(results: Sequence[Results], path: str | Path) -> None:
    """Write several runs (e.g. PID and ISMC) to one CSV, one header, rows in order."""
    if not results:
        raise ParameterError("write_csv needs at least one result")
    headers = {r.columns() for r in results}
    if len(headers) != 1:
        raise ParameterError("write_csv: the runs have different columns (wheel count or sensing)")
    text = results[0].to_csv() + "".join(r.to_csv(header=False) for r in results[1:])
    Path(path).write_text(text)


@dataclass(frozen=True)
class BatchResults:
    """``B`` runs of one controller, each array with a leading batch axis.

    ``t`` has shape ``(N,)`` (every ``log_every``-th sample); ``pose``,
    ``measured_pose``, ``error``, ``s``, ``u`` have shape ``(B, N, 3)``,
    ``voltage`` ``(B, N, n)``; ``reference`` ``(N, 9)``; ``final_state`` is the
    plant state ``[P_w, P_w', phi]`` after the last sample, ``(B, 6 + n)``.
    ``error`` is computed on first access (a large batch need not pay for it).
    """

    controller: str
    t: Array
    pose: Array
    measured_pose: Array
    reference: Array
    s: Array
    u: Array
    voltage: Array
    final_state: Array
    voltage_limit: float
    sensing: str
    steps: int
    """Controller steps per run."""

    @cached_property
    def error(self) -> Array:
        """True tracking error ``P_des - P_w`` (eq. (30)), ``(B, N, 3)``."""
        return self.reference[None, :, _POSITION] - self.pose

    def run(self, index: int) -> Results:
        """Run ``index`` as :class:`Results`."""
        return Results(
            controller=self.controller,
            t=self.t,
            pose=self.pose[index],
            measured_pose=self.measured_pose[index],
            reference=self.reference,
            error=self.reference[:, _POSITION] - self.pose[index],
            s=self.s[index],
            u=self.u[index],
            voltage=self.voltage[index],
            voltage_limit=self.voltage_limit,
            sensing=self.sensing,
        )
