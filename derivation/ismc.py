"""The integral sliding mode theory of Sections III and IV.C, derived symbolically.

Eqs. (18)-(24) are worked out for one axis of the robot's error dynamics
(46), ``e'' = U + d`` with state ``x = [e, e']``; the same holds for x, y and
theta (eq. (34) decouples them). With ``s_0 = e'`` and the nominal PD law (47)
the general surface (23) becomes the paper's (49). Sign conventions are those
of :mod:`omni_toolbox.conventions`: ``e = P_des - P_w``, ``U = -K_p e - K_d e' - ...``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import sympy as sp

from derivation._algebra import vanishes
from derivation.model import Equation
from omni_toolbox.exceptions import ProofError

__all__ = [
    "ISMC_PROOFS",
    "IsmcDerivation",
    "derive_ismc",
    "prove_boundary_layer_pid",
    "prove_delayed_boundary_layer",
    "prove_ismc",
    "prove_nominal_error_dynamics",
    "prove_sampled_boundary_layer",
    "prove_sliding_dynamics",
    "prove_surface",
    "prove_transfer_function",
]


@dataclass(frozen=True, slots=True)
class IsmcDerivation:
    """Everything derived about the integral sliding mode controller of one axis.

    Attributes
    ----------
    t, tau, p, w : sympy.Symbol
        Time [s], integration variable [s], Laplace variable and frequency [rad/s].
    K_p, K_d, rho, Phi : sympy.Symbol
        PD gains of (47) [1/s^2, 1/s], switching gain of (50) [m/s^2 or rad/s^2] and
        boundary-layer width of (52) (all positive).
    e, d, U_1 : sympy.Expr
        ``e(t)``, ``d(t)`` and ``U_1(t)`` (applied undefined functions of ``t``).
    equations : Mapping[int, Equation]
        (18), (21), (22), (23), (24), (42), (47), (48), (49), (50), (52) keyed by number.
    z_s, s : sympy.Expr
        ``z_s(t)`` from (21)-(22) and ``s(t)`` from (23), as derived (not as printed).
    s_at_zero, s_dot : sympy.Expr
        ``s(0)`` and ``s'`` with (42), (47) and (48) substituted.
    nominal_error_dynamics : sympy.Expr
        The left side of ``e'' + K_d e' + K_p e = 0`` that holds when ``d = 0``.
    pid_gains : tuple of sympy.Expr
        The equivalent PID inside the boundary layer: gains on ``e'``, ``e``, ``int e``.
    pid_offset : sympy.Expr
        The constant the boundary-layer law adds, ``(rho/Phi)(K_d e(0) + e'(0))``.
    transfer_function : sympy.Expr
        ``E(p)/S(p)`` from (49) with zero initial conditions.
    peak_gain : sympy.Expr
        ``max_w |E/S (j w)| = 1/K_d``, reached at ``w = sqrt(K_p)``.
    sampled_pole : sympy.Expr
        ``1 - T_s rho/Phi``: one step of the boundary-layer dynamics under forward Euler.
    T_s : sympy.Symbol
        Sampling period [s].
    input_gain : sympy.Expr
        ``(ds_0/dx) B``, which (24) needs to be the identity (here 1).
    """

    t: sp.Symbol
    tau: sp.Symbol
    p: sp.Symbol
    w: sp.Symbol
    K_p: sp.Symbol
    K_d: sp.Symbol
    rho: sp.Symbol
    Phi: sp.Symbol
    T_s: sp.Symbol
    e: sp.Expr
    d: sp.Expr
    U_1: sp.Expr
    equations: Mapping[int, Equation]
    z_s: sp.Expr
    s: sp.Expr
    s_at_zero: sp.Expr
    s_dot: sp.Expr
    nominal_error_dynamics: sp.Expr
    pid_gains: tuple[sp.Expr, sp.Expr, sp.Expr]
    pid_offset: sp.Expr
    transfer_function: sp.Expr
    peak_gain: sp.Expr
    sampled_pole: sp.Expr
    input_gain: sp.Expr


def _integrate_from_zero(expr: sp.Expr, tau: sp.Symbol, t: sp.Symbol) -> sp.Expr:
    """``int_0^t expr dtau`` by linearity; derivative terms by the fundamental theorem of calculus.

    Faster than ``sympy.integrate`` on undefined functions, and the terms it
    cannot integrate stay as ``Integral(e(tau), (tau, 0, t))``, as printed in (49).
    """
    total = sp.Integer(0)
    for term in sp.Add.make_args(sp.expand(expr)):
        coefficient, rest = term.as_independent(tau, as_Add=False)
        if isinstance(rest, sp.Derivative) and rest.variables == (tau,):
            total += coefficient * (rest.expr.subs(tau, t) - rest.expr.subs(tau, 0))
        else:
            total += coefficient * sp.Integral(rest, (tau, 0, t))
    return total


def derive_ismc() -> IsmcDerivation:
    """Derive (18)-(24) and (47)-(52) for one axis of the robot's error dynamics (46)."""
    t, tau = sp.symbols("t tau", real=True)
    p = sp.Symbol("p")
    w = sp.Symbol("omega", positive=True)
    K_p, K_d, rho, Phi, T_s = sp.symbols("K_p K_d rho Phi T_s", positive=True)
    e_fn, d_fn, u1_fn = (
        sp.Function("e", real=True),
        sp.Function("d", real=True),
        sp.Function("U_1", real=True),
    )
    e, d, U_1 = e_fn(t), d_fn(t), u1_fn(t)
    e_dot, e_ddot = e.diff(t), e.diff(t, 2)
    e0, e0_dot = e.subs(t, 0), e_dot.subs(t, 0)

    # The axis as x' = f(x) + B (u + d_m), eq. (10)-(11): x = [e, e'], f = [e', 0], B = [0, 1].
    x = sp.Matrix([e, e_dot])
    f = sp.Matrix([e_dot, 0])
    B = sp.Matrix([0, 1])
    U_0 = -K_p * e - K_d * e_dot  # (47)
    s_0 = e_dot  # the sliding variable of the nominal design
    grad = sp.Matrix([[sp.diff(s_0, xi) for xi in x]])  # ds_0/dx

    # (21)-(22): z_s' = -(ds_0/dx)[f + B u_0], z_s(0) = -s_0(x(0)); integrate.
    z_dot = sp.expand((-grad * (f + B * U_0))[0])
    integrand = z_dot.subs(t, tau)
    z_s = -s_0.subs(t, 0) + _integrate_from_zero(integrand, tau, t)
    s = sp.expand(s_0 + z_s)  # (18)/(23)

    # (23) before the integral is worked out: s_0(x) - s_0(x(0)) - int (ds_0/dx)[f + B u_0].
    general_23 = s_0 - s_0.subs(t, 0) - sp.Integral(-integrand, (tau, 0, t))

    # (49) as printed, with (42) e'' = U + d and (48) U = U_0 + U_1.
    integral = sp.Integral(e.subs(t, tau), (tau, 0, t))
    printed_49 = e_dot + K_d * e + K_p * integral - K_d * e0 - e0_dot
    plant = {e_ddot: U_0 + U_1 + d}
    s_dot = sp.expand(s.diff(t).subs(plant))
    s_at_zero = s.subs(t, 0).doit()

    # Nominal case d = 0: s(0) = 0 and s' = U_1, so the equivalent control is U_1 = 0 and
    # e'' = U_0 from t = 0 on; the error is the PD response.
    nominal = sp.expand(e_ddot - (U_0 + U_1 + d).subs({U_1: 0, d: 0}))

    # (52) inside the boundary layer |s| <= Phi, sat(s/Phi) = s/Phi.
    U_bl = sp.expand(U_0 - rho * printed_49 / Phi)
    gains = (-U_bl.coeff(e_dot), -U_bl.coeff(e), -U_bl.coeff(integral))
    offset = sp.expand(U_bl + gains[0] * e_dot + gains[1] * e + gains[2] * integral)

    # Laplace transform of (49) with zero initial conditions: e' -> p E, int e -> E / p.
    E = sp.Symbol("E")
    S_of_E = printed_49.subs({e0: 0, e0_dot: 0}).subs({e_dot: p * E, integral: E / p}).subs(e, E)
    transfer = sp.factor(sp.cancel(E / S_of_E))

    equations = {
        18: Equation(
            18, "integral sliding surface", sp.Symbol("s"), sp.Symbol("s_0") + sp.Symbol("z_s"), s
        ),
        21: Equation(
            21,
            "integral term",
            sp.Derivative(sp.Function("z_s")(t), t),
            sp.MatMul(-grad, f + B * U_0, evaluate=False),
            z_dot,
        ),
        22: Equation(
            22,
            "initial condition of the integral term",
            sp.Function("z_s")(0),
            -s_0.subs(t, 0),
            -e0_dot,
        ),
        23: Equation(23, "the sliding variable", sp.Symbol("s"), general_23, s),
        24: Equation(
            24,
            "discontinuous control (one axis: Gamma = rho)",
            U_1,
            -rho * sp.sign(sp.Symbol("s")),
            -rho * sp.sign(sp.Symbol("s")),
        ),
        42: Equation(
            42, "perturbed error dynamics", e_ddot, sp.Symbol("U") + d, sp.Symbol("U") + d
        ),
        47: Equation(47, "nominal PD law", sp.Symbol("U_0"), U_0, U_0),
        48: Equation(48, "ISMC law", sp.Symbol("U"), sp.Symbol("U_0") + U_1, U_0 + U_1),
        49: Equation(49, "the sliding variable of the robot", sp.Symbol("s"), printed_49, s),
        50: Equation(
            50,
            "switching term",
            U_1,
            -rho * sp.sign(sp.Symbol("s")),
            -rho * sp.sign(sp.Symbol("s")),
        ),
        52: Equation(
            52,
            "boundary layer, inside |s| <= Phi",
            sp.Symbol("U"),
            U_0 - rho * sp.Symbol("s") / Phi,
            U_bl,
        ),
    }
    return IsmcDerivation(
        t=t,
        tau=tau,
        p=p,
        w=w,
        K_p=K_p,
        K_d=K_d,
        rho=rho,
        Phi=Phi,
        T_s=T_s,
        e=e,
        d=d,
        U_1=U_1,
        equations=MappingProxyType(dict(sorted(equations.items()))),
        z_s=z_s,
        s=s,
        s_at_zero=s_at_zero,
        s_dot=s_dot,
        nominal_error_dynamics=nominal,
        pid_gains=gains,
        pid_offset=offset,
        transfer_function=transfer,
        peak_gain=1 / K_d,
        sampled_pole=1 - T_s * rho / Phi,
        input_gain=(grad * B)[0],
    )


def _require(equation: int, statement: str, residual: sp.Expr) -> None:
    if not vanishes(residual):
        raise ProofError(equation, statement, residual)


def prove_surface(ismc: IsmcDerivation) -> None:
    """(21)-(23) give (49); (22) gives ``s(0) = 0``; (24) applies since ``(ds_0/dx) B = 1``."""
    _require(23, "s from (21)-(23) = (49)", ismc.s - ismc.equations[49].form)
    _require(22, "s(0) = 0", ismc.s_at_zero)
    _require(24, "(ds_0/dx) B = 1", ismc.input_gain - 1)


def prove_sliding_dynamics(ismc: IsmcDerivation) -> None:
    """(49) with (42), (47), (48): ``s' = U_1 + d``, so the nominal part cancels exactly."""
    _require(49, "s' = U_1 + d", ismc.s_dot - (ismc.U_1 + ismc.d))


def prove_nominal_error_dynamics(ismc: IsmcDerivation) -> None:
    """(47): with ``d = 0``, ``e'' + K_d e' + K_p e = 0`` from ``t = 0``, and it is stable.

    Also ``d/dt s = 0`` (sliding from t = 0) gives the same equation, and the
    characteristic polynomial ``p^2 + K_d p + K_p`` is Hurwitz for ``K_p, K_d > 0``:
    its roots sum to ``-K_d < 0`` and multiply to ``K_p > 0`` (Vieta).
    """
    e, t = ismc.e, ismc.t
    expected = e.diff(t, 2) + ismc.K_d * e.diff(t) + ismc.K_p * e
    _require(47, "e'' + K_d e' + K_p e = 0 when d = 0", ismc.nominal_error_dynamics - expected)
    sliding = ismc.equations[49].form.diff(t).doit()
    _require(47, "s' = 0 gives the same equation", sliding - expected)
    p = ismc.p
    roots = sp.roots(sp.Poly(p**2 + ismc.K_d * p + ismc.K_p, p))
    values = [root for root, multiplicity in roots.items() for _ in range(multiplicity)]
    _require(47, "sum of roots = -K_d", sum(values) + ismc.K_d)
    _require(47, "product of roots = K_p", sp.expand(values[0] * values[1]) - ismc.K_p)
    if not ((-ismc.K_d).is_negative and ismc.K_p.is_positive):
        raise ProofError(47, "p^2 + K_d p + K_p is Hurwitz", ismc.K_d)


def prove_boundary_layer_pid(ismc: IsmcDerivation) -> None:
    """(52) inside ``|s| <= Phi`` is a PID.

    Its gains are ``K_d + rho/Phi`` on ``e'``, ``K_p + rho K_d/Phi`` on ``e`` and
    ``rho K_p/Phi`` on ``int e``.
    """
    rho, Phi, K_p, K_d = ismc.rho, ismc.Phi, ismc.K_p, ismc.K_d
    expected = (K_d + rho / Phi, K_p + rho * K_d / Phi, rho * K_p / Phi)
    for name, got, want in zip(("e'", "e", "int e"), ismc.pid_gains, expected, strict=True):
        _require(52, f"PID gain on {name}", got - want)


def prove_transfer_function(ismc: IsmcDerivation) -> None:
    """(49): ``E(p)/S(p) = p / (p^2 + K_d p + K_p)``, peak gain ``1/K_d`` at ``w = sqrt(K_p)``.

    ``1/K_d^2 - |G(j w)|^2 = (K_p - w^2)^2 / (K_d^2 ((K_p - w^2)^2 + K_d^2 w^2)) >= 0``,
    with equality at ``w^2 = K_p``, so ``|s| <= Phi`` bounds the steady error by ``Phi/K_d``.
    """
    p, w, K_p, K_d = ismc.p, ismc.w, ismc.K_p, ismc.K_d
    G = ismc.transfer_function
    _require(49, "E/S = p/(p^2 + K_d p + K_p)", G - p / (p**2 + K_d * p + K_p))
    magnitude_squared = sp.cancel(sp.expand(G.subs(p, sp.I * w) * G.subs(p, -sp.I * w)))
    denominator = (K_p - w**2) ** 2 + K_d**2 * w**2
    _require(
        49, "|G(j w)|^2 = w^2/((K_p - w^2)^2 + K_d^2 w^2)", magnitude_squared - w**2 / denominator
    )
    gap = (K_p - w**2) ** 2 / (K_d**2 * denominator)
    _require(
        49,
        "1/K_d^2 - |G(j w)|^2 = (K_p - w^2)^2/(K_d^2 D)",
        ismc.peak_gain**2 - magnitude_squared - gap,
    )
    _require(
        49, "|G(j sqrt(K_p))| = 1/K_d", magnitude_squared.subs(w, sp.sqrt(K_p)) - ismc.peak_gain**2
    )


def prove_sampled_boundary_layer(ismc: IsmcDerivation) -> None:
    """(52) sampled at ``T_s`` (Euler), no delay: ``|1 - T_s rho/Phi| < 1`` iff ``T_s rho/Phi < 2``.

    Without computation delay; the toolbox's loop has one sample of delay
    (:func:`prove_delayed_boundary_layer`).
    """
    ratio = sp.Symbol("r", positive=True)
    pole = ismc.sampled_pole.subs(ismc.T_s, ratio * ismc.Phi / ismc.rho)
    # |pole| < 1 iff pole^2 < 1: a polynomial inequality in the ratio (fast, exact).
    squared = sp.Poly(sp.expand(pole**2 - 1), ratio)
    if squared.free_symbols_in_domain:
        raise ProofError(52, "the Euler step depends on T_s rho/Phi alone", pole)
    region = sp.Intersection(
        sp.Union(*sp.solve_poly_inequality(squared, "<")), sp.Interval.open(0, sp.oo)
    )
    if region != sp.Interval.open(0, 2):
        raise ProofError(52, "|1 - T_s rho/Phi| < 1 iff 0 < T_s rho/Phi < 2", region)


def prove_delayed_boundary_layer(ismc: IsmcDerivation) -> None:
    """(52) sampled with one sample of delay: stable iff ``0 < T_s rho/Phi < 1``.

    The correction computed from ``s_{k-1}`` acts at sample ``k``, so the Euler step
    of :func:`prove_sampled_boundary_layer` becomes ``s_{k+1} = s_k - kappa s_{k-1}``,
    ``kappa = T_s rho/Phi``: characteristic polynomial ``z^2 + a_1 z + a_0`` with
    ``a_1 = -1``, ``a_0 = kappa``. Real roots (discriminant ``D >= 0``, that is
    ``kappa <= 1/4``) lie in ``(-1, 1)`` iff ``sqrt(D) < 2 + a_1`` and
    ``sqrt(D) < 2 - a_1`` (both sides positive, so squared: polynomial
    inequalities); a complex pair has ``|z|^2 = a_0``. This is the rule the
    design enforces (it analyses the loop with the delay; :mod:`design.bounds`).
    """
    z = sp.Symbol("z")
    kappa = sp.Symbol("kappa", positive=True)
    step = ismc.sampled_pole.subs(ismc.T_s, kappa * ismc.Phi / ismc.rho)  # 1 - kappa
    characteristic = sp.Poly(z**2 - z - (step - 1), z)
    a_1, a_0 = characteristic.coeff_monomial(z), characteristic.coeff_monomial(1)
    if not (a_1.is_number and (2 + a_1).is_positive and (2 - a_1).is_positive):
        raise ProofError(52, "z^2 - z + kappa: the z coefficient is -1", a_1 + 1)
    discriminant = sp.Poly(a_1**2 - 4 * a_0, kappa)
    if discriminant.free_symbols_in_domain:
        raise ProofError(52, "the delayed step depends on T_s rho/Phi alone", a_0)

    def region(poly: sp.Poly, relation: str) -> sp.Set:
        return sp.Union(*sp.solve_poly_inequality(poly, relation))

    real = sp.Intersection(
        region(discriminant, ">="),
        region(sp.Poly((2 + a_1) ** 2, kappa) - discriminant, ">"),
        region(sp.Poly((2 - a_1) ** 2, kappa) - discriminant, ">"),
    )
    complex_pair = sp.Intersection(region(discriminant, "<"), region(sp.Poly(a_0 - 1, kappa), "<"))
    stable = sp.Intersection(sp.Union(real, complex_pair), sp.Interval.open(0, sp.oo))
    if stable != sp.Interval.open(0, 1):
        raise ProofError(52, "z^2 - z + kappa stable iff 0 < T_s rho/Phi < 1", stable)


ISMC_PROOFS = (
    ((21, 22, 23, 24), "(21)-(23) give (49); s(0) = 0; (ds_0/dx) B = 1", prove_surface),
    ((49,), "s' = U_1 + d", prove_sliding_dynamics),
    ((47,), "nominal error: e'' + K_d e' + K_p e = 0, Hurwitz", prove_nominal_error_dynamics),
    (
        (52,),
        "boundary layer = PID (K_d + rho/Phi, K_p + rho K_d/Phi, rho K_p/Phi)",
        prove_boundary_layer_pid,
    ),
    ((49,), "E/S = p/(p^2 + K_d p + K_p), peak gain 1/K_d", prove_transfer_function),
    (
        (52,),
        "sampled boundary layer, no delay: stable iff T_s rho/Phi < 2",
        prove_sampled_boundary_layer,
    ),
    (
        (52,),
        "sampled boundary layer, one sample of delay: stable iff T_s rho/Phi < 1",
        prove_delayed_boundary_layer,
    ),
)
"""The ISMC proofs ``(equations, statement, function)``, in the order they are run."""


def prove_ismc(ismc: IsmcDerivation) -> None:
    """Run every proof of :data:`ISMC_PROOFS`; raise :class:`ProofError` on the first failure."""
    for _, _, proof in ISMC_PROOFS:
        proof(ismc)
