"""Run Frama-C Eva on an exported folder and read its report."""

from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import tempfile
import time
from collections import Counter
from pathlib import Path

from omni_toolbox.exceptions import ToolchainError
from omni_toolbox.prove import unchanged
from omni_toolbox.prove.driver import ExportInfo, describe, driver_text
from omni_toolbox.prove.result import Alarm, FunctionProof, ProofResult, StateClaim

__all__ = [
    "DEBIAN_PACKAGE",
    "EVA_SETTINGS",
    "STATE_SETTINGS",
    "WP_PACKAGES",
    "WP_SETTINGS",
    "prove_export",
    "require_frama_c",
    "require_wp",
]

DEBIAN_PACKAGE = "frama-c-base"
"""The Debian package of Frama-C (Eva and WP)."""

WP_PACKAGES = ("why3", "z3")
"""The Debian packages WP needs here: Why3 (its link to the provers) and the prover Z3."""

WP_SETTINGS = ("-wp-prover", "z3", "-wp-timeout", "30")
"""WP's settings for the contracts Eva uses instead of a body (:func:`prove_export`)."""

EVA_SETTINGS = (
    "-eva-precision",
    "1",
    "-eva-split-limit",
    "256",
    "-eva-split-return",
    "auto",
    "-eva-partition-history",
    "1",
    "-eva-interprocedural-history",
    "-eva-auto-loop-unroll",
    "64",
    "-warn-signed-downcast",
)
"""Eva's precision settings, as passed. ``-eva-precision 1`` (Eva's own presets: slevel,
plevel, ...); ``-eva-split-limit 256`` lets the ``split`` comment of the fixed-point
``fx_quarter`` analyse each of its (at most 129) table segments apart;
``-eva-split-return auto`` with ``-eva-partition-history 1 -eva-interprocedural-history``
keeps a call's refused and accepted paths apart up to the caller, so that the driver's
assertions see each status alone; ``-eva-auto-loop-unroll 64`` unrolls the loops over
the parameter vector (31 elements), so that each element keeps its own range. None
restricts an input: the driver gives every input every value of its C type.
``-warn-signed-downcast`` makes every conversion to a signed type of a value it cannot hold
an alarm too (C99 leaves its result to the implementation; the fixed-point products are
``int64`` narrowed to ``int32``, so this is where their overflow would show). Signed
overflow, invalid memory access, division by zero, invalid shifts, uninitialised reads,
float-to-int conversions out of range and (fixed point) every assertion of the driver
are alarms (Frama-C's defaults)."""

STATE_SETTINGS = ("-eva-split-return", "full", "-eva-partition-value", "fc_wrote")
"""The settings of the two runs on the state (:mod:`omni_toolbox.prove.unchanged`):
each status a call returns, and each value of the ghost ``fc_wrote`` (the fields the call
wrote), kept apart up to the driver's assertions."""

TIMEOUT_SECONDS = 600.0


def require_frama_c() -> str:
    """The path of ``frama-c``; :class:`ToolchainError` (one line naming the Debian
    package) if it is not on ``PATH``."""
    found = shutil.which("frama-c")
    if found is None:
        raise ToolchainError(
            f"--prove needs frama-c, not found on PATH; install the Debian package"
            f" {DEBIAN_PACKAGE} (apt-get install {DEBIAN_PACKAGE})"
        )
    return found


def require_wp() -> None:
    """:class:`ToolchainError` (one line naming the Debian packages) unless ``why3`` and
    ``z3`` are on ``PATH`` (the proof of a float or double export runs WP with Z3)."""
    missing = [name for name in WP_PACKAGES if shutil.which(name) is None]
    if missing:
        raise ToolchainError(
            f"--prove of a float or double export needs {' and '.join(missing)} (WP's"
            f" prover), not found on PATH; install the Debian packages"
            f" {' '.join(WP_PACKAGES)} (apt-get install {' '.join(WP_PACKAGES)})"
        )


def _special_float(info: ExportInfo) -> tuple[str, ...]:
    # The float exports detect a non-finite input or result by computing with it (x - x
    # is NaN for NaN and +-Inf) and refuse it with a status: such an operation is the
    # design, not an error, so Eva is told not to alarm on non-finite values; what must
    # hold, finite voltages within the limit on status 0, is the driver's assertion.
    return () if info.fixed else ("-warn-special-float", "none")


def _use_spec(info: ExportInfo) -> tuple[str, ...]:
    # The clips with an ACSL contract in the source (codegen.wrapper.clip_contracts): Eva
    # uses the contract, WP proves it on the body (prove_export).
    return ("-eva-use-spec", ",".join(info.contracted)) if info.contracted else ()


def _partition(info: ExportInfo) -> tuple[str, ...]:
    # Run-time parameters: the driver's fc_ready is st.ready after each call; keeping the
    # states of each value apart keeps a refused p out of the accepted states' intervals.
    return ("-eva-partition-value", "fc_ready") if info.parameters else ()


def _run(command: list[str], cwd: Path, env: dict[str, str] | None = None) -> str:
    try:
        done = subprocess.run(
            command,
            cwd=cwd,
            capture_output=True,
            text=True,
            check=False,
            timeout=TIMEOUT_SECONDS,
            env=env,
        )
    except subprocess.TimeoutExpired:
        raise ToolchainError(f"frama-c did not finish in {TIMEOUT_SECONDS:g} s") from None
    output = done.stdout + done.stderr
    if done.returncode != 0:
        tail = " ".join(line.strip() for line in output.strip().splitlines()[-3:])
        raise ToolchainError(f"frama-c failed (exit status {done.returncode}): {tail}")
    return output


def _read_report(path: Path, info: ExportInfo, driver: Path) -> list[dict[str, str]]:
    """The report's rows of the export (source, and the header's contracts) and the driver
    (not Frama-C's library)."""
    names = {info.source.name, info.header.name, driver.name}
    with path.open(encoding="utf-8", newline="") as stream:
        rows = list(csv.DictReader(stream, delimiter="\t"))
    return [row for row in rows if row.get("file") in names]


_VALID = {"Valid", "Valid under hyp.", "Valid but dead"}


def prove_export(directory: Path, *, frama_c: str | None = None) -> ProofResult:
    """Frama-C Eva on the export in ``directory`` driven by its header's contract.

    The first run proves the absence of run-time errors and the status contract over
    every call sequence; two more runs of one call each (:mod:`omni_toolbox.prove.
    unchanged`, :data:`STATE_SETTINGS`) prove per exported function what a refused call
    writes of the state (``ProofResult.state_claims``), under the absence of run-time
    errors the first run establishes.

    Parameters
    ----------
    directory
        A folder ``omni-toolbox export`` wrote (``--real`` any, either controller, baked
        or vector parameters).
    frama_c
        The ``frama-c`` executable (default: :func:`require_frama_c`).

    Returns
    -------
    ProofResult
        Per function the alarms by kind and the properties proven, the analysis
        settings and the verdict. The export's folder is not written to.

    Raises
    ------
    ToolchainError
        If Frama-C is missing (naming :data:`DEBIAN_PACKAGE`), fails or times out.
    InputFileError
        If ``directory`` holds no export.
    """
    info = describe(Path(directory))
    executable = frama_c or require_frama_c()
    if info.contracted:
        require_wp()
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="omni-prove-") as scratch:
        work = Path(scratch)
        driver = work / "omni_prove_driver.c"
        driver.write_text(driver_text(info), encoding="utf-8")
        report = work / "report.csv"
        settings = (*EVA_SETTINGS, *_partition(info), *_special_float(info), *_use_spec(info))
        env, wp = None, _wp(info)
        if wp:
            # A Why3 configuration of this run's own (the provers found on PATH), so that
            # the user's ~/.why3.conf is neither needed nor read.
            env = {**os.environ, "WHY3CONFIG": str(work / "why3.conf")}
            _run(["why3", "config", "detect"], work, env)
        sources = (info.source.resolve(), driver)
        command = _eva_command(executable, info, sources, settings, report, then=wp)
        output = _run(command, work, env)
        rows = _read_report(report, info, driver)
        state_settings = _state_settings(info)
        claims, writes = _state_on_refusal(info, executable, work, state_settings)
    seconds = time.monotonic() - start
    exported = [info.api + "_reset", info.api + "_step"]
    if info.parameters:
        exported.append(info.api + "_set_parameters")
    # Eva prints a function's final values only if some call of it returns.
    reached = tuple(name for name in exported if f"Values at end of function {name}:" in output)
    missing = tuple(name for name in exported if name not in reached)
    alarms, functions = _tally(rows)
    listed = {f.function for f in functions}
    # An exported function with no property left to check (every operation proven safe
    # without an alarm to report) is listed too, with 0 of 0.
    functions = tuple(
        sorted(
            (*functions, *(FunctionProof(n, (), 0, 0) for n in reached if n not in listed)),
            key=lambda f: f.function,
        )
    )
    return ProofResult(
        api=info.api,
        real="fixed" if info.fixed else info.real,
        functions=functions,
        alarms=alarms,
        settings="frama-c -eva " + " ".join((*settings, *wp)),
        reached=reached,
        missing=missing,
        seconds=seconds,
        wp_goals=_wp_goals(output) if wp else None,
        wp_functions=info.contracted,
        state_claims=claims,
        state_settings="frama-c -eva " + " ".join(state_settings),
        state_writes=writes,
    )


def _eva_command(
    executable: str,
    info: ExportInfo,
    sources: tuple[Path, ...],
    settings: tuple[str, ...],
    report: Path,
    *,
    then: tuple[str, ...] = (),
) -> list[str]:
    """Frama-C on ``sources`` (the export's headers on the include path) from ``main``: Eva
    with ``settings``, the stages ``then`` (e.g. ``-then -wp ...``), then the CSV report."""
    return [
        executable,
        "-machdep",
        "x86_64",
        f"-cpp-extra-args=-I{info.directory.resolve()}",
        *(str(source) for source in sources),
        "-main",
        "main",
        "-eva",
        *settings,
        "-eva-msg-key=-summary",
        *then,
        "-then",
        "-report-csv",
        str(report),
    ]


def _state_settings(info: ExportInfo) -> tuple[str, ...]:
    """The state runs' settings: :data:`STATE_SETTINGS` and, as in the first run, no
    alarm on non-finite floats and the clips' contracts (which the first run's WP
    proves)."""
    return (*STATE_SETTINGS, *_special_float(info), *_use_spec(info))


def _state_on_refusal(
    info: ExportInfo, executable: str, work: Path, settings: tuple[str, ...]
) -> tuple[tuple[StateClaim, ...], tuple[str, ...]]:
    """The two runs of :mod:`omni_toolbox.prove.unchanged`: the claims with their status,
    and the writes to the state no ``st->`` statement makes (run 1's alarms)."""
    text = info.source.read_text(encoding="utf-8")
    unit = work / info.source.name  # the copies keep the source's name and lines

    def eva(code: str, name: str) -> list[dict[str, str]]:
        unit.write_text(code, encoding="utf-8")
        report = work / f"{name}.csv"
        _run(_eva_command(executable, info, (unit,), settings, report), work)
        with report.open(encoding="utf-8", newline="") as stream:
            rows = list(csv.DictReader(stream, delimiter="\t"))
        return [row for row in rows if row.get("file") == unit.name]

    ghost = "/*@ ghost int fc_wrote; */ "
    sites = ghost + unchanged.without_writes(text) + unchanged.sites_driver_text(info)
    writes = unchanged.write_alarms(eva(sites, "writes"))
    fields = unchanged.instrument(text, unchanged.field_bits(info))
    fields += unchanged.flag_driver_text(info)
    # The report names an assertion by its predicate, not its name: find it by its line.
    lines = {
        name: number
        for number, line in enumerate(fields.splitlines(), start=1)
        for name in re.findall(r"assert (\w+):", line)
    }
    status = {
        int(row.get("line") or 0): row.get("status", "")
        for row in eva(fields, "fields")
        if row.get("property kind") == "user assertion"
    }
    claims = tuple(
        StateClaim(
            c.function,
            c.text,
            "unmarked writes" if writes else status.get(lines.get(c.name, 0), ""),
        )
        for c in unchanged.claims(info)
    )
    return claims, writes


def _wp(info: ExportInfo) -> tuple[str, ...]:
    """``-then -wp`` on the functions Eva used the contract of (none: no WP)."""
    if not info.contracted:
        return ()
    return ("-then", "-wp", "-wp-fct", ",".join(info.contracted), *WP_SETTINGS)


def _wp_goals(output: str) -> tuple[int, int]:
    """``(proven, total)`` of WP's summary line ``[wp] Proved goals: 12 / 12``."""
    found = re.search(r"\[wp\] Proved goals:\s+(\d+) / (\d+)", output)
    if found is None:
        raise ToolchainError("frama-c -wp printed no goal summary")
    return int(found.group(1)), int(found.group(2))


def _tally(rows: list[dict[str, str]]) -> tuple[tuple[Alarm, ...], tuple[FunctionProof, ...]]:
    alarms: list[Alarm] = []
    per_kind: dict[str, Counter[str]] = {}
    proven: Counter[str] = Counter()
    total: Counter[str] = Counter()
    for row in rows:
        function = row.get("function", "")
        status = row.get("status", "")
        kind = row.get("property kind", "")
        if kind in {"assigns clause", "from clause"} and status == "Considered valid":
            continue  # the library's specifications of Frama-C's own builtins
        total[function] += 1
        per_kind.setdefault(function, Counter())
        if status in _VALID:
            proven[function] += 1
            continue
        per_kind[function][kind] += 1
        alarms.append(
            Alarm(
                function=function,
                kind=kind,
                file=row.get("file", ""),
                line=int(row.get("line") or 0),
                property=row.get("property", ""),
            )
        )
    functions = tuple(
        FunctionProof(
            function=name,
            alarms=tuple(sorted(per_kind[name].items())),
            proven=proven[name],
            total=total[name],
        )
        for name in sorted(total)
    )
    return tuple(alarms), functions
