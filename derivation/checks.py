"""Run every proof and every numeric consistency check; report them per equation.

This is what ``omni-toolbox derive --check`` prints: :func:`run_checks` derives
the model and the ISMC theory, runs the applicable proofs of
:mod:`derivation.proofs` and :mod:`derivation.ismc` and compares the
lambdified model with :mod:`omni_toolbox.model` on random robots and headings.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from functools import partial
from typing import Literal

import numpy as np

from derivation.consistency import (
    LambdifiedModel,
    compare_coefficients,
    compare_jacobian,
    compare_matrices,
    lambdify_model,
)
from derivation.ismc import ISMC_PROOFS, derive_ismc
from derivation.kane import KaneModel, derive_kane
from derivation.model import PAPER_WHEEL_ANGLES, SymbolicModel, derive
from derivation.proofs import Proof, ProofError, applicable_proofs, prove_routes_agree
from omni_toolbox.params import RobotParams

__all__ = ["JACOBIAN_TOLERANCE", "MATRIX_TOLERANCE", "CheckReport", "CheckResult", "run_checks"]

MATRIX_TOLERANCE = 1e-12
"""Largest relative error accepted between lambdified and numeric matrices."""
JACOBIAN_TOLERANCE = 1e-6
"""Largest relative error accepted between the symbolic Jacobian and central differences."""


@dataclass(frozen=True, slots=True)
class CheckResult:
    """One check: the equation it supports, what it checks, and whether it passed."""

    equation: int
    kind: Literal["proof", "numeric"]
    name: str
    passed: bool
    detail: str

    @property
    def label(self) -> str:
        """One line naming the check, e.g. ``"(5) proof: T(theta) (R B_k)^T = I"``."""
        return f"({self.equation}) {self.kind}: {self.name}"


@dataclass(frozen=True, slots=True)
class CheckReport:
    """All results of :func:`run_checks`, in the order they ran."""

    wheel_angles: tuple[str, ...]
    results: tuple[CheckResult, ...]

    def __iter__(self) -> Iterator[CheckResult]:
        """The results, in order."""
        return iter(self.results)

    def __len__(self) -> int:
        return len(self.results)

    @property
    def passed(self) -> bool:
        """Whether every check passed."""
        return all(result.passed for result in self.results)

    @property
    def equations(self) -> tuple[int, ...]:
        """The equation numbers checked, ascending."""
        return tuple(sorted({result.equation for result in self.results}))

    def for_equation(self, number: int) -> tuple[CheckResult, ...]:
        """The results that support equation ``number``."""
        return tuple(result for result in self.results if result.equation == number)

    @property
    def failed_equations(self) -> tuple[int, ...]:
        """The numbers of the equations with at least one failed check."""
        return tuple(sorted({r.equation for r in self.results if not r.passed}))


def _run_proof(
    equations: Sequence[int], name: str, function: Callable[[], None]
) -> list[CheckResult]:
    try:
        function()
    except ProofError as error:
        return [CheckResult(k, "proof", name, False, str(error)) for k in equations]
    return [CheckResult(k, "proof", name, True, "") for k in equations]


def _bind(proof: Proof, model: SymbolicModel, kane: KaneModel) -> Callable[[], None]:
    """``proof`` applied to ``model``; the Kane route is derived once and shared."""
    if proof.function is prove_routes_agree:
        return lambda: prove_routes_agree(model, kane=kane)
    return lambda: proof.function(model)


def _random_robot(rng: np.random.Generator, lambdified: LambdifiedModel) -> RobotParams:
    def log_uniform(low: float, high: float) -> float:
        return float(math.exp(rng.uniform(math.log(low), math.log(high))))

    robot = RobotParams(
        mass=log_uniform(0.5, 100.0),
        inertia=log_uniform(0.005, 10.0),
        body_radius=log_uniform(0.05, 0.5),
        wheel_radius=log_uniform(0.01, 0.2),
        torque_constant=log_uniform(0.005, 0.5),
        armature_resistance=log_uniform(0.1, 20.0),
        gear_ratio=log_uniform(1.0, 100.0),
        back_emf_constant=log_uniform(0.005, 0.5),
    )
    model = lambdified.source
    if lambdified.angle_symbols:
        count = model.n_wheels
        angles = tuple(2 * math.pi * k / count + rng.uniform(-0.3, 0.3) for k in range(count))
    else:
        angles = tuple(float(a) for a in model.wheel_angles)
    return replace(robot, wheel_angles=angles)


def _numeric_checks(model: SymbolicModel, *, samples: int, seed: int) -> list[CheckResult]:
    lambdified = lambdify_model(model)
    rng = np.random.default_rng(seed)
    worst: dict[str, float] = {}
    tolerance: dict[str, float] = {}

    def record(errors: dict[str, float], limit: float) -> None:
        for key, value in errors.items():
            worst[key] = max(worst.get(key, 0.0), value)
            tolerance[key] = limit

    for _ in range(samples):
        robot = _random_robot(rng, lambdified)
        theta = float(rng.uniform(-math.pi, math.pi))
        record(compare_matrices(lambdified, robot, theta), MATRIX_TOLERANCE)
        pose = np.array([rng.normal(), rng.normal(), theta])
        velocity = rng.normal(size=3)
        voltages = rng.uniform(-24.0, 24.0, size=model.n_wheels)
        record(compare_jacobian(lambdified, robot, pose, velocity, voltages), JACOBIAN_TOLERANCE)
        if lambdified.coefficients is not None:
            record(
                {"(9) a_1, a_2, b_1, b_2": compare_coefficients(lambdified, robot)},
                MATRIX_TOLERANCE,
            )
    results = []
    for key, value in worst.items():
        number = int(key[1 : key.index(")")])
        name = f"{key[key.index(')') + 2 :]} = omni_toolbox.model"
        detail = f"max rel. error {value:.1e} over {samples} robots (tol {tolerance[key]:.0e})"
        results.append(CheckResult(number, "numeric", name, value <= tolerance[key], detail))
    return results


def run_checks(
    *, wheel_angles: Sequence[object] = PAPER_WHEEL_ANGLES, samples: int = 10, seed: int = 0
) -> CheckReport:
    """Derive, prove and compare; never raises on a failed check (see :attr:`CheckReport.passed`).

    Parameters
    ----------
    wheel_angles : sequence of float or sympy.Expr
        The layout (rad); default the paper's.
    samples : int
        Number of random robots (and headings) for the numeric comparisons.
    seed : int
        Seed of the random robots, so a run is reproducible.
    """
    model = derive(wheel_angles=wheel_angles)
    kane = derive_kane(wheel_angles=model.wheel_angles, symbols=model.symbols)
    results: list[CheckResult] = []
    for proof in applicable_proofs(model):
        results.extend(_run_proof(proof.equations, proof.statement, _bind(proof, model, kane)))
    results.extend(_numeric_checks(model, samples=samples, seed=seed))
    ismc = derive_ismc()
    for equations, statement, function in ISMC_PROOFS:
        results.extend(_run_proof(equations, statement, partial(function, ismc)))
    order = sorted(range(len(results)), key=lambda i: (results[i].equation, i))
    return CheckReport(
        wheel_angles=tuple(str(a) for a in model.wheel_angles),
        results=tuple(results[i] for i in order),
    )
