"""The fastest certified design: :func:`fastest` searches the PD bandwidth (``tune --fastest``).

The certificate (:mod:`design.sampled`) depends on the bandwidth through the PD gains
only: a faster loop asks more of the drives during the initial transient, a slower one
leaves more error. :func:`fastest` finds the largest speed that certifies, for the
robot, box, loads, sample rate and design scenarios given:

* **speed**: ``omega_n`` with the given ``zeta`` (:class:`~design.specs.PoleSpec`), or
  ``1 / settling_time`` with the given overshoot (:class:`~design.specs.TransientSpec`);
* **grid**: the speeds ``START * RESOLUTION^k`` for integer ``k`` (10 % apart);
* **bracket**: from ``k = 0``, about doubled (7 levels) while it certifies, halved while
  it does not (at most :data:`STEPS` times each way);
* **bisection** on ``k`` until a certified level and the refused one just above it are
  found: "10 % more is refused" is then a speed this run tried, not an inference.
  (Bisection assumes a faster design does not certify where a slower one fails; the
  result certifies and the one above it is refused whatever the case.)

A speed *certifies* when :func:`design.tune.tune` would certify it (``bound="auto"``):
:func:`design.tune.certifies` runs tune's checks, the sampled proof and the layer
candidate, whose ``Phi`` holds the proven ``|s_k|`` by construction, so the proof's
voltage need (and tune's own kappa rule) decide. Each step records the speed, the verdict and the
reason (the limiting wheel and axis when the drives saturate). The design returned is
the full :func:`~design.tune.tune` at the speed found.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from design.specs import PDSpec, PoleSpec, TransientSpec, pd_gains
from omni_toolbox.exceptions import SpecError

__all__ = [
    "RESOLUTION",
    "START",
    "STEPS",
    "FastestDesign",
    "SearchStep",
    "describe",
    "fastest",
    "steps_to_reach",
]

RESOLUTION = 1.1
"""The search stops when the refused speed is at most 10 % above the certified one."""

START = 2.0
"""First ``omega_n`` tried, rad/s (a settling-time search starts at the same speed)."""

STEPS = 8
"""Most doublings (or halvings) while bracketing: ``omega_n`` from about 0.01 to 420 rad/s."""


@dataclass(frozen=True, slots=True)
class SearchStep:
    """One speed tried: the spec, whether it certifies, and why (one line)."""

    spec: PDSpec
    certified: bool
    reason: str


@dataclass(frozen=True, slots=True)
class FastestDesign:
    """What :func:`fastest` found (module docstring)."""

    design: Any
    """The :class:`~design.record.Design` at the fastest certified speed."""
    steps: tuple[SearchStep, ...]
    """Every speed tried, in the order tried."""
    refused_above: SearchStep
    """The speed :data:`RESOLUTION` times faster, refused, with its reason."""


def _spec_at(template: PDSpec, speed: float) -> PDSpec:
    """``template`` with its speed set: ``omega_n`` or ``1 / settling_time``."""
    if isinstance(template, PoleSpec):
        return PoleSpec(omega_n=speed, zeta=template.zeta)
    if isinstance(template, TransientSpec):
        return TransientSpec(
            settling_time=_settling_scale(template) / speed, overshoot=template.overshoot
        )
    raise SpecError(
        "--fastest searches --omega-n (with --zeta) or --settling-time (with --overshoot); "
        f"got a {type(template).__name__}"
    )


def steps_to_reach(template: PDSpec) -> int:
    """Bracketing steps (doublings from :data:`START`) whose last speed is above ``template``'s.

    A refused spec's certified neighbour is below its speed: searching that far up (and
    at least 3 steps down) finds it.
    """
    if isinstance(template, PoleSpec):
        speed = template.omega_n
    elif isinstance(template, TransientSpec):
        speed = _settling_scale(template) / template.settling_time
    else:
        return STEPS
    ratio = max(speed / START, 1.0)
    return max(3, math.ceil(math.log(ratio) / math.log(RESOLUTION**_OCTAVE)) + 1)


def _settling_scale(template: TransientSpec) -> float:
    """``settling_time * omega_n`` of the template's form, so that speeds compare with omega_n."""
    kp, _ = pd_gains(template)
    return template.settling_time * math.sqrt(kp)


def _verdict(spec: PDSpec, options: dict[str, Any]) -> SearchStep:
    """Whether ``tune(spec, **options)`` certifies, without building the whole design."""
    from design.tune import certifies

    certified, reason = certifies(spec, **options)
    return SearchStep(spec, certified, reason)


def fastest(template: PDSpec | None = None, *, steps: int = STEPS, **options: Any) -> FastestDesign:
    """The fastest certified design for ``options`` (those of :func:`design.tune.tune`).

    ``template`` gives the form and its shape parameter (``zeta`` or the overshoot);
    its speed is ignored. Default: ``omega_n`` with ``zeta = 1``. ``allow_saturation`` is
    not accepted: the search is for a certified design. ``steps`` bounds the bracketing
    (doublings or halvings from :data:`START`).

    Raises
    ------
    SpecError
        When no speed from :data:`START` down to about ``START / 2^steps`` certifies,
        naming the slowest one tried and why it is refused, or when every speed up to
        about ``START 2^steps`` does.
    """
    from design.tune import tune

    template = PoleSpec(omega_n=START, zeta=1.0) if template is None else template
    if options.get("allow_saturation"):
        raise SpecError("--fastest searches for a certified design: leave out --allow-saturation")
    tried: dict[int, SearchStep] = {}

    def verdict(level: int) -> SearchStep:
        if level not in tried:
            tried[level] = _verdict(_spec_at(template, _speed(level)), options)
        return tried[level]

    low, high = _bracket(verdict, steps)
    while high - low > 1:
        middle = (low + high) // 2
        if verdict(middle).certified:
            low = middle
        else:
            high = middle
    design = tune(spec=_spec_at(template, _speed(low)), **options)
    return FastestDesign(design=design, steps=tuple(tried.values()), refused_above=tried[high])


def _speed(level: int) -> float:
    """The speed of grid ``level``: ``START * RESOLUTION^level``."""
    return START * RESOLUTION**level


_OCTAVE = 7
"""Grid levels per bracketing step: ``1.1^7 = 1.95``, about a doubling."""


def _bracket(verdict: Any, steps: int) -> tuple[int, int]:
    """Grid levels ``low < high``: ``low`` certifies, ``high`` does not (module docstring)."""
    if verdict(0).certified:
        for step in range(1, steps + 1):
            if not verdict(step * _OCTAVE).certified:
                return (step - 1) * _OCTAVE, step * _OCTAVE
        raise SpecError(
            f"--fastest: every omega_n up to {_speed(steps * _OCTAVE):.4g} rad/s certifies; "
            "give a spec instead"
        )
    for step in range(1, steps + 1):
        if verdict(-step * _OCTAVE).certified:
            return -step * _OCTAVE, -(step - 1) * _OCTAVE
    slowest = verdict(-steps * _OCTAVE)
    raise SpecError(
        f"no omega_n from {_speed(0):.3g} down to {_speed(-steps * _OCTAVE):.3g} rad/s "
        f"certifies (at the slowest: {slowest.reason}); use a smaller uncertainty box or loads, "
        "or a higher voltage_limit"
    )


def describe(found: FastestDesign) -> Sequence[str]:
    """The search as text lines: each speed tried, its verdict, and the one refused above."""
    lines = []
    for step in found.steps:
        mark = "certified" if step.certified else "refused"
        lines.append(
            f"  {_speed_text(step.spec)}: {mark}" + ("" if step.certified else f" ({step.reason})")
        )
    return lines


def _speed_text(spec: PDSpec) -> str:
    if isinstance(spec, PoleSpec):
        return f"omega_n {spec.omega_n:.4g} rad/s (zeta {spec.zeta:g})"
    assert isinstance(spec, TransientSpec)
    return f"settling time {spec.settling_time:.4g} s (overshoot {spec.overshoot:g} %)"
