"""The control laws, defined once as CasADi SX functions (eqs. (35)-(37), (47)-(52)).

The same symbolic definition serves the Python controllers
(:mod:`omni_toolbox.control`), the compiled closed-loop simulator
(:mod:`omni_toolbox.simulate`) and the C export (``omni_toolbox.codegen``).
The nominal model of eq. (9) inside the laws is :class:`omni_toolbox.plant.Dynamics`.

Modules: :mod:`~omni_toolbox.laws.parameters` (kinds, states, the vector ``p``),
:mod:`~omni_toolbox.laws.expressions` (the laws as SX, with their equations),
:mod:`~omni_toolbox.laws.functions` (the CasADi functions below).

Functions built here
--------------------
``law_function(kind, robot, gains, *, smc_lambda=None, anti_windup=True, name=None)``
    Gains and nominal model baked in as constants (the default for export).
    Inputs ``(x, pose, velocity, ref)``, outputs ``(voltage, s, x_next, e, e_dot, U)``.
``parametric_law_function(kind, wheel_angles, *, anti_windup=True, name=None)``
    Same law, gains and nominal model passed at run time. Inputs
    ``(x, pose, velocity, ref, p)``, same outputs. ``p`` has the order
    :data:`LAW_PARAMETERS`; build it with :func:`law_parameters`.
``initial_state_function(kind, robot, gains, *, smc_lambda=None)`` and
``parametric_initial_state_function(kind)``
    The controller state at reset: ``(pose, velocity, ref) -> x0`` (plus ``p``
    for the parametric form). For ISMC it stores the initial error terms so
    that ``s(0) = 0`` (eq. (22)).
``linearisation_function(robot)``
    Eq. (35) alone: ``(theta, velocity, v) -> voltage`` with ``v = P_des'' - U``.
``nominal_acceleration(wheel_angles, theta, velocity, voltage, p)``
    The SX expression ``A_w P_w' + B_w U_C`` of the nominal model (for observers).

All are SX functions with dense column-vector inputs and outputs, straight-line
code (no loops or branches: ``fmin``/``fmax``, and for the heading wrap one ``ceil``
and two comparisons worth 0 or 1), ``cos``/``sin`` of theta evaluated once; the
numbers of instructions are small (ISMC, 3 wheels: about 210).

Signals and orders (all column vectors)
---------------------------------------
* ``kind``: a controller of the registry :mod:`omni_toolbox.controllers`: ismc
  (eqs. (47)-(52)), pid (eqs. (36)-(37)), smc (classical sliding mode,
  ``s = e' + lambda e``), sta (super-twisting on eq. (49)'s ``s``).
* ``x``: controller state, ``state_names(kind)``; size ``state_size(kind)``:

  - ismc: ``[int_e_x, int_e_y, int_e_theta, s0_x, s0_y, s0_theta]``, 6, with
    ``s0 = K_d e(0) + e'(0)`` the stored initial error terms of eq. (49);
  - pid: ``[int_e_x, int_e_y, int_e_theta]``, 3;
  - smc: no state, size 0;
  - sta: the ISMC's six, then ``[v_x, v_y, v_theta]`` (the super-twisting integral), 9.

* ``pose`` (3) ``[x, y, theta]`` and ``velocity`` (3) ``[x', y', theta']``:
  the measured robot state (``conventions.POSE``, ``conventions.VELOCITY``).
* ``ref`` (9): ``[P_des, P_des', P_des'']``, order ``conventions.REFERENCE``.
* ``voltage`` (n): saturated wheel voltages ``U_C`` (V), wheel order of ``robot.wheel_angles``.
* ``s`` (3): the sliding variable (ismc, sta: eq. (49); smc: ``e' + lambda e``);
  for pid the integral of the error ``int e`` (what the CSV logs in its s columns).
* ``x_next``: controller state at the next sample (integral updated at ``T_s``).
* ``e`` (3) ``= P_des - P_w`` (eq. (30)) with ``e_theta`` wrapped to ``(-pi, pi]``
  (``conventions.wrap_angle``; ``theta`` and ``theta_des`` may be wrapped or not),
  ``e_dot`` (3) ``= P_des' - P_w'``,
  ``U`` (3): the commanded outer-loop acceleration of eq. (33) before saturation.

Parameter vector
----------------
:data:`LAW_PARAMETERS` is the one declared order of ``p``
(:data:`omni_toolbox.signals.LAW_PARAMETER_LAYOUT`): per axis
``kp, kd, rho, phi, kp_pid, ki_pid, kd_pid, lambda`` (x, y, theta each), then
the nominal model ``mass, inertia, body_radius, force_gain, damping_gain,
voltage_limit`` and ``sample_time``. The wheel layout (angles) is structural
and always baked in.
"""

from __future__ import annotations

from omni_toolbox.laws.functions import (
    LAW_OUTPUTS,
    initial_state_function,
    law_function,
    linearisation_function,
    nominal_acceleration,
    parametric_initial_state_function,
    parametric_law_function,
)
from omni_toolbox.laws.parameters import (
    GAIN_NAMES,
    LAW_KINDS,
    LAW_PARAMETERS,
    MODEL_NAMES,
    LawKind,
    law_parameters,
    levant_gains,
    smc_lambda_default,
    sta_gains,
    state_names,
    state_size,
)

__all__ = [
    "GAIN_NAMES",
    "LAW_KINDS",
    "LAW_OUTPUTS",
    "LAW_PARAMETERS",
    "MODEL_NAMES",
    "LawKind",
    "initial_state_function",
    "law_function",
    "law_parameters",
    "levant_gains",
    "linearisation_function",
    "nominal_acceleration",
    "parametric_initial_state_function",
    "parametric_law_function",
    "smc_lambda_default",
    "sta_gains",
    "state_names",
    "state_size",
]
