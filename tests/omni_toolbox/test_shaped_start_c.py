"""The README's C function for the shaped start, compiled and checked against ``ShapedStart``.

Firmware reproduces the join from the README ("The shaped start"): the block is taken
from the README itself, compiled with the system C compiler (C99, warnings as errors)
and run on the paper's circle and line; its reference must equal Python's to 1e-13.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox.trajectories import Circle, Line, ShapedStart

README = Path(__file__).resolve().parents[2] / "README.md"
COMPILER = shutil.which("cc") or shutil.which("gcc")

_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
int main(int argc, char **argv) {
    /* argv: join, start pose (3), path(0) pose (3), path(0) velocity (3), then per line
       on stdin: t and the path's pose, velocity, acceleration (9 numbers). */
    (void)argc;
    double join = atof(argv[1]), start[3], p0[3], v0[3], rest[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < 3; ++i) {
        start[i] = atof(argv[2 + i]); p0[i] = atof(argv[5 + i]); v0[i] = atof(argv[8 + i]);
    }
    double t, r[9];
    while (scanf("%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", &t, r, r + 1, r + 2, r + 3,
                 r + 4, r + 5, r + 6, r + 7, r + 8) == 10) {
        omni_shaped_start(t, join, start, rest, p0, v0, r, r + 3, r + 6);
        for (int i = 0; i < 9; ++i) printf("%.17g%c", r[i], i == 8 ? '\n' : ' ');
    }
    return 0;
}
"""


def _readme_function() -> str:
    blocks = re.findall(r"```c\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    found = [block for block in blocks if "omni_shaped_start(" in block]
    assert len(found) == 1, "the README holds one C block of omni_shaped_start"
    return found[0]


@pytest.mark.skipif(COMPILER is None, reason="needs a C compiler (Debian: gcc)")
@pytest.mark.parametrize(
    "shaped",
    [
        ShapedStart(
            Circle(radius=0.2, angular_rate=0.5 * math.pi), (0.0319, -0.0865, 0.1418), 0.793
        ),
        ShapedStart(Line(velocity=(0.16, 0.2, 0.0)), (0.0865, -0.1455, 0.1617), 0.721),
        ShapedStart(Line(velocity=(0.1, 0.0, 0.3)), (0.0, 0.0, 2.0 * math.pi + 3.0), 0.5),
    ],
    ids=["circle", "line", "wrapped heading"],
)
def test_the_readme_c_function_matches_python(shaped: ShapedStart, tmp_path: Path) -> None:
    source = tmp_path / "shaped.c"
    source.write_text(_readme_function() + _DRIVER, encoding="utf-8")
    binary = tmp_path / "shaped"
    subprocess.run(
        [COMPILER, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2",  # type: ignore[list-item]
         str(source), "-o", str(binary), "-lm"],
        check=True,
    )  # fmt: skip
    times = np.concatenate([np.linspace(-0.1, 1.2 * shaped.join_time, 301), [shaped.join_time]])
    path = shaped.path.evaluate(times)
    begin = shaped.path.evaluate(0.0)
    rows = np.column_stack([times, path.pose, path.velocity, path.acceleration])
    arguments = [repr(shaped.join_time), *map(repr, shaped.start)]
    arguments += [*map(repr, begin.pose.tolist()), *map(repr, begin.velocity.tolist())]
    run = subprocess.run(
        [str(binary), *arguments],
        input="\n".join(" ".join(repr(float(v)) for v in row) for row in rows),
        capture_output=True,
        text=True,
        check=True,
    )
    result = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    expected = shaped.evaluate(times)
    np.testing.assert_allclose(result[:, 0:3], expected.pose, rtol=0, atol=1e-13)
    np.testing.assert_allclose(result[:, 3:6], expected.velocity, rtol=0, atol=1e-13)
    np.testing.assert_allclose(result[:, 6:9], expected.acceleration, rtol=0, atol=1e-12)
