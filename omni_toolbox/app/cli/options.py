"""Options shared by several subcommands, so each is spelled and validated once."""

from __future__ import annotations

import contextlib
import math
import os
import stat
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

import click

from omni_toolbox.params import RobotParams

__all__ = ["InputFile", "force_option", "load_gains", "load_robot", "robot_option"]

F = TypeVar("F", bound=Callable[..., Any])

_KINDS = (
    (stat.S_ISFIFO, "a FIFO, a named pipe"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


class InputFile(click.Path):
    """A file the command reads, refused while the options are parsed unless it is regular.

    A FIFO would block the command and ``/dev/zero`` would never end; a directory
    or a device is no file of ``what`` either. The error is one line naming the
    path, the file's role, its kind and the option as typed, before any work
    (``error: /dev/zero: robot file is not a regular file: it is a character
    device (--robot)``). A path that does not exist is left to the reader, which
    says so with the file's role.

    Parameters
    ----------
    what : str
        The file's role, for the message: ``"robot file"``, ``"log"``.
    """

    def __init__(self, what: str) -> None:
        super().__init__(path_type=Path)
        self.what = what

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        from omni_toolbox.exceptions import InputFileError

        path = super().convert(value, param, ctx)
        if isinstance(param, click.Option):
            where = f" ({'/'.join(param.opts)})"
        else:
            where = f" ({param.human_readable_name})" if param is not None else ""
        shown = f"{os.fsdecode(path)}: {self.what}"
        try:
            mode = os.stat(path).st_mode
        except FileNotFoundError:
            return path  # the reader says "not found", naming the file's role
        except OSError as error:
            raise InputFileError(f"{shown} cannot be read ({error.strerror}){where}") from None
        if stat.S_ISDIR(mode):
            raise InputFileError(f"{shown} is a directory, not a regular file{where}")
        for test, kind in _KINDS:
            if test(mode):
                raise InputFileError(f"{shown} is not a regular file: it is {kind}{where}")
        return path


def robot_option(name: str = "--robot", help_text: str | None = None) -> Callable[[F], F]:
    """A ``--robot FILE`` option (TOML, see ``examples/default_robot.toml``)."""
    return click.option(
        name,
        type=InputFile("robot file"),
        metavar="FILE",
        default=None,
        help=help_text or "Robot parameters as TOML; default: the built-in default robot.",
    )


def gains_option(help_text: str) -> Callable[[F], F]:
    """A ``--gains FILE`` option (a gains TOML of ``omni-toolbox tune``) as ``gains_path``."""
    return click.option(
        "--gains",
        "gains_path",
        type=InputFile("gains file"),
        metavar="FILE",
        default=None,
        help=help_text,
    )


def force_option(function: F | None = None, *, writes: str = "file") -> Any:
    """A ``--force`` flag: replace existing files the command did not write (``app.outputs``).

    ``writes`` is ``"file"`` (the command writes named files) or ``"folder"``
    (it writes into an output folder, keeping a manifest); the help says which.
    Use as ``@force_option`` or ``@force_option(writes="folder")``.
    """
    if writes == "folder":
        text = (
            "Replace files in the output folder that omni-toolbox did not write there "
            "(not in its manifest), or that were changed since (never an input of the command)."
        )
    else:
        text = (
            "Replace an existing output file that omni-toolbox did not write, or that was "
            "changed since (never an input of the command)."
        )

    def decorate(target: F) -> F:
        return click.option("--force", is_flag=True, help=text)(target)

    return decorate if function is None else decorate(function)


def load_gains(path: Path, robot: RobotParams) -> Any:
    """The gains in ``path``, with a note when they were designed for another robot."""
    from omni_toolbox.gains import Gains

    gains = Gains.from_toml(path)
    warn_if_designed_for_another_robot(gains, robot)
    return gains


def load_robot(path: Path | None) -> RobotParams:
    """The robot in ``path``, or the built-in default robot when ``path`` is None.

    A robot file whose wheel angles exceed 2 pi gets a note on stderr: they are in
    radians, and degrees (the unit of ``--wheel-angles`` and ``--theta``) are an easy slip.
    """
    if path is None:
        return RobotParams.default()
    robot = RobotParams.from_toml(path)
    if any(abs(angle) > 2 * math.pi for angle in robot.wheel_angles):
        click.echo(
            f"note: {path}: wheel_angles {list(robot.wheel_angles)} are read as radians",
            err=True,
        )
    return robot


# -- the PD design spec, shared by ``tune`` and ``design`` -----------------------------------

SPEC_FORMS: tuple[tuple[str, tuple[str, str]], ...] = (
    ("poles", ("omega_n", "zeta")),
    ("transient", ("settling_time", "overshoot")),
    ("lqr", ("lqr_q", "lqr_r")),
    ("loop", ("crossover", "phase_margin")),
)
"""The four spec forms and their two options each; give one form, whole."""


def spec_options(function: F) -> F:
    """The spec options ``--omega-n/--zeta | --settling-time/--overshoot | --lqr-q/--lqr-r |
    --crossover/--phase-margin``; the command receives them as keyword arguments."""
    decorators = [
        click.option(
            "--omega-n",
            type=float,
            default=None,
            help="Natural frequency, rad/s (default 10; --zeta defaults to 1 with it).",
        ),
        click.option(
            "--zeta", type=float, default=None, help="Damping ratio (default 1; with --omega-n)."
        ),
        click.option(
            "--settling-time",
            type=float,
            default=None,
            help="2 % settling time of the error from e(0) = 1 at rest, s (with --overshoot).",
        ),
        click.option(
            "--overshoot", type=float, default=None, help="Overshoot of that error, percent."
        ),
        click.option(
            "--lqr-q", default=None, help="LQR weights Q_E,Q_DE on e and e' (with --lqr-r)."
        ),
        click.option("--lqr-r", type=float, default=None, help="LQR weight on U."),
        click.option(
            "--crossover",
            type=float,
            default=None,
            help="Gain crossover of (K_d s + K_p)/s^2, rad/s (with --phase-margin).",
        ),
        click.option(
            "--phase-margin", type=float, default=None, help="Phase margin, deg, in (0, 90)."
        ),
    ]
    for decorator in reversed(decorators):
        function = decorator(function)
    return function


def option_name(name: str) -> str:
    """``"omega_n" -> "--omega-n"``."""
    return "--" + name.replace("_", "-")


def float_list(name: str, text: str, count: int) -> tuple[float, ...]:
    """``count`` comma-separated numbers given to option ``name``; SpecError otherwise."""
    from omni_toolbox.exceptions import SpecError

    try:
        # Python's float() takes "1_000" as 1000: a typo here, not a number.
        values = () if "_" in text else tuple(float(part) for part in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise SpecError(
            f"{option_name(name)} must be {count} comma-separated numbers, got {text!r}"
        )
    return values


def parse_spec(values: dict[str, Any], *, command: str) -> Any:
    """The :mod:`design.specs` spec named by the options (default ``omega_n = 10, zeta = 1``).

    A mixed or partial spec is a :class:`~omni_toolbox.exceptions.SpecError`.
    """
    from design.specs import LoopSpec, LQRSpec, PoleSpec, TransientSpec
    from omni_toolbox.exceptions import OmniToolboxError, SpecError

    given = [
        (form, names) for form, names in SPEC_FORMS if any(values[n] is not None for n in names)
    ]
    if len(given) > 1:
        options = " and ".join(option_name(names[0]) for _, names in given)
        raise SpecError(f"give one spec form, got {options}; see omni-toolbox {command} --help")
    if not given:
        return PoleSpec(omega_n=10.0, zeta=1.0)
    form, names = given[0]
    if form == "poles":
        # Critical damping is the documented default: --omega-n alone means zeta = 1.
        values = {**values, "omega_n": values["omega_n"] if values["omega_n"] is not None else 10.0}
        values["zeta"] = values["zeta"] if values["zeta"] is not None else 1.0
    missing = [n for n in names if values[n] is None]
    if missing:
        present = next(n for n in names if values[n] is not None)
        raise SpecError(
            f"{option_name(present)} needs {option_name(missing[0])}: give "
            f"{' and '.join(option_name(n) for n in names)} together"
        )
    try:
        if form == "poles":
            return PoleSpec(omega_n=values["omega_n"], zeta=values["zeta"])
        if form == "transient":
            return TransientSpec(
                settling_time=values["settling_time"], overshoot=values["overshoot"]
            )
        if form == "lqr":
            q_e, q_de = float_list("lqr_q", values["lqr_q"], 2)
            return LQRSpec(q_e=q_e, q_de=q_de, r=values["lqr_r"])
        return LoopSpec(crossover=values["crossover"], phase_margin=values["phase_margin"])
    except OmniToolboxError as error:
        fields = {name: option_name(name) for name in names} | {
            "q_e": "--lqr-q",
            "q_de": "--lqr-q",
            "r": "--lqr-r",
        }
        raise type(error)(as_option_names(str(error), fields)) from None


def as_option_names(message: str, options: Mapping[str, str]) -> str:
    """``message`` with a leading field name (``omega_n``, ``lqr_q[1]``) as its option.

    The library names its parameters (``design.specs``, ``simulate``); the user
    typed options. ``options`` maps a field to the option as typed
    (``{"omega_n": "--omega-n"}``); other messages are returned unchanged.
    """
    head, _, rest = message.partition(" ")
    base, bracket, index = head.partition("[")
    if base in options:
        return f"{options[base]}{bracket}{index} {rest}"
    return message


@contextlib.contextmanager
def options_named(options: Mapping[str, str]) -> Iterator[None]:
    """Re-raise a toolbox error whose message starts with a field of ``options`` by its option."""
    from omni_toolbox.exceptions import OmniToolboxError

    try:
        yield
    except OmniToolboxError as error:
        renamed = as_option_names(str(error), options)
        if renamed == str(error):
            raise
        raise type(error)(renamed) from None


def uncertainty_option(function: F) -> F:
    """An ``--uncertainty FILE`` option (TOML, see ``examples/uncertainty.toml``)."""
    return click.option(
        "--uncertainty",
        type=InputFile("uncertainty file"),
        metavar="FILE",
        default=None,
        help="Uncertainty box as TOML (examples/uncertainty.toml); default: the documented box.",
    )(function)


def load_uncertainty(path: Path | None) -> Any:
    """The uncertainty spec in ``path``, or the documented default box."""
    from omni_toolbox.uncertainty import UncertaintySpec

    return UncertaintySpec.default() if path is None else UncertaintySpec.from_toml(path)


def bound_option(function: F) -> F:
    """A ``--bound auto|voltage|layer`` option: how ``delta`` of eq. (51) is bounded."""
    return click.option(
        "--bound",
        type=click.Choice(["auto", "voltage", "layer"]),
        default="auto",
        show_default=True,
        help="delta over the whole voltage range, or the boundary-layer bound (the smallest "
        "Phi the sampled proof allows; design.layer); auto: the first that certifies "
        "(layer, then voltage), named with the reason in the output.",
    )(function)


VELOCITY_ENVELOPE_DEFAULT_HELP = (
    "Bound of |P_w'| that delta covers, X,Y,THETA in m/s, m/s, rad/s. Default, voltage "
    "bound: per axis the largest |P_des' - e_0'| over the design scenarios (the reference "
    "speed with the initial error's transient) plus the error velocity |s| <= Phi permits, "
    "solved with Phi as a fixed point; the layer bound uses the reference speed alone."
)
"""The one description of the default envelope (``design.envelope``), for every command."""


def velocity_envelope_option(function: F) -> F:
    """A ``--velocity-envelope X,Y,THETA`` option: the bound of ``|P_w'|`` that ``delta`` covers."""
    return click.option(
        "--velocity-envelope",
        default=None,
        help=VELOCITY_ENVELOPE_DEFAULT_HELP,
    )(function)


def parse_velocity_envelope(text: str | None) -> tuple[float, float, float] | None:
    """The ``--velocity-envelope`` triple, each >= 0; None when not given."""
    from omni_toolbox.exceptions import SpecError

    if text is None:
        return None
    values = float_list("velocity_envelope", text, 3)
    if not all(0.0 <= v < float("inf") for v in values):
        raise SpecError(f"--velocity-envelope must be 3 finite numbers >= 0, got {text!r}")
    return values[0], values[1], values[2]


MAX_SAMPLE_RATE = 1e6
"""Largest controller rate the design accepts, Hz (python-control's sampled loops degrade above)."""


def check_sample_rate(sample_rate: float) -> float:
    """``--sample-rate`` in (0, MAX_SAMPLE_RATE] Hz; SpecError naming the option otherwise."""
    from omni_toolbox.exceptions import SpecError

    if not 0.0 < sample_rate <= MAX_SAMPLE_RATE:
        raise SpecError(
            f"--sample-rate must be a number in (0, {MAX_SAMPLE_RATE:g}] Hz, got {sample_rate!r}"
        )
    return sample_rate


def warn_if_designed_for_another_robot(gains: Any, robot: RobotParams) -> None:
    """A note on stderr when a gains file records a different nominal robot than ``robot``."""
    if gains.robot is not None and gains.robot != robot:
        changed = [
            name
            for name, value in robot.to_dict().items()
            if gains.robot.to_dict().get(name) != value
        ]
        click.echo(
            "note: the gains were designed for a different robot (differs in "
            f"{', '.join(changed)}); using them unchanged with this one",
            err=True,
        )


def named_folder(ctx: click.Context, param: click.Parameter, value: str | None) -> Path | None:
    """A folder option's value as a path, refusing an empty one (``Path('')`` is ``.``).

    A click callback: ``--out ''`` would otherwise write into the current folder.
    """
    if value is None:
        return None
    if not value:
        raise click.BadParameter("expected a folder name, got ''", ctx=ctx, param=param)
    return Path(value)
