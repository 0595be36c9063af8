"""Options shared by several subcommands, so each is spelled and validated once."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

from omni_toolbox.params import RobotParams

__all__ = ["load_robot", "robot_option"]

F = TypeVar("F", bound=Callable[..., Any])


def robot_option(name: str = "--robot", help_text: str | None = None) -> Callable[[F], F]:
    """A ``--robot FILE`` option (TOML, see ``examples/default_robot.toml``)."""
    return click.option(
        name,
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        help=help_text or "Robot parameters as TOML; default: the built-in default robot.",
    )


def load_robot(path: Path | None) -> RobotParams:
    """The robot in ``path``, or the built-in default robot when ``path`` is None."""
    return RobotParams.default() if path is None else RobotParams.from_toml(path)
