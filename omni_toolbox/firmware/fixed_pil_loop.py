"""The fixed-point export in closed loop on an emulated Cortex-M, against the host.

:func:`closed_loop_pil` builds ``<api>.c`` (``arm-none-eabi-gcc -O2``) with a
harness that closes the loop on the plant of eq. (9) **on the target**: the
project's CasADi plant (one RK4 step of ``T_s``, default robot, no loads),
printed to C by CasADi and run in double (soft float on the M0; the harness,
not the controller). Each sample converts the plant's pose and velocity to the
export's formats (``rint``, binary angle), steps the controller, converts the
voltages back and steps the plant. The host runs the same loop with the
bit-accurate model and the same CasADi plant; the result is the largest
difference of the position over the scenario, m.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.firmware.emulator import run_image
from omni_toolbox.firmware.harness import copy_sources, write_linker_script
from omni_toolbox.firmware.targets import get_target
from omni_toolbox.firmware.toolchain import compile_object, link, require_tools
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

__all__ = ["closed_loop_pil"]

Array = npt.NDArray[np.float64]

_MAIN = r"""
#include <math.h>
#include <stdint.h>
#include "semihost.h"
#include "{api}.h"
#include "fx_plant.h"

static double state[{n_plant}], next[{n_plant}], volts[{n_wheels}];
static double w[{sz_w}];
static casadi_int iw[{sz_iw}];
static int32_t ref[9], pose[3], vel[3], voltage[{n_wheels}], s[3];
static const int pose_frac[3] = {{ {pose_frac} }};
static const int vel_frac[3] = {{ {vel_frac} }};

static int32_t to_fixed(double value, int frac) {{
  if (frac < 0) {{
    /* a binary angle: the turn fraction, rounded to 2^-32 turns, wrapped */
    double turns = value / 6.283185307179586;
    return (int32_t) (uint32_t) (int64_t) rint((turns - rint(turns)) * 4294967296.0);
  }}
  return (int32_t) rint(value * ldexp(1.0, frac));
}}

int main(void) {{
  int in = pil_open("loop_in.bin", 1);
  int out = pil_open("loop_out.bin", 5);
  const double *arg[2];
  double *res[1];
  {api}_state st = {macro}_STATE_INIT;
  long k;
  int j;
  if (in < 0 || out < 0) return 1;
  (void) pil_read(in, state, sizeof state);
  for (k = 0; k < {steps}; ++k) {{
    (void) pil_read(in, ref, sizeof ref);
    for (j = 0; j < 3; ++j) {{
      pose[j] = to_fixed(state[j], pose_frac[j]);
      vel[j] = to_fixed(state[3 + j], vel_frac[j]);
    }}
    (void) pil_write(out, state, 3 * sizeof(double));
    if (k == 0) (void) {api}_reset(&st, pose, vel, ref);
    (void) {api}_step(&st, pose, vel, ref, voltage, s);
    for (j = 0; j < {n_wheels}; ++j) volts[j] = ldexp((double) voltage[j], -{voltage_frac});
    arg[0] = state;
    arg[1] = volts;
    res[0] = next;
    (void) fx_plant(arg, res, iw, w, 0);
    for (j = 0; j < {n_plant}; ++j) state[j] = next[j];
  }}
  pil_close(in);
  pil_close(out);
  return 0;
}}
"""


def _plant(robot: RobotParams, sample_time: float):
    import casadi as ca

    from omni_toolbox.disturbances import disturbance_parameters
    from omni_toolbox.plant import plant_parameters, step_function

    n = robot.n_wheels
    x, v = ca.SX.sym("x", 6 + n), ca.SX.sym("v", n)
    full = step_function(robot.wheel_angles)
    nxt = full(x, v, 0.0, sample_time, plant_parameters(robot), disturbance_parameters(()))
    return ca.Function("fx_plant", [x, v], [nxt])


def _host_loop(law: FixedLaw, plant, state: Array, refs: npt.NDArray[np.int64]) -> Array:
    x = np.zeros((1, law.n_state), dtype=np.int64)
    poses = np.empty((len(refs), 3))
    for k, ref in enumerate(refs):
        pose = law.to_int("pose", state[None, :3])
        velocity = law.to_int("velocity", state[None, 3:6])
        poses[k] = state[:3]
        if k == 0:
            _, x = law.evaluate_reset(pose, velocity, ref[None, :], x)
        _, voltage, _, x = law.evaluate_step(x, pose, velocity, ref[None, :])
        state = np.asarray(plant(state, voltage[0] / 2.0**law.voltage_frac)).ravel()
    return poses


def closed_loop_pil(
    law: FixedLaw,
    directory: Path,
    api: str,
    robot: RobotParams,
    gains: Gains,
    *,
    scenario: str = "line",
    target: str = "cortex-m0",
) -> float:
    """Largest ``|P_target - P_host|`` (position, m) over ``scenario`` in closed loop."""
    import casadi as ca

    from omni_toolbox.scenarios import SCENARIOS

    require_tools()
    directory = Path(directory).resolve()  # the compiler runs in the scratch directory
    board = get_target(target)
    case = SCENARIOS[scenario]
    steps = round(case.duration / gains.sample_time)
    times = np.arange(steps) * gains.sample_time
    reference = case.trajectory.evaluate(times)
    refs = law.to_int(
        "ref", np.column_stack([reference.pose, reference.velocity, reference.acceleration])
    )
    n = robot.n_wheels
    state = np.zeros(6 + n)
    state[:3] = case.initial_pose
    plant = _plant(robot, gains.sample_time)
    host = _host_loop(law, plant, state, refs)
    fracs = law.input_fracs
    with tempfile.TemporaryDirectory(prefix="omni-fixed-loop-") as scratch:
        build = Path(scratch)
        copy_sources(build)
        script = write_linker_script(build, board)
        generator = ca.CodeGenerator("fx_plant.c", {"with_header": True})
        generator.add(plant)
        generator.generate(str(build) + "/")
        main = build / "loop.c"
        main.write_text(
            _MAIN.format(
                api=api,
                macro=api.upper(),
                n_plant=6 + n,
                n_wheels=n,
                sz_w=max(plant.sz_w(), 1),
                sz_iw=max(plant.sz_iw(), 1),
                steps=steps,
                pose_frac=", ".join(str(-1 if f is None else f) for f in fracs["pose"]),
                vel_frac=", ".join(str(f) for f in fracs["velocity"]),
                voltage_frac=law.voltage_frac,
            )
        )
        include = [Path(directory), build]
        objects = [
            compile_object(Path(directory) / f"{api}.c", board, build / "c.o", include=include),
            compile_object(build / "startup.c", board, build / "startup.o", include=include),
            compile_object(
                build / "fx_plant.c", board, build / "plant.o", include=include, flags=("-w",)
            ),
            compile_object(main, board, build / "loop.o", include=include),
        ]
        elf = link(objects, board, script, build / "loop.elf")
        blob = state.astype("<f8").tobytes() + refs.astype("<i4").tobytes()
        (build / "loop_in.bin").write_bytes(blob)
        run_image(elf, board, cwd=build, timeout=900.0, expect=("loop_out.bin",))
        got = np.frombuffer((build / "loop_out.bin").read_bytes(), dtype="<f8").reshape(-1, 3)
    return float(np.max(np.hypot(*(got[:, :2] - host[:, :2]).T)))
