"""Do the 95 % intervals of identify hold? 50 independent experiments against the truth.

Exact structure (the logs are played on eq. (9) with 500-ppr encoders at a random
phase and Coulomb friction; the second test with logged currents too): the intervals
must cover the truth in 90-99 % of the experiments, and the residual diagnostics
must not call the model a misfit (their family-wise false-misfit rate is ``ALPHA``:
at most one of 50 is allowed).
"""

from __future__ import annotations

import numpy as np
import pytest

from omni_toolbox.disturbances import WheelFriction
from omni_toolbox.identify import design_excitation, identify, play
from tests.omni_toolbox.test_identify import COULOMB, GUESS, TRUE

NAMES = ("inertia", "torque_constant", "back_emf_constant", "armature_resistance")


@pytest.mark.slow
def test_intervals_cover_the_truth_in_50_experiments() -> None:
    """Each experiment: two new 20-s excitations, played with encoders and friction."""
    covered = dict.fromkeys(NAMES, 0)
    z_scores: dict[str, list[float]] = {name: [] for name in NAMES}
    misfits = []
    seeds = 50
    for seed in range(seeds):
        runs = []
        for k in (2 * seed, 2 * seed + 1):
            excitation = design_excitation(GUESS, duration=20, seed=k)
            log, _ = play(
                excitation.t, excitation.voltage, robot=TRUE, sensing="encoder", seed=k,
                disturbances=[WheelFriction(coulomb=COULOMB)], name=f"run{k}",
            )  # fmt: skip
            runs.append(log)
        result = identify(runs, robot=GUESS, fix={"mass": TRUE.mass})
        intervals = result.ci95()
        for name in NAMES:
            low, high = intervals[name]  # type: ignore[misc]
            truth = float(getattr(TRUE, name))
            covered[name] += low <= truth <= high
            value = result.parameters()[name]
            z_scores[name].append((value - truth) / ((high - low) / (2 * 1.959964)))
        if result.diagnostics.misfit:
            misfits.append((seed, result.diagnostics.summary()))
    rates = {name: count / seeds for name, count in covered.items()}
    pooled = float(np.mean(list(rates.values())))
    spread = {name: float(np.std(z)) for name, z in z_scores.items()}
    message = f"coverage {rates}, pooled {pooled:.3f}, z std {spread}, misfits {misfits}"
    print(message)
    assert 0.90 <= pooled <= 0.99, message
    assert min(rates.values()) >= 0.84, message  # 42/50: p(X <= 41 | 0.95) = 0.2 %
    assert len(misfits) <= 1, message  # ALPHA = 0.001 per experiment


@pytest.mark.slow
def test_intervals_with_logged_currents_in_50_experiments() -> None:
    """With currents (a sensor's 0.01 A white noise) and no fixed value: every parameter.

    ``R_a`` from the current regression (eq. (6)) on the fitted model's wheel speeds,
    with the fit's share by the delta method (:mod:`omni_toolbox.identify.currents`).
    History: with the white least-squares variance on smoothed encoder speeds the
    intervals covered ``M_t`` and ``R_a`` in 26 % and 21 % of 19 experiments; with
    the long-run variance and the back-EMF group's share, 83 % and 75 % of 12 (the
    smoothing biased ``R_a``, mean z -1.5); on the model's wheel speeds (2026-12-24):
    ``M_t`` 94 %, ``I_z`` 94 %, ``K_t`` 100 %, ``R_a`` 94 % of these 50 (pooled 95.5 %,
    every mean z within 0.21), no misfit; with other current-noise draws 88, 90, 100, 94 %.
    """
    names = ("mass", "inertia", "torque_constant", "armature_resistance")
    z_scores: dict[str, list[float]] = {name: [] for name in names}
    misfits = []
    seeds = 50
    for seed in range(seeds):
        runs = []
        for k in (2 * seed, 2 * seed + 1):
            excitation = design_excitation(GUESS, duration=20, seed=100 + k)
            log, _ = play(
                excitation.t, excitation.voltage, robot=TRUE, sensing="encoder", seed=k,
                disturbances=[WheelFriction(coulomb=COULOMB)], with_currents=True,
                name=f"run{k}",
            )  # fmt: skip
            runs.append(log)
        result = identify(runs, robot=GUESS)
        if result.diagnostics.misfit:
            misfits.append((seed, result.diagnostics.summary()))
        for name in names:
            low, high = result.ci95()[name]  # type: ignore[misc]
            value, truth = result.parameters()[name], float(getattr(TRUE, name))
            z_scores[name].append((value - truth) / ((high - low) / (2 * 1.959964)))
    rates = {name: float(np.mean(np.abs(z) < 1.959964)) for name, z in z_scores.items()}
    means = {name: float(np.mean(z)) for name, z in z_scores.items()}
    pooled = float(np.mean(list(rates.values())))
    message = f"coverage with currents {rates}, pooled {pooled:.3f}, mean z {means}, {misfits}"
    print(message)
    assert 0.90 <= pooled <= 0.99, message
    assert min(rates.values()) >= 0.84, message  # 42/50: p(X <= 41 | 0.95) = 0.2 %
    assert max(abs(m) for m in means.values()) < 0.5, message  # no bias left
    assert len(misfits) <= 1, message  # ALPHA = 0.001 per experiment, current tests included
