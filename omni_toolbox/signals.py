"""Named layouts of the packed vectors that cross module boundaries.

Every packed vector of the toolbox (parameter vectors, controller and plant
states, the closed loop's inputs and logged outputs) is described by one
:class:`Layout`: an ordered list of named fields, each a run of consecutive
elements with their own names (:mod:`omni_toolbox.layout`); this module names
them. Offsets are computed once; other modules slice with :meth:`Layout.slice` or
:meth:`Layout.split` and never count by hand. A vector whose width depends on a
structural choice (the number of wheels, the law, the sensing kind) has a layout
*function* taking that choice, so the width is always read from a layout.

Layouts defined here (each documents its order and units)
---------------------------------------------------------
Parameters: :data:`LAW_PARAMETER_LAYOUT` (``omni_toolbox.laws``),
:data:`PLANT_PARAMETER_LAYOUT`, :data:`DISTURBANCE_PARAMETER_LAYOUT`,
:data:`SENSING_PARAMETER_LAYOUT`. States: :func:`controller_state_layout`,
:func:`plant_state_layout`, :func:`sensor_state_layout`. The sampled closed loop
``step(X, u, p) -> (X_next, y)`` of ``omni_toolbox.simulate``:
:func:`closed_loop_state_layout`, :data:`CLOSED_LOOP_INPUT_LAYOUT`,
:data:`CLOSED_LOOP_PARAMETER_LAYOUT`, :func:`closed_loop_output_layout` (whose
``measured_pose`` field exists with encoder sensing only). The compiled law of
``omni_toolbox.control``: :data:`CONTROLLER_INPUT_LAYOUT`,
:func:`controller_output_layout`. :data:`REFERENCE_LAYOUT` is ``[P_des, P_des', P_des'']``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from functools import lru_cache
from typing import Final

from omni_toolbox.controllers import controller
from omni_toolbox.conventions import AXES, POSE, REFERENCE, VELOCITY, wheel_names
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.layout import Field, Layout

__all__ = [
    "CLOSED_LOOP_INPUT_LAYOUT",
    "CLOSED_LOOP_PARAMETER_LAYOUT",
    "CONTROLLER_INPUT_LAYOUT",
    "DISTURBANCE_PARAMETER_LAYOUT",
    "LAW_GAIN_NAMES",
    "LAW_MODEL_NAMES",
    "LAW_PARAMETER_LAYOUT",
    "PLANT_PARAMETER_LAYOUT",
    "REFERENCE_LAYOUT",
    "SENSING_PARAMETER_LAYOUT",
    "Field",
    "Layout",
    "closed_loop_output_layout",
    "closed_loop_state_layout",
    "controller_output_layout",
    "controller_state_layout",
    "plant_state_layout",
    "sensor_state_layout",
]


def _per_axis(names: Iterable[str]) -> list[tuple[str, tuple[str, ...]]]:
    return [(n, tuple(f"{n}_{a}" for a in AXES)) for n in names]


def _scalars(names: str) -> list[tuple[str, None]]:
    return [(n, None) for n in names.split()]


LAW_GAIN_NAMES: Final = ("kp", "kd", "rho", "phi", "kp_pid", "ki_pid", "kd_pid", "lambda")
"""Per-axis gains of the law parameters, each ``[x, y, theta]``."""

LAW_MODEL_NAMES: Final = (
    *("mass", "inertia", "body_radius", "force_gain", "damping_gain"),
    *("voltage_limit", "sample_time"),
)
"""Nominal model constants and the sample period, after the gains."""

LAW_PARAMETER_LAYOUT: Final = Layout.of(
    "law parameters", *_per_axis(LAW_GAIN_NAMES), *_scalars(" ".join(LAW_MODEL_NAMES))
)
"""Law parameter vector ``p`` (module docstring); kg, kg m^2, m, N/V, N s/m, V, s."""

PLANT_PARAMETER_LAYOUT: Final = Layout.of(
    "plant parameters",
    *_scalars("mass inertia body_radius wheel_radius force_gain damping_gain voltage_limit"),
)
"""True-plant parameter vector; kg, kg m^2, m, m, N/V, N s/m, V."""

DISTURBANCE_PARAMETER_LAYOUT: Final = Layout.of(
    "disturbance parameters",
    ("constant", ("constant_fx", "constant_fy", "constant_m")),
    ("step", ("step_fx", "step_fy", "step_m")),
    ("step_t", None),
    ("sine", ("sine_fx", "sine_fy", "sine_m")),
    *_scalars("sine_freq sine_phase friction_viscous friction_coulomb friction_speed"),
)
"""Disturbance parameter vector: loads N, N, N m; ``step_t`` s; ``sine_freq`` Hz;
``sine_phase`` rad; friction N s/m, N, m/s (``omni_toolbox.disturbances``)."""

SENSING_PARAMETER_LAYOUT: Final = Layout.of(
    "sensing parameters",
    *_scalars("wheel_radius body_radius counts_per_turn sample_time alpha l_1 l_2"),
)
"""Sensing parameters: nominal odometry constants (m, m, counts, s) and filter gains."""

REFERENCE_LAYOUT: Final = Layout.of(
    "reference",
    ("position", REFERENCE[0:3]),
    ("velocity", REFERENCE[3:6]),
    ("acceleration", REFERENCE[6:9]),
)
"""``[P_des, P_des', P_des'']`` in m, rad and their derivatives."""

CLOSED_LOOP_INPUT_LAYOUT: Final = Layout.of(
    "closed-loop input", ("t", None), ("ref", REFERENCE_LAYOUT.elements)
)
"""Per-sample input ``u`` of the closed loop: time (s) and the reference."""

CLOSED_LOOP_PARAMETER_LAYOUT: Final = Layout.concat(
    "closed-loop parameters",
    {
        "law": LAW_PARAMETER_LAYOUT,
        "plant": PLANT_PARAMETER_LAYOUT,
        "disturbance": DISTURBANCE_PARAMETER_LAYOUT,
        "sensing": SENSING_PARAMETER_LAYOUT,
    },
)
"""Parameters ``p`` of the closed loop: law, true plant, disturbances, sensing."""

CONTROLLER_INPUT_LAYOUT: Final = Layout.of(
    "controller input", ("pose", POSE), ("velocity", VELOCITY), ("ref", REFERENCE)
)
"""Per-sample input of the compiled law: measured pose, velocity and the reference."""


@lru_cache(maxsize=8)
def controller_state_layout(kind: str) -> Layout:
    """Controller state of law ``kind``: the fields of its registry entry.

    ismc ``int_e, s0``; pid ``int_e``; smc empty; sta ``int_e, s0, v``
    (:data:`omni_toolbox.controllers.CONTROLLERS`). ``s0 = K_d e(0) + e'(0)`` are the
    stored initial error terms of eq. (49).
    """
    return Layout.of(f"{kind} controller state", *controller(kind).state)


@lru_cache(maxsize=32)
def plant_state_layout(n_wheels: int) -> Layout:
    """Plant state ``[P_w (m, m, rad), P_w' (m/s, m/s, rad/s), phi (rad, n wheels)]``."""
    return Layout.of(
        "plant state",
        ("pose", POSE),
        ("velocity", VELOCITY),
        ("wheel_angle", tuple(f"phi_{i + 1}" for i in range(n_wheels))),
    )


@lru_cache(maxsize=32)
def sensor_state_layout(sensing_kind: str, n_wheels: int) -> Layout:
    """Sensor state: empty for ``"ideal"``; for ``"encoder"`` the fields

    ``counts`` (last quantised wheel angles, rad), ``odometry`` (pose), ``estimate``
    (velocity estimate), ``observer`` (observer pose) and ``last_voltage`` (V).
    """
    if sensing_kind == "ideal":
        return Layout("ideal sensor state", ())
    if sensing_kind != "encoder":
        raise ParameterError(f"sensing kind must be 'ideal' or 'encoder', got {sensing_kind!r}")
    return Layout.of(
        "encoder sensor state",
        ("counts", tuple(f"count_{i + 1}" for i in range(n_wheels))),
        ("odometry", tuple(f"odometry_{a}" for a in AXES)),
        ("estimate", tuple(f"estimate_{v}" for v in VELOCITY)),
        ("observer", tuple(f"observer_{a}" for a in AXES)),
        ("last_voltage", tuple(f"last_{u}" for u in wheel_names(n_wheels))),
    )


@lru_cache(maxsize=64)
def closed_loop_state_layout(kind: str, sensing_kind: str, n_wheels: int) -> Layout:
    """State ``X`` of the closed loop: fields ``plant``, ``controller``, ``sensor``."""
    return Layout.concat(
        "closed-loop state",
        {
            "plant": plant_state_layout(n_wheels),
            "controller": controller_state_layout(kind),
            "sensor": sensor_state_layout(sensing_kind, n_wheels),
        },
    )


@lru_cache(maxsize=32)
def closed_loop_output_layout(sensing_kind: str, n_wheels: int) -> Layout:
    """Logged output ``y``: ``pose, s, U, voltage`` and, with encoders, ``measured_pose``.

    With ideal sensing the measured pose equals the true one and is not logged.
    """
    sensor_state_layout(sensing_kind, n_wheels)  # validates the kind
    fields: list[tuple[str, Sequence[str]]] = [
        ("pose", POSE),
        ("s", tuple(f"s_{a}" for a in AXES)),
        ("U", tuple(f"U_{a}" for a in AXES)),
        ("voltage", wheel_names(n_wheels)),
    ]
    if sensing_kind != "ideal":
        fields.append(("measured_pose", tuple(f"{a}_meas" for a in AXES)))
    return Layout.of("closed-loop output", *fields)


@lru_cache(maxsize=32)
def controller_output_layout(n_wheels: int) -> Layout:
    """Output of the compiled law: ``voltage [n], s, e, e_dot, U`` (each 3 but the first)."""
    return Layout.of(
        "controller output",
        ("voltage", wheel_names(n_wheels)),
        ("s", tuple(f"s_{a}" for a in AXES)),
        ("e", tuple(f"e_{a}" for a in AXES)),
        ("e_dot", tuple(f"e_dot_{a}" for a in AXES)),
        ("U", tuple(f"U_{a}" for a in AXES)),
    )
