"""The sampled double integrator with one sample of delay, against the closed form."""

from __future__ import annotations

import control
import numpy as np

from design.plant import discrete_loop, double_integrator, sampled_double_integrator


def test_zoh_with_delay_matches_the_closed_form() -> None:
    ts = 2e-3
    plant = sampled_double_integrator(ts)
    expected_a = np.array([[1.0, ts, ts**2 / 2], [0.0, 1.0, ts], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(plant.A, expected_a, atol=1e-15)
    np.testing.assert_allclose(plant.B, [[0.0], [0.0], [1.0]])
    assert plant.dt == ts
    # One sample late: the first step response sample moves only after two samples.
    response = control.step_response(plant, T=np.arange(4) * ts)
    np.testing.assert_allclose(np.squeeze(response.outputs)[1], [0.0, 0.0, ts, 2 * ts])


def test_continuous_plant_is_eq_46() -> None:
    plant = double_integrator()
    np.testing.assert_allclose(control.poles(plant), [0.0, 0.0])
    np.testing.assert_allclose(plant.A, [[0.0, 1.0], [0.0, 0.0]])


def test_pd_discrete_closed_loop_poles_are_the_augmented_eigenvalues() -> None:
    ts, kp, kd = 1e-3, 100.0, 20.0
    closed = control.feedback(discrete_loop(kp, kd, 0.0, ts), 1)
    plant = sampled_double_integrator(ts)
    augmented = plant.A - plant.B @ np.array([[kp, kd, 0.0]])
    np.testing.assert_allclose(
        np.sort_complex(control.poles(closed)), np.sort_complex(np.linalg.eigvals(augmented))
    )
