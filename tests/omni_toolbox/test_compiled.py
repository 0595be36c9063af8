"""The compiled batched loop against CasADi's own evaluation."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from omni_toolbox import compiled, exceptions
from omni_toolbox.compiled import cache_directory, compile_stepper
from omni_toolbox.exceptions import ParameterError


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


def test_unwritable_cache_falls_back_to_a_temporary_build(tmp_path, monkeypatch) -> None:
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
