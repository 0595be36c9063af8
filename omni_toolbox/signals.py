"""Named layouts of the packed vectors that cross module boundaries.

Every packed vector of the toolbox (parameter vectors, controller and plant
states, the closed loop's inputs and logged outputs) is described by one
:class:`Layout`: an ordered list of named fields, each a run of consecutive
elements with their own names. Offsets are computed here, once; other modules
slice with :meth:`Layout.slice` or :meth:`Layout.split` and never count by hand.
A vector whose width depends on a structural choice (the number of wheels, the
law, the sensing kind) has a layout *function* taking that choice, so the
width is always read from a layout.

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

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from omni_toolbox.controllers import controller
from omni_toolbox.conventions import AXES, POSE, REFERENCE, VELOCITY, wheel_names
from omni_toolbox.exceptions import ParameterError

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


@dataclass(frozen=True, slots=True)
class Field:
    """One named run of consecutive elements of a packed vector.

    Attributes
    ----------
    name : str
        The field's name, unique within its layout.
    elements : tuple of str
        The names of its elements, in order; ``len(elements)`` is its width.
    """

    name: str
    elements: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of elements."""
        return len(self.elements)


def _field(name: str, elements: Sequence[str] | None = None) -> Field:
    """A field: a scalar named ``name`` (``None``) or the given element names."""
    return Field(name, (name,) if elements is None else tuple(elements))


@dataclass(frozen=True, slots=True)
class Layout:
    """An ordered set of named fields: names to slices of one packed vector.

    Attributes
    ----------
    name : str
        What the vector is (used in error messages).
    fields : tuple of Field
        In order. Field names and element names must each be unique.

    Examples
    --------
    >>> layout = Layout.of("demo", ("pose", POSE), ("mass", None))
    >>> layout.size, layout.slice("mass"), layout.elements[-1]
    (4, slice(3, 4, None), 'mass')
    """

    name: str
    fields: tuple[Field, ...]
    _offsets: dict[str, tuple[int, int]] = field(
        init=False, repr=False, compare=False, hash=False, default_factory=dict
    )
    _derived: dict[str, Any] = field(
        init=False, repr=False, compare=False, hash=False, default_factory=dict
    )

    def __post_init__(self) -> None:
        start = 0
        for item in self.fields:
            self._offsets[item.name] = (start, start + item.size)
            start += item.size
        names = [f.name for f in self.fields]
        elements = [e for f in self.fields for e in f.elements]
        # Computed once: read on every pack and split.
        self._derived.update(names=tuple(names), elements=tuple(elements), size=len(elements))
        for kind, items in (("field", names), ("element", elements)):
            repeated = sorted({n for n in items if items.count(n) > 1})
            if repeated:
                raise ParameterError(f"layout {self.name!r}: {kind} names repeated: {repeated}")

    @classmethod
    def of(cls, name: str, *fields: tuple[str, Sequence[str] | None]) -> Layout:
        """Build from ``(field, element names)`` pairs; ``None``: a scalar named as the field."""
        return cls(name, tuple(_field(n, e) for n, e in fields))

    @classmethod
    def concat(cls, name: str, parts: Mapping[str, Layout]) -> Layout:
        """Lay several layouts end to end, each as one field named by its key.

        The element names are ``key.element``, so parts may share element names.
        """
        return cls(
            name,
            tuple(
                Field(key, tuple(f"{key}.{e}" for e in part.elements))
                for key, part in parts.items()
            ),
        )

    @property
    def names(self) -> tuple[str, ...]:
        """Field names, in order."""
        names: tuple[str, ...] = self._derived["names"]
        return names

    @property
    def elements(self) -> tuple[str, ...]:
        """Element names of the whole vector, in order (its documented order)."""
        elements: tuple[str, ...] = self._derived["elements"]
        return elements

    @property
    def size(self) -> int:
        """Length of the packed vector."""
        size: int = self._derived["size"]
        return size

    def width(self, name: str) -> int:
        """Number of elements of field ``name`` (0 for an empty field)."""
        start, stop = self._bounds(name)
        return stop - start

    def elements_of(self, name: str) -> tuple[str, ...]:
        """Element names of field ``name``."""
        self._bounds(name)
        return next(f.elements for f in self.fields if f.name == name)

    def offset(self, name: str) -> int:
        """Index of the first element of field ``name``."""
        return self._bounds(name)[0]

    def slice(self, name: str) -> slice:
        """The slice of field ``name`` in the packed vector."""
        start, stop = self._bounds(name)
        return slice(start, stop)

    def index(self, element: str) -> int:
        """Index of the element named ``element``."""
        try:
            return self.elements.index(element)
        except ValueError:
            raise ParameterError(
                f"layout {self.name!r} has no element {element!r}; it has {list(self.elements)}"
            ) from None

    def split(self, vector: Any) -> dict[str, Any]:
        """``{field: vector[slice]}`` along the last axis (NumPy) or the rows (CasADi).

        Works for NumPy arrays of shape ``(..., size)`` and for CasADi column
        vectors; scalar fields stay one-element slices.
        """
        if isinstance(vector, np.ndarray):
            if vector.shape[-1:] != (self.size,):
                raise ParameterError(
                    f"{self.name} must have {self.size} elements in its last axis, "
                    f"got shape {vector.shape}"
                )
            return {n: vector[..., self.slice(n)] for n in self.names}
        if vector.shape[0] != self.size:
            raise ParameterError(
                f"{self.name} must have {self.size} elements, got shape {vector.shape}"
            )
        return {n: vector[self.slice(n)] for n in self.names}

    def pack(self, values: Mapping[str, npt.ArrayLike]) -> npt.NDArray[np.float64]:
        """The packed vector(s) from ``{field: value}``.

        A value has shape ``(..., width)``, or ``(...)`` for a one-element field, or
        is a scalar that fills its field. Every field must be given (empty fields may
        be left out); leading axes broadcast, so ``(B, ...)`` values give ``(B, size)``.
        """
        missing = [f.name for f in self.fields if f.size and f.name not in values]
        extra = [k for k in values if k not in self._offsets]
        if missing or extra:
            raise ParameterError(f"{self.name}: missing fields {missing}, unknown fields {extra}")
        parts = []
        for item in self.fields:
            if not item.size:
                continue
            part = np.asarray(values[item.name], dtype=float)
            if item.size == 1:
                part = part[..., None]  # a one-element field takes values of shape (...)
            elif part.ndim == 0:
                part = np.full(item.size, float(part))  # a scalar fills the field
            if part.shape[-1] != item.size:
                raise ParameterError(
                    f"{self.name}.{item.name} must have {item.size} elements, "
                    f"got shape {part.shape}"
                )
            parts.append((self._offsets[item.name], part))
        shapes = {part.shape[:-1] for _, part in parts}
        if len(shapes) == 1 and len(parts) == len(self.fields):
            return np.concatenate([part for _, part in parts], axis=-1)  # nothing to broadcast
        shape = np.broadcast_shapes(*shapes)
        packed = np.empty((*shape, self.size))
        for (start, stop), part in parts:
            packed[..., start:stop] = part
        return packed

    def _bounds(self, name: str) -> tuple[int, int]:
        try:
            return self._offsets[name]
        except KeyError:
            raise ParameterError(
                f"layout {self.name!r} has no field {name!r}; it has {list(self.names)}"
            ) from None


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
