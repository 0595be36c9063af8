"""A control law lowered to fixed point: :class:`FixedLaw`, its formats and its bit-accurate
evaluation (the step, the reset and, with run-time parameters, ``set_parameters``).

Made by :func:`omni_toolbox.codegen.fixed.lowering.law.fixed_law`; run by :mod:`.model`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.fixed.lowering import trig
from omni_toolbox.codegen.fixed.lowering.model import Events, run
from omni_toolbox.codegen.fixed.lowering.nodes import Program
from omni_toolbox.codegen.fixed.lowering.parameters import ParameterBox, check_parameters
from omni_toolbox.codegen.fixed.lowering.ranges import OperatingRange
from omni_toolbox.exceptions import FixedPointError
from omni_toolbox.laws import LawKind

__all__ = ["FixedLaw"]

IntArray = npt.NDArray[np.int64]
Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class FixedLaw:
    """The fixed-point step and reset of one law, and the formats of its API.

    Attributes
    ----------
    kind : str
        A ``fixed_point`` controller of the registry (ismc, pid).
    step, reset : Program
        The lowered law and reset (:mod:`.program`).
    box : OperatingRange
    input_fracs : dict
        Fraction bits per input array element (``None``: a binary angle).
    state_fracs : tuple of int
        Fraction bits of the state elements (accumulators are int64).
    integral_bounds : tuple of float
        Saturation bound of each accumulator, m s or rad s.
    voltage_frac : int
        Fraction bits of the output voltages.
    voltage_limit : float
        The largest voltage limit, V.
    setup : Program or None
        ``q = setup(p)`` with run-time parameters, else None.
    parameters : ParameterBox or None
        The declared ranges of ``p`` with run-time parameters, else None.
    precise : bool
        Lowered without 15-bit constants (:func:`~.program.fixed_program`).
    """

    kind: LawKind
    step: Program
    reset: Program
    box: OperatingRange
    input_fracs: dict[str, tuple[int | None, ...]]
    state_fracs: tuple[int, ...]
    integral_bounds: tuple[float, ...]
    voltage_frac: int
    voltage_limit: float
    setup: Program | None = None
    parameters: ParameterBox | None = None
    precise: bool = False

    @property
    def s_fracs(self) -> tuple[int, ...]:
        """Fraction bits of the ``s`` output per axis."""
        return tuple(frac for _, frac in self.step.outputs["s"])

    @property
    def trig_bits(self) -> int:
        """``2^trig_bits`` segments of the sin/cos table (:mod:`.trig`)."""
        return next(
            (n.value[0] for n in self.step.nodes if n.op in ("cos", "sin")), trig.SEGMENT_BITS
        )

    @property
    def n_state(self) -> int:
        """Controller state size."""
        return len(self.state_fracs)

    # -- conversions (float <-> integer) for tests, verification and the loops -------------

    def to_int(self, array: str, values: Array) -> IntArray:
        """SI ``values`` ``(n, size)`` of input ``array`` as the program's integers."""
        values = np.atleast_2d(np.asarray(values, dtype=np.float64))
        if array == "x":
            fracs: tuple[int | None, ...] = self.state_fracs
        elif array == "p" and self.parameters is not None:
            return self.parameters.to_int(values)
        else:
            fracs = self.input_fracs[array]
        out = np.empty(values.shape, dtype=np.int64)
        for j, frac in enumerate(fracs):
            if frac is None:
                turns = values[:, j] / (2.0 * np.pi)
                counts = np.round((turns - np.round(turns)) * 2.0**32).astype(np.int64)
                out[:, j] = ((counts + 2**31) & 0xFFFFFFFF) - 2**31
            else:
                out[:, j] = np.round(values[:, j] * 2.0**frac).astype(np.int64)
        return out

    def from_int(self, array: str, values: IntArray) -> Array:
        """The SI values of integer input ``array`` (``x`` the state); binary angles in rad."""
        fracs = self.state_fracs if array == "x" else self.input_fracs[array]
        values = np.atleast_2d(np.asarray(values, dtype=np.int64))
        out = np.empty(values.shape)
        for j, frac in enumerate(fracs):
            scale = 2.0 * np.pi / 2**32 if frac is None else 2.0**-frac
            out[:, j] = values[:, j] * scale
        return out

    def output_fracs(self, program: Program, name: str) -> tuple[int, ...]:
        """Fraction bits of the elements of output ``name`` of ``program``."""
        return tuple(frac for _, frac in program.outputs[name])

    def to_si(self, program: Program, name: str, values: IntArray) -> Array:
        """Integer output ``name`` of ``program`` as SI values."""
        fracs = np.array(self.output_fracs(program, name), dtype=np.float64)
        return np.asarray(values, dtype=np.float64) / 2.0**fracs

    @property
    def n_derived(self) -> int:
        """Size of ``q`` (0 without run-time parameters)."""
        return 0 if self.setup is None else len(self.setup.outputs["q"])

    def evaluate_setup(self, p: IntArray) -> tuple[IntArray, IntArray]:
        """The bit-accurate ``set_parameters``: ``(status, q)``, status 0 or 3.

        ``q`` is 0 where the parameters are refused.
        """
        if self.setup is None or self.parameters is None:
            raise FixedPointError("this fixed-point law has no run-time parameters")
        p = np.atleast_2d(np.asarray(p, dtype=np.int64))
        accepted = check_parameters(self.kind, self.parameters, p)
        _, out = run(self.setup, {"p": p})
        return np.where(accepted, 0, 3), np.where(accepted[:, None], out["q"], 0)

    def _with_parameters(
        self, data: dict[str, IntArray], p: IntArray | None
    ) -> tuple[dict[str, IntArray], IntArray]:
        """``data`` with ``p`` and ``q`` added, and the setup's status (0 without ``p``).

        ``p`` None: the design values, those of ``<API>_STATE_INIT``.
        """
        n = len(data["pose"])
        if self.setup is None or self.parameters is None:
            return data, np.zeros(n, dtype=np.int64)
        if p is None:
            p = self.parameters.to_int(np.asarray(self.parameters.values))
        rows = np.atleast_2d(np.asarray(p, dtype=np.int64))
        p = np.broadcast_to(rows, (n, rows.shape[1]))
        status, q = self.evaluate_setup(p)
        return {**data, "p": p, "q": q}, status

    def evaluate_step(
        self,
        x: IntArray,
        pose: IntArray,
        velocity: IntArray,
        ref: IntArray,
        p: IntArray | None = None,
        *,
        events: Events | None = None,
    ) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        """The bit-accurate step on integer arrays: ``(status, voltage, s, x_next)``.

        ``status`` is 0, 1 (an input outside the box: zero outputs, ``x`` unchanged) or,
        with run-time parameters ``p`` (one row, or one per input; None: the design values),
        3 where ``set_parameters`` refuses them (zero outputs, ``x`` unchanged).
        """
        data, p_status = self._with_parameters(
            {"x": x, "pose": pose, "velocity": velocity, "ref": ref}, p
        )
        valid, out = run(self.step, data, events=events)
        valid &= p_status == 0
        x_next = np.where(valid[:, None], out["x_next"], x)
        status = np.where(p_status != 0, p_status, np.where(valid, 0, 1))
        zero = ~valid[:, None]
        return status, np.where(zero, 0, out["voltage"]), np.where(zero, 0, out["s"]), x_next

    def evaluate_reset(
        self,
        pose: IntArray,
        velocity: IntArray,
        ref: IntArray,
        x: IntArray,
        p: IntArray | None = None,
    ) -> tuple[IntArray, IntArray]:
        """The bit-accurate reset: ``(status, x0)`` (``x`` kept where status is not 0)."""
        data, p_status = self._with_parameters({"pose": pose, "velocity": velocity, "ref": ref}, p)
        valid, out = run(self.reset, data)
        valid &= p_status == 0
        status = np.where(p_status != 0, p_status, np.where(valid, 0, 1))
        return status, np.where(valid[:, None], out["x0"], x)
