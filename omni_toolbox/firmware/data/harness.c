/* harness.c: the processor-in-the-loop program around one exported controller.
 *
 * Part of omni_toolbox.firmware (package data); built for the target (semihosting
 * file I/O) and, with -DPIL_HOST, for the host (stdio), from the same source, so
 * that both run the same inputs through the same code. pil_config.h (generated per
 * export) names the API and the real type; pil_plant.h is the plant of eq. (9).
 *
 * Default build, two tasks in one run:
 *   b2b.in  -> b2b.out   independent steps: each record x[N_STATE], pose[3],
 *                        velocity[3], ref[9] (real) gives voltage[N_WHEELS], s[3],
 *                        x_next[N_STATE], status (real); stack.out gets the stack
 *                        bytes of the deepest step (target only: painted stack).
 *   loop.in -> loop.out  closed loops: per scenario, a header [steps, x0, y0, theta0]
 *                        and steps rows of ref[9] (double); out: per sample the
 *                        position error P_des - P_w (x, y) before the step (double).
 * -DPIL_COPIES=1 or 2: the instruction-count build; steps the PIL_TABLE_N inputs
 * of pil_table.h once or twice per record (two states, identical inputs), no I/O.
 */
#include "pil_config.h"

#define PIL_IN (PIL_N_STATE + 15)
#define PIL_OUT (PIL_N_WHEELS + 3 + PIL_N_STATE + 1)
#define PIL_BATCH 16

#ifdef PIL_HOST
#include <stdio.h>
#include <stdlib.h>
static FILE *pil_files[4];
static int pil_open(const char *name, int mode) {
  int i;
  for (i = 0; i < 4; ++i) {
    if (pil_files[i] == NULL) {
      pil_files[i] = fopen(name, mode == 1 ? "rb" : "wb");
      return pil_files[i] == NULL ? -1 : i;
    }
  }
  return -1;
}
static void pil_close(int handle) {
  (void) fclose(pil_files[handle]);
  pil_files[handle] = NULL;
}
static unsigned long pil_read(int handle, void *data, unsigned long bytes) {
  return (unsigned long) fread(data, 1, bytes, pil_files[handle]);
}
static unsigned long pil_write(int handle, const void *data, unsigned long bytes) {
  return (unsigned long) fwrite(data, 1, bytes, pil_files[handle]);
}
static void pil_write0(const char *text) { (void) fputs(text, stderr); }
#else
#include "semihost.h"
#endif

#ifndef PIL_COPIES
#include "pil_plant.h"

/* One sample of the plant: PIL_PLANT_STEP is CasADi's C of one RK4 step of eq. (9)
   (omni_toolbox.codegen.plant, the plant of the export's example), voltage held. */
static void pil_plant_step(double x[6], const double u[PIL_N_WHEELS]) {
  const double *arg[2];
  double *res[1], x_next[6] = {0.0}, w[PIL_PLANT_SZ_W];
  int iw[PIL_PLANT_SZ_IW], j;
  arg[0] = x;
  arg[1] = u;
  res[0] = x_next;
  (void) PIL_PLANT_STEP(arg, res, iw, w, 0);
  for (j = 0; j < 6; ++j) x[j] = x_next[j];
}

static pil_real pil_in[PIL_BATCH][PIL_IN];
static pil_real pil_out[PIL_BATCH][PIL_OUT];

#ifndef PIL_HOST
extern uint32_t __stack_limit[];
#define PIL_PAINT 0xA5A5A5A5u

static uintptr_t pil_sp(void) {
  uintptr_t sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  return sp;
}
#endif

static int pil_back_to_back(void) {
  int in = pil_open("b2b.in", 1), out = pil_open("b2b.out", 5);
  unsigned long n, i;
  int j;
#ifndef PIL_HOST
  /* Paint the free stack below this frame (keeping 64 bytes), step, find the low mark. */
  volatile uint32_t *word;
  uintptr_t top = pil_sp() - 64u, stack;
  for (word = __stack_limit; (uintptr_t) word < top; ++word) *word = PIL_PAINT;
#endif
  if (in < 0 || out < 0) return 2;
  while ((n = pil_read(in, pil_in, sizeof pil_in) / sizeof pil_in[0]) > 0) {
    for (i = 0; i < n; ++i) {
      const pil_real *record = pil_in[i];
      pil_real *result = pil_out[i];
      PIL_STATE st = PIL_STATE_INIT;
      for (j = 0; j < PIL_N_STATE; ++j) st.x[j] = record[j];
      result[PIL_OUT - 1] = (pil_real) PIL_CALL_STEP(&st, record + PIL_N_STATE,
          record + PIL_N_STATE + 3, record + PIL_N_STATE + 6, result, result + PIL_N_WHEELS);
      for (j = 0; j < PIL_N_STATE; ++j) result[PIL_N_WHEELS + 3 + j] = st.x[j];
    }
    if (pil_write(out, pil_out, (unsigned long) (n * sizeof pil_out[0])) != n * sizeof pil_out[0])
      return 2;
  }
  pil_close(in);
  pil_close(out);
#ifndef PIL_HOST
  for (word = __stack_limit; (uintptr_t) word < top && *word == PIL_PAINT; ++word) {
  }
  stack = top + 64u - (uintptr_t) word;
  out = pil_open("stack.out", 5);
  if (out < 0 || pil_write(out, &stack, sizeof stack) != sizeof stack) return 2;
  pil_close(out);
#endif
  return 0;
}

static int pil_closed_loop(void) {
  int in = pil_open("loop.in", 1), out = pil_open("loop.out", 5);
  double header[4], ref[PIL_BATCH][9], error[PIL_BATCH][2], x[6], u[PIL_N_WHEELS];
  pil_real pose[3], velocity[3], reference[9], voltage[PIL_N_WHEELS], s[3];
  long steps, k, done;
  int j, i;
  if (in < 0 || out < 0) return 2;
  while (pil_read(in, header, sizeof header) == sizeof header) {
    PIL_STATE st = PIL_STATE_INIT;
    steps = (long) header[0];
    for (j = 0; j < 6; ++j) x[j] = j < 3 ? header[1 + j] : 0.0;
    for (k = 0; k < steps; k += done) {
      done = steps - k < PIL_BATCH ? steps - k : PIL_BATCH;
      if (pil_read(in, ref, (unsigned long) done * sizeof ref[0]) != done * sizeof ref[0])
        return 2;
      for (i = 0; i < done; ++i) {
        for (j = 0; j < 3; ++j) {
          pose[j] = (pil_real) x[j];
          velocity[j] = (pil_real) x[3 + j];
        }
        for (j = 0; j < 9; ++j) reference[j] = (pil_real) ref[i][j];
        error[i][0] = ref[i][0] - x[0];
        error[i][1] = ref[i][1] - x[1];
        if (k + i == 0) (void) PIL_CALL_RESET(&st, pose, velocity, reference);
        (void) PIL_CALL_STEP(&st, pose, velocity, reference, voltage, s);
        for (j = 0; j < PIL_N_WHEELS; ++j) u[j] = (double) voltage[j];
        pil_plant_step(x, u);
      }
      if (pil_write(out, error, (unsigned long) done * sizeof error[0]) != done * sizeof error[0])
        return 2;
    }
  }
  pil_close(in);
  pil_close(out);
  return 0;
}

int main(void) {
  if (pil_back_to_back() != 0) {
    pil_write0("pil: back-to-back I/O failed\n");
    return 1;
  }
  if (pil_closed_loop() != 0) {
    pil_write0("pil: closed-loop I/O failed\n");
    return 1;
  }
  return 0;
}

#else /* PIL_COPIES: the instruction-count build */
#include "pil_table.h"

static pil_real pil_voltage[2][PIL_N_WHEELS], pil_s[2][3];

int main(void) {
  int i, j, copy;
  for (i = 0; i < PIL_TABLE_N; ++i) {
    PIL_STATE st[2] = {PIL_STATE_INIT, PIL_STATE_INIT};
    const pil_real *record = pil_table[i];
    for (copy = 0; copy < 2; ++copy) {
      for (j = 0; j < PIL_N_STATE; ++j) st[copy].x[j] = record[j];
    }
    for (copy = 0; copy < PIL_COPIES; ++copy) {
      (void) PIL_CALL_STEP(&st[copy], record + PIL_N_STATE, record + PIL_N_STATE + 3,
          record + PIL_N_STATE + 6, pil_voltage[copy], pil_s[copy]);
    }
  }
  return 0;
}
#endif
