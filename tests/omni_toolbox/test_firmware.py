"""The firmware building blocks: targets, tool check, stack graph, inputs, exact counting.

The tests that need ``arm-none-eabi-gcc`` and ``qemu-system-arm`` skip, naming the
Debian packages, where those are absent; the others always run.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox.exceptions import OmniToolboxError, ParameterError, ToolchainError
from omni_toolbox.firmware import (
    DEBIAN_PACKAGES,
    PIL_LIMITS,
    TARGETS,
    emulator,
    get_target,
    harness,
    toolchain,
)
from omni_toolbox.firmware.results import PilReport, TargetResult


def _tools_reason() -> str | None:
    try:
        toolchain.require_tools()
    except ToolchainError as error:
        return str(error)
    return None


TOOLS_MISSING = _tools_reason()
needs_tools = pytest.mark.skipif(TOOLS_MISSING is not None, reason=TOOLS_MISSING or "")


# -- targets -------------------------------------------------------------------------------


def test_targets_are_the_three_boards_with_their_memory() -> None:
    assert {n: t.board for n, t in TARGETS.items()} == {
        "cortex-m4f": "mps2-an386",
        "cortex-m3": "mps2-an385",
        "cortex-m0": "microbit",
    }
    microbit = TARGETS["cortex-m0"]
    assert (microbit.flash_origin, microbit.flash_length) == (0, 256 * 1024)
    assert (microbit.ram_origin, microbit.ram_length) == (0x20000000, 16 * 1024)
    assert TARGETS["cortex-m4f"].hard_float and not TARGETS["cortex-m3"].hard_float


@pytest.mark.parametrize("name", ["cortex-m7", "", None, 4])
def test_unknown_target_names_the_choices(name: object) -> None:
    with pytest.raises(ParameterError, match=r"pil target must be one of cortex-m4f, cortex-m3"):
        get_target(name)


def test_linker_script_has_the_board_memory(tmp_path: Path) -> None:
    text = harness.write_linker_script(tmp_path, TARGETS["cortex-m0"]).read_text()
    assert "ORIGIN = 0x00000000, LENGTH = 0x40000" in text
    assert "ORIGIN = 0x20000000, LENGTH = 0x4000" in text


# -- missing tools ---------------------------------------------------------------------------


def test_missing_tools_is_one_line_naming_the_debian_packages(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(toolchain.shutil, "which", lambda name: None)
    with pytest.raises(ToolchainError) as caught:
        toolchain.require_tools()
    message = str(caught.value)
    assert "\n" not in message
    assert "arm-none-eabi-gcc" in message and "qemu-system-arm" in message
    for package in DEBIAN_PACKAGES:
        assert package in message
    assert isinstance(caught.value, OmniToolboxError) and isinstance(caught.value, RuntimeError)


# -- the stack over the call graph --------------------------------------------------------------


def test_stack_usage_is_the_deepest_path_of_the_call_graph(tmp_path: Path) -> None:
    graph = tmp_path / "x.ci"
    graph.write_text(
        'graph: { title: "x.c"\n'
        'node: { title: "api_step" label: "api_step\\nx.c:1:1\\n24 bytes (static)" }\n'
        'node: { title: "law" label: "law\\nx.c:2:1\\n100 bytes (static)" }\n'
        'node: { title: "small" label: "small\\nx.c:3:1\\n8 bytes (static)" }\n'
        'node: { title: "sinf" label: "sinf\\n<built-in>" shape : ellipse }\n'
        'edge: { sourcename: "api_step" targetname: "law" label: "x.c:1:2" }\n'
        'edge: { sourcename: "api_step" targetname: "small" label: "x.c:1:3" }\n'
        'edge: { sourcename: "law" targetname: "sinf" label: "x.c:2:3" }\n'
        "}\n"
    )
    assert toolchain.stack_usage(graph, "api_step") == 124
    assert toolchain.stack_usage(graph, "small") == 8
    with pytest.raises(ToolchainError, match="missing not found"):
        toolchain.stack_usage(graph, "missing")


# -- inputs ----------------------------------------------------------------------------------


def test_operating_inputs_span_the_range_and_cross_the_heading_wrap() -> None:
    inputs = harness.operating_inputs(10_000, 6, seed=3)
    assert inputs.shape == (10_000, 6 + 15)
    x, pose, velocity, ref = inputs[:, :6], inputs[:, 6:9], inputs[:, 9:12], inputs[:, 12:]
    assert np.all(np.abs(pose[:, :2]) <= 2) and np.all(np.abs(pose[:, 2]) <= math.pi)
    assert np.max(np.abs(velocity[:, 2])) > 2.9
    error = np.abs(ref[:, :2] - pose[:, :2])
    assert np.median(error[0::3]) < 1e-3 < np.median(error[2::3])
    wrap = slice(7, None, 8)
    assert np.all(np.abs(ref[wrap, 2] - pose[wrap, 2]) > 2 * math.pi - 0.11)
    assert np.all(np.abs(x[0::3]) < 1e-3)
    np.testing.assert_array_equal(inputs, harness.operating_inputs(10_000, 6, seed=3))


# -- the report --------------------------------------------------------------------------------


def _row(**changes: float) -> TargetResult:
    values: dict[str, object] = dict(
        target=TARGETS["cortex-m4f"],
        real="float",
        instructions_per_step=300.0,
        text_bytes=2000,
        data_bytes=0,
        bss_bytes=0,
        stack_bytes=128,
        stack_bytes_measured=160,
        linked_bytes=1500,
        libm_bytes=4000,
        max_voltage_difference=1e-5,
        max_s_relative_difference=0.0,
        max_state_relative_difference=0.0,
        status_mismatches=0,
        closed_loop_max_difference_m=1e-9,
        closed_loop_final_difference_m=1e-9,
        samples=10,
    )
    values.update(changes)
    return TargetResult(**values)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value", "passed"),
    [
        ("max_voltage_difference", PIL_LIMITS["float"]["voltage"], True),
        ("max_voltage_difference", 2e-4, False),
        ("max_voltage_difference", math.nan, False),
        ("max_s_relative_difference", 2e-5, False),
        ("closed_loop_max_difference_m", 2e-5, False),
        ("closed_loop_final_difference_m", math.inf, False),
        ("status_mismatches", 1, False),
    ],
)
def test_a_target_passes_only_within_every_limit(field: str, value: float, passed: bool) -> None:
    assert _row(**{field: value}).passed is passed


def test_report_json_has_the_documented_keys() -> None:
    report = PilReport(api="omni_ismc", real="float", optimization="-O2", results=(_row(),))
    record = report.to_dict()
    assert record["passed"] is True
    targets = record["targets"]
    assert isinstance(targets, list) and len(targets) == 1
    target = targets[0]
    assert record["limits"] == PIL_LIMITS["float"]
    for key in (
        "instructions_per_step",
        "text_bytes",
        "stack_bytes",
        "max_voltage_difference",
        "closed_loop_max_difference_m",
        "passed",
    ):
        assert key in target
    assert "cortex-m4f" in report.format() and report.format().endswith("=> PASSED")


# -- exact instruction count and the emulator's limits ---------------------------------------

_BLOCK = """#include "semihost.h"
__attribute__((noinline)) void block(void) { __asm__ volatile(".rept 100\\n\\tnop\\n\\t.endr"); }
int main(void) {
  block();
#if COPIES == 2
  block();
#endif
#ifdef FOREVER
  for (;;) {
  }
#endif
  return 0;
}
"""


def _image(directory: Path, name: str, target: str, *defines: str) -> Path:
    chosen = TARGETS[target]
    harness.copy_sources(directory)
    (directory / "block.c").write_text(_BLOCK)
    script = harness.write_linker_script(directory, chosen)
    objects = [
        toolchain.compile_object(
            directory / f, chosen, directory / f"{name}_{f}.o", include=[directory], flags=defines
        )
        for f in ("startup.c", "block.c")
    ]
    return toolchain.link(objects, chosen, script, directory / f"{name}.elf")


@needs_tools
@pytest.mark.parametrize("target", ["cortex-m4f", "cortex-m0"])
def test_instruction_count_difference_is_exact(tmp_path: Path, target: str) -> None:
    """100 nops, the call and the return: 102 instructions, exactly."""
    once = _image(tmp_path, "once", target, "-DCOPIES=1")
    twice = _image(tmp_path, "twice", target, "-DCOPIES=2")
    counts = [emulator.instructions(e, TARGETS[target], cwd=tmp_path) for e in (once, twice)]
    assert counts[1] - counts[0] == 102
    assert not list(tmp_path.glob("*.trace"))


@needs_tools
def test_a_firmware_that_never_exits_times_out(tmp_path: Path) -> None:
    elf = _image(tmp_path, "forever", "cortex-m3", "-DCOPIES=1", "-DFOREVER")
    with pytest.raises(ToolchainError, match="did not finish within 1 s"):
        emulator.run_image(elf, TARGETS["cortex-m3"], cwd=tmp_path, timeout=1.0)
    with pytest.raises(ToolchainError, match="did not finish within 1 s"):
        emulator.instructions(elf, TARGETS["cortex-m3"], cwd=tmp_path, timeout=1.0)
    assert not list(tmp_path.glob("*.trace"))


_SLOW_QEMU = """#!/bin/sh
# Stands in for qemu-system-arm: answers --version, else runs until stopped and
# records a SIGTERM (a SIGKILL, what subprocess.run sends on a timeout, leaves no mark).
if [ "$1" = "--version" ]; then echo "QEMU emulator version 8.2.2"; exit 0; fi
sleep 30 &
child=$!
trap 'kill $child; echo stopped >> terminated.txt; exit 143' TERM
wait $child
"""


@pytest.mark.skipif(not Path("/bin/sh").is_file(), reason="needs /bin/sh")
def test_a_timed_out_emulator_gets_sigterm_first(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """QEMU stopped at a timeout (run and traced) is sent SIGTERM before SIGKILL."""
    tools = tmp_path / "bin"
    tools.mkdir()
    fake = tools / "qemu-system-arm"
    fake.write_text(_SLOW_QEMU)
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tools}:{os.environ.get('PATH', '')}")
    run = tmp_path / "run"
    run.mkdir()
    elf = run / "image.elf"
    emulator._one_instruction_per_block.cache_clear()
    try:
        with pytest.raises(ToolchainError, match=r"did not finish within 0\.5 s"):
            emulator.run_image(elf, TARGETS["cortex-m3"], cwd=run, timeout=0.5)
        with pytest.raises(ToolchainError, match=r"traced .* did not finish within 0\.5 s"):
            emulator.instructions(elf, TARGETS["cortex-m3"], cwd=run, timeout=0.5)
    finally:
        emulator._one_instruction_per_block.cache_clear()  # not the fake's version
    assert (run / "terminated.txt").read_text() == "stopped\nstopped\n"
    assert sorted(path.name for path in run.iterdir()) == ["terminated.txt"]


@needs_tools
def test_object_size_and_library_bytes(tmp_path: Path) -> None:
    elf = _image(tmp_path, "size", "cortex-m4f", "-DCOPIES=1")
    size = toolchain.object_size(tmp_path / "size_block.c.o")
    symbols = {name: length for _, length, name in toolchain.symbol_table(elf)}
    assert size.text >= symbols["block"] == 100 * 2 + 2
    assert (size.data, size.bss) == (0, 0)
    assert toolchain.library_bytes(elf.with_suffix(".map"), "libm.a") == 0


def test_fault_inputs_have_one_non_finite_measurement_or_reference_each() -> None:
    inputs = harness.fault_inputs(30, 6, seed=0)
    bad = ~np.isfinite(inputs)
    assert np.all(bad.sum(axis=1) == 1)
    assert not bad[:, :6].any()  # the state is never the bad entry
    values = inputs[bad]
    assert np.isnan(values[0::3]).all() and (values[1::3] == np.inf).all()
    assert (values[2::3] == -np.inf).all()


def test_difference_treats_equal_nans_and_infinities_as_equal() -> None:
    from omni_toolbox.firmware.pil import _difference

    a = np.array([1.0, np.nan, np.inf, np.nan, 2.0])
    b = np.array([1.5, np.nan, np.inf, 0.0, np.inf])
    got = _difference(a, b)
    np.testing.assert_array_equal(got[:3], [0.5, 0.0, 0.0])
    assert np.isnan(got[3]) and got[4] == np.inf
