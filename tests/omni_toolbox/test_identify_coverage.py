"""Do the 95 % intervals of identify hold? 50 independent experiments against the truth."""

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
        intervals = identify(runs, robot=GUESS, fix={"mass": TRUE.mass}).ci95()
        for name in NAMES:
            low, high = intervals[name]  # type: ignore[misc]
            covered[name] += low <= float(getattr(TRUE, name)) <= high
    rates = {name: count / seeds for name, count in covered.items()}
    assert min(rates.values()) >= 0.85, rates
    # Not wildly conservative either: intervals that always cover would be useless.
    assert np.mean(list(rates.values())) <= 0.995, rates
