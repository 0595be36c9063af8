"""The compiled batched loop against CasADi's own evaluation."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile
from collections import OrderedDict
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from omni_toolbox import compile_cache, compiled, exceptions
from omni_toolbox.compiled import cache_directory, compile_stepper
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains


def _toy() -> ca.Function:
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    return ca.Function("toy", [x, u, p], [ca.vertcat(x[0] + p * x[1], ca.sin(x[1]) + u), x * p])


def test_loop_matches_casadi_mapaccum(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("OMNI_TOOLBOX_CACHE", str(tmp_path))
    step = _toy()
    stepper = compile_stepper(step)
    assert stepper.library_path.parent == tmp_path == cache_directory()
    rng = np.random.default_rng(0)
    x0, u, p = rng.normal(size=(3, 2)), rng.normal(size=(7, 1)), rng.normal(size=(3, 1))
    final, y = stepper.run(x0, u, p)
    horizon = step.mapaccum("horizon", 7, [0], [0])
    for b in range(3):
        states, outputs = horizon(x0[b], u.T, p[b])
        np.testing.assert_allclose(final[b], np.asarray(states)[:, -1], rtol=1e-14)
        np.testing.assert_allclose(y[b], np.asarray(outputs).T, rtol=1e-14)
    # Per-run inputs, decimated logging and one thread give the same numbers.
    final_3d, y_3d = stepper.run(x0, np.broadcast_to(u, (3, 7, 1)), p, log_every=3, threads=1)
    np.testing.assert_array_equal(final_3d, final)
    np.testing.assert_array_equal(y_3d, y[:, ::3])
    # The second request is served from memory.
    assert compile_stepper(_toy()) is stepper


def test_shape_errors() -> None:
    stepper = compile_stepper(_toy())
    with pytest.raises(ParameterError, match=r"params must have shape \(2, 1\)"):
        stepper.run(np.zeros((2, 2)), np.zeros((5, 1)), np.zeros((3, 1)))
    with pytest.raises(ParameterError, match="inputs must have shape"):
        stepper.run(np.zeros((2, 2)), np.zeros((5, 2)), np.zeros((2, 1)))
    with pytest.raises(ParameterError, match="log_every must be a whole number >= 1"):
        stepper.run(np.zeros((2, 2)), np.zeros((5, 1)), np.zeros((2, 1)), log_every=0)
    x = ca.SX.sym("x")
    with pytest.raises(ParameterError, match="step must map"):
        compile_stepper(ca.Function("bad", [x], [x]))


def test_unwritable_cache_falls_back_to_a_temporary_build(fresh, tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("OMNI_TOOLBOX_CACHE", str(blocker / "cache"))
    x, u, p = ca.SX.sym("x"), ca.SX.sym("u"), ca.SX.sym("p")
    stepper = compile_stepper(ca.Function("fallback", [x, u, p], [x + u * p, x]))
    final, y = stepper.run([[1.0]], [[2.0], [3.0]], [[0.5]])
    assert final[0, 0] == pytest.approx(1.0 + 1.0 + 1.5)
    np.testing.assert_allclose(y[0, :, 0], [1.0, 2.0])


def test_compile_error_is_one_class_in_exceptions() -> None:
    assert compiled.CompileError is exceptions.CompileError
    assert issubclass(exceptions.CompileError, exceptions.OmniToolboxError)
    assert issubclass(exceptions.CompileError, RuntimeError)


@pytest.fixture
def fresh(tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    """An empty cache in tmp_path, an empty memory cache, notes shown again, temp dirs in tmp."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("OMNI_TOOLBOX_CACHE", str(cache))
    monkeypatch.setattr(compiled, "_MEMORY", OrderedDict())
    monkeypatch.setattr(compile_cache, "_NOTES", set())
    monkeypatch.setattr(compile_cache, "_FALLBACK", [])
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    return cache


def _check_toy(stepper: compiled.Stepper) -> None:
    """The stepper's runs against CasADi's mapaccum of the toy (per-run inputs, decimation)."""
    rng = np.random.default_rng(4)
    x0, u, p = rng.normal(size=(3, 2)), rng.normal(size=(3, 7, 1)), rng.normal(size=(3, 1))
    final, y = stepper.run(x0, u, p, log_every=2)
    horizon = _toy().mapaccum("horizon", 7)
    for b in range(3):
        states, outputs = horizon(x0[b], u[b].T, p[b])
        np.testing.assert_allclose(final[b], np.asarray(states)[:, -1], rtol=1e-14)
        np.testing.assert_allclose(y[b], np.asarray(outputs).T[::2], rtol=1e-14)


def _library(cache: Path) -> Path:
    (path,) = cache.glob("toy-*.so")
    return path


_CHILD = """
import casadi as ca, json, numpy as np
from omni_toolbox.compiled import compile_stepper
x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
toy = ca.Function("toy", [x, u, p], [ca.vertcat(x[0] + p * x[1], ca.sin(x[1]) + u), x * p])
stepper = compile_stepper(toy)
final, y = stepper.run([[0.5, -0.2]], [[0.1], [0.2], [0.3]], [[0.7]])
print(json.dumps({"final": final.tolist(), "y": y.tolist(), "seconds": stepper.compile_seconds}))
"""


def _child(cache: Path) -> tuple[dict[str, object], str]:
    """Compile and run the toy in a new process (a library loaded here stays mapped)."""
    env = {**os.environ, "OMNI_TOOLBOX_CACHE": str(cache), "TMPDIR": str(cache.parent)}
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[2])
    done = subprocess.run(
        [sys.executable, "-c", _CHILD], capture_output=True, text=True, env=env, check=False
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout), done.stderr


def test_a_truncated_cached_library_is_detected_and_rebuilt(tmp_path) -> None:  # type: ignore[no-untyped-def]
    cache = tmp_path / "cache"
    first, err = _child(cache)
    assert err == ""
    library = _library(cache)
    data = library.read_bytes()
    library.write_bytes(data[: len(data) // 2])  # what a full disk or a killed copy leaves
    again, err = _child(cache)
    assert err.count("\n") == 1 and "failed its size/SHA-256 check; rebuilding it" in err
    assert str(cache) in err
    assert again["final"] == first["final"] and again["y"] == first["y"]
    assert library.read_bytes() == data  # rebuilt, the same library
    third, err = _child(cache)  # now served from the healed cache, silently
    assert err == "" and third["seconds"] == 0.0


def test_a_cached_library_that_fails_to_load_is_rebuilt(tmp_path) -> None:  # type: ignore[no-untyped-def]
    cache = tmp_path / "cache"
    first, _ = _child(cache)
    library = _library(cache)
    garbage = b"not an ELF file" * 100
    library.write_bytes(garbage)  # ... with a record that matches it
    record = library.with_name(library.name + ".json")
    record.write_text(
        json.dumps({"size": len(garbage), "sha256": hashlib.sha256(garbage).hexdigest()})
    )
    again, err = _child(cache)
    assert err.count("\n") == 1 and "failed to load" in err and str(library) in err
    assert again["final"] == first["final"]


def test_without_a_compiler_the_casadi_evaluator_runs(fresh, monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setenv("CC", "/nonexistent/cc")
    stepper = compile_stepper(_toy())
    err = capsys.readouterr().err
    assert stepper.backend == "casadi" and stepper.library_path is None
    assert err.count("\n") == 1 and "no C compiler" in err and "/nonexistent/cc" in err
    _check_toy(stepper)
    assert not fresh.exists() or not list(fresh.glob("*.so"))


def test_the_closed_loop_on_the_evaluator_equals_the_compiled_one(fresh, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from omni_toolbox import laws
    from omni_toolbox.disturbances import disturbance_parameters
    from omni_toolbox.params import RobotParams
    from omni_toolbox.plant import plant_parameters
    from omni_toolbox.signals import CLOSED_LOOP_PARAMETER_LAYOUT, closed_loop_state_layout
    from omni_toolbox.simulate import closed_loop_function

    robot = RobotParams.default()
    step = closed_loop_function("pid", robot.wheel_angles, friction=False, sine=False)
    p = CLOSED_LOOP_PARAMETER_LAYOUT.pack(
        {
            "law": laws.law_parameters(robot, Gains.default()),
            "plant": plant_parameters(robot),
            "disturbance": disturbance_parameters(()),
            "sensing": np.zeros(7),
        }
    )[None, :]
    x0 = closed_loop_state_layout("pid", "ideal", 3).pack(
        {"plant": [0.1, -0.1, 0.2, 0, 0, 0, 0, 0, 0], "controller": 0.0}
    )[None, :]
    t = np.arange(200) * 1e-3
    inputs = np.column_stack(
        [t, 0.1 * t, 0.2 * t, 0 * t, 0.1 + 0 * t, 0.2 + 0 * t, np.zeros((200, 4))]
    )
    compiled_run = compile_stepper(step).run(x0, inputs, p)
    monkeypatch.setenv("CC", "/nonexistent/cc")
    evaluated = compile_stepper(step)
    assert evaluated.backend == "casadi"
    for a, b in zip(compiled_run, evaluated.run(x0, inputs, p), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13)


def test_a_compiler_without_openmp_builds_single_threaded(
    fresh, tmp_path, monkeypatch, capsys
) -> None:  # type: ignore[no-untyped-def]
    fake = tmp_path / "no-openmp-cc"
    fake.write_text(
        '#!/bin/sh\nfor a in "$@"; do [ "$a" = -fopenmp ] && '
        '{ echo "cc: error: unsupported option -fopenmp" >&2; exit 1; }; done\nexec cc "$@"\n'
    )
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    stepper = compile_stepper(_toy())
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "has no OpenMP" in err and "single-threaded" in err
    assert stepper.backend == "c"
    _check_toy(stepper)
    record = json.loads(_library(fresh).with_name(_library(fresh).name + ".json").read_text())
    assert record["openmp"] is False


@pytest.mark.parametrize("how", ["under a regular file", "a folder nothing can be written in"])
def test_an_unwritable_cache_falls_back_to_a_temporary_one(fresh, monkeypatch, capsys, how) -> None:  # type: ignore[no-untyped-def]
    """The cache cannot be created (a regular file in its path: ENOTDIR), or it exists but
    refuses new files. The second is /proc, where no user, root included, creates a
    file: a folder of mode 0o500 would not do, root (the CI) writes into it anyway."""
    if how == "under a regular file":
        blocker = fresh.parent / "file"
        blocker.write_text("not a directory")
        monkeypatch.setenv("OMNI_TOOLBOX_CACHE", str(blocker / "cache"))
    else:
        if not Path("/proc/self").is_dir():
            pytest.skip("no /proc (not Linux)")
        monkeypatch.setenv("OMNI_TOOLBOX_CACHE", "/proc")
    stepper = compile_stepper(_toy())
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot be written" in err and "temporary cache" in err
    assert stepper.library_path is not None
    assert stepper.library_path.parent == compile_cache.fallback_directory()
    assert str(stepper.library_path).startswith(tempfile.gettempdir())
    _check_toy(stepper)


def test_cc_and_the_cache_location_are_read_from_the_environment(monkeypatch) -> None:
    monkeypatch.setenv("CC", "clang -m64")
    assert compile_cache.compiler_command() == ("clang", "-m64")
    monkeypatch.setenv("CC", "")
    assert compile_cache.compiler_command() == ("cc",)
    monkeypatch.setenv("OMNI_TOOLBOX_CACHE", "/some/where")
    assert cache_directory() == Path("/some/where")
