"""The ``omni-toolbox`` command line.

The CLI is thin: each subcommand lives in its own module of this package,
parses its options, calls one library function and prints. Subcommands are
imported only when invoked, so ``omni-toolbox --help`` stays fast and does not
import SymPy, CasADi or python-control.

Every :class:`~omni_toolbox.exceptions.OmniToolboxError` (bad file, bad value,
infeasible spec) becomes a one-line ``error: ...`` on stderr and exit status 2,
as do click's own usage errors and an ``OSError`` on a path the user gave (an
unwritable output directory, say).
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

import click

from omni_toolbox.exceptions import OmniToolboxError

__all__ = ["main"]

# name -> (module under omni_toolbox.cli, one-line help). The order is the
# pipeline's: parameters -> derivation -> design -> simulation -> C code.
_COMMANDS: dict[str, tuple[str, str]] = {
    "robot": ("robot", "Show a robot's parameters and its numeric model, eq. (9)."),
    "derive": ("derive", "Derive eqs. (1)-(9) and the ISMC law symbolically; check them."),
    "tune": ("tune", "Tune PD/PID gains and switching bounds with python-control."),
    "simulate": ("simulate", "Simulate PID, ISMC or SMC on the paper's scenarios."),
    "export": ("export", "Generate C code of the control law with CasADi; verify it."),
    "design": ("design", "Run the whole pipeline: derive, tune, simulate, export, report."),
    "robustness": ("robustness", "Monte Carlo robustness campaign over the uncertainty box."),
    "excite": ("excite", "Design a voltage profile that excites every axis, for identify."),
    "play": ("play", "Play a voltage profile open loop on the simulated robot; log it."),
    "identify": ("identify", "Identify the robot from logs: parameters, 95 % CIs, a box."),
}


class _UserError(click.ClickException):
    """A user-input error: one line on stderr, exit status 2."""

    exit_code = 2

    def show(self, file: Any = None) -> None:
        click.echo(f"error: {self.format_message()}", err=True)


class _LazyGroup(click.Group):
    """A group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return [name for name, (module, _) in _COMMANDS.items() if _module_exists(module)]

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in _COMMANDS or not _module_exists(_COMMANDS[cmd_name][0]):
            return None
        module = importlib.import_module(f"omni_toolbox.cli.{_COMMANDS[cmd_name][0]}")
        command: click.Command = module.command
        return command

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # Listing the commands needs only their help lines, not their imports.
        rows = [(name, _COMMANDS[name][1]) for name in self.list_commands(ctx)]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except OmniToolboxError as error:
            raise _UserError(str(error)) from None
        except OSError as error:
            # A path the user gave cannot be read or written (or a scheduler not reached).
            where = f"{error.filename}: " if error.filename else ""
            raise _UserError(f"{where}{error.strerror or error}") from None
        except click.UsageError as error:
            # One line, not click's usage block: name the command and where help is.
            where = error.ctx.command_path if error.ctx else "omni-toolbox"
            raise _UserError(f"{error.format_message()} (see '{where} --help')") from None


def _module_exists(module: str) -> bool:
    return importlib.util.find_spec(f"omni_toolbox.cli.{module}") is not None


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="omni-toolbox")
def cli() -> None:
    """omni-toolbox: integral sliding mode control design for omnidirectional robots.

    Built from Kao, Chiou and Ho, "Integral Sliding Mode Control for Trajectory
    Tracking Control of an Omnidirectional Mobile Robot" (ASCC 2011).
    """


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``omni-toolbox`` console script."""
    cli.main(args=argv, prog_name="omni-toolbox")
