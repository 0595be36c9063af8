"""The paper's route to eq. (9), step by step: Newton (1), wheel geometry (2)-(3),
rotation and (4), kinematics (5), the DC motor (6)-(8) and the assembled model (9).

One call, :func:`derive`, returns a frozen :class:`SymbolicModel`; nothing has to
be called in a set order. Sign conventions and vector orders are those of
:mod:`omni_toolbox.conventions`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import sympy as sp
from sympy import ImmutableMatrix as Matrix

from derivation._algebra import trig_reduce, vanishes
from derivation.layout import (
    PAPER_WHEEL_ANGLES,
    angles_from_degrees,
    exact_angles,
    has_symmetric_layout_exact,
    is_paper_layout,
    layout_orientation,
)
from derivation.symbols import RobotSymbols, robot_symbols
from omni_toolbox.exceptions import ParameterError

__all__ = [
    "PAPER_WHEEL_ANGLES",
    "ClosedForms",
    "Equation",
    "SymbolicModel",
    "angles_from_degrees",
    "derive",
    "has_symmetric_layout_exact",
    "is_paper_layout",
    "layout_orientation",
]


@dataclass(frozen=True, slots=True)
class Equation:
    """One derived equation ``lhs = form = rhs``, tagged with the paper's number.

    Attributes
    ----------
    number : int
        The paper's equation number.
    title : str
        What the equation says, in a few words.
    lhs : sympy expression or matrix
    form : sympy expression or matrix
        The right-hand side in the paper's structured form (an unevaluated
        product of named matrices, e.g. ``H R B_k f``), for display.
    rhs : sympy expression or matrix
        The right-hand side worked out entry by entry.
    """

    number: int
    title: str
    lhs: sp.Basic
    form: sp.Basic
    rhs: sp.Basic

    @property
    def tag(self) -> str:
        """The equation number as printed in the paper, ``"(9)"``."""
        return f"({self.number})"

    @property
    def relation(self) -> sp.Eq:
        """``lhs = rhs`` as an unevaluated :class:`sympy.Eq`."""
        return sp.Eq(self.lhs, self.rhs, evaluate=False)


@dataclass(frozen=True, slots=True)
class ClosedForms:
    """The closed forms of eq. (9) for a symmetric three-wheel layout (the paper's).

    They hold for drive directions 120 deg apart in either order
    (:func:`has_symmetric_layout_exact`); the paper has ``d_k = 2 pi k/3``.
    ``a_1 ... b_2`` are symbols; ``values`` maps each to its expression.

    Attributes
    ----------
    a_1, a_2, b_1, b_2 : sympy.Symbol
        The coefficients of eq. (9).
    values : Mapping[sympy.Symbol, sympy.Expr]
        ``a_1 = -3 n^2 K_t K_b / (2 R_w^2 M_t R_a)``,
        ``a_2 = -3 n^2 K_t K_b L^2 / (R_w^2 I_z R_a)``,
        ``b_1 = n K_t / (2 R_w M_t R_a)``, ``b_2 = n K_t L / (R_w I_z R_a)``.
    A_w, B_w : sympy.ImmutableMatrix
        ``diag(a_1, a_1, a_2)`` and ``B_w(theta)`` written with ``b_1``, ``b_2``.
    T : sympy.ImmutableMatrix
        ``T(theta)`` of eq. (5): column ``k`` is
        ``[2 cos(theta + d_k), 2 sin(theta + d_k), 1/L] / 3``.
    det_B_w : sympy.Expr
        ``+-3 sqrt3 n^3 K_t^3 L / (2 I_z M_t^2 R_a^3 R_w^3)``, independent of theta:
        ``+`` for wheels counter-clockwise (the paper's), ``-`` for clockwise
        (:func:`layout_orientation`); never zero.
    B_w_inverse : sympy.ImmutableMatrix
        Row ``k``: ``[cos(theta + d_k) / (3 b_1), sin(theta + d_k) / (3 b_1), 1 / (3 b_2)]``.
    """

    a_1: sp.Symbol
    a_2: sp.Symbol
    b_1: sp.Symbol
    b_2: sp.Symbol
    values: Mapping[sp.Symbol, sp.Expr]
    A_w: Matrix
    B_w: Matrix
    T: Matrix
    det_B_w: sp.Expr  # noqa: N815 - the paper's name
    B_w_inverse: Matrix

    def substitute(self, expr: sp.Basic) -> sp.Basic:
        """``expr`` with ``a_1 ... b_2`` replaced by their values in the physical parameters."""
        return expr.xreplace(dict(self.values))


@dataclass(frozen=True, slots=True)
class SymbolicModel:
    """Everything the paper's route derives, for one wheel layout.

    Attributes
    ----------
    symbols : RobotSymbols
    wheel_angles : tuple of sympy.Expr
        Exact drive-direction angles ``d_i``, rad.
    equations : Mapping[int, Equation]
        Eqs. (1)-(9) keyed by their number.
    H, R, B_k, T, A_w, B_w : sympy.ImmutableMatrix
        ``H`` of (1), ``R(theta)`` of (4), ``B_k`` of (3), ``T(theta)`` of (5),
        ``A_w`` and ``B_w(theta)`` of (9).
    force_gain, damping_gain : sympy.Expr
        The coefficients of eq. (8): ``f = force_gain u - (damping_gain R_w) omega``, i.e.
        ``n K_t / (R_w R_a)`` [N/V] and ``n^2 K_t K_b / (R_a R_w^2)`` [N s/m].
    closed : ClosedForms or None
        The closed forms ``a_1, a_2, b_1, b_2`` etc. for a symmetric three-wheel
        layout; ``None`` for any other layout, where they do not exist.
    """

    symbols: RobotSymbols
    wheel_angles: tuple[sp.Expr, ...]
    equations: Mapping[int, Equation]
    H: Matrix
    R: Matrix
    B_k: Matrix
    T: Matrix
    A_w: Matrix
    B_w: Matrix
    force_gain: sp.Expr
    damping_gain: sp.Expr
    closed: ClosedForms | None

    @property
    def n_wheels(self) -> int:
        """Number of wheels."""
        return len(self.wheel_angles)

    @property
    def is_paper_layout(self) -> bool:
        """Whether the wheels are the paper's ``(0, 2 pi/3, 4 pi/3)`` (modulo 2 pi)."""
        return is_paper_layout(self.wheel_angles)


def _wheel_matrix(symbols: RobotSymbols, angles: Sequence[sp.Expr]) -> tuple[Matrix, Matrix]:
    """Eqs. (2)-(3): the body-frame force components and ``B_k``."""
    f = Matrix(symbols.forces)
    components = Matrix(
        [
            sum((fi * sp.cos(d) for fi, d in zip(f, angles, strict=True)), sp.Integer(0)),
            sum((fi * sp.sin(d) for fi, d in zip(f, angles, strict=True)), sp.Integer(0)),
            sum((symbols.L * fi for fi in f), sp.Integer(0)),
        ]
    )
    # B_k is read off (2) as the Jacobian of the body force in the wheel forces.
    return components, Matrix(components.jacobian(list(f)))


def _rotation(theta: sp.Symbol) -> Matrix:
    """``R(theta)`` of eq. (4): the body-to-world rotation about z."""
    c, s = sp.cos(theta), sp.sin(theta)
    return Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _reducer(angles: Sequence[sp.Expr]) -> Callable[[sp.MatrixBase], Matrix]:
    """Entry-wise :func:`trig_reduce` for exact layouts; only ``expand`` for symbolic angles.

    With symbolic wheel angles the entries are large rational functions of
    their sines and cosines; they serve lambdify, and reducing them would take
    minutes for four wheels.
    """
    symbolic = any(angle.free_symbols for angle in angles)
    simplify: Callable[[sp.Expr], sp.Expr] = (lambda x: x) if symbolic else trig_reduce

    def reduce(matrix: sp.MatrixBase) -> Matrix:
        return Matrix(matrix.applyfunc(simplify))

    return reduce


def _inverse(matrix: sp.MatrixBase, reduce: Callable[[sp.MatrixBase], Matrix]) -> sp.MatrixBase:
    """``adj(M) / det(M)``: ``M.inv()`` without its ``simplify``-based invertibility test.

    The adjugate and the determinant are reduced separately, which keeps the
    quotient small. :func:`derive` has already rejected rank-deficient layouts.
    """
    determinant = reduce(Matrix([matrix.det(method="berkowitz")]))[0]
    return reduce(matrix.adjugate()) / determinant


def _motor(symbols: RobotSymbols) -> dict[int, Equation]:
    """Eqs. (6)-(8): DC motor, gearbox and traction force at the rim."""
    s = symbols
    tau_m = s.K_t / s.R_a * s.voltage - s.K_t * s.K_b / s.R_a * s.motor_speed
    eq6 = Equation(
        6, "DC motor torque (steady current, no inductance)", s.motor_torque, tau_m, tau_m
    )
    # The gearbox multiplies the torque by n at the wheel and the wheel speed by n at the motor.
    traction = s.n * s.motor_torque / s.R_w
    eq7 = Equation(
        7, "traction force at the rim, through a gear ratio n", s.force, traction, traction
    )
    eq8_rhs = sp.expand(
        traction.subs(s.motor_torque, tau_m).subs(s.motor_speed, s.n * s.wheel_speed)
    )
    eq8 = Equation(
        8, "traction force per wheel from its voltage and speed", s.force, eq8_rhs, eq8_rhs
    )
    return {6: eq6, 7: eq7, 8: eq8}


def _closed_forms(symbols: RobotSymbols, angles: Sequence[sp.Expr]) -> ClosedForms:
    s = symbols
    a_1, a_2, b_1, b_2 = sp.symbols("a_1 a_2 b_1 b_2", real=True)
    gain = s.n**2 * s.K_t * s.K_b / (s.R_a * s.R_w**2)
    values = {
        a_1: -3 * gain / (2 * s.M_t),
        a_2: -3 * gain * s.L**2 / s.I_z,
        b_1: s.n * s.K_t / (2 * s.R_w * s.M_t * s.R_a),
        b_2: s.n * s.K_t * s.L / (s.R_w * s.I_z * s.R_a),
    }
    theta = s.theta
    heading = [sp.expand_trig(theta + d) for d in angles]
    columns = [(sp.expand_trig(sp.cos(h)), sp.expand_trig(sp.sin(h))) for h in heading]
    B_w = Matrix(
        [[2 * b_1 * c for c, _ in columns], [2 * b_1 * si for _, si in columns], [b_2] * 3]
    )
    T = Matrix(
        [[2 * c / 3 for c, _ in columns], [2 * si / 3 for _, si in columns], [1 / (3 * s.L)] * 3]
    )
    inverse = Matrix([[c / (3 * b_1), si / (3 * b_1), 1 / (3 * b_2)] for c, si in columns])
    det = (
        layout_orientation(angles)
        * 3
        * sp.sqrt(3)
        * s.n**3
        * s.K_t**3
        * s.L
        / (2 * s.I_z * s.M_t**2 * s.R_a**3 * s.R_w**3)
    )
    return ClosedForms(
        a_1=a_1,
        a_2=a_2,
        b_1=b_1,
        b_2=b_2,
        values=MappingProxyType(values),
        A_w=Matrix(sp.diag(a_1, a_1, a_2)),
        B_w=B_w,
        T=T,
        det_B_w=det,
        B_w_inverse=inverse,
    )


def derive(*, wheel_angles: Sequence[object] = PAPER_WHEEL_ANGLES) -> SymbolicModel:
    """Derive eqs. (1)-(9) along the paper's route for any layout of ``n >= 3`` wheels.

    Parameters
    ----------
    wheel_angles : sequence of float or sympy.Expr, optional
        Drive direction ``d_i`` of each wheel in the body frame, rad. Floats that
        are the nearest doubles to ``(p/q) pi`` (``q <= 720``) become exact
        multiples of pi; SymPy symbols give a model for a symbolic layout.
        Default: the paper's ``(0, 2 pi/3, 4 pi/3)``.

    Returns
    -------
    SymbolicModel

    Raises
    ------
    ParameterError, ParameterTypeError
        If fewer than three angles are given, an angle is not a real number,
        or the layout cannot produce every body force and torque (rank of ``B_k`` < 3).

    Examples
    --------
    >>> model = derive()
    >>> model.closed.substitute(model.closed.A_w) == model.A_w
    True
    """
    angles = exact_angles(wheel_angles)
    _reduce = _reducer(angles)
    exact = not any(angle.free_symbols for angle in angles)
    # The worked-out right-hand sides are for reading; with symbolic angles they would be huge.
    _expand = _reduce if not exact else lambda m: Matrix(m.applyfunc(sp.expand))
    s = robot_symbols(len(angles))
    f = Matrix(s.forces)
    acceleration = Matrix(s.acceleration)
    velocity = Matrix(s.velocity)
    voltages = Matrix(s.voltages)

    # (1) Newton and Euler in the world frame.
    H = Matrix(sp.diag(1 / s.M_t, 1 / s.M_t, 1 / s.I_z))
    world_force = Matrix(s.world_force)
    eq1 = Equation(
        1,
        "Newton's law in the world frame",
        acceleration,
        sp.MatMul(H, world_force, evaluate=False),
        H * world_force,
    )

    # (2)-(3) wheel forces to body force and torque.
    components, B_k = _wheel_matrix(s, angles)
    gram = _reduce(B_k * B_k.T)
    # The rank test needs exact angles; a symbolic layout is checked when it is evaluated.
    if exact and vanishes(gram.det()):
        raise ParameterError(
            f"wheel_angles {angles!r} give a rank-deficient B_k (eq. (3)): the wheels cannot "
            "produce every body force and torque; expected drive directions that span the plane"
        )
    body_force = Matrix(s.body_force)
    eq2 = Equation(
        2,
        "body force and torque from the wheel traction forces",
        body_force,
        components,
        components,
    )
    eq3 = Equation(
        3, "the wheel matrix B_k", body_force, sp.MatMul(B_k, f, evaluate=False), B_k * f
    )

    # Rotation to the world frame, then (4).
    R = _rotation(s.theta)
    world_wheel = Matrix(R * B_k)
    eq4_rhs = _expand(H * world_wheel * f)
    eq4 = Equation(
        4,
        "world acceleration from the wheel forces",
        acceleration,
        sp.MatMul(H, R, B_k, f, evaluate=False),
        eq4_rhs,
    )

    # (5) kinematics: rim speeds R_w omega = (R B_k)^T P_w', inverted. Since R^{-1} = R^T,
    # ((R B_k)^T)^{-1} = R (B_k^T)^{-1}, and the least-squares inverse for n > 3 wheels,
    # (R B_k B_k^T R^T)^{-1} R B_k, is R (B_k B_k^T)^{-1} B_k: only the theta-free B_k is
    # inverted, which keeps T small. proofs.prove_kinematics_inverse checks the result.
    inverse = _inverse(B_k.T, _reduce) if len(angles) == 3 else _inverse(gram, _reduce) * B_k
    T = _reduce(R * inverse)
    rim = Matrix(s.wheel_speeds) * s.R_w
    eq5 = Equation(
        5,
        "kinematics: world velocity from the wheel speeds",
        velocity,
        sp.MatMul(T, rim, evaluate=False),
        _expand(T * rim),
    )

    # (6)-(8) the motors, then (9): substitute (8) with the wheel speeds of (5) into (4).
    motor = _motor(s)
    wheel_speed = (world_wheel.T * velocity) / s.R_w
    f_of_state = Matrix(
        [
            motor[8].rhs.subs({s.voltage: u, s.wheel_speed: w})
            for u, w in zip(voltages, wheel_speed, strict=True)
        ]
    )
    accel = H * world_wheel * f_of_state
    A_w = _reduce(accel.jacobian(list(velocity)))
    B_w = _reduce(accel.jacobian(list(voltages)))
    eq9 = Equation(
        9,
        "the robot model",
        acceleration,
        sp.MatAdd(
            sp.MatMul(A_w, velocity, evaluate=False),
            sp.MatMul(B_w, voltages, evaluate=False),
            evaluate=False,
        ),
        _expand(A_w * velocity + B_w * voltages),
    )

    force_gain = sp.expand(motor[8].rhs).coeff(s.voltage)
    damping_gain = -sp.expand(motor[8].rhs).coeff(s.wheel_speed) / s.R_w
    equations = {1: eq1, 2: eq2, 3: eq3, 4: eq4, 5: eq5, **motor, 9: eq9}
    return SymbolicModel(
        symbols=s,
        wheel_angles=angles,
        equations=MappingProxyType(dict(sorted(equations.items()))),
        H=H,
        R=R,
        B_k=B_k,
        T=T,
        A_w=A_w,
        B_w=B_w,
        force_gain=force_gain,
        damping_gain=damping_gain,
        closed=_closed_forms(s, angles) if has_symmetric_layout_exact(angles) else None,
    )
