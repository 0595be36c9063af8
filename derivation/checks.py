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
from omni_toolbox import model as numeric
from omni_toolbox.params import RobotParams

__all__ = [
    "CONDITIONING_FACTOR",
    "INVERTED",
    "JACOBIAN_TOLERANCE",
    "MATRIX_TOLERANCE",
    "MAX_SCALED_TOLERANCE",
    "CheckReport",
    "CheckResult",
    "run_checks",
]

MATRIX_TOLERANCE = 1e-12
"""Largest relative error accepted between lambdified and numeric matrices.

For a matrix computed through an inverse (:data:`INVERTED`) round-off grows with
the conditioning of what is inverted, so there the tolerance is
``max(MATRIX_TOLERANCE, CONDITIONING_FACTOR * eps * cond(B_k B_k^T))`` for the
worst sampled robot: a valid but nearly degenerate layout (wheels at 0, 1, 2
deg: ``cond(B_k B_k^T)`` about 1e10) then does not read as a failed derivation.
"""
CONDITIONING_FACTOR = 100.0
"""Round-off allowance of a linear solve, in units of ``eps cond`` (a loose, standard bound)."""
INVERTED = ("(5) T",)
"""The compared matrices computed through an inverse: ``T = (R B_k B_k^T R^T)^{-1} R B_k``."""
MAX_SCALED_TOLERANCE = 1e-2
"""Cap of the scaled tolerance: beyond it the comparison would prove nothing, and the
detail names the conditioning of the layout instead."""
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
    worst_condition = 1.0

    def record(errors: dict[str, float], limit: float) -> None:
        for key, value in errors.items():
            worst[key] = max(worst.get(key, 0.0), value)
            tolerance[key] = max(tolerance.get(key, 0.0), limit)

    for _ in range(samples):
        robot = _random_robot(rng, lambdified)
        theta = float(rng.uniform(-math.pi, math.pi))
        wheels = numeric.wheel_matrix(robot)
        condition = float(np.linalg.cond(wheels @ wheels.T))
        worst_condition = max(worst_condition, condition)
        scaled = min(
            MAX_SCALED_TOLERANCE,
            max(MATRIX_TOLERANCE, CONDITIONING_FACTOR * np.finfo(float).eps * condition),
        )
        errors = compare_matrices(lambdified, robot, theta)
        record({k: v for k, v in errors.items() if k not in INVERTED}, MATRIX_TOLERANCE)
        record({k: v for k, v in errors.items() if k in INVERTED}, scaled)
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
        note = f" scaled by cond(B_k B_k^T) up to {worst_condition:.1e}" if key in INVERTED else ""
        detail = (
            f"max rel. error {value:.1e} over {samples} robots (tol {tolerance[key]:.0e}{note})"
        )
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
