"""What the PD transient leaves of a box of initial errors (``design.transient.residual_over_box``).

Oracles: the closed form of the critically damped free response, and a campaign of
simulated runs whose initial poses are spread around the line's start.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from design.specs import PoleSpec
from design.transient import residual_over_box
from design.tune import tune
from omni_toolbox.app.cli.robustness import designed_error_bound
from omni_toolbox.params import RobotParams
from omni_toolbox.robustness import run_campaign, sample_campaign
from omni_toolbox.scenarios import SCENARIOS
from omni_toolbox.uncertainty import UncertaintySpec


def test_matches_the_critically_damped_closed_form() -> None:
    # e'' + 2 w e' + w^2 e = 0: e(t) = (e0 + (w e0 + r0) t) exp(-w t). With e0, r0 >= 0 both
    # parts are positive and decreasing after 1/w, so the bound over the last second is
    # their value at its start plus one grid step times the largest slope there.
    w, duration = 2.0, 4.0
    error, rate = np.array([0.1, 0.2, 0.15]), np.array([0.16, 0.2, 0.0])
    got = residual_over_box(np.full(3, w * w), np.full(3, 2 * w), error, rate, duration)
    start = duration - 1.0
    closed = (error + (w * error + rate) * start) * math.exp(-w * start)
    step = duration / 4000
    slope = np.abs(-(w**2) * start * error + (1 - w * start) * rate) * math.exp(-w * start)
    np.testing.assert_allclose(got, closed + step * slope, rtol=1e-6)
    # The sign of the start does not matter, only its size.
    np.testing.assert_allclose(
        residual_over_box(np.full(3, w * w), np.full(3, 2 * w), -error, -rate, duration), got
    )


def test_a_slow_design_is_judged_with_what_its_transient_leaves() -> None:
    # omega_n = 2: the line's initial error has not died out in its last second, so
    # ||h||_1 Phi alone would count correct runs as missing the design.
    box = dataclasses.replace(
        UncertaintySpec.from_mapping({name: 0.0 for name in UncertaintySpec().to_dict()}),
        force=2.0,
        torque=0.2,
    )
    robot = RobotParams.default()
    gains = tune(robot, uncertainty=box, spec=PoleSpec(omega_n=2.0, zeta=1.0)).gains
    line = SCENARIOS["line"]
    drawn = sample_campaign(box, line, samples=8, seed=3)
    layer_only = designed_error_bound(gains)
    bound = designed_error_bound(gains, line, duration=line.duration)
    assert np.all(np.array(bound) > np.array(layer_only))
    result = run_campaign(
        drawn, line, robot=robot, gains=gains, duration=line.duration, workers=1, error_bound=bound
    )
    assert result.met_error_bound.all()
    assert np.any(result.steady_error > np.array(layer_only))
