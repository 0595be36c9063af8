"""Named layouts: offsets, packing and agreement with the functions that use them."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from omni_toolbox import laws, signals
from omni_toolbox.disturbances import DISTURBANCE_PARAMETERS
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.sensing import SENSING_PARAMETERS, EncoderSensing, IdealSensing
from omni_toolbox.signals import Layout
from omni_toolbox.simulate import PLANT_PARAMETERS, closed_loop_function

ROBOT = RobotParams.default()


def test_offsets_slices_and_names() -> None:
    layout = Layout.of("demo", ("pose", ("x", "y", "theta")), ("mass", None), ("u", ("u_1",)))
    assert (layout.size, layout.names, layout.elements[-2:]) == (
        5,
        ("pose", "mass", "u"),
        ("mass", "u_1"),
    )
    assert layout.slice("mass") == slice(3, 4)
    assert (layout.offset("u"), layout.width("pose"), layout.index("theta")) == (4, 3, 2)
    assert layout.elements_of("pose") == ("x", "y", "theta")
    with pytest.raises(ParameterError, match="layout 'demo' has no field 'speed'"):
        layout.slice("speed")
    with pytest.raises(ParameterError, match="field names repeated"):
        Layout.of("bad", ("a", None), ("a", ("b",)))
    with pytest.raises(ParameterError, match=r"element names repeated: \['x'\]"):
        Layout.of("bad", ("a", ("x",)), ("b", ("x",)))


def test_pack_and_split_round_trip_in_numpy_and_casadi() -> None:
    layout = Layout.of("demo", ("pose", ("x", "y", "theta")), ("mass", None), ("empty", ()))
    packed = layout.pack({"pose": [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], "mass": 7.0})
    np.testing.assert_array_equal(packed, [[1, 2, 3, 7], [4, 5, 6, 7]])
    parts = layout.split(packed)
    np.testing.assert_array_equal(parts["mass"], [[7.0], [7.0]])
    assert parts["empty"].shape == (2, 0)
    symbol = ca.SX.sym("v", 4)
    assert str(layout.split(symbol)["mass"]) == "v_3"
    with pytest.raises(ParameterError, match="missing fields \\['mass'\\]"):
        layout.pack({"pose": [1.0, 2.0, 3.0]})
    with pytest.raises(ParameterError, match=r"demo\.pose must have 3 elements"):
        layout.pack({"pose": [1.0, 2.0], "mass": 1.0})
    with pytest.raises(ParameterError, match="demo must have 4 elements"):
        layout.split(np.zeros(5))


def test_the_exported_tuples_are_the_layouts() -> None:
    assert signals.LAW_PARAMETER_LAYOUT.elements == laws.LAW_PARAMETERS
    assert laws.LAW_PARAMETERS[:4] == ("kp_x", "kp_y", "kp_theta", "kd_x")
    assert laws.LAW_PARAMETERS[-7:] == signals.LAW_MODEL_NAMES
    assert len(laws.LAW_PARAMETERS) == 31
    assert signals.PLANT_PARAMETER_LAYOUT.elements == PLANT_PARAMETERS
    assert signals.DISTURBANCE_PARAMETER_LAYOUT.elements == DISTURBANCE_PARAMETERS
    assert DISTURBANCE_PARAMETERS[6] == "step_t" and len(DISTURBANCE_PARAMETERS) == 15
    assert signals.SENSING_PARAMETER_LAYOUT.elements == SENSING_PARAMETERS
    for kind in laws.LAW_KINDS:
        assert laws.state_names(kind) == signals.controller_state_layout(kind).elements
    p = laws.law_parameters(ROBOT, Gains.default())
    named = signals.LAW_PARAMETER_LAYOUT.split(p)
    assert named["force_gain"][0] == ROBOT.force_gain
    assert named["sample_time"][0] == 1e-3


@pytest.mark.parametrize("sensing", [IdealSensing(), EncoderSensing()])
@pytest.mark.parametrize("kind", laws.LAW_KINDS)
@pytest.mark.parametrize("n_wheels", [3, 4])
def test_closed_loop_sizes_come_from_the_layouts(sensing, kind, n_wheels) -> None:  # type: ignore[no-untyped-def]
    angles = tuple(2 * np.pi * k / n_wheels + 0.1 for k in range(n_wheels))
    step = closed_loop_function(kind, angles, sensing=sensing, friction=False, sine=False)
    state = signals.closed_loop_state_layout(kind, sensing.kind, n_wheels)
    output = signals.closed_loop_output_layout(sensing.kind, n_wheels)
    assert step.nnz_in(0) == state.size == step.nnz_out(0)
    assert step.nnz_in(1) == signals.CLOSED_LOOP_INPUT_LAYOUT.size == 10
    assert step.nnz_in(2) == signals.CLOSED_LOOP_PARAMETER_LAYOUT.size == 31 + 7 + 15 + 7
    assert step.nnz_out(1) == output.size
    encoder = sensing.kind == "encoder"
    assert output.size == 9 + n_wheels + (3 if encoder else 0)
    assert ("measured_pose" in output.names) is encoder
    assert state.width("sensor") == (2 * n_wheels + 9 if encoder else 0)


def test_bad_kinds() -> None:
    with pytest.raises(ParameterError, match="controller must be one of"):
        signals.controller_state_layout("lqr")
    with pytest.raises(ParameterError, match="sensing kind must be 'ideal' or 'encoder'"):
        signals.sensor_state_layout("lidar", 3)
