"""The exported ISMC step in C: ns per call against hand-written C, flops, DSP share.

``python -m benchmarks codegen``. Everything is measured in the same run:

* ``omni_ismc_step`` exported by :func:`omni_toolbox.codegen.export_controller`
  (double, default robot and gains), fail-safe checks included, timed **in C**
  by a small generated harness with ``clock_gettime(CLOCK_THREAD_CPUTIME_ID)``
  on 1,024 varying inputs (errors of 1e-4, 1e-2 and 0.3 in turn, about a
  quarter of the voltages saturated; the state is reset every 1,024 calls),
  compiled with ``cc -std=c99 -Wall -Wextra -Werror -pedantic -O2``. Each
  process times chunks of 16,384 calls and keeps the fastest chunk (the
  machine is shared; the fastest chunk is the least disturbed); the row is the
  median over :data:`REPEATS` processes, generated and hand-written interleaved;
* the same law written by hand as well as we can (:data:`HAND_WRITTEN`): the
  symmetric three-wheel closed form of ``docs/paper_equations.md`` with every
  constant folded and every reciprocal precomputed, the state updated in place
  (no copies), no checks, branch-free clipping, and ``cos``/``sin`` of theta
  with one argument reduction, in two versions: the C library's (gcc merges
  ``cos`` and ``sin`` into one ``sincos`` call) and the export's own
  (:mod:`omni_toolbox.codegen.trig`), which is the fair comparison of the law
  and its fail-safe wrapper alone. Both are timed by the same harness with the
  same flags; their outputs are checked against the export before timing.

Target: generated <= 1.25 x the best hand-written. What closed the gap: CasADi
folds the constants but keeps ``x / M``, ``s / Phi``, ``x / K_aw`` as 13
divisions (38 ns against 22 ns hand-written, 1.7x); the export rewrites
divisions by constants as multiplications
(:func:`omni_toolbox.codegen.rewrite.reciprocal_divisions`), replaces CasADi's
``fmin``/``fmax`` library calls by comparisons (about 1.2x then), drops
CasADi's null-pointer tests on ``arg``/``res`` (about 1.13x), and computes
``cos``/``sin`` of theta with one reduction of its own.

The flop count is CasADi's SX instruction list of the exported law classified
by opcode (:func:`omni_toolbox.codegen.count_operations`; loads, stores and
constants excluded) plus ``cos``/``sin`` of theta, counted as two ``trig``
(the law reads them from its ``trig`` input). The DSP share is an **estimate,
not a measurement**: a 150 MHz TMS320F2812 (C28x, fixed point, no FPU) running
the ``float`` export with a software floating-point library, at
:data:`DSP_CYCLES` cycles per operation (our assumption, of the order of TI's
C28x RTS float routines: tens of cycles per add or multiply, hundreds per
divide, about a thousand per sin or cos), as a share of a 1 kHz loop (150,000
cycles).
"""

from __future__ import annotations

import statistics
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.harness import Row
from omni_toolbox.codegen import count_operations, export_controller
from omni_toolbox.codegen.backtoback import random_inputs
from omni_toolbox.codegen.build import STRICT_FLAGS, compile_executable
from omni_toolbox.codegen.trig import sincos_text
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

DSP_CLOCK = 150e6
"""Hz."""
LOOP_RATE = 1e3
"""Hz."""
DSP_CYCLES = {"add": 60, "mul": 50, "div": 250, "compare": 20, "trig": 1000, "sqrt": 400}
"""Assumed C28x cycles per software-float operation (no FPU), by class."""

N_INPUTS = 1024
CALLS = 4_000_000
REPEATS = 7

HAND_WRITTEN = r"""
/* ISMC, eqs. (35), (47)-(52), symmetric three-wheel layout, written by hand. */
#include <float.h>
#include <math.h>
TRIG_HELPER
typedef struct { double x[6]; } hand_state;

static const double KP[3] = {KP_}, KD[3] = {KD_}, RHO[3] = {RHO_}, INV_PHI[3] = {INV_PHI_};
static const double DAMP[3] = {DAMP_};   /* -A_w diagonal */
static const double CX = CX_, CT = CT_;  /* M 2/(3 g_f), I/(3 L g_f) */
static const double VMAX = VMAX_, TS = TS_;
static const double FX = FX_, FT = FT_;  /* g_f/(M K_p), g_f L/(I K_p) per axis x,y / theta */
static const double FTH = FTH_;

static double clip(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* The heading error wrapped to (-pi, pi], omni_toolbox.conventions.wrap_angle. */
static double wrap(double e) {
  double r;
  if (fabs(e) < 3.141592653589793) return e + 0.0;
  r = e - 6.283185307179586 * ceil((e - 3.141592653589793) * 0.15915494309189535);
  return r - 6.283185307179586 * (r > 3.141592653589793)
         + 6.283185307179586 * (r <= -3.141592653589793);
}

void hand_reset(hand_state *st, const double pose[3], const double vel[3], const double ref[9]) {
  int i;
  for (i = 0; i < 3; ++i) {
    st->x[i] = 0.0;
    double e = i == 2 ? wrap(ref[i] - pose[i]) : ref[i] - pose[i];
    st->x[3 + i] = KD[i] * e + ref[3 + i] - vel[i];
  }
}

void hand_step(hand_state *st, const double pose[3], const double vel[3], const double ref[9],
               double voltage[3], double s[3]) {
  double e[3], a[3], c, sn;
  double bx, by, bt, v0, v1, v2, d0, d1, d2, fx, fy, fm;
  int i;
  SINCOS
  for (i = 0; i < 3; ++i) {
    double ed = ref[3 + i] - vel[i];
    e[i] = i == 2 ? wrap(ref[i] - pose[i]) : ref[i] - pose[i];
    s[i] = ed + KD[i] * e[i] + KP[i] * st->x[i] - st->x[3 + i];
    /* a = P_des'' - A_w P_w' - U with U = -K_p e - K_d e' - rho sat(s / Phi) */
    a[i] = ref[6 + i] + DAMP[i] * vel[i] + KP[i] * e[i] + KD[i] * ed
           + RHO[i] * clip(s[i] * INV_PHI[i], -1.0, 1.0);
  }
  /* rows of B_w^{-1}: [cos(theta + d_k), sin(theta + d_k)] 2M/(3 g_f), I/(3 L g_f) */
  bx = CX * (c * a[0] + sn * a[1]);
  by = CX * (-sn * a[0] + c * a[1]);
  bt = CT * a[2];
  v0 = bx + bt;
  v1 = -0.5 * bx + 0.86602540378443865 * by + bt;
  v2 = -0.5 * bx - 0.86602540378443865 * by + bt;
  voltage[0] = clip(v0, -VMAX, VMAX);
  voltage[1] = clip(v1, -VMAX, VMAX);
  voltage[2] = clip(v2, -VMAX, VMAX);
  /* back-calculation: B_w (U_C,sat - U_C) / K_p */
  d0 = voltage[0] - v0;
  d1 = voltage[1] - v1;
  d2 = voltage[2] - v2;
  fx = d0 - 0.5 * (d1 + d2);
  fy = 0.86602540378443865 * (d1 - d2);
  fm = d0 + d1 + d2;
  st->x[0] += TS * (e[0] + FX * (c * fx - sn * fy));
  st->x[1] += TS * (e[1] + FX * (sn * fx + c * fy));
  st->x[2] += TS * (e[2] + FTH * fm);
  (void) FT;
}
"""

TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "inputs.h"
#define CHUNK 16384L
#ifdef HAND
#include <math.h>
typedef struct { double x[6]; } hand_state;
void hand_reset(hand_state *st, const double pose[3], const double vel[3], const double ref[9]);
void hand_step(hand_state *st, const double pose[3], const double vel[3], const double ref[9],
               double voltage[3], double s[3]);
#define STATE hand_state
#define RESET hand_reset
#define STEP hand_step
#else
#include "omni_ismc.h"
#define STATE omni_ismc_state
#define RESET omni_ismc_reset
#define STEP omni_ismc_step
#endif

int main(int argc, char **argv) {
  long calls = argc > 1 ? atol(argv[1]) : 1000000L, k;
  STATE st;
  double voltage[3], s[3], sink = 0.0;
  struct timespec t0, t1;
  if (argc > 2) { /* dump the outputs of one pass for the equality check */
    for (k = 0; k < N_INPUTS; ++k) {
      RESET(&st, POSE[k], VEL[k], REF[k]);
      st.x[0] = X[k][0]; st.x[1] = X[k][1]; st.x[2] = X[k][2];
      STEP(&st, POSE[k], VEL[k], REF[k], voltage, s);
      printf("%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", voltage[0], voltage[1],
             voltage[2], s[0], s[1], s[2], st.x[0], st.x[1], st.x[2]);
    }
    return 0;
  }
  /* Many short chunks; the fastest chunk is the least disturbed by other processes. */
  {
    double best = 1e300;
    long chunk, chunks = calls / CHUNK;
    for (chunk = 0; chunk < chunks; ++chunk) {
      double ns;
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);
      for (k = 0; k < CHUNK; ++k) {
        long i = k % N_INPUTS;
        if (i == 0) RESET(&st, POSE[0], VEL[0], REF[0]);
        STEP(&st, POSE[i], VEL[i], REF[i], voltage, s);
        sink += voltage[0] + s[2];
      }
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
      ns = ((double) (t1.tv_sec - t0.tv_sec) * 1e9 + (double) (t1.tv_nsec - t0.tv_nsec)) / CHUNK;
      if (ns < best) best = ns;
    }
    printf("%.6f %g\n", best, sink);
  }
  return 0;
}
"""


def _c_array(name: str, values: np.ndarray) -> str:
    rows = ",\n".join("{" + ", ".join(repr(float(v)) for v in row) + "}" for row in values)
    return f"static const double {name}[{len(values)}][{values.shape[1]}] = {{\n{rows}}};\n"


def _inputs_header() -> str:
    x, pose, velocity, ref = random_inputs(N_INPUTS, 6, seed=1)
    return (
        f"#define N_INPUTS {N_INPUTS}\n"
        + _c_array("POSE", pose)
        + _c_array("VEL", velocity)
        + _c_array("REF", ref)
        + _c_array("X", x)
    )


def _hand_source(robot: RobotParams, gains: Gains, *, trig: str) -> str:
    """:data:`HAND_WRITTEN` for ``robot`` and ``gains``; ``trig`` "libm" or "export"."""
    gram_xx, gram_tt = 1.5, 3.0  # B_c B_c^T of the symmetric layout
    arm, g_f, g_d = robot.body_radius, robot.force_gain, robot.damping_gain
    a_1 = -g_d * gram_xx / robot.mass
    a_2 = -g_d * gram_tt * arm**2 / robot.inertia
    kp = gains.column("kp")
    values = {
        "KP_": ", ".join(map(repr, kp)),
        "KD_": ", ".join(map(repr, gains.column("kd"))),
        "RHO_": ", ".join(map(repr, gains.column("rho"))),
        "INV_PHI_": ", ".join(repr(1.0 / p) for p in gains.column("phi")),
        "DAMP_": ", ".join(repr(-a) for a in (a_1, a_1, a_2)),
        "CX_": repr(robot.mass / gram_xx / g_f),
        "CT_": repr(robot.inertia / arm / gram_tt / g_f),
        "VMAX_": repr(robot.voltage_limit),
        "TS_": repr(gains.sample_time),
        "FX_": repr(g_f / robot.mass / kp[0]),
        "FT_": repr(0.0),
        "FTH_": repr(g_f * arm / robot.inertia / kp[2]),
    }
    if trig == "libm":
        values["TRIG_HELPER"] = ""
        values["SINCOS"] = "c = cos(pose[2]);\n  sn = sin(pose[2]);"
    else:
        values["TRIG_HELPER"] = sincos_text("hand", "double")
        # Initialised: gcc 12 cannot see that hand_sincos writes both on every path.
        values["SINCOS"] = (
            "{\n    double trig[2] = {0.0, 0.0};\n    hand_sincos(pose[2], trig);\n"
            "    c = trig[0];\n    sn = trig[1];\n  }"
        )
    text = HAND_WRITTEN
    for key, value in values.items():
        text = text.replace(key, value)
    return text


def _time(program: Path) -> float:
    out = subprocess.run([str(program), str(CALLS)], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[0])


def _outputs(program: Path) -> np.ndarray:
    out = subprocess.run([str(program), "1", "dump"], capture_output=True, text=True, check=True)
    return np.loadtxt(out.stdout.splitlines())


def run() -> list[Row]:
    """Time the generated and the hand-written steps; count flops; estimate the DSP share."""
    robot, gains = RobotParams.default(), Gains.default()
    programs: dict[str, Path] = {}
    with tempfile.TemporaryDirectory(prefix="bench-codegen-") as scratch:
        root = Path(scratch)
        result = export_controller(robot, gains, root / "export", kind="ismc")
        (root / "inputs.h").write_text(_inputs_header())
        (root / "timer.c").write_text(TIMER)
        include = [root, result.directory]
        programs["generated"] = compile_executable(
            [root / "timer.c", result.source], root / "generated", include=include
        )
        for trig in ("libm", "export"):
            (root / f"hand_{trig}.c").write_text(_hand_source(robot, gains, trig=trig))
            programs[trig] = compile_executable(
                [root / "timer.c", root / f"hand_{trig}.c"],
                root / f"hand_{trig}",
                include=include,
                flags=["-DHAND"],
            )
        reference = _outputs(programs["generated"])
        difference = {
            name: float(np.max(np.abs(_outputs(programs[name]) - reference)))
            for name in ("libm", "export")
        }
        if not max(difference.values()) < 1e-9:
            raise RuntimeError(f"hand-written law differs from the export by {difference}")
        samples: dict[str, list[float]] = {name: [] for name in programs}
        for _ in range(REPEATS):  # interleaved, so drift affects both alike
            for name, program in programs.items():
                samples[name].append(_time(program))
    times = {name: statistics.median(values) for name, values in samples.items()}
    ops = count_operations(result.law)
    ops["trig"] += 2  # cos and sin of theta, computed by the wrapper (one reduction)
    cycles = sum(DSP_CYCLES[name] * ops[name] for name in DSP_CYCLES)
    budget = DSP_CLOCK / LOOP_RATE
    flags = " ".join(STRICT_FLAGS)
    t_gen = times["generated"]
    best = min(times["libm"], times["export"])
    return [
        Row("omni_ismc_step, CasADi export (C timer)", t_gen, "ns/call", f"fail-safe; {flags}"),
        Row("ISMC step, hand-written C, libm sincos", times["libm"], "ns/call", "no checks"),
        Row("ISMC step, hand-written C, export's sincos", times["export"], "ns/call", "no checks"),
        Row("generated / best hand-written", t_gen / best, "x", "target <= 1.25"),
        Row(
            "outputs generated vs hand-written",
            max(difference.values()),
            "max abs",
            "same law",
        ),
        Row(
            "trig operations in the CasADi law",
            count_operations(result.law)["trig"],
            "ops",
            "cos/sin of theta: one reduction in omni_ismc_sincos",
        ),
        Row(
            "flops per step (CasADi SX instructions)",
            ops["total"] + 2,
            "ops",
            ", ".join(f"{k} {ops[k]}" for k in ("add", "mul", "div", "compare", "trig")),
        ),
        Row(
            "TMS320F2812 150 MHz, software float (est.)",
            cycles,
            "cycles",
            f"assumed cycles/op {DSP_CYCLES}",
        ),
        Row(
            "share of a 1 kHz loop on that DSP (est.)",
            100.0 * cycles / budget,
            "%",
            f"{cycles:.0f} of {budget:.0f} cycles",
        ),
        Row("share of a 1 kHz loop on this CPU", 100.0 * t_gen * 1e-9 * LOOP_RATE, "%", ""),
    ]
