"""Sections of ``report.md`` that interpret rather than list: the derivation and the
certificate (:mod:`omni_toolbox.app.report` assembles them; where ISMC's advantage comes
from is :mod:`omni_toolbox.app.report_advantage`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from omni_toolbox.app.markdown import table
from omni_toolbox.app.report_choice import opening_claim
from omni_toolbox.conventions import AXES

if TYPE_CHECKING:
    from omni_toolbox.app.results import PipelineResult

__all__ = [
    "EQUATION_TITLES",
    "axis_certificates",
    "certificate_lines",
    "certificate_table",
    "derivation_section",
]

EQUATION_TITLES = {
    1: "Newton in the world frame, H = diag(1/M_t, 1/M_t, 1/I_z)",
    2: "body-frame force and moment from the wheel forces",
    3: "[f_x, f_y, M] = B_k f",
    4: "P_w'' = H R(theta) B_k f",
    5: "kinematics P_w' = T(theta) R_w omega",
    6: "DC motor torque",
    7: "wheel force f = tau_m / R_w",
    8: "wheel force from the voltage",
    9: "the model P_w'' = A_w P_w' + B_w(theta) U_C",
    21: "z_s' of the integral sliding surface",
    22: "z_s(0) = -s_0(x(0)), so s(0) = 0",
    23: "the integral sliding variable s",
    24: "switching control u_1 = -Gamma sgn(s)",
    47: "PD law U_0 = -K_p e - K_d e'",
    49: "the robot's sliding variable s",
    52: "boundary layer U = -K_p e - K_d e' - rho sat(s/Phi)",
}
"""A short title per checked equation (``/docs`` and the paper's numbering)."""


def derivation_section(result: PipelineResult) -> list[str]:
    """One row per equation; each proof stated once, by number, with the equations it supports."""
    failed = [label for label, ok, _ in result.derivation_checks if not ok]
    verdict = "all passed" if not failed else f"FAILED: {', '.join(failed)}"
    lines = [
        "## 1. Derivation (SymPy)",
        "",
        f"Eqs. (1)-(9) and the ISMC law derived symbolically and checked against the numeric "
        f"model (`omni_toolbox.model`): {verdict}.",
        "",
    ]
    report = result.derivation
    if report is None:  # a result built by hand: only the labels are known
        plain = [(label, "ok" if ok else "FAILED", d) for label, ok, d in result.derivation_checks]
        return [*lines, *table(["check", "result", "detail"], plain)]
    proofs: dict[str, list[int]] = {}
    proof_ok: dict[str, bool] = {}
    for check in report.results:
        if check.kind == "proof":
            proofs.setdefault(check.name, []).append(check.equation)
            proof_ok[check.name] = proof_ok.get(check.name, True) and check.passed
    number = {name: k + 1 for k, name in enumerate(proofs)}
    rows = []
    for equation in report.equations:
        checks = report.for_equation(equation)
        cited = sorted({number[c.name] for c in checks if c.kind == "proof"})
        numeric = [
            f"{c.name.removesuffix(' = omni_toolbox.model')}: {c.detail}"
            for c in checks
            if c.kind == "numeric"
        ]
        rows.append(
            (
                f"({equation})",
                EQUATION_TITLES.get(equation, ""),
                ", ".join(f"P{k}" for k in cited) or "-",
                "; ".join(numeric) or "-",
                "ok" if all(c.passed for c in checks) else "FAILED",
            )
        )
    lines += table(
        ["eq.", "what", "proofs", "numeric checks (against omni_toolbox.model)", "result"], rows
    )
    proof_rows = [
        (
            f"P{number[name]}",
            name,
            ", ".join(f"({e})" for e in sorted(set(equations))),
            "ok" if proof_ok[name] else "FAILED",
        )
        for name, equations in proofs.items()
    ]
    lines += ["The proofs, each once:", ""]
    lines += table(["proof", "statement", "supports", "result"], proof_rows)
    return lines


_ACCELERATION = ("m/s^2", "m/s^2", "rad/s^2")


def _because(reason: str) -> str:
    """The certificate's reason without its "not certified: " lead, capitalised."""
    text = reason.removeprefix("not certified: ")
    return text[:1].upper() + text[1:]


def axis_certificates(result: PipelineResult) -> list[tuple[str, bool, str]]:
    """``(axis, certified, why not)`` per axis, from the design's certificate.

    A saturated wheel perturbs every axis through ``B_w``, so when any wheel
    saturates no axis is certified; the axes whose demand exceeds their
    authority are named as the cause, the others as within theirs.
    """
    certificate = result.design.certificate
    if certificate is None:
        return [(axis, False, "the design carries no certificate") for axis in AXES]
    if certificate.certified:
        return [(axis, True, "") for axis in AXES]
    wheels = ", ".join(str(k) for k in certificate.saturating_wheels) or "none"
    rows = []
    for i, axis in enumerate(AXES):
        asks = (
            f"the law may ask {certificate.demand[i]:.4g} {_ACCELERATION[i]}, the drives give "
            f"{certificate.authority[i]:.4g} {_ACCELERATION[i]} at rest"
        )
        if axis in certificate.limiting_axes:
            why = f"beyond the drives: {asks}"
        else:
            why = (
                f"within its authority ({asks}), but wheel(s) {wheels} saturate and a "
                "saturated wheel perturbs every axis"
            )
        rows.append((axis, False, why))
    return rows


def certificate_table(result: PipelineResult) -> list[str]:
    """Section 2's certificate: the bound used and why, voltages needed, authority per axis."""
    design = result.design
    certificate = design.certificate
    lines = [
        "### Certificate",
        "",
        f"Bound used: {design.bound_used} ({design.bound_reason or 'as given'}).",
    ]
    lines += [f"Not used: {bound} bound, {why}." for bound, why in design.rejected]
    if certificate is None:
        return [*lines, "", "No certificate was computed for this design.", ""]
    lines += [
        "",
        f"{certificate.reason[0].upper()}{certificate.reason[1:]}.",
        "",
        "Worst case over every plant of the box and load within its bounds, on "
        f"{', '.join(certificate.scenarios)} from their initial poses "
        f"(initial error up to {', '.join(f'{v:.4g}' for v in design.initial_error)} m, m, rad):",
        "",
    ]
    wheels = [
        (f"wheel {k + 1}", f"{v:.4g} V", f"{certificate.voltage_limit:g} V",
         "saturates" if v > certificate.voltage_limit else "ok")
        for k, v in enumerate(certificate.voltage_needed)
    ]  # fmt: skip
    lines += table(["wheel", "voltage needed", "limit", ""], wheels)
    axes = [
        (
            axis,
            f"{certificate.demand[i]:.4g} {_ACCELERATION[i]}",
            f"{certificate.authority[i]:.4g} {_ACCELERATION[i]}",
            "ok" if ok else "not certified",
        )
        for i, (axis, ok, _) in enumerate(axis_certificates(result))
    ]
    lines += table(["axis", "demand (largest acceleration asked)", "authority at rest", ""], axes)
    return lines


Where = Literal["opening", "simulation", "advantage"]


def _scope(result: PipelineResult) -> str:
    """How ``delta`` was bounded, in words."""
    if result.design.bound_method == "layer":
        return (
            "delta by the boundary-layer bound, which covers the transient from the initial "
            "error and needs unsaturated drives, checked by the voltage each wheel needs"
        )
    return "delta by the voltage bound, over the whole voltage range and the velocity envelope"


def certificate_lines(result: PipelineResult, *, where: Where) -> list[str]:
    """What the certificate covers, for the place in the report that asks.

    ``"opening"``: when certified, one sentence saying what is certified and for what
    (the certificate's own line); else which axis is not and why; ``"simulation"``:
    what the certificate says about the runs of section 3; ``"advantage"``: what the
    sliding surface adds over a PID with the same gains.
    """
    axes = axis_certificates(result)
    missing = [(axis, why) for axis, ok, why in axes if not ok]
    held = [axis for axis, ok, _ in axes if ok]
    if where == "opening":
        if not missing:
            certificate = result.design.certificate
            claim = "" if certificate is None else opening_claim(certificate.reason)
            return [f"**Certified.** {claim}", ""]
        certificate = result.design.certificate
        reason = "" if certificate is None else f" {_because(certificate.reason)}."
        ideal = [case.s_over_phi for case in result.cases if case.sensing == "ideal"]
        measured = (
            f" (the ideal-sensing runs of section 3 stay at max |s|/Phi <= "
            f"{max(max(r) for r in ideal):.2g}, but that is measured, not proven)"
            if ideal
            else ""
        )
        lines = [
            f"**Not certified.**{reason} The voltage each wheel needs is a worst case over "
            "every plant of the uncertainty box, every load within its bounds and the whole "
            "error envelope, so the drives may saturate; then |s| <= Phi, hence the error bound "
            f"of section 2, is not guaranteed on these axes{measured}:",
            "",
        ]
        lines += [f"- {axis}: {why}" for axis, why in missing]
        return [
            *lines,
            "",
            "`design` carried on with the design marked not certified (`gains.toml` records "
            "it); the numbers below are measured, not guaranteed.",
            "",
        ]
    if where == "simulation":
        if missing:
            return [
                "Nothing here is certified (see the top of the report): the drives saturate, so "
                "neither |s| <= Phi nor the error bound is guaranteed for these runs. The rows "
                "max abs(s)/Phi show how far the ISMC's s actually went (1 = the layer's edge).",
                "",
            ]
        return [
            f"The certificate of section 2 holds ({_scope(result)}): for every plant of the "
            "box with loads within its bounds, on the design scenarios from their initial "
            "poses, with ideal sensing, |s| <= Phi at every sample and the steady error "
            "within ||h||_1 Phi. The ideal-sensing runs below are instances of it; the encoder "
            "runs measure a quantised pose, which it does not cover. The rows max abs(s)/Phi "
            "show how far the ISMC's s went (1 = the layer's edge).",
            "",
        ]
    if not held:
        return [
            "No axis of this design is certified, so here the ISMC adds no guarantee over a "
            "PID with the same gains either.",
            "",
        ]
    return [
        "What the integral sliding surface adds is the certificate of section 2 on "
        f"{', '.join(held)}: for every plant in the uncertainty box, {_scope(result)}, "
        "|s| <= Phi bounds the error by ||h||_1 Phi; a PID with the same gains has no such "
        "certificate."
        + (
            f" Axes {', '.join(a for a, _ in missing)} are not certified (see the top)."
            if missing
            else ""
        ),
        "",
    ]
