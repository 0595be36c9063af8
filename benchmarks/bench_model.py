"""The NumPy model of eq. (9): batched evaluation against a Python loop over the batch."""

from __future__ import annotations

import numpy as np

from benchmarks.harness import Row, median_seconds
from omni_toolbox import model
from omni_toolbox.params import RobotParams, stack_params

BATCH = 2000


def run() -> list[Row]:
    """Time ``state_derivative`` for 2,000 robots at once and robot by robot."""
    rng = np.random.default_rng(0)
    nominal = RobotParams.default()
    robots = [
        RobotParams(
            **{
                **nominal.to_dict(),
                "mass": nominal.mass * rng.uniform(0.8, 1.2),
                "wheel_angles": nominal.wheel_angles,
            }
        )
        for _ in range(BATCH)
    ]
    batch = stack_params(robots)
    states = rng.normal(size=(BATCH, 6))
    voltages = rng.uniform(-24, 24, size=(BATCH, 3))

    batched = median_seconds(lambda: model.state_derivative(batch, states, voltages))
    looped = median_seconds(
        lambda: [
            model.state_derivative(r, x, u)
            for r, x, u in zip(robots, states, voltages, strict=True)
        ],
        repeat=3,
    )
    return [
        Row("state_derivative, 2000 robots batched", batched * 1e6, "us"),
        Row(
            "state_derivative, 2000 robots looped",
            looped * 1e6,
            "us",
            f"{looped / batched:.0f}x slower",
        ),
    ]
