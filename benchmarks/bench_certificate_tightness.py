"""How tight the certificate's voltage need is: claimed worst case over worst simulated.

The default robot with the documented box (``UncertaintySpec.default()``,
``examples/uncertainty.toml``), tuned at ``omega_n`` = 2, 3 and 4 rad/s (``zeta = 1``,
1 kHz, ``bound="auto"``; ``allow_saturation=True`` so that a refused design still
shows its need). Each design is simulated with the drives' limit lifted (controller
and plants at 1e6 V, so no wheel is clipped and the law asks what it would ask
unclipped) at the 32 corners of the box, with 16 worst-sign constant loads
(``tests/design/test_certificate_soundness.worst_sign_loads``: 2 N along the four axis
directions and the four diagonals, each with +-0.2 N m), on both paper scenarios from
their initial poses: 1,024 runs per design. The ratio is the certificate's largest
per-wheel need over the largest simulated ``|u_k|``; issue 21 asks for <= 1.5. A ratio
below 1 would be an unsound need (on a certified design: a false certificate).
The worst simulated voltage is a maximum over corners and these loads only: an
interior plant or another load can ask more, so the ratio is an upper estimate.
"""

from __future__ import annotations

import math
import time

import numpy as np

from benchmarks.harness import Row
from design.specs import PoleSpec
from design.tune import DEFAULT_SCENARIOS, tune
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec
from tests.design.test_certificate_soundness import (
    corner_plants,
    simulate_design,
    worst_sign_loads,
)

OMEGAS = (2.0, 3.0, 4.0)
"""rad/s: the bandwidths measured."""

TARGET = 1.5
"""Claimed over simulated voltage that issue 21 asks for at most."""


def run() -> list[Row]:
    """One row per ``omega_n``: the ratio, with the claimed and simulated volts in the note."""
    robot, box = RobotParams.default(), UncertaintySpec.default()
    loads = worst_sign_loads(box)
    corners = len(corner_plants(robot, box))
    rows = []
    for omega_n in OMEGAS:
        case = f"voltage need / simulated, omega_n {omega_n:g}"
        try:
            design = tune(
                robot,
                PoleSpec(omega_n=omega_n, zeta=1.0),
                uncertainty=box,
                allow_saturation=True,
            )
        except SpecError as error:
            rows.append(Row(case, math.nan, "x", f"no design: {error}"))
            continue
        certificate = design.certificate
        assert certificate is not None  # tune always attaches one
        claimed = float(max(certificate.voltage_needed))
        start = time.perf_counter()
        peaks = simulate_design(design, robot, box, loads, DEFAULT_SCENARIOS)
        seconds = time.perf_counter() - start
        simulated = float(np.max(peaks.voltage))
        runs = peaks.runs
        ratio = claimed / simulated
        verdict = "meets" if 1.0 <= ratio <= TARGET else ("UNSOUND" if ratio < 1.0 else "above")
        status = "certified" if certificate.certified else "not certified"
        rows.append(
            Row(
                case,
                ratio,
                "x",
                f"claimed {claimed:.3g} V, simulated {simulated:.3g} V "
                f"({corners} corners x {len(loads)} loads x {len(DEFAULT_SCENARIOS)} "
                f"scenarios = {runs} runs, {seconds:.1f} s); {design.bound_used} bound, "
                f"{status} at {robot.voltage_limit:g} V; {verdict} the <= {TARGET:g} target",
            )
        )
    return rows
