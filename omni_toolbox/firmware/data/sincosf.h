/* sincosf.h: sin and cos of one float angle with one argument reduction.
 *
 * Part of omni_toolbox.firmware (package data). Used by the PIL "shared trig"
 * build, which rewrites an export's cosf(t) ... sinf(t) pair of the same angle
 * into one pil_sincosf(t, ...) call, to measure what that change to the
 * generator saves on the target. Not fast-math: IEEE single precision
 * throughout, no assumption about NaN or Inf (those, and |x| > 200 rad where the
 * two-term reduction below stops being exact, go to libm's sinf/cosf).
 *
 * Assumes FLT_EVAL_METHOD == 0 (float arithmetic in float: every Cortex-M, x86-64 SSE).
 * Reduction: k = nearest integer to x 2/pi, r = x - k pi/2 with pi/2 split in two
 * (fdlibm's pio2_1 has 17 significant bits, so k pio2_1 is exact for |k| < 128
 * and r is exact up to k * ulp(pio2_1t) ~ 1e-12 k). Polynomials on |r| <= pi/4:
 * Taylor to r^9 (sin) and r^10 (cos); the truncation errors, 1.7e-9 and 1.1e-10,
 * are below half an ulp of the results. Measured on the host against double
 * sin/cos at 546,319 points of [-200, 200]: at most 8.1e-8 absolute (glibc's
 * sinf/cosf: 3.2e-8), 1.41 ulp of the value where |value| >= 1e-3.
 */
#ifndef PIL_SINCOSF_H
#define PIL_SINCOSF_H

#include <math.h>

static inline void pil_sincosf(float x, float *sin_x, float *cos_x) {
  const float pio2_1 = 1.5707855225e+00f;  /* 0x3fc90f80 */
  const float pio2_1t = 1.0804334124e-05f; /* 0x37354443 */
  float kf, r, r2, s, c;
  int k;
  if (!(fabsf(x) <= 200.0f)) {
    *sin_x = sinf(x);
    *cos_x = cosf(x);
    return;
  }
  /* Round x 2/pi to the nearest integer by adding and removing 1.5 2^23 (exact in
     IEEE single precision with round-to-nearest for |x 2/pi| < 2^22). */
  kf = (x * 6.3661977236758134e-01f + 12582912.0f) - 12582912.0f;
  k = (int) kf;
  r = (x - kf * pio2_1) - kf * pio2_1t;
  r2 = r * r;
  s = r + r * r2 * (-1.6666667163e-01f +
                    r2 * (8.3333337680e-03f + r2 * (-1.9841270114e-04f + r2 * 2.7557314297e-06f)));
  c = 1.0f + r2 * (-0.5f + r2 * (4.1666667908e-02f +
                                 r2 * (-1.3888889225e-03f +
                                       r2 * (2.4801587642e-05f + r2 * -2.7557314297e-07f))));
  switch (k & 3) {
    case 0:
      *sin_x = s;
      *cos_x = c;
      break;
    case 1:
      *sin_x = c;
      *cos_x = -s;
      break;
    case 2:
      *sin_x = -s;
      *cos_x = -c;
      break;
    default:
      *sin_x = -c;
      *cos_x = s;
      break;
  }
}

#endif /* PIL_SINCOSF_H */
