"""A control law in fixed point: :func:`fixed_law` -> :class:`FixedLaw` (step and reset).

The law is the baked CasADi function of :mod:`omni_toolbox.laws`
(:func:`~omni_toolbox.laws.law_function`, eqs. (35)-(37), (47)-(52)) and its reset
(:func:`~omni_toolbox.laws.initial_state_function`, eq. (22)), lowered by
:func:`~.program.fixed_program` over the declared :class:`~.ranges.OperatingRange`.

Integral range: the accumulator of ``int e`` saturates at ``I = 2 (|e'|max K_d + |e|max
K_p') / K_i'`` per axis, with ``(K_p', K_d', K_i') = (K_d, 1, K_p)`` for the ISMC
(``K_p int e`` of eq. (49) is then at most twice the largest ``|e' + K_d e|``, the
size of ``s0``) and the PID gains of eq. (36) for the PID. Inside the operating
range of the nominal loop the integral stays far below it (the sliding variable
``s`` is held inside ``Phi``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from omni_toolbox import laws
from omni_toolbox.codegen.fixed.model import Events, run
from omni_toolbox.codegen.fixed.nodes import Program, frac_for
from omni_toolbox.codegen.fixed.program import fixed_program
from omni_toolbox.codegen.fixed.ranges import OperatingRange
from omni_toolbox.exceptions import FixedPointError
from omni_toolbox.gains import Gains
from omni_toolbox.laws import LawKind
from omni_toolbox.params import RobotParams

__all__ = ["FixedLaw", "fixed_law", "integral_bounds"]

IntArray = npt.NDArray[np.int64]
Array = npt.NDArray[np.float64]

_N_INTEGRALS = 3


def integral_bounds(kind: str, gains: Gains, box: OperatingRange) -> tuple[float, ...]:
    """The saturation bound ``I`` of each integral accumulator (module docstring)."""
    bounds = []
    for axis, (e, v) in enumerate(zip(box.error, box.velocity, strict=True)):
        g = gains.axes[axis]
        kp, kd, ki = (g.kd, 1.0, g.kp) if kind == "ismc" else (g.kp_pid, g.kd_pid, g.ki_pid)
        bounds.append(2.0 * (2.0 * v * kd + e * kp) / ki)
    return tuple(bounds)


@dataclass(frozen=True)
class FixedLaw:
    """The fixed-point step and reset of one law, and the formats of its API.

    Attributes
    ----------
    kind : {"ismc", "pid"}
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

    @property
    def s_fracs(self) -> tuple[int, ...]:
        """Fraction bits of the ``s`` output per axis."""
        return tuple(frac for _, frac in self.step.outputs["s"])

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

    def output_fracs(self, program: Program, name: str) -> tuple[int, ...]:
        """Fraction bits of the elements of output ``name`` of ``program``."""
        return tuple(frac for _, frac in program.outputs[name])

    def to_si(self, program: Program, name: str, values: IntArray) -> Array:
        """Integer output ``name`` of ``program`` as SI values."""
        fracs = np.array(self.output_fracs(program, name), dtype=np.float64)
        return np.asarray(values, dtype=np.float64) / 2.0**fracs

    def evaluate_step(
        self,
        x: IntArray,
        pose: IntArray,
        velocity: IntArray,
        ref: IntArray,
        *,
        events: Events | None = None,
    ) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        """The bit-accurate step on integer arrays: ``(status, voltage, s, x_next)``.

        ``status`` is 0 or 1 (an input outside the box: zero outputs, ``x`` unchanged).
        """
        data = {"x": x, "pose": pose, "velocity": velocity, "ref": ref}
        valid, out = run(self.step, data, events=events)
        x_next = np.where(valid[:, None], out["x_next"], x)
        status = np.where(valid, 0, 1)
        return status, out["voltage"], out["s"], x_next

    def evaluate_reset(
        self, pose: IntArray, velocity: IntArray, ref: IntArray, x: IntArray
    ) -> tuple[IntArray, IntArray]:
        """The bit-accurate reset: ``(status, x0)`` (``x`` kept where status is 1)."""
        valid, out = run(self.reset, {"pose": pose, "velocity": velocity, "ref": ref})
        return np.where(valid, 0, 1), np.where(valid[:, None], out["x0"], x)


def _input_fracs(box: OperatingRange) -> dict[str, tuple[int | None, ...]]:
    pose = frac_for(box.pose)
    velocity = tuple(frac_for(v) for v in box.velocity)
    acceleration = tuple(frac_for(a) for a in box.acceleration)
    return {
        "pose": (pose, pose, None),
        "velocity": velocity,
        "ref": (pose, pose, None, *velocity, *acceleration),
    }


def fixed_law(kind: LawKind, robot: RobotParams, gains: Gains, box: OperatingRange) -> FixedLaw:
    """Lower law ``kind`` (baked ``robot`` and ``gains``) over ``box`` (module docstring).

    Raises
    ------
    FixedPointError
        The law contains an operation the lowering does not support.
    """
    if kind not in ("ismc", "pid"):
        raise FixedPointError(f"fixed-point export: controller must be ismc or pid, got {kind!r}")
    law = laws.law_function(kind, robot, gains, name=f"{kind}_law")
    init = laws.initial_state_function(kind, robot, gains)
    t_s = gains.sample_time
    reset = fixed_program(
        init,
        box=box,
        arrays=("pose", "velocity", "ref"),
        state_ranges={},
        accumulators={},
        sample_time=t_s,
    )
    bounds = integral_bounds(kind, gains, box)
    x0 = reset.outputs["x0"]
    stored = {}
    for element in range(_N_INTEGRALS, len(x0)):
        node = reset.node(x0[element][0])
        stored[element] = (node.lo, node.hi, node.frac)
    accumulators = dict(enumerate(bounds))

    def lower(acc_fracs: tuple[int, ...], *, check: bool = True) -> Program:
        ranges = {i: (-bounds[i], bounds[i], acc_fracs[i]) for i in range(_N_INTEGRALS)}
        return fixed_program(
            law,
            box=box,
            arrays=("x", "pose", "velocity", "ref"),
            state_ranges={**ranges, **stored},
            accumulators=accumulators,
            sample_time=t_s,
            check=check,
        )

    # The accumulator format follows from its increment: lower once to learn it.
    first = lower((40,) * _N_INTEGRALS, check=False)
    acc_fracs = tuple(
        first.node(first.node(index).args[1]).frac
        for index, _ in first.outputs["x_next"][:_N_INTEGRALS]
    )
    step = lower(acc_fracs)
    # The voltages leave in the format of the voltage limit.
    limit = robot.voltage_limit
    voltage_frac = frac_for(limit)
    outputs = dict(step.outputs)
    outputs["voltage"] = tuple((node, voltage_frac) for node, _ in outputs["voltage"])
    step = Program(name=step.name, nodes=step.nodes, outputs=outputs)
    x0_out = tuple(
        (node, acc_fracs[i] if i < _N_INTEGRALS else frac) for i, (node, frac) in enumerate(x0)
    )
    reset = Program(name=reset.name, nodes=reset.nodes, outputs={**reset.outputs, "x0": x0_out})
    state_fracs = (*acc_fracs, *(stored[i][2] for i in sorted(stored)))
    return FixedLaw(
        kind=kind,
        step=step,
        reset=reset,
        box=box,
        input_fracs=_input_fracs(box),
        state_fracs=state_fracs,
        integral_bounds=bounds,
        voltage_frac=voltage_frac,
        voltage_limit=limit,
    )
