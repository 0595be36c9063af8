"""The tune table's number formatting: noise-free poles, one damping ratio per pole group."""

from __future__ import annotations

import numpy as np
import pytest

from design.report import _fmt_once, _fmt_pole, design_table
from design.tune import tune


def test_a_triple_root_computed_with_noise_prints_real() -> None:
    # numpy's roots of (s + 10)^3 split the root by about eps^(1/3) of its size.
    computed = np.roots(np.poly([-10.0, -10.0, -10.0]))
    cells = [_fmt_pole([float(p.real), float(p.imag)]) for p in computed]
    assert cells == ["-10", "-10", "-10"]
    assert _fmt_pole([-10.0, 9.092e-05]) == "-10"
    # A genuine pair keeps its imaginary part, even a small one.
    assert _fmt_pole([0.9916, 0.00171]) == "0.9916+0.00171j"
    assert _fmt_pole([-5.0, -5.0]) == "-5-5j"


def test_damping_prints_once_per_pole_group() -> None:
    assert _fmt_once([1.0, 1.0]) == "1"
    assert _fmt_once([0.7, 0.7, 1.0]) == "0.7 1"


@pytest.mark.slow
def test_the_table_has_no_noise_poles_and_no_repeated_damping() -> None:
    text = design_table(tune(allow_saturation=True))
    damping = next(line for line in text.splitlines() if line.startswith("damping, continuous"))
    assert damping.split()[2:] == ["1", "1", "1"]
    pid = next(line for line in text.splitlines() if line.startswith("  PID x"))
    assert pid.split("|")[0].split()[2:] == ["-10", "-10", "-10"]
