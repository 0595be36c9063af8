"""The C helper functions of a fixed-point export, as text: what the programs call.

* ``fx_mul_S`` / ``fx_mul31_S``: the exact rounded product of two 32-bit values, one
  function per shift, from 16-bit halves on ARMv6-M (:func:`mul_helpers`; which one a
  product may use is proven by :func:`~.products.halves_variant`);
* ``fx_div``, ``fx_isqrt``: the setup's division and root (:data:`RUNTIME_HELPERS`);
* ``fx_sincos``: the sine table and its interpolation (:func:`sincos_text`, the C of
  :func:`~.trig.sincos`).

:mod:`.emit` writes the calls; :mod:`.model` computes the same integers.
"""

from __future__ import annotations

from collections.abc import Iterable

from omni_toolbox.codegen.fixed.lowering import trig
from omni_toolbox.codegen.fixed.lowering.ops import (
    Div,
    Sqrt,
    mul_call,
    rounding_bias,
    rounding_text,
    sqrt_bounds,
)

__all__ = [
    "RUNTIME_HELPERS",
    "mul_call",
    "mul_helpers",
    "sincos_text",
    "sqrt_bounds",
    "status_contract",
    "table_text",
]

_MUL_COMMENT = """
/* fx_mul_S(a, b) = {rounding}, one function per shift S (a constant
   shift costs no instructions): int64, or, where the 64-bit multiply is a library call
   (ARMv6-M, ARMv8-M Baseline; FX_MUL_HALVES forces it), from four 16 x 16-bit products in
   32 bits, for 17 <= S <= 32 (the export proves every term of each call within int32):
   a b + 2^(S-1) = ah bh 2^32 + y 2^16 + (al bl mod 2^16), y = ah bl + al bh
   + (al bl >> 16) + 2^(S-17) in 33 bits (two words), and the result is
   ah bh 2^(32-S) + (y >> (S-16)). fx_mul31_S is the same where the export proves y itself
   within int32 (one word). All give the same integer. */
#if defined(FX_MUL_HALVES) || defined(__ARM_ARCH_6M__) || defined(__ARM_ARCH_8M_BASE__)
#if defined(__GNUC__)
#define FX_MUL_CALLED __attribute__((noinline))  /* one copy each: inlined, it costs flash */
#else
#define FX_MUL_CALLED
#endif
"""

_MUL31_HALVES = """FX_MUL_CALLED static int32_t fx_mul31_{s}(int32_t a, int32_t b) {{
  const int32_t ah = a >> 16, bh = b >> 16;
  const uint32_t al = (uint32_t) a & 0xFFFFu, bl = (uint32_t) b & 0xFFFFu;
  const int32_t y = ah * (int32_t) bl + (int32_t) al * bh + (int32_t) ((al * bl) >> 16) + {carry};
  return ah * bh * {top} + (y >> {low});
}}
"""

_MUL_HALVES = """FX_MUL_CALLED static int32_t fx_mul_{s}(int32_t a, int32_t b) {{
  const int32_t ah = a >> 16, bh = b >> 16;
  const uint32_t al = (uint32_t) a & 0xFFFFu, bl = (uint32_t) b & 0xFFFFu;
  const int32_t c1 = ah * (int32_t) bl;
  const int32_t c2 = (int32_t) al * bh + (int32_t) ((al * bl) >> 16) + {carry};
  const uint32_t low = (uint32_t) c1 + (uint32_t) c2;
  const int32_t high = (int32_t) (low < (uint32_t) c1) - (c1 < 0) - (c2 < 0);
  return ah * bh * {top} + (int32_t) ((low >> {low}) | ((uint32_t) high << {high}));
}}
"""

_MUL_INT64 = """static inline int32_t {name}(int32_t a, int32_t b) {{
  return (int32_t) (((int64_t) a * b + INT64_C({half})) >> {s});
}}
"""


def mul_helpers(variants: Iterable[tuple[int, int]]) -> str:
    """The ``fx_mul`` of each ``(shift, variant)`` (shifts in
    :data:`~.products.HALVES_SHIFTS`, variants 1 and 2 of :func:`~.products.halves_variant`):
    the C text, from halves on ARMv6-M and in int64 elsewhere."""
    chosen = sorted(set(variants))
    halves, wide = "", ""
    for k, variant in chosen:
        template = _MUL31_HALVES if variant == 2 else _MUL_HALVES
        # The rounding bias 2^(S-1) of .ops, in units of 2^16 in the middle term y.
        carry = rounding_bias(k) >> 16
        halves += template.format(s=k, carry=carry, top=1 << (32 - k), low=k - 16, high=48 - k)
        name = mul_call(k, variant, "a", "b").split("(")[0]
        wide += _MUL_INT64.format(name=name, s=k, half=rounding_bias(k))
    comment = _MUL_COMMENT.format(rounding=rounding_text("a b / 2^S"))
    return comment + halves + "#else\n" + wide + "#endif\n"


RUNTIME_HELPERS = {"div": Div.helper, "sqrt": Sqrt.helper}
"""C helpers of the setup of run-time parameters, per operation (``div``, ``sqrt``)."""


def table_text(bits: int = trig.SEGMENT_BITS) -> str:
    """The sine table of ``2^bits`` segments as a C array definition."""
    rows = []
    values = list(trig.table(bits))
    for start in range(0, len(values), 6):
        rows.append("  " + ", ".join(str(v) for v in values[start : start + 6]))
    return f"static const int32_t fx_sin_table[{len(values)}] = {{\n" + ",\n".join(rows) + "\n};\n"


def sincos_text(table_bits: int = trig.SEGMENT_BITS) -> str:
    """``fx_sincos``: the C of :func:`omni_toolbox.codegen.fixed.lowering.trig.sincos`."""
    shifts = trig.interpolation(table_bits)
    bits, wf = shifts.fraction_bits, shifts.w_frac
    half = 1 << (wf - 1)
    return (
        table_text(table_bits)
        + "\n/* sin(r pi/2 / 2^30) in Q30, 0 <= r <= 2^30: table and cubic (Newton forward)\n"
        + "   interpolation f0 + u d1 + u (u-1)/2 d2 + u (u-1) (u-2)/6 d3, every product\n"
        + "   within 32 bits (d1 split in two).\n"
        + "   The result is at most 2^30 (an exhaustive check of every r at 64 and 128\n"
        + "   segments); the final min states it for a static analysis, whose intervals\n"
        + "   cannot see that the interpolation terms cancel, and the split comment\n"
        + "   lets Frama-C Eva analyse each segment apart (a C compiler ignores it). */\n"
        + "static int32_t fx_quarter(uint32_t r) {\n"
        + f"  const uint32_t i = r >> {bits};\n"
        + "  /*@ split i; */\n"
        + f"  const uint32_t t = r & {(1 << bits) - 1}u;\n"
        + f"  const int32_t ul = (int32_t) (t >> {bits - shifts.u_bits});\n"
        + f"  const int32_t u = (int32_t) (t >> {shifts.u_shift});\n"
        + "  const int32_t f0 = fx_sin_table[i];\n"
        + "  const int32_t f1 = fx_sin_table[i + 1u];\n"
        + "  const int32_t f2 = fx_sin_table[i + 2u];\n"
        + "  const int32_t d1 = f1 - f0;\n"
        + "  const int32_t e1 = f2 - f1;\n"
        + "  const int32_t d2 = e1 - d1;  /* differences of differences: no term near 2^31 */\n"
        + "  const int32_t d3 = (fx_sin_table[i + 3u] - f2 - e1) - d2;\n"
        + f"  const int32_t high = (d1 >> {trig.SPLIT}) * ul;\n"
        + f"  const int32_t low = (d1 & {(1 << trig.SPLIT) - 1}) * ul;\n"
        + f"  const int32_t linear = (high + ((low + {1 << (trig.SPLIT - 1)}) >> {trig.SPLIT})"
        + f" + {1 << (shifts.u_bits - trig.SPLIT - 1)}) >> {shifts.u_bits - trig.SPLIT};\n"
        + "  const int32_t w = (int32_t) (((uint32_t) u * (65536u - (uint32_t) u))"
        + f" >> {33 - wf});\n"
        + f"  const int32_t c = (((w * (131072 - u)) >> 16) * {trig.THIRD}) >> 16;\n"
        + f"  const int32_t v = f0 + linear - ((w * d2 + {half}) >> {wf})"
        + f" + ((c * d3 + {half}) >> {wf});\n"
        + f"  return v < {1 << trig.FRAC} ? v : {1 << trig.FRAC};\n"
        + "}\n\n"
        + "/* cos and sin (Q30) of a binary angle, by quadrant symmetry. */\n"
        + "static void fx_sincos(int32_t angle, int32_t *c, int32_t *s) {\n"
        + "  const uint32_t u = (uint32_t) angle;\n"
        + "  const uint32_t r = u & 0x3FFFFFFFu;\n"
        + "  const int32_t sr = fx_quarter(r);\n"
        + "  const int32_t cr = fx_quarter(0x40000000u - r);\n"
        + "  switch (u >> 30) {\n"
        + "  case 0u: *c = cr; *s = sr; break;\n"
        + "  case 1u: *c = -sr; *s = cr; break;\n"
        + "  case 2u: *c = -cr; *s = -sr; break;\n"
        + "  default: *c = sr; *s = -cr; break;\n"
        + "  }\n"
        + "}\n"
    )


def status_contract(macro: str, wheels: int, bound: int) -> str:
    """The ACSL contract of ``<api>_step``'s status, for the header (a C compiler reads a
    comment): a nonzero status leaves every voltage and ``s`` at 0; status 0 gives voltages
    within ``+-bound`` (the voltage limit in the voltage's Q format). ``omni-toolbox export
    --prove`` (:mod:`omni_toolbox.prove`) has Frama-C Eva prove both at every call."""
    zero = [f"voltage[{i}] == 0" for i in range(wheels)] + [f"s[{i}] == 0" for i in range(3)]
    within = [f"-{bound} <= voltage[{i}] <= {bound}" for i in range(wheels)]
    join = "\n      && "
    return (
        "/* The status contract in ACSL (Frama-C; `omni-toolbox export --prove` proves it). */\n"
        f"/*@ ensures refused: \\result != {macro}_OK\n      ==> {join.join(zero)};\n"
        f"    ensures within_limit: \\result == {macro}_OK\n      ==> {join.join(within)};\n"
        "*/\n"
    )
