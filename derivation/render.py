"""The derived equations as text, LaTeX and Markdown, each tagged with the paper's number."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal

import sympy as sp

from derivation.checks import CheckReport
from derivation.ismc import IsmcDerivation
from derivation.model import Equation, SymbolicModel

__all__ = ["equation_latex", "latex_document", "markdown_document", "report_lines", "text"]

_MODEL = "Robot model, eqs. (1)-(9)"
_ISMC = "Integral sliding mode control, eqs. (18)-(52)"


def _groups(model: SymbolicModel, ismc: IsmcDerivation) -> Iterable[tuple[str, Iterable[Equation]]]:
    return ((_MODEL, model.equations.values()), (_ISMC, ismc.equations.values()))


def _closed_forms(model: SymbolicModel) -> list[tuple[sp.Basic, sp.Expr]]:
    """``(symbol, value)`` of the closed forms of (9); empty unless three wheels 120 deg apart."""
    closed = model.closed
    if closed is None:
        return []
    rows: list[tuple[sp.Basic, sp.Expr]] = [
        (c, closed.values[c]) for c in (closed.a_1, closed.a_2, closed.b_1, closed.b_2)
    ]
    rows.append((sp.Symbol(r"\det B_w"), closed.det_B_w))
    return rows


def text(model: SymbolicModel, ismc: IsmcDerivation) -> str:
    """Every equation pretty-printed (ASCII) under its number, e.g. ``(9) the robot model``."""
    angles = ", ".join(sp.sstr(a) for a in model.wheel_angles)
    lines = [f"wheel angles d_i = ({angles}) rad"]
    for section, equations in _groups(model, ismc):
        lines += ["", section, "=" * len(section)]
        for equation in equations:
            lines += ["", f"{equation.tag} {equation.title}"]
            shown = sp.Eq(equation.lhs, equation.form, evaluate=False)
            lines.append(sp.pretty(shown, use_unicode=False, wrap_line=False))
        if section == _MODEL and model.closed is not None:
            lines += ["", "closed forms of (9):"]
            for symbol, value in _closed_forms(model):
                name = "det B_w" if str(symbol).startswith("\\") else str(symbol)
                lines.append(f"  {name} = {sp.sstr(value)}")
    return "\n".join(lines) + "\n"


def equation_latex(equation: Equation, names: dict[sp.Symbol, str] | None = None) -> str:
    """``lhs = form = rhs \\tag{n}`` in LaTeX, for ``IPython.display.Math``."""
    return f"{_equation_latex(equation, names or {})} \\tag{{{equation.number}}}"


def report_lines(report: CheckReport) -> list[str]:
    """The results of :func:`~derivation.checks.run_checks`: ``(n) ok``, then one line per check."""
    lines = [f"wheel angles d_i = ({', '.join(report.wheel_angles)}) rad"]
    for number in report.equations:
        results = report.for_equation(number)
        lines.append(f"({number}) {'ok' if all(r.passed for r in results) else 'FAILED'}")
        for result in results:
            mark = "ok" if result.passed else "FAILED"
            detail = f": {result.detail}" if result.detail else ""
            lines.append(f"    {result.kind:<7} {mark:<6} {result.name}{detail}")
    return lines


def _equation_latex(equation: Equation, names: dict[sp.Symbol, str]) -> str:
    parts = [equation.lhs, equation.form]
    if equation.form != equation.rhs:
        parts.append(equation.rhs)
    return " = ".join(sp.latex(part, symbol_names=names, mat_delim="[") for part in parts)


def _blocks(model: SymbolicModel, ismc: IsmcDerivation, kind: Literal["latex", "markdown"]) -> str:
    names = model.symbols.latex_names
    out: list[str] = []
    for section, equations in _groups(model, ismc):
        out.append(rf"\section*{{{section}}}" if kind == "latex" else f"## {section}")
        for equation in equations:
            body = _equation_latex(equation, names)
            number = equation.number
            if kind == "latex":
                out.append(
                    f"% {equation.tag} {equation.title}\n\\begin{{equation}}\n{body}\n"
                    f"\\tag{{{number}}}\\label{{eq:{number}}}\n\\end{{equation}}"
                )
            else:
                out.append(
                    f"**{equation.tag}** {equation.title}\n\n$$\n{body} \\tag{{{number}}}\n$$"
                )
        if section == _MODEL and model.closed is not None:
            rows = [f"{sp.latex(s)} = {sp.latex(v)}" for s, v in _closed_forms(model)]
            if kind == "latex":
                out.append(
                    "Closed forms of (9):\n\\begin{gather*}\n"
                    + r" \\" "\n".join(rows)
                    + "\n\\end{gather*}"
                )
            else:
                out.append("Closed forms of (9):\n\n" + "\n".join(f"$$\n{row}\n$$" for row in rows))
    return "\n\n".join(out)


def _angles_latex(model: SymbolicModel) -> str:
    return ", ".join(sp.latex(a) for a in model.wheel_angles)


def latex_document(model: SymbolicModel, ismc: IsmcDerivation) -> str:
    """A standalone LaTeX document (amsmath) with every equation, ``\\tag``-ged with its number."""
    return (
        "% Generated by omni-toolbox derive (derivation package, SymPy); do not edit.\n"
        "\\documentclass{article}\n\\usepackage{amsmath}\n\\begin{document}\n"
        f"Wheel angles $d_i = ({_angles_latex(model)})$ rad.\n\n"
        f"{_blocks(model, ismc, 'latex')}\n\\end{{document}}\n"
    )


def markdown_document(model: SymbolicModel, ismc: IsmcDerivation) -> str:
    """Markdown with one ``$$ ... \\tag{n} $$`` block per equation."""
    return (
        "<!-- Generated by omni-toolbox derive (derivation package, SymPy); do not edit. -->\n\n"
        f"# Derived equations\n\nWheel angles $d_i = ({_angles_latex(model)})$ rad.\n\n"
        f"{_blocks(model, ismc, 'markdown')}\n"
    )
