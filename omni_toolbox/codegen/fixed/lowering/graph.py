"""The plain graph of a CasADi instruction list, and its rewrites before lowering.

:func:`read_graph` turns ``casadi.Function.instruction_*`` into one :class:`Raw`
node per value (SSA); :func:`fold_divisions` makes divisions by constants
products; :func:`bake_inputs` makes run-time inputs of fixed value constants;
:func:`fold_heading_wrap` drops the laws' heading wrap (binary angles
wrap by themselves); :func:`fuse_saturations` makes ``sat(s/Phi)`` one node;
:func:`accumulator_terms` finds the integral updates.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from omni_toolbox.exceptions import FixedPointError

if TYPE_CHECKING:
    import casadi

__all__ = [
    "Raw",
    "accumulator_terms",
    "bake_inputs",
    "fold_divisions",
    "fold_heading_wrap",
    "fuse_saturations",
    "read_graph",
    "share_constant_products",
]


@dataclass
class Raw:
    """A node of the plain graph read from CasADi, before formats."""

    op: str
    args: tuple[int, ...]
    const: float | None = None
    where: tuple[str, int] | None = None


def read_graph(function: casadi.Function, arrays: tuple[str, ...]) -> tuple[list[Raw], dict]:
    """The SSA graph of ``function``'s instruction list and its outputs."""
    import casadi as ca

    ops = {getattr(ca, name): name[3:].lower() for name in dir(ca) if name.startswith("OP_")}
    raw: list[Raw] = []
    register: dict[int, int] = {}
    outputs: dict[tuple[int, int], int] = {}
    for k in range(function.n_instructions()):
        op = ops.get(function.instruction_id(k), "?")
        inputs = [int(i) for i in function.instruction_input(k)]
        out = [int(i) for i in function.instruction_output(k)]
        if op == "input":
            raw.append(Raw("input", (), where=(arrays[inputs[0]], inputs[1])))
        elif op == "const":
            raw.append(Raw("const", (), const=float(function.instruction_constant(k))))
        elif op == "output":
            outputs[(out[0], out[1])] = register[inputs[0]]
            continue
        elif op == "assign":
            register[out[0]] = register[inputs[0]]
            continue
        else:
            raw.append(Raw(op, tuple(register[i] for i in inputs)))
        register[out[0]] = len(raw) - 1
    return raw, outputs


def bake_inputs(raw: list[Raw], constants: dict[tuple[str, int], float]) -> None:
    """Input elements ``(array, element)`` in ``constants`` become those constants."""
    for index, item in enumerate(raw):
        if item.op == "input" and item.where in constants:
            raw[index] = Raw("const", (), const=constants[item.where])


def fold_divisions(raw: list[Raw]) -> list[Raw]:
    """Divisions by constants become products by reciprocals (others stay divisions)."""
    for node in raw:
        if node.op == "div":
            a, b = node.args
            if raw[b].const is None:
                continue  # by a run-time value: only the setup of run-time parameters does
            # One operand and a constant factor: the reciprocal becomes its own node later.
            node.op, node.args, node.const = "mul", (a,), 1.0 / float(raw[b].const)  # type: ignore[arg-type]
    return raw


def _factor(raw: list[Raw], item: Raw) -> tuple[int, float] | None:
    """``(x, c)`` if ``item`` is ``x * c`` with a constant ``c``, else None."""
    if item.op != "mul":
        return None
    if len(item.args) == 1 and item.const is not None:
        return item.args[0], float(item.const)
    constants = [a for a in item.args if raw[a].op == "const"]
    if len(item.args) == 2 and len(constants) == 1:
        other = next(a for a in item.args if a != constants[0])
        return other, float(raw[constants[0]].const)  # type: ignore[arg-type]
    return None


def share_constant_products(raw: list[Raw]) -> None:
    """Fewer products by constants: chains fold, and power-of-two ratios share one product.

    ``(x c1) c2`` with the inner product used once becomes ``x (c1 c2)``; of the
    products ``x c_i`` of one ``x`` whose factors differ by a power of two of at most
    4 octaves (up to sign, within 1e-12), or are equal, the later ones become a
    ``scale`` node of the first (an exact change of format, no multiply).
    """
    uses: dict[int, int] = {}
    for item in raw:
        for a in item.args:
            uses[a] = uses.get(a, 0) + 1
    for index, item in enumerate(raw):
        outer = _factor(raw, item)
        if outer is None:
            continue
        inner = _factor(raw, raw[outer[0]])
        if inner is not None and uses.get(outer[0], 0) == 1:
            raw[outer[0]] = Raw("dead", ())
            raw[index] = Raw("mul", (inner[0],), const=inner[1] * outer[1])
    first: dict[int, list[tuple[int, float]]] = {}
    for index, item in enumerate(raw):
        factor = _factor(raw, item)
        if factor is None or factor[1] == 0.0:
            continue
        x, c = factor
        for base, base_c in first.get(x, []):
            ratio = c / base_c
            k = round(math.log2(abs(ratio)))
            # Only near ratios: a base many octaves smaller (e.g. a rounding residue
            # such as cos(pi/2) = 6e-17) would keep none of the other product's bits.
            if abs(k) <= 4 and abs(abs(ratio) / 2.0**k - 1.0) <= 1e-12:
                raw[index] = Raw("scale", (base,), const=math.copysign(2.0**k, ratio))
                break
        else:
            first.setdefault(x, []).append((index, c))


def fuse_saturations(raw: list[Raw], uses: dict[int, int]) -> None:
    """``fmin(fmax(s * (1/Phi), -1), 1)`` -> one node (eq. (52)).

    ``satdiv`` with a constant ``Phi``; ``satmul`` (of ``s`` and ``q_j``) where
    ``1/Phi`` is an element of the run-time ``q``.
    """
    consumer: dict[int, int] = {}
    for index, item in enumerate(raw):
        for a in item.args:
            consumer[a] = index
    for index, item in enumerate(raw):
        if item.op != "mul" or uses.get(index, 0) != 1:
            continue
        constants = [a for a in item.args if raw[a].const is not None]
        inverse = -1
        if len(item.args) == 1 and item.const is not None:
            factor, signal = float(item.const), item.args[0]
        elif len(constants) == 1:
            factor = float(raw[constants[0]].const)  # type: ignore[arg-type]
            signal = next(a for a in item.args if a not in constants)
        elif len(item.args) == 2 and any(_is_input(raw, a, "q") for a in item.args):
            # With run-time parameters 1/Phi is an element of q (set_parameters).
            inverse = next(a for a in item.args if _is_input(raw, a, "q"))
            factor, signal = math.nan, next(a for a in item.args if a != inverse)
        else:
            continue
        upper = consumer.get(index)
        if upper is None or raw[upper].op != "fmax" or uses.get(upper, 0) != 1:
            continue
        top = consumer.get(upper)
        if top is None or raw[top].op != "fmin":
            continue
        low = [raw[a].const for a in raw[upper].args if a != index]
        high = [raw[a].const for a in raw[top].args if a != upper]
        if low != [-1.0] or high != [1.0]:
            continue
        if math.isnan(factor):
            raw[top] = Raw("satmul", (signal, inverse))
        else:
            raw[top] = Raw("satdiv", (signal,), const=1.0 / factor)
        raw[upper] = Raw("dead", ())
        raw[index] = Raw("dead", ())


def _is_input(raw: list[Raw], index: int, array: str) -> bool:
    return raw[index].op == "input" and (raw[index].where or ("",))[0] == array


_EVALUATE: dict[str, Callable[..., Any]] = {
    "add": lambda a, b: a + b,
    "sub": lambda a, b: a - b,
    "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b,
    "neg": lambda a: -a,
    "twice": lambda a: 2.0 * a,
    "sq": lambda a: a * a,
    "ceil": np.ceil,
    "floor": np.floor,
    "lt": lambda a, b: (a < b).astype(float),
    "le": lambda a, b: (a <= b).astype(float),
    "fmin": np.minimum,
    "fmax": np.maximum,
}


def fold_heading_wrap(raw: list[Raw], outputs: dict, bound: float) -> None:
    """Replace the wrap of ``theta_des - theta`` by the difference itself.

    With binary angles the difference is already wrapped. The nodes computed from
    that difference alone (and constants) are evaluated in double on the checked
    range ``|e| <= bound``; those equal to the difference there (the wrap of eq.
    (30)) are replaced by it, and what only they used is dropped.
    """
    base = next(
        (
            i
            for i, item in enumerate(raw)
            if item.op == "sub"
            and raw[item.args[0]].where == ("ref", 2)
            and raw[item.args[1]].where == ("pose", 2)
        ),
        None,
    )
    if base is None:
        return
    samples = np.linspace(-bound, bound, 2001)
    value: dict[int, np.ndarray] = {base: samples}
    for index in range(base + 1, len(raw)):
        item = raw[index]
        if item.op == "const" or not item.args:
            continue
        if all(a in value or raw[a].op == "const" for a in item.args) and any(
            a in value for a in item.args
        ):
            if item.op not in _EVALUATE:
                raise FixedPointError(f"fixed-point export: {item.op!r} of the heading error")
            args: list[Any] = [
                value[a] if a in value else float(raw[a].const)  # type: ignore[arg-type]
                for a in item.args
            ]
            if item.op == "mul" and len(item.args) == 1:  # a division by a constant
                result = args[0] * float(item.const)  # type: ignore[arg-type]
            else:
                result = _EVALUATE[item.op](*args)
            value[index] = np.broadcast_to(np.asarray(result, dtype=float), samples.shape)
    identity = {
        i for i in set(value) - {base} if np.allclose(value[i], samples, rtol=0.0, atol=1e-12)
    }
    for item in raw:
        item.args = tuple(base if a in identity else a for a in item.args)
    for key, index in outputs.items():
        if index in identity:
            outputs[key] = base
    # What only the wrap used is now dead; what is left must lower on its own.
    live: set[int] = set()
    stack = list(outputs.values())
    while stack:
        index = stack.pop()
        if index not in live:
            live.add(index)
            stack.extend(raw[index].args)
    for index in range(len(raw)):
        if index not in live:
            raw[index] = Raw("dead", ())


def accumulator_terms(raw: list[Raw], outputs: dict, accumulators: set[int]) -> set[int]:
    """Raw ids of each accumulator update ``x + T_s * (integrand)`` and its integrand."""
    terms: set[int] = set()
    for (slot, element), index in outputs.items():
        if slot != 2 or element not in accumulators:
            continue
        update = raw[index]
        if update.op not in ("add", "sub"):
            raise FixedPointError("fixed-point export: integral update is not a sum")
        update.op = "acc_" + update.op
        terms.add(index)
        for a in update.args:
            if raw[a].op == "mul":
                terms.add(a)
                for b in raw[a].args:
                    if raw[b].op in ("add", "sub"):
                        terms.add(b)
    return terms
