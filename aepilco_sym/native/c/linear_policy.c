/* A learned linear policy u = pi(x) with fixed parameters, libm only (codegen/policy_c.py).

   u_a = u_max_a (9 sin v_a + sin 3 v_a) / 8,  v_a = sum_p W_ap y_p + b_a,
   y = the policy inputs (non-angle states, then sin/cos of each angle), built from the ODE
   state x by POLICY_INPUTS(x).

   aepilco_sym writes, before the body below: the header include, the macros NAME (the
   function), NX_ (states), P_ (policy inputs), U_ (actions), POLICY_INPUTS(x) (P_
   expressions in x), and the tables W[U_ * P_] (row-major), b[U_] and umax[U_]. The
   defaults only let this file be compiled on its own (tests/native/). */
#ifndef NAME
#include <math.h>
#define NAME linear_policy_standalone
#define NX_ 2
#define P_ 3
#define U_ 1
#define POLICY_INPUTS(x) x[0], sin(x[1]), cos(x[1])
static const double W[U_ * P_] = {0.1, -0.2, 0.3};
static const double b[U_] = {0.05};
static const double umax[U_] = {1.0};
void NAME(const double x[NX_], double u[U_]);
#endif
/* BODY */
void NAME(const double x[NX_], double u[U_]) {
  const double y[P_] = {POLICY_INPUTS(x)};
  for (int a = 0; a < U_; ++a) {
    double v = 0.0;
    for (int p = 0; p < P_; ++p) v += W[a * P_ + p] * y[p];
    v += b[a];
    u[a] = umax[a] * (9.0 * sin(v) + sin(3.0 * v)) / 8.0;
  }
}
