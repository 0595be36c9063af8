"""The :class:`Layout` of a packed vector: named fields of consecutive, named elements.

A layout is an ordered list of fields (:class:`Field`), each a run of consecutive
elements with their own names. Offsets are computed here, once; code slices with
:meth:`Layout.slice` or :meth:`Layout.split` and never counts by hand. The toolbox's
own layouts (parameters, states, the closed loop's signals) are named in
:mod:`omni_toolbox.signals`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import ParameterError

__all__ = ["Field", "Layout"]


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
