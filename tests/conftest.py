"""Shared test configuration: hypothesis profiles and robot strategies."""

from __future__ import annotations

import math
import os

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from omni_toolbox.params import PAPER_WHEEL_ANGLES, RobotParams

# CI gets more examples; a developer's run stays quick. Deadlines are off:
# these machines are noisy and speed is measured in benchmarks/, not here.
settings.register_profile("dev", max_examples=40, deadline=None)
settings.register_profile(
    "ci", max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def positive(low: float, high: float) -> st.SearchStrategy[float]:
    """Log-uniform-ish positive floats in [low, high]."""
    return st.floats(math.log(low), math.log(high)).map(math.exp)


@st.composite
def robots(draw: st.DrawFn, *, wheels: int | None = None) -> RobotParams:
    """Random physically plausible robots; paper layout, a rotated 3-wheel one, or 4-6 wheels."""
    n = wheels if wheels is not None else draw(st.sampled_from([3, 3, 4, 5]))
    if n == 3 and draw(st.booleans()):
        angles = PAPER_WHEEL_ANGLES
    else:
        offset = draw(st.floats(-math.pi, math.pi))
        jitter = draw(st.lists(st.floats(-0.3, 0.3), min_size=n, max_size=n))
        angles = tuple(offset + 2 * math.pi * k / n + j for k, j in enumerate(jitter))
    return RobotParams(
        mass=draw(positive(0.5, 100.0)),
        inertia=draw(positive(0.005, 10.0)),
        body_radius=draw(positive(0.05, 0.5)),
        wheel_radius=draw(positive(0.01, 0.2)),
        torque_constant=draw(positive(0.005, 0.5)),
        armature_resistance=draw(positive(0.1, 20.0)),
        gear_ratio=draw(positive(1.0, 100.0)),
        back_emf_constant=draw(positive(0.005, 0.5)),
        wheel_angles=angles,
    )


angles_rad = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False)
vectors3 = st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3).map(np.array)
