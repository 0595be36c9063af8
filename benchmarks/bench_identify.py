"""``omni-toolbox identify`` speed: two 20-s logs at 1 kHz, encoder counts and Coulomb friction.

Target: at most 10 s on the project's 2-core machine, end to end (a fresh process:
imports, reading the logs, the fit, the validation-free report). The library
row is the fit alone (compiled model warm in the on-disk cache).
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.harness import Row, median_seconds

_ROOT = Path(__file__).resolve().parents[1]
_ENTRY = "import sys; from omni_toolbox.cli import main; main(sys.argv[1:])"


def run() -> list[Row]:
    """Median times of the identification call and of the command in a fresh process."""
    from omni_toolbox.disturbances import WheelFriction
    from omni_toolbox.identify import design_excitation, identify, play, write_log
    from omni_toolbox.params import RobotParams

    true = RobotParams(
        mass=3.5, inertia=0.03, body_radius=0.12, wheel_radius=0.024, torque_constant=0.018,
        armature_resistance=3.2, gear_ratio=19.0, voltage_limit=12.0,
    )  # fmt: skip
    guess = RobotParams(
        mass=4.0, inertia=0.05, body_radius=0.12, wheel_radius=0.024, torque_constant=0.025,
        armature_resistance=4.5, gear_ratio=19.0, voltage_limit=12.0,
    )  # fmt: skip
    scratch = Path(tempfile.mkdtemp(prefix="omni-bench-identify-"))
    try:
        logs, paths, with_currents = [], [], []
        for seed in (1, 2):
            excitation = design_excitation(guess, duration=20.0, seed=seed)
            log, counts = play(
                excitation.t, excitation.voltage, robot=true, sensing="encoder", seed=seed,
                disturbances=[WheelFriction(coulomb=0.3)], name=f"log{seed}",
            )  # fmt: skip
            with_currents.append(
                play(
                    excitation.t, excitation.voltage, robot=true, sensing="encoder", seed=seed,
                    disturbances=[WheelFriction(coulomb=0.3, viscous=8.0)], name=f"log{seed}",
                    with_currents=True,
                )[0]
            )  # fmt: skip
            path = scratch / f"log{seed}.csv"
            write_log(path, log.t, log.voltage, counts=counts)
            logs.append(log)
            paths.append(str(path))
        guess.to_toml(scratch / "guess.toml")
        library = median_seconds(lambda: identify(logs, robot=guess, fix={"mass": 3.5}), repeat=3)
        viscous = median_seconds(
            lambda: identify(with_currents, robot=guess, friction="viscous"), repeat=3
        )
        command = [
            sys.executable, "-c", _ENTRY, "identify", *paths, "--robot",
            str(scratch / "guess.toml"), "--fix", "mass=3.5", "--out", str(scratch / "id.toml"),
        ]  # fmt: skip
        samples = []
        for _ in range(4):
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True, cwd=_ROOT)
            samples.append(time.perf_counter() - start)
        cli = statistics.median(samples[1:])  # the first run warms the file cache
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return [
        Row("identify(), two 20-s 1-kHz logs, --fix mass", library, "s"),
        Row("identify(), the same logs with currents, --friction viscous", viscous, "s"),
        Row(
            "omni-toolbox identify, two 20-s 1-kHz logs (process)",
            cli,
            "s",
            "target <= 10 s on 2 cores",
        ),
    ]
