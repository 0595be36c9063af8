"""What a robustness campaign found: per-sample outcomes, their summary and its table.

Per sample the campaign records the max and RMS tracking error per axis and the
steady error over the last second (all three by :func:`omni_toolbox.metrics.batch_metrics`),
the peak of ``|s| / Phi`` (the design's guarantee is ``<= 1``) and the peak
voltage. A sample **meets the designed bound** when ``|s| <= Phi`` on every
axis for the whole run *and* its steady error is within the design's ultimate
bound ``||h||_1 Phi``, which the caller passes (``design.bounds.error_gains``
computes it; the runtime does not import the design package).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from omni_toolbox import controllers
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.robustness.sampling import CampaignSamples

__all__ = ["CampaignResult", "summary", "summary_table"]

Array = npt.NDArray[np.float64]
Mask = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class CampaignResult:
    """Per-sample outcomes of a campaign (arrays with a leading axis ``B``)."""

    samples: CampaignSamples
    controller: str
    max_error: Array
    """``max_t |e|`` per axis, shape (B, 3), m, m, rad."""
    rms_error: Array
    """RMS of ``e`` per axis (``metrics``: trapezoidal mean of ``e^2``), shape (B, 3)."""
    s_ratio: Array
    """``max_t |s| / Phi`` per axis, shape (B, 3) (ISMC and SMC; NaN for PID)."""
    steady_error: Array
    """``max |e|`` over the last second, per axis, shape (B, 3)."""
    peak_voltage: Array
    """``max |u_i|``, shape (B,), V."""
    error_bound: tuple[float, float, float] | None
    """The design's ultimate bound ``||h||_1 Phi`` per axis, m, m, rad; None if not given."""
    controller_steps: int
    """Controller steps simulated in all."""
    peak_error: Array | None = None
    """``max |e|`` per axis after the transient, shape (B, 3), m, m, rad: from the PD
    design's 2 % settling time (``metrics.pd_settling_time``), as in the report;
    ``max_error`` includes the initial offset. None if not computed."""
    transient_end: tuple[float, float, float] | None = None
    """Where :attr:`peak_error`'s window starts per axis, s."""

    @property
    def certified(self) -> bool:
        """Whether the designed bound applies: the controller is ``certifiable`` (the ISMC).

        A PID has no ``s``; the classical SMC's ``s`` starts away from 0 (reaching phase);
        the super-twisting law is not what the certificate proves.
        """
        return controllers.controller(self.controller).certifiable

    @property
    def judged(self) -> bool:
        """Whether the steady errors can be judged: an ISMC campaign given its error bound."""
        return self.certified and self.error_bound is not None

    @property
    def met_layer(self) -> Mask:
        """Per sample: ``|s| <= Phi`` on every axis for the whole run, shape (B,)."""
        return np.all(self.s_ratio <= 1.0, axis=1)

    @property
    def met_error_bound(self) -> Mask:
        """Per sample: steady error within the design's bound on every axis, shape (B,).

        Raises
        ------
        ParameterError
            If the campaign was run without ``error_bound``.
        """
        if self.error_bound is None:
            raise ParameterError("the campaign was run without error_bound: nothing to meet")
        return np.all(self.steady_error <= np.asarray(self.error_bound), axis=1)

    @property
    def met_bound(self) -> Mask:
        """Per sample: both of the above, shape (B,)."""
        return self.met_layer & self.met_error_bound

    @property
    def worst_index(self) -> int:
        """The sample with the largest steady error relative to the bound.

        Without a bound, relative to the largest steady error of each axis.
        """
        scale = (
            np.max(self.steady_error, axis=0)
            if self.error_bound is None
            else np.asarray(self.error_bound)
        )
        with np.errstate(divide="ignore", invalid="ignore"):
            relative = np.nan_to_num(self.steady_error / scale, nan=0.0)
        return int(np.argmax(np.max(relative, axis=1)))

    def worst_case(self) -> dict[str, float]:
        """Parameters and outcome of :attr:`worst_index`, for the report."""
        k = self.worst_index
        case = {f"{name}_factor": float(v[k]) for name, v in self.samples.factors.items()}
        case.update(dict(zip(("F_x", "F_y", "M"), map(float, self.samples.loads[k]), strict=True)))
        case.update(
            {f"{a}_0": float(v) for a, v in zip(AXES, self.samples.initial_poses[k], strict=True)}
        )
        case.update(
            {f"steady_e_{a}": float(v) for a, v in zip(AXES, self.steady_error[k], strict=True)}
        )
        case.update(
            {f"max_s_over_phi_{a}": float(v) for a, v in zip(AXES, self.s_ratio[k], strict=True)}
        )
        return case


def summary(result: CampaignResult, *, gains: Gains | None = None) -> dict[str, object]:
    """Distributions (median, 95th percentile, max) and pass fractions, JSON-ready.

    A fraction is None where it means nothing: the bound is the ISMC's, and the
    steady-error fractions need ``error_bound``. Non-finite figures stay floats
    (``omni_toolbox.app.outputs.to_json`` writes them as null). With ``gains``,
    also ``gains_certified`` (true, false, or None when unknown) and
    ``gains_certificate`` (``Gains.certificate``): for gains that are not
    certified the fractions measure the design, they do not confirm a guarantee.
    """

    def spread(values: Array) -> dict[str, list[float]]:
        # A diverged run's inf makes the percentile's interpolation inf - inf: NaN (null).
        with np.errstate(invalid="ignore"):
            return {
                "median": np.nanmedian(values, axis=0).tolist(),
                "p95": np.nanpercentile(values, 95, axis=0).tolist(),
                "max": np.nanmax(values, axis=0).tolist(),
            }

    info: dict[str, object] = {
        "controller": result.controller,
        "samples": result.samples.size,
        "max_error": spread(result.max_error),
        "peak_error_after_transient": (
            None if result.peak_error is None else spread(result.peak_error)
        ),
        "transient_end": None if result.transient_end is None else list(result.transient_end),
        "rms_error": spread(result.rms_error),
        "s_over_phi": (
            spread(result.s_ratio)
            if controllers.controller(result.controller).boundary_layer
            else None
        ),
        "steady_error": spread(result.steady_error),
        "error_bound": None if result.error_bound is None else list(result.error_bound),
        # The designed bound is the ISMC's; for PID and SMC the fractions mean nothing.
        "fraction_met_layer": float(np.mean(result.met_layer)) if result.certified else None,
        "fraction_met_error_bound": (
            float(np.mean(result.met_error_bound)) if result.judged else None
        ),
        "fraction_met_bound": float(np.mean(result.met_bound)) if result.judged else None,
        "worst_case": result.worst_case(),
    }
    if gains is not None:
        info["gains_certified"] = gains.certified
        info["gains_certificate"] = gains.certificate
    return info


def _cell(value: float | None) -> str:
    return f"{'n/a':>11}" if value is None else f"{value:>11.3g}"


def summary_table(result: CampaignResult, *, gains: Gains | None = None) -> str:
    """A plain-text report of :func:`summary`; first the certificate of ``gains`` if not held."""
    info = summary(result)
    units = ("m", "m", "rad")
    lines = []
    if gains is not None and gains.certified is False:
        reason = gains.certificate.removeprefix("not certified: ") or "no reason recorded"
        lines.append(
            "NOT CERTIFIED: the fractions below measure the design, they do not confirm a "
            f"guarantee, because {reason}"
        )
    lines += [
        f"{result.controller.upper()}: {result.samples.size} samples",
        f"{'quantity':<32} {'axis':<6} {'median':>11} {'p95':>11} {'max':>11}",
    ]
    rows = [("max |e| (incl. initial)", "max_error")]
    if info["peak_error_after_transient"] is not None:
        rows.append(("peak |e| after transient", "peak_error_after_transient"))
    rows += [
        ("rms e", "rms_error"),
        ("steady |e| (last 1 s)", "steady_error"),
    ]
    if info["s_over_phi"] is not None:
        rows.append(("max |s|/Phi", "s_over_phi"))
    for label, key in rows:
        table = info[key]
        assert isinstance(table, dict)
        for i, axis in enumerate(AXES):
            unit = "" if key == "s_over_phi" else f" [{units[i]}]"
            lines.append(
                f"{label + unit:<32} {axis:<6} {_cell(table['median'][i])} "
                f"{_cell(table['p95'][i])} {_cell(table['max'][i])}"
            )
    if result.transient_end is not None:
        ends = ", ".join(f"{v:.3g}" for v in result.transient_end)
        lines.append(f"transient: until the PD design's 2 % settling time (x, y, theta): {ends} s")
    if result.error_bound is not None:
        bound = ", ".join(f"{b:.3g}" for b in result.error_bound)
        lines.append(f"designed error bound ||h||_1 Phi (x, y, theta): {bound}")
    if result.judged:
        lines += [
            f"met |s| <= Phi throughout:        {100 * np.mean(result.met_layer):.1f} %",
            f"met the steady error bound:       {100 * np.mean(result.met_error_bound):.1f} %",
            f"met both (the designed bound):    {100 * np.mean(result.met_bound):.1f} %",
        ]
    elif result.certified:
        lines += [
            f"met |s| <= Phi throughout:        {100 * np.mean(result.met_layer):.1f} %",
            "met the steady error bound:       n/a (no error bound given)",
        ]
    else:
        lines.append("met the designed bound:           n/a (the bound is the ISMC's)")
    lines.append("worst case (largest steady error / bound):")
    lines += [f"  {k} = {v:.6g}" for k, v in result.worst_case().items()]
    return "\n".join(lines)
