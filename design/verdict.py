"""Whether a design certifies, and which bound :func:`design.tune.tune` keeps (see there).

:func:`choose_bound` picks the candidate of ``bound`` (``auto``: the first that certifies,
layer then voltage) and raises :class:`NotCertifiedError` when none does and saturation is
not allowed; :func:`certifies` answers "would :func:`~design.tune.tune` certify?" at the
cost of one proof (:func:`design.search.fastest` asks it per speed); :func:`joined_options`
chooses the shaped start's join times as :func:`~design.tune.tune` does.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from design.candidate import Candidate, Setting, layer_candidate, voltage_candidate
from design.envelope import resolve_scenarios
from design.setting import DEFAULT_MARGIN, DEFAULT_SCENARIOS, build_setting
from design.specs import PDSpec
from design.start import join_choices
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import DEFAULT_KAPPA
from omni_toolbox.params import RobotParams

__all__ = ["REMEDY", "NotCertifiedError", "certifies", "choose_bound", "joined_options"]

REMEDY = (
    "lower the bandwidth (--fastest finds the fastest that certifies), use a smaller "
    "uncertainty box or loads, a higher voltage_limit, or allow saturation "
    "(--allow-saturation: uncertified gains)"
)
"""What fixes a design whose drives saturate, as the refusal says it."""


class NotCertifiedError(SpecError):
    """:func:`tune` refused a design because it is not certified (the drives saturate, or the
    proof does not apply); a spec the options refuse outright is a plain SpecError.

    ``proof`` is False when the sampled proof does not apply at all (the layout, the
    trajectory or the sample count), so that no other bandwidth can certify either.
    """

    def __init__(self, message: str, *, proof: bool = True) -> None:
        super().__init__(message)
        self.proof = proof


def certifies(spec: PDSpec | Sequence[PDSpec], **options: Any) -> tuple[bool, str]:
    """Whether :func:`tune` with ``spec`` and ``options`` certifies, and the one-line reason.

    Cheaper than :func:`tune` where the layer bound decides alone (``bound`` ``"auto"``
    or ``"layer"``: the voltage bound, on the same proof with a larger ``Phi``, never
    certifies where the layer bound does not); used by :func:`design.search.fastest`. A
    spec the options refuse outright (:class:`~omni_toolbox.exceptions.SpecError`) does
    not certify. The shaped start's join times are chosen as :func:`tune` chooses them.
    """
    try:
        options = joined_options(spec, options)
    except SpecError as error:
        return False, str(error)
    return _certifies(spec, options)


def joined_options(spec: PDSpec | Sequence[PDSpec], options: dict[str, Any]) -> dict[str, Any]:
    """``options`` with the shaped start's join times chosen (:mod:`design.start`).

    The join of each share of :data:`design.start.JOIN_SHARES` in turn, the first that
    certifies; none: the first share's (its refusal is the one reported).
    """
    if options.get("start", "step") != "shaped" or options.get("join_time") is not None:
        return options
    robot = options.get("robot") or RobotParams.default()
    cases = resolve_scenarios(options.get("scenarios", DEFAULT_SCENARIOS))
    choices = join_choices(robot, cases)
    for joins in choices:
        trial = {**options, "join_time": joins}
        if _certifies(spec, trial)[0]:
            return trial
    return {**options, "join_time": choices[0]}


def _certifies(spec: PDSpec | Sequence[PDSpec], options: dict[str, Any]) -> tuple[bool, str]:
    """:func:`certifies` with the join times given (or the step start)."""
    bound = options.get("bound", "auto")
    try:
        _, setting = build_setting(
            options.get("robot"),
            spec,
            uncertainty=options.get("uncertainty"),
            sample_time=options.get("sample_time", 1e-3),
            alpha=options.get("alpha", 1.0),
            kappa=options.get("kappa", DEFAULT_KAPPA),
            margin=options.get("margin", DEFAULT_MARGIN),
            eta=options.get("eta", 0.0),
            error_bound=options.get("error_bound"),
            velocity_envelope=options.get("velocity_envelope"),
            voltage=options.get("voltage"),
            bound=bound,
            acceleration_envelope=options.get("acceleration_envelope"),
            scenarios=options.get("scenarios", DEFAULT_SCENARIOS),
            start=options.get("start", "step"),
            join_time=options.get("join_time"),
        )
        if bound in ("auto", "layer") and not isinstance(setting.sampled, str):
            # The layer bound certifies whenever any does (same proof, the smallest Phi).
            certificate = layer_candidate(setting).certificate
            return certificate.certified, certificate.reason
        chosen, _, _ = choose_bound(setting, bound, allow_saturation=True)
    except SpecError as error:
        return False, str(error)
    return chosen.certificate.certified, chosen.certificate.reason


def choose_bound(
    setting: Setting, bound: str, allow_saturation: bool
) -> tuple[Candidate, str, list[tuple[str, str]]]:
    """The candidate ``bound`` asks for (:mod:`design.tune`), why, and what was rejected."""
    names = ["layer", "voltage"] if bound == "auto" else [bound]
    builders = {"voltage": voltage_candidate, "layer": layer_candidate}
    tried: list[Candidate] = []
    rejected: list[tuple[str, str]] = []
    for name in names:
        try:
            candidate = builders[name](setting)
        except SpecError as error:
            if bound != "auto":
                raise
            rejected.append((name, str(error)))
            continue
        if candidate.certificate.certified:
            if bound != "auto":
                return candidate, "given (--bound)", rejected
            why = "auto: the first bound that certifies" + (
                f" ({rejected[0][0]} bound not used: {rejected[0][1]})" if rejected else ""
            )
            return candidate, why, rejected
        tried.append(candidate)
        rejected.append((name, candidate.certificate.reason))
    if not tried:
        # auto and every bound failed outright: say why for each.
        raise SpecError(_reasons(rejected))
    # A bound whose own assumptions fail is no design at all: prefer those that only saturate.
    best = min(tried, key=lambda c: (c.certificate.refused, max(c.need.voltage_needed)))
    if not allow_saturation:
        proof = not isinstance(setting.sampled, str)
        remedy = REMEDY if proof else "--allow-saturation writes the design, not certified"
        raise NotCertifiedError(f"{_reasons(rejected)}; {remedy}", proof=proof)
    rejected = [(name, why) for name, why in rejected if name != best.bound]
    why = (
        "given (--bound), not certified"
        if bound != "auto"
        else "auto: no bound certifies; the one with the smaller voltage need"
    )
    return best, why, rejected


def _reasons(rejected: list[tuple[str, str]]) -> str:
    """Every rejected bound with its reason, on one line (``auto`` reports all it tried)."""
    return "; ".join(
        f"{name} bound {why}" if why.startswith("not certified") else f"{name} bound: {why}"
        for name, why in rejected
    )
