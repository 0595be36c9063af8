"""``omni-toolbox derive``: derive eqs. (1)-(9) and the ISMC law symbolically; check them.

SymPy is imported only when the command runs (``import omni_toolbox`` and
``omni-toolbox --help`` stay light).
"""

from __future__ import annotations

from pathlib import Path

import click

from omni_toolbox.app.cli.options import force_option, options_named
from omni_toolbox.app.outputs import atomic_write, check_file_output, check_paths_distinct

MAX_SAMPLES = 1000
"""Most random robots of ``--check`` (each takes a few milliseconds of numeric checks)."""


@click.command("derive")
@click.option(
    "--latex",
    "latex_path",
    type=click.Path(dir_okay=False, writable=True, path_type=Path),
    default=None,
    help="Write the numbered equations as a LaTeX document to FILE.",
)
@click.option(
    "--markdown",
    "markdown_path",
    type=click.Path(dir_okay=False, writable=True, path_type=Path),
    default=None,
    help="Write the numbered equations as Markdown to FILE.",
)
@click.option(
    "--check",
    is_flag=True,
    help="Run the symbolic proofs and the numeric consistency checks; exit 1 on a mismatch.",
)
@click.option(
    "--wheel-angles",
    default=None,
    metavar="DEG,DEG,...",
    help="Drive-direction angles of the wheels in degrees, e.g. 45,135,225,315. "
    "Default: the paper's 0,120,240.",
)
@click.option(
    "--samples",
    type=click.IntRange(1, MAX_SAMPLES),
    default=10,
    show_default=True,
    help=f"Random robots for the numeric checks of --check, 1 to {MAX_SAMPLES}.",
)
@force_option
def command(
    latex_path: Path | None,
    markdown_path: Path | None,
    check: bool,
    wheel_angles: str | None,
    samples: int,
    force: bool,
) -> None:
    """Derive eqs. (1)-(9) and the ISMC law symbolically; print them numbered, or --check them."""
    check_paths_distinct({}, {"--latex": latex_path, "--markdown": markdown_path})
    check_file_output("--latex", latex_path, suffixes=(".tex",), kind="LaTeX file", force=force)
    check_file_output(
        "--markdown",
        markdown_path,
        suffixes=(".md", ".markdown"),
        kind="Markdown file",
        force=force,
    )
    # Submodules, not the package namespace: an editable install made before
    # derivation/__init__.py existed maps ``derivation`` to a namespace package.
    from derivation import model
    from omni_toolbox.exceptions import OmniToolboxError

    try:
        angles = (
            model.PAPER_WHEEL_ANGLES
            if wheel_angles is None
            else model.angles_from_degrees(wheel_angles)
        )
    except OmniToolboxError as error:
        raise type(error)(f"--wheel-angles {wheel_angles!r}: {error}") from None
    with options_named({"wheel_angles": "--wheel-angles"}):
        _run(angles, check, samples, latex_path, markdown_path)


def _run(
    angles: tuple[object, ...],
    check: bool,
    samples: int,
    latex_path: Path | None,
    markdown_path: Path | None,
) -> None:
    """The derivation or its checks for ``angles``, and the documents asked for."""
    from derivation import checks, ismc, model, render

    if check:
        report = checks.run_checks(wheel_angles=angles, samples=samples)
        for line in render.report_lines(report):
            click.echo(line)
        if not report.passed:
            failed = ", ".join(f"({n})" for n in report.failed_equations)
            raise click.ClickException(f"checks failed for equation(s) {failed}")
    else:
        symbolic = model.derive(wheel_angles=angles)
        theory = ismc.derive_ismc()
        if latex_path is None and markdown_path is None:
            click.echo(render.text(symbolic, theory), nl=False)
    if latex_path is not None or markdown_path is not None:
        symbolic = model.derive(wheel_angles=angles)
        theory = ismc.derive_ismc()
        if latex_path is not None:
            latex = render.latex_document(symbolic, theory)
            atomic_write(latex_path, lambda path: path.write_text(latex), option="--latex")
            click.echo(f"wrote {latex_path}")
        if markdown_path is not None:
            markdown = render.markdown_document(symbolic, theory)
            atomic_write(markdown_path, lambda path: path.write_text(markdown), option="--markdown")
            click.echo(f"wrote {markdown_path}")
