"""Disturbance records, their parameter vector and the --disturbance syntax."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from omni_toolbox.disturbances import (
    DISTURBANCE_PARAMETERS,
    ConstantLoad,
    SineLoad,
    StepLoad,
    WheelFriction,
    disturbance_parameters,
    friction_expression,
    parse_disturbance,
    world_load,
    world_load_expression,
)
from omni_toolbox.exceptions import ParameterError


def test_parse_each_kind() -> None:
    assert parse_disturbance("constant:fx=1,fy=0,m=0") == ConstantLoad(fx=1.0)
    assert parse_disturbance("step:fx=2,t=1") == StepLoad(t=1.0, fx=2.0)
    assert parse_disturbance("sine:fy=1.5,freq=2,phase=0.5") == SineLoad(freq=2, fy=1.5, phase=0.5)
    assert parse_disturbance("friction:viscous=0.5,coulomb=0.3") == WheelFriction(0.5, 0.3)


@pytest.mark.parametrize(
    ("token", "message"),
    [
        ("wind:fx=1", "unknown kind 'wind'"),
        ("constant", "sets no load; give a nonzero fx or fy or m"),
        ("step:t=1", "sets no load"),
        ("friction:speed=0.1", "sets no load; give a nonzero viscous or coulomb"),
        ("step:fx=2,t=-1", "StepLoad.t must be >= 0"),
        ("sine:fy=1,freq=0", "SineLoad.freq must be a finite number > 0"),
        ("constant:q=1", "unknown key 'q' for constant; expected fx, fy, m"),
        ("constant:fx", "'fx' is not key=value"),
        ("constant:fx=abc", "fx='abc' is not a number"),
        ("constant:fx=1,fx=2", "key 'fx' given twice"),
        ("step:fx=1", "missing key 't' for step"),
        ("sine:fx=1", "missing key 'freq' for sine"),
        ("friction:viscous=-1", "viscous must be >= 0"),
        ("constant:fx=nan", "fx must be a finite number"),
    ],
)
def test_malformed_tokens_are_rejected_naming_the_token(token: str, message: str) -> None:
    with pytest.raises(ParameterError, match=f"--disturbance '{token}': .*{message}"):
        parse_disturbance(token)


def test_parameter_vector_and_loads() -> None:
    p = disturbance_parameters(
        [ConstantLoad(fx=1.0), StepLoad(t=1.0, m=2.0), SineLoad(freq=0.5, fy=3.0)]
    )
    assert len(p) == len(DISTURBANCE_PARAMETERS)
    t = np.array([0.0, 0.5, 1.0, 1.5])
    load = world_load(t, p)
    np.testing.assert_allclose(load[:, 0], 1.0)
    np.testing.assert_allclose(load[:, 1], 3.0 * np.sin(np.pi * t), atol=1e-15)
    np.testing.assert_allclose(load[:, 2], [0.0, 0.0, 2.0, 2.0])
    symbol = ca.SX.sym("t")
    expression = ca.Function("load", [symbol], [world_load_expression(symbol, ca.DM(p))])
    for time in t:
        np.testing.assert_allclose(
            np.asarray(expression(time)).ravel(), world_load(time, p), atol=1e-15
        )
    with pytest.raises(ParameterError, match="at most one constant disturbance"):
        disturbance_parameters([ConstantLoad(), ConstantLoad()])


def test_no_disturbance_means_no_load_and_no_friction() -> None:
    p = disturbance_parameters(())
    np.testing.assert_array_equal(world_load(np.linspace(0, 10, 5), p), 0.0)
    rim = ca.SX.sym("v", 3)
    friction = ca.Function("f", [rim], [friction_expression(rim, ca.DM(p))])
    np.testing.assert_array_equal(np.asarray(friction([1.0, -2.0, 0.5])).ravel(), 0.0)


@pytest.mark.parametrize("value", [10**400, math.inf, math.nan])
def test_loads_beyond_the_float_range_are_refused(value: float) -> None:
    with pytest.raises(ParameterError, match=r"ConstantLoad\.fx must be a finite number"):
        ConstantLoad(fx=value)


@pytest.mark.parametrize(
    "token", ["constant:fx=1e300", "step:m=-2e6,t=1", "sine:fy=1,freq=1e7", "friction:viscous=1e9"]
)
def test_loads_beyond_the_documented_magnitude_are_refused(token: str) -> None:
    with pytest.raises(ParameterError, match=r"must be at most 1e\+06 in magnitude"):
        parse_disturbance(token)
    assert parse_disturbance("step:fx=1e6,t=1e300") == StepLoad(t=1e300, fx=1e6)
