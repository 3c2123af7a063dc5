/* A learned RBF policy u = pi(x) with fixed parameters, libm only (codegen/policy_c.py).

   u_a = u_max_a (9 sin v_a + sin 3 v_a) / 8,  v_a = sum_i beta_ai exp(-|(y - c_i) / ell_a|^2 / 2),
   y = the policy inputs (non-angle states, then sin/cos of each angle), built from the ODE
   state x by POLICY_INPUTS(x).

   aepilco_sym writes, before the body below: the header include, the macros NAME (the
   function), NX_ (states), NC_ (centres), P_ (policy inputs), U_ (actions),
   POLICY_INPUTS(x) (P_ expressions in x), and the tables ell[U_ * P_] (length-scales),
   zc[U_ * NC_ * P_] (centres divided by ell, per output), beta[U_ * NC_] (weights) and
   umax[U_]. The defaults only let this file be compiled on its own (tests/native/). */
#ifndef NAME
#include <math.h>
#define NAME rbf_policy_standalone
#define NX_ 2
#define NC_ 2
#define P_ 3
#define U_ 1
#define POLICY_INPUTS(x) x[0], sin(x[1]), cos(x[1])
static const double ell[U_ * P_] = {1.0, 1.0, 1.0};
static const double zc[U_ * NC_ * P_] = {0.0, 0.0, 1.0, 0.5, 0.5, 0.5};
static const double beta[U_ * NC_] = {0.1, -0.1};
static const double umax[U_] = {1.0};
void NAME(const double x[NX_], double u[U_]);
#endif
/* BODY */
void NAME(const double x[NX_], double u[U_]) {
  const double y[P_] = {POLICY_INPUTS(x)};
  for (int a = 0; a < U_; ++a) {
    double zx[P_];
    for (int p = 0; p < P_; ++p) zx[p] = y[p] / ell[a * P_ + p];
    double v = 0.0;
    for (int i = 0; i < NC_; ++i) {
      double d2 = 0.0;
      for (int p = 0; p < P_; ++p) {
        const double d = zx[p] - zc[(a * NC_ + i) * P_ + p];
        d2 += d * d;
      }
      v += beta[a * NC_ + i] * exp(-0.5 * d2);
    }
    u[a] = umax[a] * (9.0 * sin(v) + sin(3.0 * v)) / 8.0;
  }
}
