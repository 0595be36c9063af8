"""The ISMC theory of Sections III and IV.C against the paper's (49) and python-control."""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest
import sympy as sp

from derivation import ismc
from derivation.proofs import ProofError


@pytest.fixture(scope="module")
def theory() -> ismc.IsmcDerivation:
    return ismc.derive_ismc()


def test_every_proof_passes(theory: ismc.IsmcDerivation) -> None:
    assert ismc.prove_ismc(theory) is None


def test_surface_is_49(theory: ismc.IsmcDerivation) -> None:
    """(49) typed in as printed: s = e' + K_d e + K_p int e - K_d e(0) - e'(0)."""
    t, tau, e = theory.t, theory.tau, theory.e
    printed = (
        e.diff(t)
        + theory.K_d * e
        + theory.K_p * sp.Integral(e.subs(t, tau), (tau, 0, t))
        - theory.K_d * e.subs(t, 0)
        - e.diff(t).subs(t, 0)
    )
    assert sp.expand(theory.s - printed) == 0
    assert theory.s_at_zero == 0
    assert sp.expand(theory.s_dot - theory.U_1 - theory.d) == 0


def test_pid_gains_and_offset(theory: ismc.IsmcDerivation) -> None:
    K_p, K_d, rho, Phi = theory.K_p, theory.K_d, theory.rho, theory.Phi
    assert theory.pid_gains == (K_d + rho / Phi, K_p + rho * K_d / Phi, rho * K_p / Phi)
    e, t = theory.e, theory.t
    offset = rho / Phi * (K_d * e.subs(t, 0) + e.diff(t).subs(t, 0))
    assert sp.expand(theory.pid_offset - offset) == 0


@pytest.mark.parametrize(("kp", "kd"), [(4.0, 4.0), (100.0, 20.0), (25.0, 2.0)])
def test_transfer_function_against_python_control(
    theory: ismc.IsmcDerivation, kp: float, kd: float
) -> None:
    """The peak of |E/S| from python-control's frequency response is 1/K_d at sqrt(K_p)."""
    numerator, denominator = sp.fraction(
        theory.transfer_function.subs({theory.K_p: kp, theory.K_d: kd})
    )
    coefficients = [sp.Poly(x, theory.p).all_coeffs() for x in (numerator, denominator)]
    system = control.tf(*[[float(c) for c in cs] for cs in coefficients])
    omega = np.linspace(0.01, 10 * np.sqrt(kp), 20001)
    magnitude = np.abs(np.asarray(system(1j * omega)).ravel())
    assert magnitude.max() == pytest.approx(1.0 / kd, rel=1e-6)
    assert omega[np.argmax(magnitude)] == pytest.approx(np.sqrt(kp), rel=1e-3)
    peak = float(theory.peak_gain.subs(theory.K_d, kd))
    assert peak == pytest.approx(1.0 / kd)


def test_nominal_response_is_the_pd_response(theory: ismc.IsmcDerivation) -> None:
    """d = 0: e'' + K_d e' + K_p e = 0; dsolve's solution decays for positive gains."""
    e, t = theory.e, theory.t
    values = {theory.K_p: 4, theory.K_d: 5}
    solution = sp.dsolve(theory.nominal_error_dynamics.subs(values), e).rhs
    assert sp.limit(solution.subs({"C1": 1, "C2": 1}), t, sp.oo) == 0


def test_wrong_surface_fails(theory: ismc.IsmcDerivation) -> None:
    wrong = dataclasses.replace(theory, s=theory.s + theory.K_d * theory.e)
    with pytest.raises(ProofError, match=r"^\(23\) s from \(21\)-\(23\) = \(49\)"):
        ismc.prove_surface(wrong)
    wrong = dataclasses.replace(theory, s_dot=theory.s_dot + theory.e)
    with pytest.raises(ProofError, match=r"^\(49\) s' = U_1 \+ d"):
        ismc.prove_sliding_dynamics(wrong)


def test_wrong_gains_fail(theory: ismc.IsmcDerivation) -> None:
    gains = (theory.K_d, *theory.pid_gains[1:])
    with pytest.raises(ProofError, match=r"^\(52\) PID gain on e'"):
        ismc.prove_boundary_layer_pid(dataclasses.replace(theory, pid_gains=gains))
    wrong_tf = dataclasses.replace(theory, transfer_function=theory.transfer_function * 2)
    with pytest.raises(ProofError, match=r"^\(49\) E/S"):
        ismc.prove_transfer_function(wrong_tf)
    wrong_pole = dataclasses.replace(theory, sampled_pole=1 - theory.T_s * theory.rho)
    with pytest.raises(ProofError, match=r"^\(52\)"):
        ismc.prove_sampled_boundary_layer(wrong_pole)


def test_delayed_boundary_layer_is_stable_below_one(theory: ismc.IsmcDerivation) -> None:
    ismc.prove_delayed_boundary_layer(theory)
    # Oracle: the roots of z^2 - z + kappa by NumPy, either side of 1 and of 1/4.
    import numpy as np

    for kappa, stable, real in ((0.1, True, True), (0.25, True, True), (0.9, True, False)):
        roots = np.roots([1.0, -1.0, kappa])
        assert bool(np.max(np.abs(roots)) < 1.0) is stable
        assert bool(np.all(np.abs(roots.imag) < 1e-7)) is real
    assert np.max(np.abs(np.roots([1.0, -1.0, 1.05]))) > 1.0
    # A delay-free reading of the same step (kappa = 2 T_s rho/Phi) is refused.
    doubled = dataclasses.replace(theory, sampled_pole=1 - 2 * theory.T_s * theory.rho / theory.Phi)
    with pytest.raises(ProofError, match=r"^\(52\)"):
        ismc.prove_delayed_boundary_layer(doubled)
