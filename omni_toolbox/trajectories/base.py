"""What every trajectory shares: the :class:`Reference` it returns and checked fields."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from omni_toolbox.conventions import REFERENCE
from omni_toolbox.exceptions import ParameterTypeError, TrajectoryError

__all__ = ["Array", "Reference", "Trajectory", "reference_matrix"]

Array = npt.NDArray[np.float64]


class Reference(NamedTuple):
    """``P_des``, ``P_des'`` and ``P_des''``, each of shape ``S + (3,)`` (m, m, rad; per s, s^2)."""

    pose: Array
    velocity: Array
    acceleration: Array


class Trajectory(Protocol):
    """Anything with a vectorised ``evaluate(t) -> Reference``."""

    def evaluate(self, t: npt.ArrayLike) -> Reference:  # pragma: no cover - protocol
        """The reference and its derivatives at times ``t`` (s)."""
        ...


def reference_matrix(trajectory: Trajectory, t: npt.ArrayLike) -> Array:
    """The reference as one array of shape ``S + (9,)``, order ``conventions.REFERENCE``.

    Raises
    ------
    TrajectoryError
        If the trajectory gives a non-finite value (naming the signal and the time).
    """
    ref = trajectory.evaluate(t)
    matrix = np.concatenate([ref.pose, ref.velocity, ref.acceleration], axis=-1)
    bad = ~np.isfinite(matrix)
    if np.any(bad):
        index = np.argwhere(bad)[0]
        time = np.broadcast_to(np.asarray(t, dtype=float), matrix.shape[:-1])[tuple(index[:-1])]
        raise TrajectoryError(
            f"the trajectory {type(trajectory).__name__} gives {REFERENCE[index[-1]]} = "
            f"{matrix[tuple(index)]} at t = {time:g} s; a reference must be finite"
        )
    return matrix


def _real(owner: str, name: str, value: object) -> float:
    """A finite real number (Python or NumPy scalar), else an error naming ``owner.name``."""
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise ParameterTypeError(
            f"{owner}.{name} must be a real number, got {value!r} of type {type(value).__name__}"
        )
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the float range
        number = math.inf
    if not math.isfinite(number):
        shown = (
            repr(value) if len(repr(value)) <= 40 else f"an integer of {len(repr(value))} digits"
        )
        raise TrajectoryError(f"{owner}.{name} must be finite, got {shown}")
    return number


def _reals(owner: str, name: str, value: object, size: int) -> tuple[float, ...]:
    """``size`` finite real numbers, else an error naming ``owner.name``."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise ParameterTypeError(
            f"{owner}.{name} must be a sequence of {size} real numbers, got {value!r} "
            f"of type {type(value).__name__}"
        )
    items = list(value)
    if len(items) != size:
        raise TrajectoryError(f"{owner}.{name} must hold {size} numbers, got {len(items)}")
    return tuple(_real(owner, f"{name}[{i}]", item) for i, item in enumerate(items))


class _Checked:
    """Validates the fields named in ``_sizes`` (0: a scalar) on construction."""

    __slots__ = ()
    _sizes: ClassVar[tuple[tuple[str, int], ...]] = ()

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, size in self._sizes:
            value = getattr(self, name)
            checked = _reals(owner, name, value, size) if size else _real(owner, name, value)
            object.__setattr__(self, name, checked)


def _stack(x: Array, y: Array, theta: Array) -> Array:
    return np.stack(np.broadcast_arrays(x, y, theta), axis=-1)
