"""The page's save buttons, through the output rules of the commands (README, "What a
command may overwrite").

Everything goes under one save folder typed on the page:

* **gains**: ``FOLDER/gains.toml``, what ``tune --out`` writes for the same spec
  (``Design.gains.to_toml``), and, when the page changed the robot (its voltage limit)
  or the box, ``robot.toml`` and ``uncertainty.toml`` with the values the design used,
  which the page's ``tune`` command names;
* **report**: ``FOLDER/design/``, what ``omni-toolbox design`` writes for the same spec
  (``omni_toolbox.app.pipeline.run_pipeline``; it is for the paper's two scenarios);
* **C export**: ``FOLDER/export/``, what ``omni-toolbox export --gains gains.toml``
  writes (``export_controller``, ISMC, double).

Each is an :class:`~omni_toolbox.app.manifest.OutputFolder`: the manifest, no file of
yours overwritten (a conflict is refused naming it), staged and moved into place, and
no input of the server (``--robot``, ``--uncertainty``, ``--gains``) written. Each
function returns the one line the page shows, or raises an
:class:`~omni_toolbox.exceptions.OmniToolboxError` or ``OSError`` the page shows.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

from omni_toolbox import controllers
from omni_toolbox.app.live.inputs import LiveInputs
from omni_toolbox.app.manifest import OutputFolder, export_file_names
from omni_toolbox.exceptions import OmniToolboxError

__all__ = ["OPTION", "save_export", "save_gains", "save_report"]

OPTION = "save folder"
"""How messages name the folder (the page's field)."""


def _inputs(inputs: LiveInputs, gains_file: str | None) -> dict[str, Path | None]:
    return {
        "--robot": None if inputs.robot_file is None else Path(inputs.robot_file),
        "--uncertainty": None if inputs.uncertainty_file is None else Path(inputs.uncertainty_file),
        "--gains": None if gains_file is None else Path(gains_file),
    }


def save_gains(folder: Path, inputs: LiveInputs, design: Any, gains_file: str | None) -> str:
    """Write the gains (and the edited robot and box) into ``folder`` (module docstring)."""
    import tomli_w

    writers: dict[str, Any] = {"gains.toml": design.gains.to_toml}
    if inputs.robot_edited:
        writers["robot.toml"] = inputs.robot.to_toml
    if inputs.uncertainty_edited:
        text = tomli_w.dumps(inputs.uncertainty.to_dict())
        writers["uncertainty.toml"] = lambda path: Path(path).write_text(text)
    prepared = OutputFolder.prepare(
        OPTION, folder, list(writers), inputs=_inputs(inputs, gains_file), owner="app"
    )
    with prepared as output:
        output.write(writers)
        output.commit()
    return f"wrote {', '.join(str(Path(folder) / name) for name in writers)}"


def save_report(folder: Path, inputs: LiveInputs, gains_file: str | None) -> str:
    """Run ``omni-toolbox design``'s pipeline for the page's design into ``folder/design``."""
    from omni_toolbox.app.pipeline import planned_outputs, run_pipeline

    if inputs.scenarios != ("line", "circle") or inputs.start != "step":
        raise OmniToolboxError(
            "the report is what omni-toolbox design writes, for the paper's line and circle "
            "with a step start: choose scenario 'line and circle' to save it"
        )
    target = Path(folder) / "design"
    OutputFolder.check(OPTION, target, planned_outputs(), inputs=_inputs(inputs, gains_file))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_pipeline(
            inputs.robot,
            spec=inputs.spec,
            uncertainty=inputs.uncertainty,
            sample_rate=inputs.sample_rate,
            bound="auto",
            out_dir=target,
            out_option=OPTION,
        )
    return f"wrote the report {result.report} (and its figures, CSVs, C code and gains)"


def save_export(folder: Path, inputs: LiveInputs, design: Any, gains_file: str | None) -> str:
    """Write the C export of the design (ISMC, double) into ``folder/export``."""
    from omni_toolbox.codegen import export_controller

    names = export_file_names("omni", controllers.ISMC.name)
    target = Path(folder) / "export"
    prepared = OutputFolder.prepare(
        OPTION, target, names, inputs=_inputs(inputs, gains_file), owner="export"
    )
    with prepared as output, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = export_controller(
            inputs.robot,
            design.gains,
            output.path,
            kind=controllers.ISMC.name,
            prefix="omni",
            real="double",
            robot_source=inputs.robot_file or "built-in default (RobotParams.default())",
            gains_source="omni-toolbox app (the design on the page)",
        )
        written = {path.relative_to(result.directory).as_posix() for path in result.files}
        output.record(sorted(written & set(names)))
        output.commit()
    return f"wrote the C export {result.api} to {target}"
