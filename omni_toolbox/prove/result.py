"""The result of a proof: per function the alarms by kind and the properties proven."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Alarm", "FunctionProof", "ProofResult", "StateClaim"]


@dataclass(frozen=True)
class Alarm:
    """One property Frama-C Eva could not prove (an alarm or an unproven assertion)."""

    function: str
    kind: str
    """Frama-C's kind: ``signed_overflow``, ``mem_access``, ``user assertion``, ..."""
    file: str
    line: int
    property: str

    def format(self) -> str:
        """``file:line function kind: property``."""
        return f"{self.file}:{self.line} {self.function} {self.kind}: {self.property}"


@dataclass(frozen=True)
class FunctionProof:
    """The properties of one C function: Eva's alarms by kind and what was proven."""

    function: str
    alarms: tuple[tuple[str, int], ...]
    """``(kind, count)`` of the unproven properties, by kind (empty: none)."""
    proven: int
    total: int

    @property
    def alarm_count(self) -> int:
        """Unproven properties of this function."""
        return sum(count for _, count in self.alarms)


@dataclass(frozen=True)
class StateClaim:
    """What one exported function writes of the state on a refused call
    (:mod:`omni_toolbox.prove.unchanged`), and whether Eva proved it."""

    function: str
    claim: str
    status: str
    """Frama-C's status of the driver's assertion: ``Valid`` (proven), ``Dead`` (the
    function never returns that status: proven, vacuously), or anything else (not
    proven)."""

    @property
    def proven(self) -> bool:
        """The assertion is valid, or the status it is about is never returned."""
        return self.status in {"Valid", "Valid under hyp.", "Valid but dead", "Dead"}

    def verdict(self) -> str:
        """``proven``, ``proven (never returned)`` or ``NOT proven (<status>)``."""
        if not self.proven:
            return f"NOT proven ({self.status or 'no status'})"
        return "proven" if "Dead" not in self.status else "proven (never returned)"


@dataclass(frozen=True)
class ProofResult:
    """What :func:`omni_toolbox.prove.prove_export` found for one export."""

    api: str
    real: str
    functions: tuple[FunctionProof, ...]
    alarms: tuple[Alarm, ...]
    settings: str
    """The Frama-C command line's analysis settings, as run."""
    reached: tuple[str, ...]
    """The exported functions the analysis reached (each must be, or the proof is void)."""
    missing: tuple[str, ...]
    """Exported functions the analysis did not reach (a non-empty tuple fails the proof)."""
    seconds: float
    wp_goals: tuple[int, int] | None = None
    """``(proven, total)`` of WP's goals: the contracts Eva used instead of a body (the
    float exports' clips), proven on the body; ``None`` where WP did not run."""
    wp_functions: tuple[str, ...] = ()
    """The functions whose contracts Eva used instead of their bodies and WP proved."""
    state_claims: tuple[StateClaim, ...] = ()
    """Per exported function, what a refused call writes of the state (the second and
    third Eva runs, :mod:`omni_toolbox.prove.unchanged`)."""
    state_settings: str = ""
    """Their Frama-C settings, as run."""
    state_writes: tuple[str, ...] = ()
    """Writes to the state that are not a ``st->field = ...;`` statement (run 1's
    alarms): any makes every state claim unproven."""

    @property
    def alarm_count(self) -> int:
        """All unproven properties."""
        return len(self.alarms)

    @property
    def passed(self) -> bool:
        """0 alarms, every exported function reached and every WP goal proven."""
        wp_done = self.wp_goals is None or self.wp_goals[0] == self.wp_goals[1]
        return not self.alarms and not self.missing and wp_done and self.state_proven

    @property
    def state_proven(self) -> bool:
        """Every state claim proven (and there are some)."""
        return bool(self.state_claims) and all(c.proven for c in self.state_claims)

    def verdict(self) -> str:
        """The one verdict line."""
        proven = sum(f.proven for f in self.functions)
        total = sum(f.total for f in self.functions)
        head = f"proof of {self.api} ({self.real}): "
        wp = ""
        if self.wp_goals is not None:
            wp = f", WP {self.wp_goals[0]}/{self.wp_goals[1]} goals"
        held = sum(c.proven for c in self.state_claims)
        wp += f", state on refusal {held}/{len(self.state_claims)} claims"
        if self.passed:
            return (
                head
                + f"PROVEN: 0 alarms, {proven}/{total} properties valid{wp}"
                + f" ({self.seconds:.0f} s)"
            )
        reasons = []
        if self.alarms:
            reasons.append(f"{len(self.alarms)} alarms")
        if self.wp_goals is not None and self.wp_goals[0] != self.wp_goals[1]:
            reasons.append(f"WP {self.wp_goals[0]}/{self.wp_goals[1]} goals")
        if self.missing:
            reasons.append(f"not reached: {', '.join(self.missing)}")
        if not self.state_proven:
            reasons.append(f"state on refusal {held}/{len(self.state_claims)} claims")
        return head + "NOT PROVEN: " + "; ".join(reasons) + f" ({self.seconds:.0f} s)"

    def format(self) -> str:
        """The report: settings, a line per function, the alarms, the verdict.

        The driver's ``main`` is shown as ``contract (driver)``: its properties are the
        status assertions after each call; its helper ``fc_any`` is left out."""
        lines = [f"Frama-C: {self.settings}"]
        shown = [f for f in self.functions if f.function != "fc_any"]
        names = {
            f.function: "contract (driver)" if f.function == "main" else f.function for f in shown
        }
        width = max((len(n) for n in names.values()), default=8)
        for f in shown:
            kinds = ", ".join(f"{kind} {count}" for kind, count in f.alarms) or "none"
            valid = f"{f.proven}/{f.total} properties valid; " if f.total else ""
            lines.append(f"  {names[f.function]:<{width}}  {valid}alarms: {kinds}")
        if self.wp_goals is not None:
            lines.append(
                f"  WP on the bodies of {', '.join(self.wp_functions)} (Eva used their"
                f" contracts): {self.wp_goals[0]}/{self.wp_goals[1]} goals proven"
            )
        lines += [f"  alarm {a.format()}" for a in self.alarms]
        lines.append(
            "State on a refused call (two more Eva runs, one call from any state; proved"
            " under the absence of run-time errors established by the first run):"
        )
        lines.append(f"  Frama-C: {self.state_settings}")
        width = max((len(c.function) for c in self.state_claims), default=8)
        lines += [f"  {c.function:<{width}}  {c.claim}: {c.verdict()}" for c in self.state_claims]
        lines += [f"  write to the state not made by st->...: {w}" for w in self.state_writes]
        lines.append(self.verdict())
        return "\n".join(lines)

    def to_dict(self) -> dict[str, object]:
        """The result as JSON-ready data."""
        return {
            "api": self.api,
            "real": self.real,
            "passed": self.passed,
            "verdict": self.verdict(),
            "settings": self.settings,
            "seconds": round(self.seconds, 2),
            "functions": {
                f.function: {"alarms": dict(f.alarms), "proven": f.proven, "total": f.total}
                for f in self.functions
            },
            "alarms": [
                {
                    "function": a.function,
                    "kind": a.kind,
                    "file": a.file,
                    "line": a.line,
                    "property": a.property,
                }
                for a in self.alarms
            ],
            "wp_functions": list(self.wp_functions),
            "wp_goals": (
                None
                if self.wp_goals is None
                else {"proven": self.wp_goals[0], "total": self.wp_goals[1]}
            ),
            "reached": list(self.reached),
            "missing": list(self.missing),
            "state_on_refusal": {
                "proven": self.state_proven,
                "settings": self.state_settings,
                "basis": "proved under the absence of run-time errors established by the first run",
                "claims": [
                    {
                        "function": c.function,
                        "claim": c.claim,
                        "proven": c.proven,
                        "status": c.status,
                    }
                    for c in self.state_claims
                ],
                "unmarked_writes": list(self.state_writes),
            },
        }
