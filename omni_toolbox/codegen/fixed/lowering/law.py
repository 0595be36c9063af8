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

Run-time parameters (``parameters`` a :class:`~.parameters.ParameterBox`): the law is
the parametric one, split into ``setup(p) -> q`` and a step that reads ``p`` and ``q``
(:func:`~.parameters.parametric_functions`); the setup is lowered over the parameter
box, the reset and the step over the operating range and the box; ``I`` takes the
gains at the ends of their ranges that make it largest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from omni_toolbox import controllers, laws
from omni_toolbox.codegen.fixed.lowering import trig
from omni_toolbox.codegen.fixed.lowering.lowered import FixedLaw
from omni_toolbox.codegen.fixed.lowering.nodes import Program, frac_for
from omni_toolbox.codegen.fixed.lowering.parameters import (
    ParameterBox,
    parametric_functions,
)
from omni_toolbox.codegen.fixed.lowering.program import fixed_program
from omni_toolbox.codegen.fixed.lowering.ranges import OperatingRange
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import FixedPointError
from omni_toolbox.gains import Gains
from omni_toolbox.laws import LawKind
from omni_toolbox.params import RobotParams

if TYPE_CHECKING:
    import casadi

__all__ = ["FixedLaw", "fixed_law", "integral_bounds"]

IntArray = npt.NDArray[np.int64]
Array = npt.NDArray[np.float64]

_N_INTEGRALS = 3


def integral_bounds(
    kind: str, gains: Gains, box: OperatingRange, parameters: ParameterBox | None = None
) -> tuple[float, ...]:
    """The saturation bound ``I`` of each integral accumulator (module docstring)."""
    bounds = []
    for axis, (e, v) in enumerate(zip(box.error, box.velocity, strict=True)):
        g = gains.axes[axis]

        def gain(name: str, end: int, axis: int = axis, g: object = g) -> float:
            if parameters is None:
                return float(getattr(g, name))
            return parameters.range_of(f"{name}_{AXES[axis]}")[end]

        if kind == controllers.ISMC.name:  # int e enters s with K_p (eq. (49))
            kp, kd, ki = gain("kd", 1), 1.0, gain("kp", 0)
        else:
            kp, kd, ki = gain("kp_pid", 1), gain("kd_pid", 1), gain("ki_pid", 0)
        bounds.append(2.0 * (2.0 * v * kd + e * kp) / ki)
    return tuple(bounds)


def _input_fracs(
    box: OperatingRange, parameters: ParameterBox | None, q_fracs: tuple[int, ...]
) -> dict[str, tuple[int | None, ...]]:
    pose = frac_for(box.pose)
    velocity = tuple(frac_for(v) for v in box.velocity)
    acceleration = tuple(frac_for(a) for a in box.acceleration)
    fracs: dict[str, tuple[int | None, ...]] = {
        "pose": (pose, pose, None),
        "velocity": velocity,
        "ref": (pose, pose, None, *velocity, *acceleration),
    }
    if parameters is not None:
        fracs["p"] = parameters.fracs
        fracs["q"] = q_fracs
    return fracs


@dataclass(frozen=True)
class _Sources:
    """What one law is lowered from: the CasADi functions, their inputs and ranges."""

    law: casadi.Function
    init: casadi.Function
    setup: casadi.Function | None
    ranges: dict[str, dict[int, tuple[float, float]]]
    constants: dict[tuple[str, int], float]


def _sources(
    kind: LawKind, robot: RobotParams, gains: Gains, parameters: ParameterBox | None
) -> _Sources:
    if parameters is None:
        law = laws.law_function(kind, robot, gains, name=f"{kind}_law")
        init = laws.initial_state_function(kind, robot, gains)
        return _Sources(law=law, init=init, setup=None, ranges={}, constants={})
    functions = parametric_functions(kind, robot.wheel_angles)
    constants = {("p", i): v for i, v in parameters.baked.items()}
    return _Sources(
        law=functions.law,
        init=functions.init,
        setup=functions.setup,
        ranges={"p": parameters.analysed},
        constants=constants,
    )


def _lower_setup(sources: _Sources, box: OperatingRange, t_s: float) -> Program | None:
    """``q = setup(p)`` over the parameter box, each ``q`` written in its range's format;
    the step then reads the run-time ones and bakes in the constant ones."""
    if sources.setup is None:
        return None
    setup = fixed_program(
        sources.setup,
        box=box,
        arrays=("p",),
        state_ranges={},
        accumulators={},
        sample_time=t_s,
        ranges=sources.ranges,
        constants=sources.constants,
    )
    q = []
    for j, (index, _) in enumerate(setup.outputs["q"]):
        node = setup.node(index)
        frac = frac_for(node.magnitude)
        q.append((index, frac))
        if node.lo == node.hi:
            sources.constants[("q", j)] = node.lo
        else:
            sources.ranges.setdefault("q", {})[j] = (node.lo, node.hi)
    return Program(name=setup.name, nodes=setup.nodes, outputs={"q": tuple(q)})


def fixed_law(
    kind: LawKind,
    robot: RobotParams,
    gains: Gains,
    box: OperatingRange,
    *,
    parameters: ParameterBox | None = None,
    precise: bool = False,
) -> FixedLaw:
    """Lower law ``kind`` over ``box`` (module docstring).

    Baked ``robot`` and ``gains`` without ``parameters``; with them, the parametric law
    over the parameter box (``robot`` gives the wheel layout, ``gains`` ``T_s``).
    ``precise``: no product by a constant cut to 15 bits (slower on a Cortex-M0), and the
    sin/cos table of 128 segments (64 in the fast lowering).

    Raises
    ------
    FixedPointError
        The law contains an operation or a range the lowering does not support.
    """
    if not controllers.controller(kind).fixed_point:
        supported = " or ".join(controllers.names(fixed_point=True))
        raise FixedPointError(f"fixed-point export: controller must be {supported}, got {kind!r}")
    t_s = gains.sample_time
    sources = _sources(kind, robot, gains, parameters)
    setup = _lower_setup(sources, box, t_s)
    p_arrays: tuple[str, ...] = () if parameters is None else ("p",)
    reset = fixed_program(
        sources.init,
        box=box,
        arrays=("pose", "velocity", "ref", *p_arrays),
        state_ranges={},
        accumulators={},
        sample_time=t_s,
        ranges=sources.ranges,
        constants=sources.constants,
    )
    bounds = integral_bounds(kind, gains, box, parameters)
    x0 = reset.outputs["x0"]
    stored = {}
    for element in range(_N_INTEGRALS, len(x0)):
        node = reset.node(x0[element][0])
        stored[element] = (node.lo, node.hi, node.frac)
    accumulators = dict(enumerate(bounds))
    step_arrays = ("x", "pose", "velocity", "ref", *p_arrays, *(("q",) if p_arrays else ()))
    # The fast lowering's table is half as long: 1.2e-7 instead of 2.4e-8, in 272 B.
    trig_bits = trig.SEGMENT_BITS if precise else trig.SEGMENT_BITS - 1

    def lower(acc_fracs: tuple[int, ...], *, check: bool = True) -> Program:
        ranges = {i: (-bounds[i], bounds[i], acc_fracs[i]) for i in range(_N_INTEGRALS)}
        return fixed_program(
            sources.law,
            box=box,
            arrays=step_arrays,
            state_ranges={**ranges, **stored},
            accumulators=accumulators,
            sample_time=t_s,
            check=check,
            ranges=sources.ranges,
            constants=sources.constants,
            trig_bits=trig_bits,
            precise=precise,
        )

    # The accumulator format follows from its increment: lower once to learn it.
    first = lower((40,) * _N_INTEGRALS, check=False)
    acc_fracs = tuple(
        first.node(first.node(index).args[1]).frac
        for index, _ in first.outputs["x_next"][:_N_INTEGRALS]
    )
    step = lower(acc_fracs)
    # The voltages leave in the format of the (largest) voltage limit.
    limit = robot.voltage_limit if parameters is None else parameters.range_of("voltage_limit")[1]
    voltage_frac = frac_for(limit)
    outputs = dict(step.outputs)
    outputs["voltage"] = tuple((node, voltage_frac) for node, _ in outputs["voltage"])
    step = Program(name=step.name, nodes=step.nodes, outputs=outputs)
    x0_out = tuple(
        (node, acc_fracs[i] if i < _N_INTEGRALS else frac) for i, (node, frac) in enumerate(x0)
    )
    reset = Program(name=reset.name, nodes=reset.nodes, outputs={**reset.outputs, "x0": x0_out})
    state_fracs = (*acc_fracs, *(stored[i][2] for i in sorted(stored)))
    q_fracs = () if setup is None else tuple(frac for _, frac in setup.outputs["q"])
    return FixedLaw(
        kind=kind,
        step=step,
        reset=reset,
        box=box,
        input_fracs=_input_fracs(box, parameters, q_fracs),
        state_fracs=state_fracs,
        integral_bounds=bounds,
        voltage_frac=voltage_frac,
        voltage_limit=limit,
        setup=setup,
        parameters=parameters,
        precise=precise,
    )
