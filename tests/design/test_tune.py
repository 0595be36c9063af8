"""The whole design: default figures, infeasible specs, bounds and the Gains it returns."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import control
import numpy as np
import pytest

from design.bounds import error_gains
from design.specs import LoopSpec, PoleSpec
from design.tune import reference_velocity_envelope
from design.tune import tune as design_tune
from design.uncertainty import UncertaintySpec
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams


def tune(*args: Any, **kwargs: Any) -> Any:
    """``design.tune.tune`` that returns uncertified designs: these tests check other things."""
    return design_tune(*args, **{"allow_saturation": True, **kwargs})


EXACT = UncertaintySpec(
    mass=0, inertia=0, torque_constant=0, armature_resistance=0, wheel_radius=0, force=0, torque=0
)

SMALL = UncertaintySpec(
    mass=0.05, inertia=0.05, torque_constant=0.02, armature_resistance=0.05, wheel_radius=0.01
)


def test_default_design_reproduces_the_documented_default_pd_and_pid() -> None:
    design = tune()
    default = Gains.default()
    for name in ("kp", "kd", "kp_pid", "ki_pid", "kd_pid"):
        assert design.gains.column(name) == pytest.approx(default.column(name), rel=1e-9)
    for axis in design.axes:
        # kappa = T_s rho / Phi exactly as documented, rho 20 % above delta.
        assert design.gains.sample_time * axis.gains.rho / axis.gains.phi == pytest.approx(0.1)
        assert axis.gains.rho == pytest.approx(1.2 * axis.bounds.delta)
        assert axis.pd.phase_margin_deg == pytest.approx(
            math.degrees(math.atan(20 * 20.58 / 100)), abs=0.1
        )


def test_reported_discrete_poles_are_python_controls() -> None:
    design = tune(sample_time=2e-3, uncertainty=SMALL)
    ts = 2e-3
    # The delayed ZOH loop: eig of [[A_d, B_d], [-K, 0]].
    a = np.array([[1.0, ts, ts**2 / 2], [0.0, 1.0, ts], [-100.0, -20.0, 0.0]])
    np.testing.assert_allclose(
        np.sort_complex(np.array(design.axes[0].pd.poles_discrete)),
        np.sort_complex(np.linalg.eigvals(a)),
        atol=1e-9,
    )
    # The sampled margins are below the continuous ones: the delay costs phase.
    pd = design.axes[0].pd
    assert pd.phase_margin_discrete_deg < pd.phase_margin_deg


def test_error_gain_of_critical_damping_is_two_over_e_omega() -> None:
    to_error, _ = error_gains(100.0, 20.0)
    assert to_error == pytest.approx(2.0 / (math.e * 10.0), rel=1e-4)


def test_reference_envelope_is_the_paper_circle() -> None:
    assert reference_velocity_envelope() == pytest.approx(
        (0.1 * math.pi, 0.1 * math.pi, 0.0), rel=1e-4
    )


def test_no_uncertainty_gives_zero_switching() -> None:
    # delta over the voltage range is 0 for an exact model, but that bound ignores the
    # sampled transient of the initial error, so it does not certify the paper scenarios.
    design = tune(uncertainty=EXACT, bound="voltage", allow_saturation=True)
    assert design.gains.column("rho") == (0.0, 0.0, 0.0)
    assert design.gains.column("phi") == (0.0, 0.0, 0.0)
    assert not design.certified
    # What auto certifies covers that transient: |s| <= 0 would be false. (At omega_n = 10
    # the layer bound's rho for it makes the drives saturate, hence the slower spec.)
    certified = tune(uncertainty=EXACT, spec=PoleSpec(omega_n=4.0, zeta=1.0))
    assert certified.certified and certified.bound_method == "layer"
    assert all(rho > 0.0 for rho in certified.gains.column("rho"))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"spec": PoleSpec(omega_n=700.0, zeta=1.0)}, "above 0.2 of the Nyquist frequency"),
        (
            {"spec": PoleSpec(omega_n=60.0, zeta=1.0), "sample_time": 0.01},
            "above 0.2 of the Nyquist frequency",
        ),
        (
            {"spec": PoleSpec(omega_n=20.0, zeta=1.0), "sample_time": 0.01},
            "PID at T_s = 0.01 s: sampled phase margin 19.5 deg (continuous 71.2 deg) is below",
        ),
        (
            {"spec": LoopSpec(crossover=100.0, phase_margin=20.0), "sample_time": 1e-3},
            "phase margin",
        ),
        ({"error_bound": (1e-4, 1e-4, 1e-3)}, "resolve with a sample rate >="),
        ({"spec": PoleSpec(omega_n=3.0, zeta=0.2)}, "raise the damping"),
        ({"kappa": 2.0}, "kappa must be a finite number in (0, 1)"),
        ({"kappa": 0.2}, "the sampled boundary layer would ring"),
        ({"sample_time": 5e-3, "bound": "voltage"}, "the velocity envelope diverges"),
    ],
)
def test_infeasible_specs_fail_with_their_message(kwargs: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(SpecError) as info:
        tune(**kwargs)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_a_reachable_error_bound_is_met() -> None:
    loose = tune(error_bound=(0.05, 0.05, 1.0))
    for axis, target in zip(loose.axes, (0.05, 0.05, 1.0), strict=True):
        assert axis.bounds.error_bound <= target


def test_gains_round_trip_through_toml(tmp_path: Path) -> None:
    design = tune()
    path = tmp_path / "gains.toml"
    design.gains.to_toml(path)
    again = Gains.from_toml(path)
    assert again == design.gains
    assert again.spec["method"] == "poles"
    assert again.uncertainty == UncertaintySpec.default().to_dict()


def test_equivalent_pid_margins_are_python_controls() -> None:
    design = tune()
    axis = design.axes[0]
    kp, ki, kd = axis.gains.equivalent_pid
    _, pm, _, _, wgc, _ = control.stability_margins(control.tf([kd, kp, ki], [1, 0, 0, 0]))
    assert axis.equivalent_pid.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert axis.equivalent_pid.crossover == pytest.approx(wgc, rel=1e-6)


def test_one_spec_per_axis(tmp_path: Path) -> None:
    design = tune(
        spec=(PoleSpec(omega_n=10.0, zeta=1.0), PoleSpec(omega_n=10.0, zeta=1.0),
              PoleSpec(omega_n=5.0, zeta=0.8)),
        uncertainty=SMALL,
    )  # fmt: skip
    assert design.gains.column("kp") == pytest.approx((100.0, 100.0, 25.0))
    assert design.gains.column("kd") == pytest.approx((20.0, 20.0, 8.0))
    assert design.gains.spec["method"] == "per_axis"
    assert design.gains.spec["theta_omega_n"] == 5.0
    path = tmp_path / "g.toml"
    design.gains.to_toml(path)
    assert Gains.from_toml(path) == design.gains


def test_a_given_velocity_envelope_is_used_as_given() -> None:
    design = tune(velocity_envelope=(0.5, 0.5, 1.0), bound="voltage")
    assert design.perturbation.velocity_envelope == (0.5, 0.5, 1.0)
    assert design.envelope_source == "given"
    wider = tune(velocity_envelope=(1.0, 1.0, 2.0), bound="voltage")
    assert all(
        a.bounds.delta < b.bounds.delta for a, b in zip(design.axes, wider.axes, strict=True)
    )


def test_package_docstring_example_runs() -> None:
    import doctest

    import design

    assert doctest.testmod(design).failed == 0


def test_auto_falls_back_to_the_layer_bound_where_the_voltage_bound_diverges() -> None:
    # A stiffer robot (more back-EMF damping per kg): the voltage bound's velocity
    # fixed point diverges at 1 kHz; auto then takes the boundary-layer bound.
    stiff = RobotParams(
        mass=4.2,
        inertia=0.05,
        body_radius=0.12,
        wheel_radius=0.029,
        torque_constant=0.0213,
        armature_resistance=4.1,
        gear_ratio=19,
        voltage_limit=12,
        encoder_ppr=512,
    )
    with pytest.raises(SpecError, match="the velocity envelope diverges"):
        tune(stiff, bound="voltage")
    design = tune(stiff)
    assert design.bound_method == "layer"
    # auto says what it did: the voltage bound is rejected with its reason.
    assert design.rejected[0][0] == "voltage"
    assert "the velocity envelope diverges" in design.rejected[0][1]
    assert "voltage bound not used" in design.bound_reason or "no bound" in design.bound_reason


@pytest.mark.parametrize(
    "spec",
    [
        PoleSpec(omega_n=1e300, zeta=1.0),
        PoleSpec(omega_n=1e-300, zeta=1.0),
        PoleSpec(omega_n=10.0, zeta=1e300),
        PoleSpec(omega_n=10.0, zeta=1e-300),
        LoopSpec(crossover=1e300, phase_margin=60.0),
    ],
)
def test_extreme_specs_are_one_line_spec_errors_without_warnings(spec: object) -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(SpecError) as info:
            tune(spec=spec)
    assert "\n" not in str(info.value)
    assert "axis x" in str(info.value) or "--" in str(info.value)


def test_a_mass_only_box_leaves_theta_unperturbed() -> None:
    """Mass acts on x and y only (eq. (9)): rho_theta = 0 is then consistent, not an error."""
    from design.perturbation import _corner_scalars
    from omni_toolbox.gains import _ACTS_ON

    robot = RobotParams.default()
    for name, axes in _ACTS_ON.items():
        box = dataclasses.replace(EXACT, **{name: 0.2})
        spread = np.ptp(_corner_scalars(robot, box), axis=0)  # (alpha, beta, h) x axes
        moved = tuple(AXES[i] for i in range(3) if np.any(spread[:, i] > 0.0))
        assert moved == axes, name
    box = dataclasses.replace(EXACT, mass=0.2)
    for bound in ("voltage", "layer"):
        design = tune(uncertainty=box, bound=bound)
        assert design.gains.column("rho")[0] > 0.0
