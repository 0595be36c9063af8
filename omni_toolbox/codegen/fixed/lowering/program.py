"""Range analysis and Q formats over a CasADi instruction list: :func:`fixed_program`.

The baked law (and its reset) of :mod:`omni_toolbox.laws` is straight-line SX code.
Its instruction list (``casadi.Function.instruction_id`` / ``_input`` / ``_output`` /
``_constant``) is read into a graph with one node per value, and then:

1. **Interval analysis** from the declared :class:`~.ranges.OperatingRange`: each
   node's range ``[lo, hi]`` from its operands' (sums, products, clamps); the
   position and heading errors ``P_des - P_w`` (eq. (30)) take the declared error
   bound, which the program checks at run time; ``sin``/``cos`` are in ``[-1, 1]``.
2. **A Q format per node**: ``frac = 29 - floor(log2 max|range|)`` fraction bits
   in an ``int32``, one bit of headroom over the range for rounding.
3. **Lowering** to integer operations: products ``int64`` then a rounding shift;
   sums aligned in ``int32`` when both operands are coarser than the result,
   else in ``int64``; division by a constant as a product by its reciprocal;
   ``rho sat(s/Phi)`` (eq. (52)) as a comparison of ``s`` with ``+-Phi`` in ``s``'s
   own format, then the product ``s (1/Phi)`` only inside the layer (it cannot
   overflow); the heading as a binary angle (:mod:`.trig`); the integral of each
   axis in an ``int64`` accumulator fine enough that one LSB of the error, times
   ``T_s``, is at least one LSB of the accumulator (no increment is lost), its
   integrand summed exactly in ``int64``, the accumulator saturated at the
   declared integral range.

:class:`Program` is what the C emitter (:mod:`.emit`) and the bit-accurate model
(:mod:`.model`) both execute.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from omni_toolbox.codegen.fixed.lowering import trig
from omni_toolbox.codegen.fixed.lowering.accumulators import Accumulators
from omni_toolbox.codegen.fixed.lowering.graph import (
    Raw,
    accumulator_terms,
    bake_inputs,
    fold_divisions,
    fold_heading_wrap,
    fuse_saturations,
    read_graph,
    share_constant_products,
)
from omni_toolbox.codegen.fixed.lowering.nodes import (
    INPUT_ARRAYS,
    INT32_MAX,
    Node,
    Program,
    frac_for,
    interval,
    is_clamp_of,
    sum_plan,
)
from omni_toolbox.codegen.fixed.lowering.products import ConstantProducts, halves_variant
from omni_toolbox.codegen.fixed.lowering.ranges import OperatingRange
from omni_toolbox.codegen.fixed.lowering.runtime_ops import RUNTIME_OPS, RuntimeOps
from omni_toolbox.exceptions import FixedPointError

if TYPE_CHECKING:
    import casadi

__all__ = ["INPUT_ARRAYS", "Node", "Program", "fixed_program", "frac_for"]


def _check_sum(nodes: list[Node], frac: int) -> None:
    """The int64 path of a sum must not overflow (:func:`.nodes.sum_plan`)."""
    ka, kb = nodes[0].frac - frac, nodes[1].frac - frac
    if 0 <= ka <= 30 and 0 <= kb <= 30:
        return
    top = sum_plan(frac + 30, nodes[0].frac, nodes[1].frac)[2]
    if max(n.magnitude for n in nodes) * 2.0 ** (top + 1) >= 2.0**62:
        raise FixedPointError("fixed-point export: a sum whose alignment overflows int64")


@dataclass
class _Builder(ConstantProducts, RuntimeOps, Accumulators):
    """Intervals, formats and lowering of one function (module docstring)."""

    box: OperatingRange
    state_ranges: dict[int, tuple[float, float, int]]
    accumulators: dict[int, float]
    sample_time: float
    name: str
    ranges: Mapping[str, Mapping[int, tuple[float, float]]]
    raw: list[Raw] = field(default_factory=list)
    nodes: list[Node] = field(default_factory=list)
    mapping: dict[int, int] = field(default_factory=dict)
    uses: dict[int, int] = field(default_factory=dict)
    strict: bool = True
    precise: bool = False
    residual: set[int] = field(default_factory=set)
    trig_bits: int = trig.SEGMENT_BITS

    # -- helpers ---------------------------------------------------------------------------

    def add(self, **kwargs: object) -> int:
        node = Node(id=len(self.nodes), **kwargs)  # type: ignore[arg-type]
        if not node.wide and node.op not in ("angle",):
            bound = node.magnitude * 2.0**node.frac
            if bound >= INT32_MAX:
                raise FixedPointError(
                    f"fixed-point export: a {node.op} node of range [{node.lo:.4g}, {node.hi:.4g}]"
                    f" does not fit int32 in Q{node.frac}"
                )
        self.nodes.append(node)
        return node.id

    def constant(self, value: float) -> int:
        frac = frac_for(abs(value))
        return self.add(
            op="const", args=(), frac=frac, lo=value, hi=value, value=(round(value * 2.0**frac),)
        )

    def input_range(self, array: str, element: int) -> tuple[float, float, int] | None:
        box = self.box
        if array in self.ranges:
            low, high = self.ranges[array][element]
            return (low, high, frac_for(max(abs(low), abs(high))))
        if array == "pose" or (array == "ref" and element < 3):
            if element == 2:
                return None
            return (-box.pose, box.pose, frac_for(box.pose))
        if array == "velocity" or (array == "ref" and element < 6):
            v = box.velocity[element % 3]
            return (-v, v, frac_for(v))
        if array == "ref":
            a = box.acceleration[element - 6]
            return (-a, a, frac_for(a))
        return self.state_ranges[element]

    def input_limit(self, array: str, element: int, high: float, bits: int) -> int | None:
        """The largest ``|integer|`` the step accepts for an input, or None (unchecked).

        Rates and positions (``pose`` and ``ref`` ``x, y``) are checked at their bound
        rounded to the format (what ``TO_FIXED`` of the bound gives). A position's bound
        is also capped at ``2^30 - 1`` (``frac_for`` leaves a bit of headroom, so the cap
        moves it by at most one LSB): the error ``ref - pose`` of two accepted positions
        is then at most ``2^31 - 2`` in magnitude, exact in ``int32``, and is checked
        against the error range after them. The state's ``s0`` is unchecked (the step
        writes it), as are ``p`` and ``q`` (``set_parameters`` checks them).
        """
        limit = round(high * 2.0**bits)
        if array == "velocity" or (array == "ref" and element >= 3):
            return limit
        if array == "pose" or array == "ref":
            return min(limit, 2**30 - 1)
        return None

    # -- the graph --------------------------------------------------------------------------

    def node_of(self, raw_id: int) -> Node:
        return self.nodes[self.mapping[raw_id]]

    def lower(self, raw_id: int, item: Raw, accumulator_terms: set[int]) -> int:
        op, args = item.op, item.args
        if op == "const":
            return self.constant(float(item.const))  # type: ignore[arg-type]
        if op == "input":
            array, element = item.where  # type: ignore[misc]
            if array == "x" and element in self.accumulators:
                limit = self.accumulators[element]
                frac = self.state_ranges[element][2]
                return self.add(
                    op="acc",
                    args=(),
                    frac=frac,
                    lo=-limit,
                    hi=limit,
                    wide=True,
                    where=(array, element),
                )
            bounds = self.input_range(array, element)
            if bounds is None:
                return self.add(
                    op="angle", args=(), frac=32, lo=-math.pi, hi=math.pi, where=(array, element)
                )
            low, high, bits = bounds
            check = self.input_limit(array, element, high, bits)
            return self.add(
                op="input",
                args=(),
                frac=bits,
                lo=low,
                hi=high,
                where=(array, element),
                limit=check,
            )
        operands = [self.operand(a, raw_id, accumulator_terms) for a in args]
        if op == "mul" and len(operands) == 1:
            operands.append(self.constant(float(item.const)))  # type: ignore[arg-type]
        nodes = [self.nodes[i] for i in operands]
        if op in ("sin", "cos"):
            if nodes[0].op != "angle" or nodes[0].where != ("pose", 2):
                raise FixedPointError(f"fixed-point export: {op} of a value other than theta")
            return self.add(
                op=op,
                args=(operands[0],),
                frac=trig.FRAC,
                lo=-1.0,
                hi=1.0,
                value=(self.trig_bits,),
            )
        if op == "sub" and nodes[0].op == "angle" and nodes[1].op == "angle":
            return self.heading_error(operands)
        if op == "sub" and self.is_error(nodes):
            axis = nodes[0].where[1] % 3  # type: ignore[index]
            bound = self.box.error[axis]
            if bound > self.box.pose:
                raise FixedPointError(
                    f"fixed-point export: the pose range {self.box.pose:g} m is below the"
                    f" error range {bound:g} m it must hold; expected a pose range of at least"
                    f" {bound:g} m"
                )
            return self.add(
                op="err",
                args=tuple(operands),
                frac=nodes[0].frac,
                lo=-bound,
                hi=bound,
                limit=math.floor(bound * 2.0 ** nodes[0].frac),
            )
        if raw_id in accumulator_terms and op in ("add", "sub"):
            return self.wide_sum(op, operands, nodes)
        if raw_id in accumulator_terms and op == "mul":
            return self.increment(operands, nodes)
        return self.arithmetic(op, operands, nodes, item)

    def operand(self, raw_arg: int, raw_id: int, accumulator_terms: set[int]) -> int:
        """The lowered operand; an accumulator read outside its update is narrowed."""
        index = self.mapping[raw_arg]
        node = self.nodes[index]
        if node.op != "acc" or raw_id in accumulator_terms:
            return index
        frac = frac_for(node.hi)
        return self.add(
            op="view", args=(index,), frac=frac, lo=node.lo, hi=node.hi, value=(node.frac - frac,)
        )

    def is_error(self, nodes: list[Node]) -> bool:
        a, b = nodes
        if a.op != "input" or b.op != "input" or a.where is None or b.where is None:
            return False
        return a.where[0] == "ref" and b.where[0] == "pose" and a.where[1] == b.where[1]

    def heading_error(self, operands: list[int]) -> int:
        bound = self.box.error[2]
        frac = frac_for(bound)
        # e [rad, Q frac] = d [counts] * 2 pi / 2^32: d * round(2 pi 2^(frac + shift - 32)) >> shift
        shift = 30
        scale = round(2.0 * math.pi * 2.0 ** (frac + shift - 32))
        limit = math.floor(bound / (2.0 * math.pi) * 2.0**32)
        # The step refuses |d| > limit before this product: fx_mul_30 where it fits.
        halves = halves_variant(limit, scale, shift)
        return self.add(
            op="angerr",
            args=tuple(operands),
            frac=frac,
            lo=-bound,
            hi=bound,
            value=(scale, shift, halves),
            limit=limit,
        )

    def arithmetic(self, op: str, operands: list[int], nodes: list[Node], item: Raw) -> int:
        if op in RUNTIME_OPS:
            return self.runtime(op, operands, nodes)
        if op in ("fmin", "fmax"):
            return self.clamp(op, operands, nodes)
        if op == "satdiv":
            return self.saturation(operands, nodes, item)
        if op in ("acc_add", "acc_sub"):
            return self.accumulate(op, operands, nodes)
        if op == "scale":
            return self.scale(operands, nodes, float(item.const))  # type: ignore[arg-type]
        if op not in ("add", "sub", "mul", "neg", "twice", "sq"):
            raise FixedPointError(f"fixed-point export: CasADi operation {op!r} is not supported")
        if op == "sq":
            op, operands, nodes = "mul", [operands[0], operands[0]], [nodes[0], nodes[0]]
        lo, hi = interval(op, nodes)
        if op == "twice":
            return self.add(op="twice", args=tuple(operands), frac=nodes[0].frac - 1, lo=lo, hi=hi)
        # The clamp residual and what is computed from it alone are zero unless a wheel
        # is clamped; a product with a residual factor is too.
        residual = any(i in self.residual for i in operands) and (
            op == "mul" or all(i in self.residual or self.nodes[i].op == "const" for i in operands)
        )
        if op == "sub" and is_clamp_of(self.nodes, operands[0], operands[1]):
            residual = True
        if op == "neg":
            index = self.add(op="neg", args=tuple(operands), frac=nodes[0].frac, lo=lo, hi=hi)
        elif op == "mul":
            index = self.product(operands, nodes, lo, hi, narrow=residual)
        else:
            frac = frac_for(max(abs(lo), abs(hi)))
            _check_sum(nodes, frac)
            index = self.add(op=op, args=tuple(operands), frac=frac, lo=lo, hi=hi)
        if residual:
            self.residual.add(index)
        return index

    def clamp(self, op: str, operands: list[int], nodes: list[Node]) -> int:
        x, c = (0, 1) if nodes[1].op == "const" else (1, 0)
        if nodes[c].op != "const":
            return self.runtime_clamp(op, operands, nodes)
        value = nodes[c].lo
        if (op == "fmax" and nodes[x].lo >= value) or (op == "fmin" and nodes[x].hi <= value):
            return operands[x]  # never active over the range (max(Phi, DBL_MIN) of the setup)
        lo, hi = interval(op, [nodes[x], nodes[c]])
        return self.add(
            op=op,
            args=(operands[x],),
            frac=nodes[x].frac,
            lo=lo,
            hi=hi,
            value=(round(value * 2.0 ** nodes[x].frac),),
        )


def fixed_program(
    function: casadi.Function,
    *,
    box: OperatingRange,
    arrays: tuple[str, ...],
    state_ranges: dict[int, tuple[float, float, int]],
    accumulators: dict[int, float],
    sample_time: float,
    check: bool = True,
    ranges: Mapping[str, Mapping[int, tuple[float, float]]] | None = None,
    constants: Mapping[tuple[str, int], float] | None = None,
    trig_bits: int = trig.SEGMENT_BITS,
    precise: bool = False,
) -> Program:
    """Lower ``function`` (a baked law or reset) to a fixed-point :class:`Program`.

    Parameters
    ----------
    function : casadi.Function
        Straight-line SX function; inputs named by ``arrays``.
    box : OperatingRange
        The declared ranges of the inputs.
    arrays : tuple of str
        Names of ``function``'s inputs (``INPUT_ARRAYS`` or its last three).
    state_ranges : dict
        Per state element ``(lo, hi, frac)``: its range and format.
    accumulators : dict
        State elements that are integral accumulators -> their saturation bound.
    sample_time : float
        ``T_s``, s.
    check : bool
        False: accept accumulator formats that differ from their increments' (a first
        pass that only learns those formats).
    ranges : mapping, optional
        ``array -> element -> (lo, hi)`` of further inputs (the run-time ``p`` and ``q``).
    constants : mapping, optional
        ``(array, element) -> value``: inputs read as these constants (a baked ``T_s``).
    trig_bits : int
        ``sin``/``cos`` from a table of ``2^trig_bits`` segments (:mod:`.trig`).
    precise : bool
        No product cut to 15 or 16 bits (the damping feed-forward, ``1/Phi`` inside the
        layer, the anti-windup residual): exact 32-bit or int64 products instead, slower
        on a Cortex-M0.
    """
    raw, outputs = read_graph(function, arrays)
    bake_inputs(raw, dict(constants or {}))
    raw = fold_divisions(raw)
    fold_heading_wrap(raw, outputs, box.error[2])
    share_constant_products(raw)
    uses: dict[int, int] = {}
    for item in raw:
        for a in item.args:
            uses[a] = uses.get(a, 0) + 1
    fuse_saturations(raw, uses)
    terms = accumulator_terms(raw, outputs, set(accumulators)) if "x" in arrays else set()
    builder = _Builder(
        box, state_ranges, accumulators, sample_time, function.name(), dict(ranges or {}), raw
    )
    builder.strict = check
    builder.precise = precise
    builder.trig_bits = trig.interpolation(trig_bits).bits
    for index, item in enumerate(raw):
        if item.op == "dead":
            continue
        builder.mapping[index] = builder.lower(index, item, terms)
    result: dict[str, list[tuple[int, int]]] = {}
    names = function.name_out()
    for (slot, _), index in sorted(outputs.items()):
        node = builder.node_of(index)
        frac = node.frac
        if node.wide and names[slot] not in ("x_next", "x0"):
            frac = frac_for(node.magnitude)  # an accumulator read out as int32
        result.setdefault(names[slot], []).append((node.id, frac))
    return Program(
        name=function.name(),
        nodes=tuple(builder.nodes),
        outputs={k: tuple(v) for k, v in result.items()},
    )
