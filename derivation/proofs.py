"""Symbolic proofs about eqs. (1)-(9). Each returns ``None`` or raises :class:`ProofError`.

Every identity is decided exactly by :func:`derivation._algebra.vanishes`
(polynomial reduction modulo ``sin^2 + cos^2 = 1``), not by ``simplify``.
:data:`PROOFS` lists them with the equation each supports;
:func:`applicable_proofs` picks those that hold for a given layout.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from derivation._algebra import matrix_vanishes, vanishes
from derivation.kane import KaneModel, derive_kane
from derivation.model import ClosedForms, SymbolicModel
from omni_toolbox.exceptions import NotApplicableError, ProofError

__all__ = [
    "PROOFS",
    "Proof",
    "ProofError",
    "applicable_proofs",
    "has_scalar_gram",
    "prove_B_w_inverse",
    "prove_closed_forms",
    "prove_constant_damping",
    "prove_det_B_w",
    "prove_kinematics_inverse",
    "prove_matrix_formulas",
    "prove_motor_law",
    "prove_paper_printed_forms",
    "prove_rotation",
    "prove_routes_agree",
    "prove_wheel_geometry",
    "prove_wheel_gram",
]


def _require_zero(equation: int, statement: str, difference: sp.MatrixBase | sp.Expr) -> None:
    """Raise :class:`ProofError` with the first entry of ``difference`` that is not 0."""
    if isinstance(difference, sp.MatrixBase):
        failures = matrix_vanishes(difference)
        if failures:
            index, value = failures[0]
            row, col = divmod(index, difference.shape[1])
            raise ProofError(equation, f"{statement} (entry [{row}, {col}])", value)
    elif not vanishes(difference):
        raise ProofError(equation, statement, difference)


def _closed(model: SymbolicModel, proof: str) -> ClosedForms:
    if model.closed is None:
        raise NotApplicableError(
            f"{proof} needs three wheels 120 deg apart (the paper's layout up to a rotation "
            f"or a mirror), got wheel_angles {model.wheel_angles!r}"
        )
    return model.closed


def _square(model: SymbolicModel, proof: str) -> None:
    if model.n_wheels != 3:
        raise NotApplicableError(
            f"{proof} needs a square B_w (3 wheels), got {model.n_wheels} wheel angles"
        )


def has_scalar_gram(model: SymbolicModel) -> bool:
    """Whether ``B_k B_k^T = diag(n/2, n/2, n L^2)``: the layout of :func:`prove_wheel_gram`."""
    angles = model.wheel_angles
    sums = [
        sum((f(k * d) for d in angles), sp.Integer(0)) for k in (1, 2) for f in (sp.cos, sp.sin)
    ]
    return all(vanishes(total) for total in sums)


def prove_wheel_geometry(model: SymbolicModel) -> None:
    """Eqs. (2)-(3): ``[f_x, f_y, M] = B_k f``, column ``i`` of ``B_k`` = ``[cos d_i, sin d_i, L]``.

    Each column's first two entries form a unit vector (the drive direction)
    and its third is the moment arm ``L`` of every wheel.
    """
    s = model.symbols
    _require_zero(3, "(2) = B_k f", model.equations[2].rhs - model.B_k * sp.Matrix(s.forces))
    for i, angle in enumerate(model.wheel_angles):
        column = model.B_k[:, i]
        expected = sp.Matrix([sp.cos(angle), sp.sin(angle), s.L])
        _require_zero(
            2, f"column {i + 1} of B_k = [cos d_{i + 1}, sin d_{i + 1}, L]", column - expected
        )
        _require_zero(2, f"|drive direction {i + 1}| = 1", column[0] ** 2 + column[1] ** 2 - 1)


def prove_rotation(model: SymbolicModel) -> None:
    """Eq. (4): ``R(theta)`` is a rotation, ``R R^T = I`` and ``det R = 1``."""
    R = model.R
    _require_zero(4, "R R^T = I", R * R.T - sp.eye(3))
    _require_zero(4, "det R = 1", R.det() - 1)


def prove_kinematics_inverse(model: SymbolicModel) -> None:
    """Eq. (5): ``T(theta) (R B_k)^T = I``, so ``T`` inverts the rim-speed map.

    For three wheels ``T`` is then the inverse of ``(R B_k)^T``; for more
    wheels it is a left inverse (the least-squares one by construction).
    """
    world = model.R * model.B_k
    _require_zero(5, "T(theta) (R B_k)^T = I", model.T * world.T - sp.eye(3))


def prove_motor_law(model: SymbolicModel) -> None:
    """Eqs. (6)-(8): the motor law, the gear and the rim.

    * (6) follows from the armature circuit ``u = R_a i + K_b omega_m`` and ``tau_m = K_t i``;
    * (7) conserves power: ``f (R_w omega) = tau_m omega_m`` with ``omega_m = n omega``;
    * (8) is ``f = n K_t/(R_w R_a) u - n^2 K_t K_b/(R_w R_a) omega``.
    """
    s = model.symbols
    eq6, eq7, eq8 = (model.equations[k] for k in (6, 7, 8))
    current = sp.solve(
        sp.Eq(s.voltage, s.R_a * sp.Symbol("i") + s.K_b * s.motor_speed), sp.Symbol("i")
    )[0]
    _require_zero(6, "tau_m = K_t i with u = R_a i + K_b omega_m", eq6.rhs - s.K_t * current)
    power = eq7.rhs * s.R_w * s.wheel_speed - s.motor_torque * s.n * s.wheel_speed
    _require_zero(7, "f R_w omega = tau_m omega_m (omega_m = n omega)", power)
    expected = (
        s.n * s.K_t / (s.R_w * s.R_a) * s.voltage
        - s.n**2 * s.K_t * s.K_b / (s.R_w * s.R_a) * s.wheel_speed
    )
    _require_zero(8, "f = n K_t/(R_w R_a) u - n^2 K_t K_b/(R_w R_a) omega", eq8.rhs - expected)


def prove_matrix_formulas(model: SymbolicModel) -> None:
    """Eq. (9) against the general formulas used by :mod:`omni_toolbox.model`.

    ``A_w = -(n^2 K_t K_b / (R_a R_w^2)) H R B_k B_k^T R^T`` and
    ``B_w = (n K_t / (R_w R_a)) H R B_k``.
    """
    s = model.symbols
    world = model.R * model.B_k
    damping = s.n**2 * s.K_t * s.K_b / (s.R_a * s.R_w**2)
    force = s.n * s.K_t / (s.R_w * s.R_a)
    _require_zero(
        9,
        "A_w = -(n^2 K_t K_b/(R_a R_w^2)) H R B_k B_k^T R^T",
        model.A_w + damping * model.H * world * world.T,
    )
    _require_zero(9, "B_w = (n K_t/(R_w R_a)) H R B_k", model.B_w - force * model.H * world)


def prove_wheel_gram(model: SymbolicModel) -> None:
    """Eq. (9): ``B_k B_k^T = diag(n/2, n/2, n L^2)`` (``diag(3/2, 3/2, 3 L^2)`` for the paper).

    Holds for equally spaced wheels (``sum exp(i d) = sum exp(2 i d) = 0``).
    """
    count = model.n_wheels
    expected = sp.diag(sp.Rational(count, 2), sp.Rational(count, 2), count * model.symbols.L**2)
    _require_zero(
        9,
        f"B_k B_k^T = diag({count}/2, {count}/2, {count} L^2)",
        model.B_k * model.B_k.T - expected,
    )


def prove_constant_damping(model: SymbolicModel) -> None:
    """Eq. (9): ``A_w`` does not depend on theta and is diagonal (follows from the wheel Gram)."""
    _require_zero(9, "dA_w/dtheta = 0", model.A_w.diff(model.symbols.theta))
    off_diagonal = model.A_w - sp.diag(*[model.A_w[i, i] for i in range(3)])
    _require_zero(9, "A_w is diagonal", off_diagonal)


def prove_closed_forms(model: SymbolicModel) -> None:
    """Eqs. (5), (9): ``A_w = diag(a_1, a_1, a_2)``, ``B_w`` and ``T`` in closed form."""
    closed = _closed(model, "prove_closed_forms")
    _require_zero(9, "A_w = diag(a_1, a_1, a_2)", model.A_w - closed.substitute(closed.A_w))
    _require_zero(9, "B_w = closed form in b_1, b_2", model.B_w - closed.substitute(closed.B_w))
    _require_zero(5, "T = closed form", model.T - closed.T)


def prove_det_B_w(model: SymbolicModel) -> None:
    """Eq. (9): ``det B_w = +-3 sqrt3 n^3 K_t^3 L / (2 I_z M_t^2 R_a^3 R_w^3)``, never zero.

    The sign is the layout's orientation (``+`` counter-clockwise, the paper's).
    """
    closed = _closed(model, "prove_det_B_w")
    _require_zero(
        9,
        "det B_w = +-3 sqrt3 n^3 K_t^3 L/(2 I_z M_t^2 R_a^3 R_w^3)",
        model.B_w.det() - closed.det_B_w,
    )
    if not closed.det_B_w.is_nonzero:
        raise ProofError(9, "det B_w != 0 for positive parameters", closed.det_B_w)


def prove_B_w_inverse(model: SymbolicModel) -> None:
    """Eq. (35): the closed form of ``B_w^{-1}``.

    Row ``k`` is ``[cos(theta + d_k)/(3 b_1), sin(theta + d_k)/(3 b_1), 1/(3 b_2)]``.
    """
    closed = _closed(model, "prove_B_w_inverse")
    inverse = closed.substitute(closed.B_w_inverse)
    _require_zero(9, "B_w B_w^{-1} = I (closed form)", model.B_w * inverse - sp.eye(3))
    _require_zero(9, "B_w^{-1} B_w = I (closed form)", inverse * model.B_w - sp.eye(3))


def prove_paper_printed_forms(model: SymbolicModel) -> None:
    """Eqs. (2), (3), (5), (9) as printed (``docs/paper_equations.md``), for the paper's layout."""
    if not model.is_paper_layout:
        raise NotApplicableError(
            f"prove_paper_printed_forms needs the paper's wheel_angles (0, 2 pi/3, 4 pi/3), "
            f"got {model.wheel_angles!r}"
        )
    closed = _closed(model, "prove_paper_printed_forms")
    s = model.symbols
    c, si = sp.cos(s.theta), sp.sin(s.theta)
    r3 = sp.sqrt(3)
    f1, f2, f3 = s.forces
    sin30, cos30 = sp.sin(sp.pi / 6), sp.cos(sp.pi / 6)
    printed_2 = sp.Matrix(
        [
            f1 * sp.cos(0) - f2 * sin30 - f3 * sin30,
            f1 * sp.sin(0) + f2 * cos30 - f3 * cos30,
            s.L * (f1 + f2 + f3),
        ]
    )
    _require_zero(2, "(2) as printed", model.equations[2].rhs - printed_2)
    printed_3 = sp.Matrix([[1, -sin30, -sin30], [0, cos30, -cos30], [s.L, s.L, s.L]])
    _require_zero(3, "B_k as printed", model.B_k - printed_3)
    printed_5 = (
        sp.Matrix(
            [
                [2 * c, -c - r3 * si, -c + r3 * si],
                [2 * si, -si + r3 * c, -si - r3 * c],
                [1 / s.L] * 3,
            ]
        )
        / 3
    )
    _require_zero(5, "T(theta) as printed", model.T - printed_5)
    b_1, b_2 = closed.b_1, closed.b_2
    printed_9 = sp.Matrix(
        [
            [2 * b_1 * c, -b_1 * c - r3 * b_1 * si, -b_1 * c + r3 * b_1 * si],
            [2 * b_1 * si, -b_1 * si + r3 * b_1 * c, -b_1 * si - r3 * b_1 * c],
            [b_2] * 3,
        ]
    )
    _require_zero(9, "B_w(theta) as printed", model.B_w - closed.substitute(printed_9))
    k_values = range(3)
    printed_inverse = sp.Matrix(
        [
            [
                sp.cos(s.theta + 2 * sp.pi * k / 3) / (3 * b_1),
                sp.sin(s.theta + 2 * sp.pi * k / 3) / (3 * b_1),
                1 / (3 * b_2),
            ]
            for k in k_values
        ]
    )
    _require_zero(9, "B_w^{-1} as printed", closed.B_w_inverse - printed_inverse)


def prove_routes_agree(model: SymbolicModel, *, kane: KaneModel | None = None) -> None:
    """Eqs. (1), (4), (5), (9): the paper's route equals Kane's method (:mod:`derivation.kane`).

    * (1) Kane's mass matrix is ``H^{-1}``;
    * (4) Kane's acceleration under wheel forces ``f`` is ``H R B_k f``;
    * (5) the contact-point speeds along the drive directions are ``(R B_k)^T P_w'``;
    * (9) Kane's acceleration under the motor voltages is ``A_w P_w' + B_w U_C``.
    """
    s = model.symbols
    if kane is None:
        kane = derive_kane(wheel_angles=model.wheel_angles, symbols=s)
    velocity, voltages, forces = sp.Matrix(s.velocity), sp.Matrix(s.voltages), sp.Matrix(s.forces)
    world = model.R * model.B_k
    _require_zero(1, "Kane mass matrix = H^{-1}", kane.mass_matrix - model.H.inv())
    _require_zero(
        4, "Kane P_w''(f) = H R B_k f", kane.force_acceleration - model.H * world * forces
    )
    _require_zero(5, "Kane rim speeds = (R B_k)^T P_w'", kane.rim_speeds - world.T * velocity)
    _require_zero(
        9,
        "Kane P_w'' = A_w P_w' + B_w U_C",
        kane.acceleration - (model.A_w * velocity + model.B_w * voltages),
    )


@dataclass(frozen=True, slots=True)
class Proof:
    """A proof function, the equations it supports and when it applies."""

    name: str
    equations: tuple[int, ...]
    statement: str
    function: Callable[[SymbolicModel], None]
    applies: Callable[[SymbolicModel], bool]


def _always(model: SymbolicModel) -> bool:
    return True


PROOFS: tuple[Proof, ...] = (
    Proof(
        "routes_agree",
        (1, 4, 5, 9),
        "paper's route = Kane's method (H^{-1}, H R B_k f, rim speeds, A_w P' + B_w U_C)",
        prove_routes_agree,
        _always,
    ),
    Proof(
        "paper_printed_forms",
        (2, 3, 5, 9),
        "(2), B_k, T, B_w, B_w^{-1} equal the forms printed in the paper",
        prove_paper_printed_forms,
        lambda m: m.is_paper_layout,
    ),
    Proof(
        "wheel_geometry",
        (2, 3),
        "(2) = B_k f; column i of B_k = [cos d_i, sin d_i, L], unit drive direction",
        prove_wheel_geometry,
        _always,
    ),
    Proof("rotation", (4,), "R R^T = I and det R = 1", prove_rotation, _always),
    Proof("kinematics_inverse", (5,), "T(theta) (R B_k)^T = I", prove_kinematics_inverse, _always),
    Proof(
        "motor_law",
        (6, 7, 8),
        "(6) from the armature circuit, (7) power balance, (8) = (6) into (7)",
        prove_motor_law,
        _always,
    ),
    Proof(
        "matrix_formulas",
        (9,),
        "A_w = -(n^2 K_t K_b/(R_a R_w^2)) H R B_k B_k^T R^T, B_w = (n K_t/(R_w R_a)) H R B_k",
        prove_matrix_formulas,
        _always,
    ),
    Proof(
        "wheel_gram", (9,), "B_k B_k^T = diag(n/2, n/2, n L^2)", prove_wheel_gram, has_scalar_gram
    ),
    Proof(
        "constant_damping",
        (9,),
        "A_w is constant and diagonal",
        prove_constant_damping,
        has_scalar_gram,
    ),
    Proof(
        "closed_forms",
        (5, 9),
        "A_w = diag(a_1, a_1, a_2), B_w(theta) and T(theta) in closed form",
        prove_closed_forms,
        lambda m: m.closed is not None,
    ),
    Proof(
        "det_B_w",
        (9,),
        "det B_w = +-3 sqrt3 n^3 K_t^3 L/(2 I_z M_t^2 R_a^3 R_w^3) != 0",
        prove_det_B_w,
        lambda m: m.closed is not None,
    ),
    Proof(
        "B_w_inverse",
        (9,),
        "B_w^{-1} row k = [cos(theta + d_k)/(3 b_1), sin(theta + d_k)/(3 b_1), 1/(3 b_2)]",
        prove_B_w_inverse,
        lambda m: m.closed is not None,
    ),
)
"""Every proof about eqs. (1)-(9), in the order :mod:`derivation.checks` runs them."""


def applicable_proofs(model: SymbolicModel) -> tuple[Proof, ...]:
    """The proofs of :data:`PROOFS` whose statement is about ``model``'s layout."""
    return tuple(proof for proof in PROOFS if proof.applies(model))
