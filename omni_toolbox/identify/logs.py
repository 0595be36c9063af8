"""The log format of identification: read, validate and write logged runs.

A log is a CSV file with a header row and one row per sample::

    t,u_1,...,u_n,count_1,...,count_n[,x,y,theta][,i_1,...,i_n]

* ``t``: time, s, strictly increasing and uniform within 1 %;
* ``u_i``: the voltage actually applied to wheel ``i``, V;
* either ``count_i``: cumulative x4-decoded encoder counts (``4 encoder_ppr`` per
  wheel turn), or ``phi_i``: the wheel angle, rad. Both have the sign and zero
  of the simulator's wheel angles: a positive wheel speed drives the robot along
  that wheel's drive direction (eq. (5));
* optional ``x, y, theta``: an external pose (m, m, rad; e.g. motion capture);
* optional ``i_i``: wheel currents, A.

An excitation profile (``omni-toolbox excite``) is the same file with only
``t`` and ``u_i``. Every defect is a :class:`~omni_toolbox.exceptions.LogError`
naming the file and what is wrong: a missing, duplicate or unknown column,
non-monotonic or non-uniform time, a value that is not a finite number, a log
too short to fit, or a wheel count that does not match the robot.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox.csvtext import decimal_fault
from omni_toolbox.exceptions import LogError

__all__ = [
    "MIN_SAMPLES",
    "SAMPLE_TIMES",
    "TIME_TOLERANCE",
    "Log",
    "read_log",
    "read_profile",
    "write_log",
]

Array = npt.NDArray[np.float64]

MIN_SAMPLES = 200
"""Fewest samples a log may have: the velocity smoothing alone spans tens of samples."""

TIME_TOLERANCE = 0.01
"""Largest relative deviation of a time step from the median step."""

SAMPLE_TIMES = (1e-4, 5e-2)
"""The sample times a log may have, s (10 kHz to 20 Hz): outside, the model's one RK4 step
per sample is either needlessly fine or no longer the robot (and ``t`` is likely not in s)."""

_INDEXED = re.compile(r"^(u|count|phi|i)_([0-9]+)$")
_POSE = ("x", "y", "theta")


@dataclass(frozen=True)
class Log:
    """One logged run, validated.

    Attributes
    ----------
    name : str
        Where it came from (the file name), for messages and reports.
    t : ndarray, shape (N,)
        s.
    voltage : ndarray, shape (N, n)
        Applied wheel voltages, V.
    wheel_angle : ndarray, shape (N, n) or None
        rad (converted from counts when the log has counts); None for a profile.
    counts_per_turn : int or None
        Counts per wheel turn when the log held counts (the quantum is
        ``2 pi / counts_per_turn``); None when it held angles.
    pose : ndarray, shape (N, 3) or None
        External ``[x, y, theta]``.
    current : ndarray, shape (N, n) or None
        Wheel currents, A.
    """

    name: str
    t: Array
    voltage: Array
    wheel_angle: Array | None = None
    counts_per_turn: int | None = None
    pose: Array | None = None
    current: Array | None = None

    @property
    def n_samples(self) -> int:
        """Number of samples ``N``."""
        return len(self.t)

    @property
    def n_wheels(self) -> int:
        """Number of wheels ``n``."""
        return int(self.voltage.shape[1])

    @property
    def sample_time(self) -> float:
        """The mean time step, s."""
        return float((self.t[-1] - self.t[0]) / (len(self.t) - 1))

    def sliced(self, start: int, stop: int | None = None) -> Log:
        """Samples ``start:stop`` as a new log (a run that starts in motion, say)."""
        cut = slice(start, stop)

        def part(values: Array | None) -> Array | None:
            return None if values is None else values[cut]

        return Log(
            name=self.name,
            t=self.t[cut],
            voltage=self.voltage[cut],
            wheel_angle=part(self.wheel_angle),
            counts_per_turn=self.counts_per_turn,
            pose=part(self.pose),
            current=part(self.current),
        )


def _parse(path: Path) -> tuple[list[str], Array]:
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark is fine
    except FileNotFoundError:
        raise LogError(f"{path}: log not found") from None
    except IsADirectoryError:
        raise LogError(f"{path}: is a directory, expected a CSV log") from None
    except UnicodeDecodeError:
        raise LogError(f"{path}: not a CSV text file (not UTF-8)") from None
    numbered = [(n + 1, line) for n, line in enumerate(text.splitlines()) if line.strip()]
    if not numbered:
        raise LogError(f"{path}: empty file, expected a CSV header t,u_1,...")
    lines = [line for _, line in numbered]
    _check_delimiter(path, numbered[0][0], lines[0])
    header = [name.strip() for name in lines[0].split(",")]
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise LogError(f"{path}: duplicate column {name!r}")
        seen.add(name)
    try:  # the fast path, for plain decimal data only; the loop below names any defect
        if len(lines) < 2:
            raise ValueError("no rows")
        data = "\n".join(lines[1:])
        if _PLAIN_DATA.fullmatch(data) is None:
            raise ValueError("not plain decimal numbers")
        rows = np.loadtxt(io.StringIO(data), delimiter=",", ndmin=2)
        if rows.shape == (len(lines) - 1, len(header)) and np.all(np.isfinite(rows)):
            return header, rows
    except ValueError:
        pass
    rows = np.empty((len(lines) - 1, len(header)))
    for row, (line_number, line) in enumerate(numbered[1:]):
        fields = line.split(",")
        if len(fields) != len(header):
            _check_delimiter(path, line_number, line, within=True)
            raise LogError(
                f"{path}: row {row + 1} has {len(fields)} fields, the header has {len(header)}"
            )
        for column, field in enumerate(fields):
            rows[row, column] = _number(path, line_number, header[column], row, field)
    return header, rows


_PLAIN_DATA = re.compile(r"[0-9eE+\-.,\s]*")
"""The characters of rows of plain decimal numbers (the fast path's precondition)."""

_DELIMITERS = {";": "semicolons", "\t": "tabs", "|": "vertical bars"}


def _check_delimiter(path: Path, line_number: int, line: str, *, within: bool = False) -> None:
    """Refuse a line separated by another delimiter than the comma (naming it); ``within``:
    any of them inside one field."""
    if not within and line.count(",") >= max(line.count(d) for d in _DELIMITERS):
        return
    found = max(_DELIMITERS, key=line.count)
    if not line.count(found):
        return
    raise LogError(
        f"{path}: line {line_number} is separated by {_DELIMITERS[found]}, not commas: the "
        "log must be comma-separated (t,u_1,...) with '.' as the decimal point; save it "
        "as CSV with the ',' delimiter"
    )


def _number(path: Path, line_number: int, name: str, row: int, field: str) -> float:
    """One field as a finite plain decimal number (:mod:`omni_toolbox.csvtext`), or a
    :class:`LogError` naming where."""
    text = field.strip()
    fault = decimal_fault(text)
    if fault is None:
        return float(text)
    if fault != "infinite":
        _check_delimiter(path, line_number, text, within=True)
    if fault == "separator":
        raise LogError(
            f"{path}: line {line_number}, column {name!r}: {text!r} is not a plain "
            "decimal number (no digit separators such as '_': write 1000, not 1_000)"
        )
    raise LogError(
        f"{path}: column {name!r} row {row + 1}: {text!r} is not a finite number "
        f"(line {line_number})"
    )


def _indexed(path: Path, header: list[str], prefix: str) -> list[int]:
    """Column positions of ``prefix_1..prefix_m``, checked to be numbered 1..m."""
    found: dict[int, int] = {}
    for position, name in enumerate(header):
        match = _INDEXED.match(name)
        if match and match.group(1) == prefix:
            index = int(match.group(2))
            if index in found or match.group(2).startswith("0"):
                other = header[found[index]] if index in found else f"{prefix}_{index}"
                raise LogError(
                    f"{path}: column {name!r}: wheel {index} is {other!r}; number the "
                    f"columns {prefix}_1..{prefix}_n without leading zeros, each once"
                )
            found[index] = position
    if not found:
        return []
    expected = list(range(1, len(found) + 1))
    if sorted(found) != expected:
        missing = next(i for i in expected if i not in found)
        raise LogError(f"{path}: missing column '{prefix}_{missing}'")
    return [found[i] for i in expected]


def _check_time(path: Path, t: Array) -> None:
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        row = int(np.argmax(steps <= 0.0)) + 2
        raise LogError(f"{path}: column 't' is not strictly increasing (row {row})")
    median = float(np.median(steps))
    deviation = np.abs(steps - median) / median
    if np.any(deviation > TIME_TOLERANCE):
        row = int(np.argmax(deviation)) + 2
        raise LogError(
            f"{path}: column 't' is not uniform within {100 * TIME_TOLERANCE:g} %: step "
            f"{steps[row - 2]:.6g} s at row {row}, median {median:.6g} s"
        )


def _read(path: str | Path, *, n_wheels: int, profile: bool, counts_per_turn: int) -> Log:
    path = Path(path)
    header, rows = _parse(path)
    known = {"t", *_POSE}
    unknown = [name for name in header if name not in known and not _INDEXED.match(name)]
    if unknown:
        raise LogError(
            f"{path}: unknown column {unknown[0]!r}; expected t, u_i, count_i or phi_i, "
            "x, y, theta, i_i"
        )
    if "t" not in header:
        raise LogError(f"{path}: missing column 't'")
    volts = _indexed(path, header, "u")
    if not volts:
        raise LogError(f"{path}: missing column 'u_1'")
    if len(volts) != n_wheels:
        raise LogError(
            f"{path}: {len(volts)} wheel voltage columns u_1..u_{len(volts)}, the robot has "
            f"{n_wheels} wheels"
        )
    counts, angles = _indexed(path, header, "count"), _indexed(path, header, "phi")
    currents = _indexed(path, header, "i")
    if counts and angles:
        raise LogError(f"{path}: both count_i and phi_i columns; give one of them")
    wheels = counts or angles
    if not profile and not wheels:
        raise LogError(f"{path}: missing column 'count_1' (or 'phi_1')")
    for prefix, columns in (("count", counts), ("phi", angles), ("i", currents)):
        if columns and len(columns) != n_wheels:
            raise LogError(
                f"{path}: {len(columns)} columns {prefix}_1..{prefix}_{len(columns)}, the robot "
                f"has {n_wheels} wheels"
            )
    present = [name for name in _POSE if name in header]
    if present and len(present) != 3:
        missing = next(name for name in _POSE if name not in header)
        raise LogError(f"{path}: pose column {missing!r} missing (give x, y and theta together)")
    if len(rows) < (MIN_SAMPLES if not profile else 2):
        need = MIN_SAMPLES if not profile else 2
        raise LogError(f"{path}: too short: {len(rows)} samples, need at least {need}")
    t = rows[:, header.index("t")]
    _check_time(path, t)
    if not profile:
        step = float(np.median(np.diff(t)))
        low, high = SAMPLE_TIMES
        if not low * (1 - TIME_TOLERANCE) <= step <= high * (1 + TIME_TOLERANCE):
            raise LogError(
                f"{path}: column 't': sample time {step:.6g} s, expected {low:g} to {high:g} s "
                "(t in seconds; a log in ms or us must be converted, one sampled slower than "
                "20 Hz cannot be fitted)"
            )
    wheel_angle = None
    if counts:
        raw = rows[:, counts]
        if np.any(raw != np.round(raw)):
            raise LogError(f"{path}: count_i columns must hold whole numbers of counts")
        wheel_angle = raw * (2.0 * math.pi / counts_per_turn)
    elif angles:
        wheel_angle = rows[:, angles]
    return Log(
        name=path.name,
        t=t,
        voltage=rows[:, volts],
        wheel_angle=wheel_angle,
        counts_per_turn=counts_per_turn if counts else None,
        pose=rows[:, [header.index(name) for name in _POSE]] if present else None,
        current=rows[:, currents] if currents else None,
    )


def read_log(path: str | Path, *, n_wheels: int, counts_per_turn: int) -> Log:
    """Read and validate a logged run (module docstring).

    Parameters
    ----------
    path : str or Path
    n_wheels : int
        The robot's wheel count; the log must have exactly that many wheels.
    counts_per_turn : int
        Encoder counts per wheel turn (``RobotParams.counts_per_wheel_turn``),
        to convert ``count_i`` to radians.

    Raises
    ------
    LogError
        On any defect, naming the file and the column or row.
    """
    return _read(path, n_wheels=n_wheels, profile=False, counts_per_turn=counts_per_turn)


def read_profile(path: str | Path, *, n_wheels: int) -> Log:
    """Read a voltage profile (``t, u_1..u_n``; a log's other columns are accepted and kept)."""
    return _read(path, n_wheels=n_wheels, profile=True, counts_per_turn=1)


def write_log(
    path: str | Path | None,
    t: Array,
    voltage: Array,
    *,
    counts: npt.NDArray[np.int64] | None = None,
    wheel_angle: Array | None = None,
    pose: Array | None = None,
    current: Array | None = None,
) -> str:
    """Write a log (or, with neither counts nor angles, a profile); returns the CSV text.

    Give at most one of ``counts`` (whole numbers) and ``wheel_angle`` (rad).
    """
    if counts is not None and wheel_angle is not None:
        raise LogError("write_log: give counts or wheel_angle, not both")
    n = voltage.shape[1]
    names = ["t", *(f"u_{i + 1}" for i in range(n))]
    columns: list[Array] = [t[:, None], voltage]
    formats = ["%.9g"] + ["%.9g"] * n
    if counts is not None:
        names += [f"count_{i + 1}" for i in range(n)]
        columns.append(np.asarray(counts, dtype=float))
        formats += ["%d"] * n
    if wheel_angle is not None:
        names += [f"phi_{i + 1}" for i in range(n)]
        columns.append(wheel_angle)
        formats += ["%.12g"] * n
    if pose is not None:
        names += list(_POSE)
        columns.append(pose)
        formats += ["%.12g"] * 3
    if current is not None:
        names += [f"i_{i + 1}" for i in range(n)]
        columns.append(current)
        formats += ["%.9g"] * n
    stream = io.StringIO()
    np.savetxt(stream, np.hstack(columns), delimiter=",", fmt=formats)
    text = ",".join(names) + "\n" + stream.getvalue()
    if path is not None:
        Path(path).write_text(text)
    return text
