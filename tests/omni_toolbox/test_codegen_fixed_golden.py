"""The default fixed-point exports are byte-identical to a recorded reference.

``omni-toolbox export --real fixed`` of the four default exports (:data:`EXPORTS`: ISMC and
PID, baked and ``--parameters vector``; the built-in robot, the design gains, the automatic
lowering) must write the very bytes recorded in :data:`REFERENCE` (SHA-256 per file): a
change of the lowering, of the operation table (:mod:`omni_toolbox.codegen.fixed.lowering.ops`) or
of the C text shows here, even one the model follows (the C and the model would still agree
bit for bit).

What varies between runs of the same code, and is left out: the package version, which
``<api>.c`` and ``<api>.h`` state in their first lines (``omni-toolbox 0.1.0``; replaced by
``omni-toolbox <version>`` before hashing, a test asserts it is there), and so the manifest
``omni-toolbox-manifest.json``, which holds the digests of the raw files (not compared). No
date, path or host is written. The ``Makefile`` and the rest of both C files are compared
whole, the header's measured accuracy included (seeded, printed to two digits).

A change of the exports that is meant (new gains, a new law parameter vector, another
lowering) is recorded deliberately, after reading the diff of the exports::

    python -m tests.omni_toolbox.test_codegen_fixed_golden --update

which rewrites :data:`REFERENCE` from the exports of the current code (commit it with the
change that caused it); ``--check`` prints the differing files without writing.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.metadata
import json
import sys
import tempfile
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.cli import cli

EXPORTS: dict[str, tuple[str, ...]] = {
    "ismc-baked": (),
    "pid-baked": ("--controller", "pid"),
    "ismc-vector": ("--parameters", "vector"),
    "pid-vector": ("--controller", "pid", "--parameters", "vector"),
}
"""The default exports: name -> the ``export --real fixed`` options besides ``--out``."""

REFERENCE = Path(__file__).parent / "data" / "fixed_golden.json"
"""The recorded SHA-256 per export and file (``--update`` writes it)."""

MANIFEST = "omni-toolbox-manifest.json"
"""Not compared: it holds the digests of the raw files, version included."""


def _version_text() -> str:
    return f"omni-toolbox {importlib.metadata.version('omni-toolbox')}"


def export(name: str, out: Path) -> Path:
    """Write export ``name`` into ``out`` by the command line; returns ``out``."""
    result = CliRunner().invoke(
        cli, ["export", "--real", "fixed", *EXPORTS[name], "--out", str(out)]
    )
    if result.exit_code != 0:
        raise AssertionError(f"export {name} exited {result.exit_code}: {result.output}")
    return out


def digests(directory: Path) -> dict[str, str]:
    """SHA-256 of every file of an export but the manifest, the version replaced."""
    version = _version_text()
    out = {}
    for path in sorted(directory.iterdir()):
        if path.name == MANIFEST:
            continue
        data = path.read_bytes().replace(version.encode(), b"omni-toolbox <version>")
        out[path.name] = hashlib.sha256(data).hexdigest()
    return out


def _recorded() -> dict[str, dict[str, str]]:
    return json.loads(REFERENCE.read_text())["exports"]


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The four default exports, written once (6 to 16 s each: each measures its accuracy)."""
    root = tmp_path_factory.mktemp("golden")
    return {name: export(name, root / name) for name in sorted(EXPORTS)}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXPORTS))
def test_default_export_is_the_recorded_one(name: str, exported: dict[str, Path]) -> None:
    """Every file of the export (but the manifest) hashes to the recorded digest."""
    directory = exported[name]
    got, want = digests(directory), _recorded()[name]
    assert sorted(p.name for p in directory.iterdir()) == sorted([*want, MANIFEST])
    differ = [file for file in want if got[file] != want[file]]
    assert not differ, (
        f"export {name}: {', '.join(differ)} differ from {REFERENCE.name}; if meant, record"
        " them with `python -m tests.omni_toolbox.test_codegen_fixed_golden --update`"
    )


@pytest.mark.slow
def test_the_version_is_what_is_left_out(exported: dict[str, Path]) -> None:
    """The version is in both C files (the replacement is not a no-op), in no other."""
    directory = exported["pid-baked"]
    version = _version_text()
    holding = sorted(p.name for p in directory.iterdir() if version in p.read_text())
    assert holding == ["omni_pid.c", "omni_pid.h"]
    assert "<version>" not in (directory / "omni_pid.c").read_text()


def main(argv: list[str] | None = None) -> int:
    """``--update``: record the digests of the current exports; ``--check``: compare only."""
    parser = argparse.ArgumentParser(prog="python -m tests.omni_toolbox.test_codegen_fixed_golden")
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--update", action="store_true", help=f"rewrite {REFERENCE}")
    mode.add_argument("--check", action="store_true", help="print the differing files")
    args = parser.parse_args(argv)
    recorded = _recorded() if REFERENCE.exists() else {}
    found: dict[str, dict[str, str]] = {}
    with tempfile.TemporaryDirectory(prefix="omni-golden-") as scratch:
        for name in sorted(EXPORTS):
            found[name] = digests(export(name, Path(scratch) / name))
    changed = [
        f"{name}/{file}"
        for name, files in found.items()
        for file in sorted(set(files) | set(recorded.get(name, {})))
        if files.get(file) != recorded.get(name, {}).get(file)
    ]
    print(f"{len(changed)} file(s) differ from {REFERENCE}: {', '.join(changed) or 'none'}")
    if args.update:
        REFERENCE.parent.mkdir(exist_ok=True)
        note = "SHA-256 of the default fixed-point exports; see test_codegen_fixed_golden.py"
        REFERENCE.write_text(json.dumps({"note": note, "exports": found}, indent=2) + "\n")
        print(f"wrote {REFERENCE}")
        return 0
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
