"""The design's choice of the shaped start's join: the first share whose join certifies."""

from __future__ import annotations

import dataclasses

import pytest

from design.specs import PoleSpec
from design.start import JOIN_SHARES, join_choices, join_time
from design.tune import certifies, tune
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import scenario
from omni_toolbox.uncertainty import UncertaintySpec


@pytest.mark.slow
def test_a_longer_join_is_chosen_when_the_first_does_not_certify() -> None:
    # Loads of 4 N: the join at half the voltage leaves too little for them; a longer join
    # (a smaller share of the voltage for the reference) certifies, and tune and certifies
    # agree on it.
    robot, spec = RobotParams.default(), PoleSpec(omega_n=10.0, zeta=1.0)
    box = dataclasses.replace(UncertaintySpec.default(), force=4.0)
    cases = (scenario("line"), scenario("circle"))
    first = tuple(join_time(robot, case, JOIN_SHARES[0]) for case in cases)
    refused, _ = certifies(spec, uncertainty=box, start="shaped", join_time=first)
    assert not refused
    design = tune(robot, spec, uncertainty=box, start="shaped")
    assert design.certified
    assert design.join_times in join_choices(robot, cases)[1:]
    assert all(mine > given for mine, given in zip(design.join_times, first, strict=True))
    assert certifies(spec, uncertainty=box, start="shaped")[0]
