"""The compiled closed-loop simulator against analytic responses and a NumPy reference loop."""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import pytest

from omni_toolbox import model
from omni_toolbox import simulate as sim
from omni_toolbox.control import make_controller
from omni_toolbox.disturbances import ConstantLoad, SineLoad, StepLoad, WheelFriction, world_load
from omni_toolbox.exceptions import ParameterError, ParameterTypeError
from omni_toolbox.gains import Gains
from omni_toolbox.metrics import compute_metrics
from omni_toolbox.params import RobotParams, stack_params
from omni_toolbox.scenarios import scenario
from omni_toolbox.sensing import EncoderSensing
from omni_toolbox.trajectories import reference_matrix

DEFAULT = RobotParams.default()
UNSATURATED = dataclasses.replace(DEFAULT, voltage_limit=1e4)
GAINS = Gains.default()
LINE, CIRCLE = scenario("line"), scenario("circle")


def _analytic_error(system: ct.StateSpace, t: np.ndarray, x0: list[float]) -> np.ndarray:
    response = ct.initial_response(system, t, x0)
    return np.asarray(response.outputs, dtype=float).ravel()


def _pd_error(t: np.ndarray, e0: np.ndarray, e_dot0: np.ndarray, gains: Gains) -> np.ndarray:
    """e'' + K_d e' + K_p e = 0 from (e(0), e'(0)), per axis, by python-control."""
    columns = []
    for axis, a, b in zip(gains.axes, e0, e_dot0, strict=True):
        system = ct.ss([[0, 1], [-axis.kp, -axis.kd]], [[0], [0]], [[1, 0]], 0)
        columns.append(_analytic_error(system, t, [a, b]))
    return np.stack(columns, axis=1)


def test_ismc_has_no_reaching_phase_and_smc_has_one() -> None:
    """Nominal plant, ideal sensing, no saturation: the ISMC error is the PD response."""
    deviations = {}
    for t_s in (1e-3, 5e-4):
        gains = Gains.default(sample_time=t_s)
        run = sim.simulate("ismc", LINE, robot=UNSATURATED, gains=gains)
        expected = _pd_error(run.t, run.error[0], run.reference[0, 3:6], gains)
        deviations[t_s] = np.max(np.abs(run.error - expected))
        scale = np.max(np.abs(run.error[0]))
        assert deviations[t_s] < 2 * t_s * scale  # O(T_s), from t = 0 on
    # First order in T_s: halving T_s halves the deviation.
    assert deviations[5e-4] / deviations[1e-3] == pytest.approx(0.5, abs=0.15)
    smc = sim.simulate("smc", LINE, robot=UNSATURATED, gains=GAINS)
    expected = _pd_error(smc.t, smc.error[0], smc.reference[0, 3:6], GAINS)
    assert np.max(np.abs(smc.error - expected)) > 50 * deviations[1e-3]
    # The reaching phase: s starts at e'(0) + lambda e(0) and falls at about rho.
    s0 = smc.reference[0, 3:6] + 10.0 * smc.error[0]
    np.testing.assert_allclose(smc.s[0], s0, rtol=1e-12)
    rho = np.array(GAINS.column("rho"))
    reach = np.argmax(np.abs(smc.s) < np.array(GAINS.column("phi")), axis=0) * GAINS.sample_time
    assert np.all(reach > 0.5 * np.abs(s0) / rho)


def test_pid_follows_its_third_order_characteristic_polynomial() -> None:
    run = sim.simulate("pid", LINE, robot=UNSATURATED, gains=GAINS)
    e_dot0 = run.reference[0, 3:6]
    scale = np.max(np.abs(run.error[0]))
    for i, axis in enumerate(GAINS.axes):
        # State [int e, e, e']: e''' + K_d e'' + K_p e' + K_i e = 0 (eq. (36) in (34)).
        a = [[0, 1, 0], [0, 0, 1], [-axis.ki_pid, -axis.kp_pid, -axis.kd_pid]]
        np.testing.assert_allclose(np.poly(a), [1, 30, 300, 1000])  # (p + 10)^3
        system = ct.ss(a, [[0], [0], [0]], [[0, 1, 0]], 0)
        expected = _analytic_error(system, run.t, [0.0, run.error[0, i], e_dot0[i]])
        assert np.max(np.abs(run.error[:, i] - expected)) < 5 * GAINS.sample_time * scale
        # The s columns of a PID hold int e.
        integral = np.concatenate([[0.0], np.cumsum(run.error[:-1, i]) * GAINS.sample_time])
        np.testing.assert_allclose(run.s[:, i], integral, atol=1e-12)


def test_ismc_rejects_a_matched_disturbance_that_pd_does_not() -> None:
    load = ConstantLoad(fx=5.0, fy=-4.0, m=0.5)
    d = -np.array([load.fx / DEFAULT.mass, load.fy / DEFAULT.mass, load.m / DEFAULT.inertia])
    rho, phi = np.array(GAINS.column("rho")), np.array(GAINS.column("phi"))
    kp, kd = np.array(GAINS.column("kp")), np.array(GAINS.column("kd"))
    assert np.all(np.abs(d) < rho)  # eq. (51)
    ismc = sim.simulate("ismc", LINE, robot=DEFAULT, disturbances=[load])
    pd_axes = tuple(dataclasses.replace(a, rho=0.0) for a in GAINS.axes)
    pd = sim.simulate(
        "ismc",
        LINE,
        robot=DEFAULT,
        gains=dataclasses.replace(GAINS, axes=pd_axes),
        disturbances=[load],
    )
    last = ismc.t >= ismc.t[-1] - 1.0
    assert np.all(np.max(np.abs(ismc.error[last]), axis=0) <= phi / kd)
    # PD alone settles at the static error e = d / K_p of e'' + K_d e' + K_p e = d.
    np.testing.assert_allclose(pd.error[-1], d / kp, rtol=1e-3)
    assert np.all(np.abs(pd.error[-1]) > 5 * phi / kd)


@pytest.mark.parametrize("case", [LINE, CIRCLE], ids=["line", "circle"])
@pytest.mark.parametrize("kind", ["pid", "ismc"])
def test_paper_scenarios_stay_bounded_and_converge_at_24_volts(case, kind) -> None:
    run = sim.simulate(kind, case, robot=DEFAULT)
    assert np.max(np.abs(run.voltage)) == pytest.approx(24.0)  # the limit is reached
    metrics = compute_metrics(run.t, run.error, run.voltage, 24.0)
    initial = np.abs(run.error[0])
    assert np.all(np.array(metrics.max_error) < 2.0 * initial + 0.05)
    assert np.all(np.array(metrics.steady_state_error) < 1e-5)  # ZOH sampling error only
    assert np.all(np.array(metrics.settling_time) < 1.5)


def test_anti_windup_prevents_windup() -> None:
    weak = dataclasses.replace(DEFAULT, voltage_limit=6.0)
    phi = np.array(GAINS.column("phi"))
    results = {
        (kind, aw): sim.simulate(kind, LINE, robot=weak, anti_windup=aw)
        for kind in ("ismc", "pid")
        for aw in (True, False)
    }
    # ISMC: with back-calculation s' = U_1 + d even while saturated, so s stays in the layer.
    assert np.all(np.max(np.abs(results["ismc", True].s), axis=0) < 0.05 * phi)
    assert np.all(np.max(np.abs(results["ismc", False].s), axis=0) > 5 * phi)

    def iae(run: sim.Results) -> np.ndarray:
        return np.array(compute_metrics(run.t, run.error, run.voltage, 6.0).iae)

    assert np.sum(iae(results["ismc", True])) < 0.8 * np.sum(iae(results["ismc", False]))
    # PID: the integral (its s columns) stays far smaller, and so does the error.
    wound = np.max(np.abs(results["pid", False].s), axis=0)
    assert np.all(np.max(np.abs(results["pid", True].s), axis=0) < 0.5 * wound)
    assert np.sum(iae(results["pid", True])) < 0.5 * np.sum(iae(results["pid", False]))


def _numpy_closed_loop(
    kind: str,
    robot: RobotParams,
    plant: RobotParams,
    pose0: np.ndarray,
    steps: int,
    load: ConstantLoad | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """An independent per-step loop: control.Controller + RK4 on model.state_derivative."""
    controller = make_controller(kind, robot, GAINS)  # type: ignore[arg-type]
    t_s = GAINS.sample_time
    t = np.arange(steps) * t_s
    ref = reference_matrix(LINE.trajectory, t)
    state = np.concatenate([pose0, np.zeros(3)])
    controller.reset(state[:3], state[3:], ref[0])
    force = None if load is None else np.array([load.fx, load.fy, load.m])
    poses, voltages = [], []
    for k in range(steps):
        out = controller.step(t[k], state[:3], state[3:], ref[k, :3], ref[k, 3:6], ref[k, 6:])
        u = np.clip(out.voltage[0], -plant.voltage_limit, plant.voltage_limit)
        poses.append(state[:3].copy())
        voltages.append(out.voltage[0])

        def f(x: np.ndarray, u: np.ndarray = u) -> np.ndarray:
            return model.state_derivative(plant, x, u, force)

        k1 = f(state)
        k2 = f(state + 0.5 * t_s * k1)
        k3 = f(state + 0.5 * t_s * k2)
        k4 = f(state + t_s * k3)
        state = state + t_s / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(poses), np.array(voltages)


FIVE = dataclasses.replace(DEFAULT, wheel_angles=(0.0, 1.0, 2.5, 4.0, 5.0))


@pytest.mark.parametrize("kind", ["ismc", "pid", "smc"])
@pytest.mark.parametrize("robot", [DEFAULT, FIVE], ids=["3", "5"])
def test_compiled_loop_equals_a_numpy_loop_with_a_different_true_plant(kind, robot) -> None:
    plant = dataclasses.replace(robot, mass=7.5, inertia=0.06, armature_resistance=6.0)
    load = ConstantLoad(fx=1.0, fy=-2.0, m=0.1)
    steps = 250
    pose0 = np.array(LINE.initial_pose)
    poses, voltages = _numpy_closed_loop(kind, robot, plant, pose0, steps, load)
    run = sim.simulate(
        kind,  # type: ignore[arg-type]
        LINE,
        robot=robot,
        plant_robot=plant,
        disturbances=[load],
        duration=(steps - 1) * GAINS.sample_time,
    )
    np.testing.assert_allclose(run.pose, poses, atol=1e-11)
    np.testing.assert_allclose(run.voltage, voltages, atol=1e-8)


def test_batch_equals_looped_runs() -> None:
    rng = np.random.default_rng(7)
    poses = np.array(CIRCLE.initial_pose) + rng.normal(size=(4, 3)) * 0.03
    robots = [dataclasses.replace(DEFAULT, mass=m) for m in (5.0, 6.0, 7.0, 8.0)]
    loads = [[ConstantLoad(fx=float(i))] for i in range(4)]
    batch = sim.simulate_batch(
        "ismc",
        CIRCLE.trajectory,
        poses,
        robot=DEFAULT,
        plant_robot=stack_params(robots),
        disturbances=loads,
        duration=0.5,
    )
    assert batch.pose.shape == (4, 501, 3)
    for i in range(4):
        single = sim.simulate(
            "ismc",
            CIRCLE,
            robot=DEFAULT,
            plant_robot=robots[i],
            disturbances=loads[i],
            duration=0.5,
            initial_pose=poses[i],
        )
        np.testing.assert_array_equal(batch.run(i).pose, single.pose)
        np.testing.assert_array_equal(batch.run(i).voltage, single.voltage)
    from omni_toolbox.disturbances import disturbance_parameters

    as_array = sim.simulate_batch(
        "ismc",
        CIRCLE.trajectory,
        poses,
        robot=DEFAULT,
        plant_robot=stack_params(robots),
        disturbances=np.array([disturbance_parameters(d) for d in loads]),
        duration=0.5,
    )
    np.testing.assert_array_equal(as_array.pose, batch.pose)
    decimated = sim.simulate_batch(
        "ismc", CIRCLE.trajectory, poses, robot=DEFAULT, duration=0.5, log_every=10
    )
    full = sim.simulate_batch("ismc", CIRCLE.trajectory, poses, robot=DEFAULT, duration=0.5)
    np.testing.assert_array_equal(decimated.pose, full.pose[:, ::10])
    np.testing.assert_array_equal(decimated.t, full.t[::10])
    np.testing.assert_array_equal(decimated.final_state, full.final_state)


def test_plant_function_equals_the_numpy_model() -> None:
    rng = np.random.default_rng(3)
    p_dist_loads = [StepLoad(t=0.5, fx=1.0, m=-0.2), SineLoad(freq=2.0, fy=0.7, phase=0.3)]
    from omni_toolbox.disturbances import disturbance_parameters

    p_dist = disturbance_parameters(p_dist_loads)
    for robot in (DEFAULT, FIVE):
        plant = sim.plant_function(robot.wheel_angles)
        n = robot.n_wheels
        for t in (0.2, 0.9):
            state = np.concatenate([rng.normal(size=6), rng.normal(size=n)])
            voltage = rng.uniform(-10, 10, size=n)
            derivative = np.asarray(
                plant(state, voltage, t, sim.plant_parameters(robot), p_dist)
            ).ravel()
            load = world_load(t, p_dist)
            expected = model.state_derivative(robot, state[:6], voltage, load)
            np.testing.assert_allclose(derivative[:6], expected, rtol=1e-12, atol=1e-12)
            omega = model.wheel_speeds(robot, state[2], state[3:6])
            np.testing.assert_allclose(derivative[6:], omega, rtol=1e-12)


def test_wheel_friction_is_viscous_plus_smooth_coulomb_at_the_rim() -> None:
    from omni_toolbox.disturbances import disturbance_parameters

    friction = WheelFriction(viscous=0.8, coulomb=0.3, speed=0.02)
    plant = sim.plant_function(DEFAULT.wheel_angles)
    state = np.array([0, 0, 0.4, 0.3, -0.1, 0.5, 0, 0, 0])
    voltage = np.array([2.0, -1.0, 0.5])
    with_friction = np.asarray(
        plant(
            state, voltage, 0.0, sim.plant_parameters(DEFAULT), disturbance_parameters([friction])
        )
    ).ravel()
    rim = DEFAULT.wheel_radius * model.wheel_speeds(DEFAULT, state[2], state[3:6])
    traction = -0.8 * rim - 0.3 * np.tanh(rim / 0.02)
    rotation = model.rotation(state[2]) @ model.wheel_matrix(DEFAULT)
    extra = model.inverse_mass_matrix(DEFAULT) @ rotation @ traction
    expected = model.state_derivative(DEFAULT, state[:6], voltage)[3:6] + extra
    np.testing.assert_allclose(with_friction[3:6], expected, rtol=1e-12)


def test_plant_clips_at_its_own_limit() -> None:
    from omni_toolbox.disturbances import disturbance_parameters

    plant = sim.plant_function(DEFAULT.wheel_angles)
    state = np.zeros(9)
    p = sim.plant_parameters(DEFAULT)
    big = np.asarray(plant(state, [100.0, 0, 0], 0.0, p, disturbance_parameters(()))).ravel()
    limit = np.asarray(plant(state, [24.0, 0, 0], 0.0, p, disturbance_parameters(()))).ravel()
    np.testing.assert_array_equal(big, limit)


def test_encoder_sensing_tracks_the_true_pose_within_the_quantum() -> None:
    run = sim.simulate("ismc", CIRCLE, robot=DEFAULT, sensing=EncoderSensing(cutoff_hz=30.0))
    quantum = 2 * math.pi / DEFAULT.counts_per_wheel_turn * DEFAULT.wheel_radius  # m per count
    drift = np.max(np.abs(run.pose - run.measured_pose), axis=0)
    assert drift[0] < 20 * quantum and drift[1] < 20 * quantum
    assert drift[2] < 20 * quantum / DEFAULT.body_radius
    assert np.any(run.pose != run.measured_pose)
    # Still converges, to within a few counts.
    assert np.all(np.abs(run.error[-500:, :2]) < 10 * quantum)
    observer = sim.simulate(
        "ismc", CIRCLE, robot=DEFAULT, sensing=EncoderSensing(cutoff_hz=30.0, velocity="observer")
    )
    assert np.all(np.abs(observer.error[-500:, :2]) < 10 * quantum)


def test_boundary_layer_ratio() -> None:
    assert sim.boundary_layer_ratio(GAINS) == pytest.approx((0.1, 0.1, 0.1))
    assert sim.boundary_layer_ratio(GAINS, 0.025) == pytest.approx((2.5, 2.5, 2.5))


def test_csv_columns_and_values(tmp_path) -> None:
    run = sim.simulate("pid", LINE, robot=DEFAULT, duration=0.01)
    text = run.to_csv(tmp_path / "run.csv")
    header, first = text.splitlines()[:2]
    assert header == (
        "controller,t,x,y,theta,x_des,y_des,theta_des,e_x,e_y,e_theta,s_x,s_y,s_theta,u_1,u_2,u_3"
    )
    values = first.split(",")
    assert values[0] == "pid"
    np.testing.assert_allclose([float(v) for v in values[2:5]], LINE.initial_pose)
    assert len(text.splitlines()) == 1 + 11
    encoder = sim.simulate("ismc", LINE, robot=DEFAULT, duration=0.01, sensing=EncoderSensing())
    assert encoder.columns()[-3:] == ("x_meas", "y_meas", "theta_meas")
    with pytest.raises(ParameterError, match="different columns"):
        sim.write_csv([run, encoder], tmp_path / "both.csv")
    sim.write_csv([run, run], tmp_path / "two.csv")
    assert (tmp_path / "two.csv").read_text().count("controller") == 1


def test_bad_inputs_are_rejected() -> None:
    with pytest.raises(ParameterError, match="duration must be a finite number > 0"):
        sim.simulate("ismc", LINE, robot=DEFAULT, duration=-1.0)
    with pytest.raises(ParameterError, match="wheel layout"):
        sim.simulate("ismc", LINE, robot=DEFAULT, plant_robot=FIVE)
    with pytest.raises(ParameterError, match="controller must be one of"):
        sim.simulate("lqr", LINE, robot=DEFAULT)  # type: ignore[arg-type]
    with pytest.raises(
        ParameterError, match=r"plant_robot must describe 1 or 3 runs, got shape \(2, 7\)"
    ):
        sim.simulate_batch(
            "ismc",
            LINE.trajectory,
            np.zeros((3, 3)),
            robot=DEFAULT,
            plant_robot=stack_params([DEFAULT, DEFAULT]),
        )


def test_one_rk4_step_per_sample_is_already_accurate() -> None:
    """With the voltage held (ZOH), finer RK4 steps change the pose by far less than T_s^2."""
    coarse = sim.simulate_batch("ismc", CIRCLE.trajectory, CIRCLE.initial_pose, robot=DEFAULT)
    fine = sim.simulate_batch(
        "ismc", CIRCLE.trajectory, CIRCLE.initial_pose, robot=DEFAULT, substeps=8
    )
    difference = np.max(np.abs(coarse.pose - fine.pose))
    assert 0.0 < difference < 1e-9


def test_numpy_scalars_are_accepted_like_python_numbers() -> None:
    plain = sim.simulate_batch(
        "pid", LINE.trajectory, LINE.initial_pose, robot=DEFAULT, duration=0.2
    )
    numpy = sim.simulate_batch(
        "pid",
        LINE.trajectory,
        np.array(LINE.initial_pose, dtype=np.float32).astype(float),
        robot=DEFAULT,
        duration=np.float32(0.2),  # type: ignore[arg-type]
        sample_time=np.float64(1e-3),
        substeps=np.int64(1),  # type: ignore[arg-type]
        log_every=np.int32(1),  # type: ignore[arg-type]
    )
    np.testing.assert_allclose(numpy.pose, plain.pose, rtol=0, atol=1e-7)


@pytest.mark.parametrize("poses", [["0.1", "0", "0"], [None, 0.0, 0.0]])
def test_non_numeric_initial_poses_are_refused(poses: list[object]) -> None:
    with pytest.raises(ParameterTypeError, match="initial_poses must be real numbers"):
        sim.simulate_batch("pid", LINE.trajectory, poses, robot=DEFAULT, duration=0.1)


@pytest.mark.parametrize("kind", ["ismc", "pid"])
def test_a_reference_heading_across_pi_does_not_spin_the_robot(kind: str) -> None:
    # The reference turns through +pi at 0.3 rad/s; the robot starts at the same
    # physical heading written one turn lower. Unwrapped, the error would read
    # -2 pi and the robot would spin a full turn; wrapped, it just follows.
    from omni_toolbox.conventions import wrap_angle
    from omni_toolbox.scenarios import Scenario
    from omni_toolbox.trajectories import Line

    case = Scenario(
        name="across pi",
        trajectory=Line(velocity=(0.1, 0.0, 0.3), start=(0.0, 0.0, math.pi - 0.3)),
        initial_pose=(0.0, 0.0, -math.pi - 0.3),
        duration=2.0,
    )
    run = sim.simulate(kind, case, robot=DEFAULT)  # type: ignore[arg-type]
    heading_error = wrap_angle(run.reference[:, 2] - run.pose[:, 2])
    assert np.max(np.abs(heading_error)) < 0.02
    turned = run.pose[-1, 2] - run.pose[0, 2]
    assert turned == pytest.approx(0.6, abs=0.02)  # 0.3 rad/s for 2 s, not 2 pi more
    assert np.max(np.abs(run.error[:, 2] - 2 * math.pi)) < 0.02  # one turn apart, throughout
