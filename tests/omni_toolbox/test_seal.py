"""The seal ties a gains file's certificate to what it certifies (issue 24, item 4).

A file ``tune`` writes reads back with its claim; any edit of the claim, a gain,
the robot, the box, the scenarios or the sample time, deleted certificate lines,
a seal of another version or no seal at all read as not certified, and the
commands that read gains say so in one line.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from collections.abc import Callable
from pathlib import Path

import pytest
from click.testing import CliRunner

import omni_toolbox
from omni_toolbox.app.cli import cli
from omni_toolbox.certificate_seal import MISMATCH, UNSEALED
from omni_toolbox.gains import Gains

SMALL_BOX = (
    "mass = 0.05\ninertia = 0.05\ntorque_constant = 0.02\narmature_resistance = 0.05\n"
    "wheel_radius = 0.01\nforce = 1.0\ntorque = 0.1\n"
)


def _tune(folder: Path, *extra: str) -> Path:
    box = folder / "small.toml"
    box.write_text(SMALL_BOX)
    out = folder / "g.toml"
    args = ["tune", "--uncertainty", str(box), "--omega-n", "4", "--zeta", "1", "--out", str(out)]
    result = CliRunner().invoke(cli, [*args, *extra])
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def certified_text(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The text of a certified gains file as ``tune`` writes it."""
    return _tune(tmp_path_factory.mktemp("certified")).read_text()


@pytest.fixture(scope="module")
def uncertified_text(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The text of ``tune --allow-saturation`` gains (the default box saturates the drives)."""
    folder = tmp_path_factory.mktemp("uncertified")
    out = folder / "g.toml"
    result = CliRunner().invoke(cli, ["tune", "--allow-saturation", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out.read_text()


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "edited.toml"
    path.write_text(text)
    return path


def _replace_line(text: str, start: str, new: str | None) -> str:
    """``text`` with its one line starting with ``start`` replaced by ``new`` (None: deleted)."""
    lines = text.splitlines()
    hits = [i for i, line in enumerate(lines) if line.startswith(start)]
    assert len(hits) == 1, (start, hits)
    if new is None:
        del lines[hits[0]]
    else:
        lines[hits[0]] = new
    return "\n".join(lines) + "\n"


def _replace_in_table(text: str, table: str, key: str, new: str) -> str:
    """``text`` with ``key = ...`` of ``[table]`` set to ``key = new``."""
    lines = text.splitlines()
    start = lines.index(f"[{table}]")
    for i in range(start + 1, len(lines)):
        if lines[i].startswith(f"{key} ="):
            lines[i] = f"{key} = {new}"
            return "\n".join(lines) + "\n"
        assert not lines[i].startswith("["), f"{key} not in [{table}]"
    raise AssertionError(f"{key} not in [{table}]")


def test_a_tune_written_file_reads_certified_and_its_seal_is_the_documented_digest(
    certified_text: str, tmp_path: Path
) -> None:
    gains = Gains.from_toml(_write(tmp_path, certified_text))
    assert gains.certified is True and gains.certificate.startswith("certified")
    # The documented digest, recomputed here from the file's own TOML (an independent
    # reading: tomllib and json, not the Gains record).
    data = tomllib.loads(certified_text)
    found = data.pop("seal")
    body = json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    payload = f"omni-toolbox {omni_toolbox.__version__}\n{body}".encode()
    digest = hashlib.sha256(payload).hexdigest()
    assert found == f"omni-toolbox {omni_toolbox.__version__} sha256:{digest}"


def test_the_seal_covers_content_not_layout(certified_text: str, tmp_path: Path) -> None:
    # Comments and blank lines keep the claim: the seal is over the values.
    text = "# my robot's gains\n\n" + certified_text.replace("\n[", "\n\n# axis\n[")
    assert Gains.from_toml(_write(tmp_path, text)).certified is True


EDITS = [
    ("claim", lambda t: _replace_line(t, "certified =", "certified = false")),
    ("reason", lambda t: _replace_line(t, "certificate =", 'certificate = "certified"')),
    ("gain", lambda t: _replace_in_table(t, "x", "kp", "5000.0")),
    ("robot", lambda t: _replace_in_table(t, "robot", "mass", "30.0")),
    ("box", lambda t: _replace_in_table(t, "uncertainty", "force", "0.0")),
    ("sample time", lambda t: t.replace("sample_time = 0.001\n", "sample_time = 0.0011\n", 1)),
    ("scenarios", lambda t: t.replace('"line",\n    "circle",\n]', '"line",\n]')),
]


@pytest.mark.parametrize(("what", "edit"), EDITS, ids=[what for what, _ in EDITS])
def test_an_edit_of_what_was_sealed_reads_not_certified(
    what: str, edit: Callable[[str], str], certified_text: str, tmp_path: Path
) -> None:
    text = edit(certified_text)
    assert text != certified_text, what
    gains = Gains.from_toml(_write(tmp_path, text))
    assert gains.certified is False
    assert gains.certificate.startswith(f"not certified: {MISMATCH} (its claim, gains")


def test_editing_false_to_true_over_other_gains_is_not_certified(
    uncertified_text: str, tmp_path: Path
) -> None:
    text = _replace_line(uncertified_text, "certified =", "certified = true")
    text = _replace_line(text, "certificate =", 'certificate = "certified (layer bound)"')
    text = _replace_in_table(text, "x", "kp", "5000.0")
    gains = Gains.from_toml(_write(tmp_path, text))
    assert gains.certified is False and MISMATCH in gains.certificate


@pytest.mark.parametrize(
    ("deleted", "reason"),
    [
        (("certified =", "certificate ="), f"{MISMATCH} (its claim"),
        (("certified =", "certificate =", "seal ="), UNSEALED),
        (("seal =",), f"{MISMATCH} (the file carries no seal"),
    ],
)
def test_deleted_certificate_lines_read_not_certified(
    deleted: tuple[str, ...], reason: str, certified_text: str, tmp_path: Path
) -> None:
    text = certified_text
    for start in deleted:
        text = _replace_line(text, start, None)
    gains = Gains.from_toml(_write(tmp_path, text))
    assert gains.certified is False
    assert gains.certificate.startswith(f"not certified: {reason}")


@pytest.mark.parametrize("seal", ["5", '"omni-toolbox"', '"omni-toolbox 0.1.0 md5:00"', '""'])
def test_a_malformed_seal_reads_not_certified(
    seal: str, certified_text: str, tmp_path: Path
) -> None:
    text = _replace_line(certified_text, "seal =", f"seal = {seal}")
    gains = Gains.from_toml(_write(tmp_path, text))
    assert gains.certified is False and "is not 'omni-toolbox <version> sha256:<digest>'" in (
        gains.certificate
    )


def test_a_seal_of_another_version_reads_not_certified(
    certified_text: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _write(tmp_path, certified_text)
    monkeypatch.setattr(omni_toolbox, "__version__", "99.0.0")
    gains = Gains.from_toml(path)
    assert gains.certified is False
    assert f"issued by omni-toolbox {'0.1.0'}, this is 99.0.0" in gains.certificate


def test_defaults_written_by_the_tool_claim_nothing_and_edited_ones_are_not_certified(
    tmp_path: Path,
) -> None:
    path = tmp_path / "defaults.toml"
    Gains.default().to_toml(path)
    assert Gains.from_toml(path) == Gains.default()
    text = _replace_in_table(path.read_text(), "y", "kd", "21.0")
    assert Gains.from_toml(_write(tmp_path, text)).certified is False


def _edited_claim(certified_text: str, tmp_path: Path) -> Path:
    return _write(tmp_path, _replace_in_table(certified_text, "x", "kp", "5000.0"))


def _one_note(stderr: str) -> None:
    notes = [line for line in stderr.splitlines() if "NOT CERTIFIED" in line]
    assert len(notes) == 1, stderr
    assert notes[0].startswith("note: these gains are NOT CERTIFIED") and MISMATCH in notes[0]


def test_simulate_says_so_in_one_line(certified_text: str, tmp_path: Path) -> None:
    path = _edited_claim(certified_text, tmp_path)
    args = ["simulate", "--scenario", "line", "--controller", "ismc", "--gains", str(path)]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    _one_note(result.stderr)


def test_export_says_so_in_one_line_and_in_the_header(certified_text: str, tmp_path: Path) -> None:
    path = _edited_claim(certified_text, tmp_path)
    out = tmp_path / "c"
    result = CliRunner().invoke(cli, ["export", "--gains", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    _one_note(result.stderr)
    headers = [p.read_text() for p in out.glob("*.h")]
    assert headers and all("NOT CERTIFIED" in h for h in headers)


def test_robustness_says_so_in_one_line(certified_text: str, tmp_path: Path) -> None:
    path = _edited_claim(certified_text, tmp_path)
    args = ["robustness", "--samples", "2", "--duration", "1.5", "--workers", "1"]
    result = CliRunner().invoke(cli, [*args, "--gains", str(path)])
    assert result.exit_code == 0, result.output
    _one_note(result.stderr)
    assert result.stdout.startswith("NOT CERTIFIED")
