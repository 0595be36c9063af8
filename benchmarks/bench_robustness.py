"""Throughput of the Monte Carlo campaign (``omni-toolbox robustness``), steps per second."""

from __future__ import annotations

import os
import time

from benchmarks.harness import Row
from design.tune import tune
from omni_toolbox.params import RobotParams
from omni_toolbox.robustness import run_campaign, sample_campaign
from omni_toolbox.scenarios import SCENARIOS
from omni_toolbox.uncertainty import UncertaintySpec

SAMPLES = 1000
TARGET = 4e6  # controller steps per second on this 2-core machine


def run() -> list[Row]:
    """1,000 ISMC runs of the 4-s line at 1 kHz, in-process and on the local process pool."""
    robot, spec, line = RobotParams.default(), UncertaintySpec.default(), SCENARIOS["line"]
    # A timing benchmark: the default robot at omega_n 10 is not certified; time it all the same.
    gains = tune(robot, uncertainty=spec, allow_saturation=True).gains
    drawn = sample_campaign(spec, line, samples=SAMPLES, seed=0)
    rows = []
    cores = os.cpu_count() or 1
    for workers in sorted({1, cores}):
        timings = []
        for _ in range(3):
            start = time.perf_counter()
            result = run_campaign(drawn, line, robot=robot, gains=gains, workers=workers)
            timings.append(time.perf_counter() - start)
        timings.sort()
        rate = result.controller_steps / timings[1]
        verdict = "meets" if rate >= TARGET else "below"
        rows.append(
            Row(
                f"campaign, {SAMPLES} runs, workers={workers}",
                rate / 1e6,
                "Msteps/s",
                f"median of 3, {timings[1]:.2f} s; {verdict} the 4 Msteps/s target",
            )
        )
    return rows
