"""Run-time parameters of a fixed-point export: the law's split and the declared ranges.

With ``--parameters vector`` the gains and the nominal model are read at run time
from ``st->p`` (order :data:`omni_toolbox.laws.LAW_PARAMETERS`), each an ``int32``
in its own Q format, and what the law would divide by, and with three wheels 120 deg
apart every product of parameters alone (:mod:`.coefficients`), is computed once into
``st->q`` by ``<api>_set_parameters``/``<api>_reset`` (:func:`parametric_functions`;
:func:`hoisted_functions` is the floating-point export's split, for other layouts).
Interval analysis needs a range for each element the law reads: :class:`ParameterBox`,
by default each design value times ``[1/F, F]`` (``--parameter-range F``, default 1.25),
or ranges given per name.

The sample time is structural: the format of each integral accumulator is chosen so
that no increment ``T_s e`` is lost, so ``T_s`` is baked in as a constant and
``set_parameters`` requires ``p[sample_time]`` to hold exactly that value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from omni_toolbox import controllers, laws
from omni_toolbox.codegen import rewrite
from omni_toolbox.codegen.fixed.lowering.coefficients import coefficient_functions
from omni_toolbox.codegen.fixed.lowering.graph import read_graph
from omni_toolbox.codegen.fixed.lowering.nodes import frac_for
from omni_toolbox.codegen.spec import BOUNDARY_LAYER_LIMIT
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import FixedPointError, ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.laws import LawKind
from omni_toolbox.params import RobotParams

if TYPE_CHECKING:
    import casadi

__all__ = [
    "DEFAULT_FACTOR",
    "LayerRule",
    "ParameterBox",
    "ParametricFunctions",
    "check_parameters",
    "hoisted_functions",
    "layer_rules",
    "parameter_box",
    "parametric_functions",
    "round_half_away",
]

DEFAULT_FACTOR = 1.25
"""Default ``F``: each run-time parameter may take values in ``[v / F, v F]``."""

IntArray = npt.NDArray[np.int64]

_MAX_FACTOR = 16.0
_MARGIN = 2.0**-20
_SAMPLE_TIME = laws.LAW_PARAMETERS.index("sample_time")


def round_half_away(values: npt.ArrayLike) -> IntArray:
    """Nearest integers, halves away from zero: what the header's ``TO_FIXED`` gives."""
    values = np.asarray(values, dtype=np.float64)
    return (np.sign(values) * np.floor(np.abs(values) + 0.5)).astype(np.int64)


@dataclass(frozen=True)
class ParametricFunctions:
    """The parametric law split for fixed point (all CasADi SX functions).

    Attributes
    ----------
    law : casadi.Function
        ``(x, pose, velocity, ref, p, q) -> (voltage, s, x_next)``; divides by nothing
        that depends on ``p``.
    setup : casadi.Function
        ``(p) -> q``: the reciprocals the law multiplies by and, in coefficient form
        (:mod:`.coefficients`), every product of parameters alone.
    init : casadi.Function
        ``(pose, velocity, ref, p) -> x0`` (eq. (22) for the ISMC).
    """

    law: casadi.Function
    setup: casadi.Function
    init: casadi.Function

    def used(self) -> frozenset[int]:
        """Indices of ``p`` that the law, its setup or its reset read."""
        read: set[int] = set()
        for function in (self.law, self.setup, self.init):
            raw, _ = read_graph(function, tuple(function.name_in()))
            read |= {item.where[1] for item in raw if item.where and item.where[0] == "p"}
        return frozenset(read)


def parametric_functions(kind: LawKind, wheel_angles: tuple[float, ...]) -> ParametricFunctions:
    """Law ``kind`` with run-time ``p``: in coefficient form (:mod:`.coefficients`) for a
    symmetric layout, else :func:`hoisted_functions`."""
    combined = coefficient_functions(kind, wheel_angles)
    if combined is not None:
        return ParametricFunctions(*combined)
    return hoisted_functions(kind, wheel_angles)


def hoisted_functions(kind: LawKind, wheel_angles: tuple[float, ...]) -> ParametricFunctions:
    """The general law with run-time ``p``, its divisions by ``p`` hoisted into ``setup``."""
    import casadi as ca

    full = laws.parametric_law_function(kind, wheel_angles)
    symbols = [ca.SX.sym(full.name_in(i), full.size1_in(i)) for i in range(full.n_in())]
    voltage, s, x_next = full.call(symbols)[:3]
    law = rewrite.reciprocal_divisions(
        ca.Function(
            f"{kind}_law", symbols, [voltage, s, x_next], full.name_in(), ["voltage", "s", "x_next"]
        )
    )
    law, setup = rewrite.hoist_parameter_divisions(law, parameter="p", name=f"{kind}_setup")
    init = laws.parametric_initial_state_function(kind)
    return ParametricFunctions(law=law, setup=setup, init=init)


@dataclass(frozen=True)
class ParameterBox:
    """The declared range of each element of ``p`` (SI, order ``LAW_PARAMETERS``).

    Attributes
    ----------
    values : tuple of float
        The design values (``st->p`` of ``<API>_STATE_INIT``).
    ranges : tuple
        Per element ``(lo, hi)``, or None where the law does not read it. ``lo == hi``:
        the element is baked in as that constant (``T_s`` always).
    factor : float
        The ``F`` the default ranges were made with (informational).
    """

    values: tuple[float, ...]
    ranges: tuple[tuple[float, float] | None, ...]
    factor: float = DEFAULT_FACTOR

    def __post_init__(self) -> None:
        names = laws.LAW_PARAMETERS
        if len(self.values) != len(names) or len(self.ranges) != len(names):
            raise ParameterError(f"parameter box must have {len(names)} elements")
        for name, value, bounds in zip(names, self.values, self.ranges, strict=True):
            if bounds is None:
                continue
            lo, hi = bounds
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= value <= hi):
                raise ParameterError(
                    f"parameter range of {name} must be finite with 0 <= lo <= {value:g} <= hi,"
                    f" got [{lo:g}, {hi:g}]"
                )

    @property
    def baked(self) -> dict[int, float]:
        """Elements read as constants: index -> value."""
        return {i: r[0] for i, r in enumerate(self.ranges) if r is not None and r[0] == r[1]}

    @property
    def runtime(self) -> dict[int, tuple[float, float]]:
        """Elements read at run time: index -> ``(lo, hi)``."""
        return {i: r for i, r in enumerate(self.ranges) if r is not None and r[0] < r[1]}

    @property
    def analysed(self) -> dict[int, tuple[float, float]]:
        """:attr:`runtime` widened by a relative ``2^-20`` at both ends: the box the
        formats are proven for. It holds the integers nearest to the declared ends
        (:meth:`limits`), which ``TO_FIXED`` of those ends gives."""
        return {
            i: (lo - abs(lo) * _MARGIN, hi + abs(hi) * _MARGIN)
            for i, (lo, hi) in self.runtime.items()
        }

    def range_of(self, name: str) -> tuple[float, float]:
        """``(lo, hi)`` of element ``name`` (its value twice where it is unused)."""
        index = laws.LAW_PARAMETERS.index(name)
        bounds = self.ranges[index]
        return bounds if bounds is not None else (self.values[index], self.values[index])

    @property
    def fracs(self) -> tuple[int, ...]:
        """Fraction bits of each element of ``st->p`` (0 where the law does not read it)."""
        return tuple(0 if r is None else frac_for(max(abs(r[0]), abs(r[1]))) for r in self.ranges)

    def limits(self) -> dict[int, tuple[int, int]]:
        """The integers ``set_parameters`` accepts per element read: ``(lo, hi)``.

        The integers nearest to the ends of each range (halves away from zero, as the
        header's ``TO_FIXED``): inside :attr:`analysed`. A baked element must be the
        integer of its value.
        """
        out = {}
        for i, (bounds, frac) in enumerate(zip(self.ranges, self.fracs, strict=True)):
            if bounds is None:
                continue
            lo, hi = (int(round_half_away(np.asarray(b * 2.0**frac))) for b in bounds)
            out[i] = (lo, hi)
        return out

    def to_int(self, values: npt.ArrayLike) -> IntArray:
        """SI parameter vectors ``(n, N)`` as the integers of ``st->p``."""
        values = np.atleast_2d(np.asarray(values, dtype=np.float64))
        return round_half_away(values * 2.0 ** np.asarray(self.fracs, dtype=np.float64))

    def to_si(self, p: IntArray) -> npt.NDArray[np.float64]:
        """Integers of ``st->p`` as SI values; a baked element as its exact value."""
        values = np.asarray(p, dtype=np.float64) / 2.0 ** np.asarray(self.fracs, dtype=np.float64)
        for i, value in self.baked.items():
            values[:, i] = value
        return values

    def lines(self) -> list[str]:
        """The box as text lines (header comment)."""
        out = []
        for i, (name, bounds) in enumerate(zip(laws.LAW_PARAMETERS, self.ranges, strict=True)):
            if bounds is None:
                out.append(f"  p[{i:2d}] {name:<14} unused (any value)")
            elif bounds[0] == bounds[1]:
                out.append(f"  p[{i:2d}] {name:<14} = {bounds[0]:.6g} exactly (baked in)")
            else:
                out.append(f"  p[{i:2d}] {name:<14} in [{bounds[0]:.6g}, {bounds[1]:.6g}]")
        return out


def parameter_box(
    kind: LawKind,
    robot: RobotParams,
    gains: Gains,
    *,
    factor: float = DEFAULT_FACTOR,
    ranges: Mapping[str, tuple[float, float]] | None = None,
) -> ParameterBox:
    """The declared ranges of ``p`` for law ``kind`` (module docstring).

    Parameters
    ----------
    factor : float
        ``F`` in ``[1, 16]``: each element the law reads may take ``[v / F, v F]``
        (``v`` its design value; 0 stays 0), except ``T_s``, which is baked in.
    ranges : mapping, optional
        ``name -> (lo, hi)`` replacing the default of those elements; each must hold
        the design value. ``sample_time`` cannot be given.

    Raises
    ------
    ParameterError
        A bad factor, an unknown or unused name, or a range without its design value.
    """
    if not (math.isfinite(factor) and 1.0 <= factor <= _MAX_FACTOR):
        raise ParameterError(
            f"parameter_range must be a factor F in [1, {_MAX_FACTOR:g}], got {factor!r}"
        )
    values = tuple(float(v) for v in laws.law_parameters(robot, gains))
    used = parametric_functions(kind, robot.wheel_angles).used() | {_SAMPLE_TIME}
    chosen: list[tuple[float, float] | None] = [
        (v / factor, v * factor) if i in used else None for i, v in enumerate(values)
    ]
    chosen[_SAMPLE_TIME] = (values[_SAMPLE_TIME], values[_SAMPLE_TIME])
    for name, bounds in (ranges or {}).items():
        if name not in laws.LAW_PARAMETERS:
            raise ParameterError(
                f"unknown parameter {name!r}; expected one of {', '.join(laws.LAW_PARAMETERS)}"
            )
        index = laws.LAW_PARAMETERS.index(name)
        if index == _SAMPLE_TIME or index not in used:
            why = "is baked in" if index == _SAMPLE_TIME else f"is not read by the {kind} law"
            raise ParameterError(f"parameter {name} {why}; no range can be given for it")
        chosen[index] = (float(bounds[0]), float(bounds[1]))
    return ParameterBox(values=values, ranges=tuple(chosen), factor=float(factor))


@dataclass(frozen=True)
class LayerRule:
    """``T_s rho < Phi`` of one axis in integers: ``p[rho] K < p[phi] 2^S`` (int64).

    ``K = ceil(T_s 2^(frac_phi - frac_rho + S))``, so the test never accepts a pair
    that breaks the rule (:data:`omni_toolbox.codegen.spec.BOUNDARY_LAYER_LIMIT`).
    """

    rho: int
    phi: int
    k: int
    shift: int

    def holds(self, p: IntArray) -> npt.NDArray[np.bool_]:
        """Where the rule holds for the integer parameter rows ``p``."""
        return p[:, self.rho] * self.k < p[:, self.phi] * (1 << self.shift)


def layer_rules(kind: LawKind, box: ParameterBox) -> tuple[LayerRule, ...]:
    """The boundary-layer rule of each axis of the ISMC (none for the PID)."""
    if not controllers.controller(kind).boundary_layer:
        return ()
    names, fracs = laws.LAW_PARAMETERS, box.fracs
    t_s = box.values[_SAMPLE_TIME] / BOUNDARY_LAYER_LIMIT
    rules = []
    for axis in AXES:
        rho, phi = names.index(f"rho_{axis}"), names.index(f"phi_{axis}")
        scale = t_s * 2.0 ** (fracs[phi] - fracs[rho])
        shift = max(0, min(31, 24 - math.floor(math.log2(scale))))
        k = math.ceil(scale * 2.0**shift)
        if not 0 < k < 2**31:
            raise FixedPointError(f"fixed-point export: the rule T_s rho < Phi of axis {axis}")
        rules.append(LayerRule(rho=rho, phi=phi, k=k, shift=shift))
    return tuple(rules)


def check_parameters(kind: LawKind, box: ParameterBox, p: IntArray) -> npt.NDArray[np.bool_]:
    """Where the integer parameter rows ``p`` pass ``set_parameters``' checks."""
    p = np.atleast_2d(np.asarray(p, dtype=np.int64))
    valid = np.ones(len(p), dtype=bool)
    for i, (lo, hi) in box.limits().items():
        valid &= (p[:, i] >= lo) & (p[:, i] <= hi)
    for rule in layer_rules(kind, box):
        valid &= rule.holds(p)
    return valid
