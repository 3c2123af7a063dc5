/* The compiled GP-moments block: every N-sized part of gp_moments_expr in one call.

   gp_moments_expr (the pure MX graph, the reference) spends most of its time outside the N x N
   kernel: per output pair it forms zeta_a T, row sums, exponentials and N x N slices of iK, each
   an MX node with its own adjoint. This block does all of it in one fused C function with a
   hand-written exact reverse mode (adj1_<name>, found by CasADi's external; adj2_, adj4_ and
   adj8_ take that many directions at once, block_adjK below):

       inputs   X (N,D), m (D), beta (N,E), hyp (D+2,E),
                iB (D, D*E)  blocks (S + Lambda_a)^-1,         ldGa (E)  ln|I + Lambda_a^-1/2 S ..|,
                T (D, D*P)   blocks T_ab of the P = E(E+1)/2 pairs a <= b (row-major order),
                ldG (P)      ln|G_ab|,                          [iK (N, N*E), latent GP only]
       outputs  M (E), C (D,E), s (P) = beta_a^T Q_ab beta_b, [t (E) = tr(iK_a Q_aa)]

   The D x D factorisations (iB, T, log-determinants) stay small SX Functions (blocks/gp_moments.py).
   Symmetric D x D inputs are read through their symmetric part (M + M^T)/2, so the adjoints are
   exact for any input. For a = b, L_aa is symmetric and only i <= j is evaluated (half the
   exponentials); t then reads the upper triangle of iK_a as a symmetric matrix (gp/
   symmetrises iK exactly), so the iK adjoint is that of the upper-triangle reading: 2 t_bar Q_ij
   above the diagonal, t_bar Q_ii on it, 0 below. Everything else equals the graph to round-off.

   Threads: the P output pairs are independent N x N sweeps. With c/gp_pool.c appended (and
   GP_BLOCK_THREADS defined, -pthread) they run on NAME_set_threads(n) threads: the caller and
   a pool of workers that a forked child rebuilds (OpenMP's pool hangs a child forked after it
   ran). Without it the block is serial and needs only libc and libm. Each pair writes its
   results and its share of the shared adjoints into its own buffer (pair_t), and the shares
   are summed in pair order afterwards, so the numbers do not depend on the thread count.

   Speed: each sweep takes JB columns per pass over the rows, and its exponentials are an
   inlined polynomial (exp_, within 1 ulp), not calls to the vector library.

   Sizes and the exported name are macros that aepilco_sym prepends (native/gp_block.py):
   N_ points, D_ input dimension, E_ outputs, LAT_ (1: latent GP, iK is an input; 0: the
   policy's mean GP) and NAME. The defaults below only let this file be compiled on its own
   (syntax and warning checks, tests/native/). */
#ifndef N_
#define N_ 8
#define D_ 3
#define E_ 2
#define LAT_ 1
#define NAME gp_block_standalone
#endif
#include <math.h>
#include <stdint.h>
#include <string.h>
#define casadi_real double
#define casadi_int long long int
#define EXPORT __attribute__((visibility("default")))
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define P_ (E_ * (E_ + 1) / 2)
#define NIN (8 + LAT_)
#define NOUT (3 + LAT_)
static int n_threads = 1;
/* pairs (a, b), a <= b, in the row-major order k of T, ldG and s; ORDER lists the
   off-diagonal pairs (a full N x N sweep) before the diagonal ones (half) for balance */
static int PA[P_], PB[P_], ORDER[P_];
static void set_pairs(void) {
  int k = 0, q = 0;
  for (int a = 0; a < E_; ++a)
    for (int b = a; b < E_; ++b, ++k) { PA[k] = a; PB[k] = b; }
  for (k = 0; k < P_; ++k) if (PA[k] != PB[k]) ORDER[q++] = k;
  for (k = 0; k < P_; ++k) if (PA[k] == PB[k]) ORDER[q++] = k;
}

static const casadi_int sp_X[3] = {N_, D_, 1}, sp_m[3] = {D_, 1, 1}, sp_beta[3] = {N_, E_, 1},
    sp_hyp[3] = {D_ + 2, E_, 1}, sp_iB[3] = {D_, D_ * E_, 1}, sp_E[3] = {E_, 1, 1},
    sp_T[3] = {D_, D_ * P_, 1}, sp_P[3] = {P_, 1, 1}, sp_iK[3] = {N_, N_ * E_, 1},
    sp_C[3] = {D_, E_, 1}, sp_e_E[4] = {E_, 1, 0, 0}, sp_e_P[4] = {P_, 1, 0, 0};
static casadi_int sp_e_C[3 + E_] = {D_, E_};  /* D x E, no nonzeros (zero-initialised) */
static const casadi_int* sp_in(casadi_int i) {
  static const casadi_int* s[] = {sp_X, sp_m, sp_beta, sp_hyp, sp_iB, sp_E, sp_T, sp_P, sp_iK};
  return s[i];
}
static const casadi_int* sp_out(casadi_int i) {
  static const casadi_int* s[] = {sp_E, sp_C, sp_P, sp_E};
  return s[i];
}
static const casadi_int* sp_out_empty(casadi_int i) {  /* nominal outputs: not needed */
  static const casadi_int* s[] = {sp_e_E, sp_e_C, sp_e_P, sp_e_E};
  return s[i];
}

/* ---- shared preparation (recomputed by the reverse pass) ---- */
typedef struct {
  double nu[N_ * D_], zeta[E_][N_ * D_], lk[E_][N_], iell2[E_][D_], lsf2[E_];
} prep_t;

static void prepare(const double* X, const double* m, const double* hyp, prep_t* p) {
  for (int d = 0; d < D_; ++d)
    for (casadi_int i = 0; i < N_; ++i) p->nu[i + d * N_] = X[i + d * N_] - m[d];
  for (int a = 0; a < E_; ++a) {
    for (int d = 0; d < D_; ++d) p->iell2[a][d] = exp(-2 * hyp[d + a * (D_ + 2)]);
    p->lsf2[a] = 2 * hyp[D_ + a * (D_ + 2)];
    double* lk = p->lk[a];
    for (casadi_int i = 0; i < N_; ++i) lk[i] = 0;
    for (int d = 0; d < D_; ++d) {
      const double w = p->iell2[a][d];
      const double* nu = p->nu + d * N_;
      double* z = p->zeta[a] + d * N_;
      for (casadi_int i = 0; i < N_; ++i) { z[i] = nu[i] * w; lk[i] += nu[i] * z[i]; }
    }
    for (casadi_int i = 0; i < N_; ++i) lk[i] = p->lsf2[a] - lk[i] / 2;
  }
}

static void sym(const double* M, double* S) {  /* S = (M + M^T) / 2, D x D column-major */
  for (int d = 0; d < D_; ++d)
    for (int e = 0; e < D_; ++e) S[d + e * D_] = 0.5 * (M[d + e * D_] + M[e + d * D_]);
}

/* R (N,D) = Z (N,D) Ts (D,D);  r[i] += R_i . Z_i / 2 */
static void rowmul(const double* restrict Z, const double* restrict Ts, double* restrict R) {
  for (int e = 0; e < D_; ++e) {
    double* Re = R + e * N_;
    for (casadi_int i = 0; i < N_; ++i) Re[i] = 0;
    for (int d = 0; d < D_; ++d) {
      const double t = Ts[d + e * D_];
      const double* Zd = Z + d * N_;
      for (casadi_int i = 0; i < N_; ++i) Re[i] += Zd[i] * t;
    }
  }
}
static void rowdot_half(const double* restrict A, const double* restrict Z,
                        const double* restrict base, double shift, double* restrict r) {
  for (casadi_int i = 0; i < N_; ++i) r[i] = base[i] + shift;
  for (int d = 0; d < D_; ++d)
    for (casadi_int i = 0; i < N_; ++i) r[i] += 0.5 * A[i + d * N_] * Z[i + d * N_];
}

/* exp for the N x N sweeps, inlined: a call to the vector library's exp clobbers every
   vector register, so the sweeps' accumulators were spilled and reloaded around each call.
   exp(x) = 2^n p(r), n = rint(x / ln 2), r = x - n ln 2 (two fma steps, |r| <= ln2 / 2),
   p the degree-11 polynomial interpolating exp at the 12 Chebyshev nodes of [-ln2/2, ln2/2]
   (coefficients from bench/results/gp-block/exp_poly.py; relative error 1.7e-17 with the
   coefficients rounded to double, against 4e-18 for the degree-13 Taylor polynomial it
   replaced, two fma fewer); within 1 ulp of libm's exp. Below
   -708 it returns 0 (libm: a denormal down to -745, an absolute difference below 4e-308), so
   that far-apart points give exact zeros, as before, and no denormal products; above 709,
   inf; a NaN stays NaN (tested by its bits: -ffast-math lets the compiler assume x == x). */
static const union { uint64_t u; double d; } EXP_INF = {0x7ff0000000000000ULL};
/* 2^n p(r) for x in [-708, 709] (2^n a normal number); no checks */
static inline __attribute__((always_inline)) double exp_core(double x) {
  const double n = __builtin_rint(x * 1.4426950408889634074);
  double r = fma(-n, 6.93147180369123816490e-01, x);  /* ln 2 = hi + lo, n hi exact */
  r = fma(-n, 1.90821492927058770002e-10, r);
  /* c_11 .. c_0 of the interpolant, highest first (Horner) */
  static const double c[12] = {2.5110037605963777e-08, 2.763263963904103e-07,
                               2.755724091857897e-06, 2.4801485482328494e-05,
                               0.00019841269890047113, 0.0013888888952314775,
                               0.008333333333319601, 0.0416666666664881,
                               0.1666666666666668, 0.5000000000000019, 1.0, 1.0};
  double p = c[0];
#pragma GCC unroll 16
  for (int k = 1; k < 12; ++k) p = fma(p, r, c[k]);
  uint64_t bits;
  memcpy(&bits, &p, sizeof bits);
  bits += (uint64_t)(int64_t)n << 52;  /* times 2^n: n within the exponent's range for x in
                                          range (unsigned: wraps as two's complement) */
  memcpy(&p, &bits, sizeof p);
  return p;
}
static inline __attribute__((always_inline)) double exp_(double x0) {
  double p = exp_core(fmin(fmax(x0, -708.0), 709.0));  /* the clamp keeps 2^n normal */
  uint64_t bits, xb;
  p = x0 > 709.0 ? EXP_INF.d : p;
  p = x0 < -708.0 ? 0.0 : p;
  memcpy(&bits, &p, sizeof bits);
  memcpy(&xb, &x0, sizeof xb);
  const uint64_t nan = -(uint64_t)((xb & 0x7fffffffffffffffULL) > EXP_INF.u);  /* all ones */
  bits = (bits & ~nan) | (xb & nan);
  memcpy(&p, &bits, sizeof p);
  return p;
}

/* one entry Q_ij = exp(u_i + v_j + A_i . b_j): uv = u_i + v_j, A_i read with ``stride``
   (N_ in A, 1 in a row already loaded); ``guard`` 0 only where the exponent is known to lie
   in [-700, 700] (bound_t), where exp_core is exp_ without its checks */
static inline __attribute__((always_inline)) double q_entry_(const double* a, casadi_int stride,
                                                             double uv, const double* b,
                                                             const int guard) {
#pragma GCC unroll 16
  for (int d = 0; d < D_; ++d) uv += a[d * stride] * b[d];
  return guard ? exp_(uv) : exp_core(uv);
}
static inline __attribute__((always_inline)) double q_entry(const double* a, casadi_int stride,
                                                            double uv, const double* b) {
  return q_entry_(a, stride, uv, b, 1);
}

/* ---- where the sweeps may skip exp_'s checks ----
   The exponent is x_ij = u_i + v_j + A_i . b_j = lk_a,i + lk_b,j - ldG / 2 + q(za_i + zb_j)
   with q(z) = z Ts z^T / 2 (pair_terms; za, zb the rows of zeta_a, zeta_b). With Ts's
   eigenvalues within [lm, lp] (Gershgorin discs) and |z|^2 <= 2 |za_i|^2 + 2 |zb_j|^2:
       lk_a,i + min(lm, 0) |za_i|^2 + cl_j  <=  x_ij  <=  lk_a,i + max(lp, 0) |za_i|^2 + cu_j,
   cu_j, cl_j the same terms of column j with - ldG / 2. A block of JB columns takes exp_core
   in its pass over the rows when these bounds, with the row terms' max and min over all rows,
   put every x_ij within [-XLIM, XLIM] (XLIM = 700 leaves 8 for the round-off of x_ij and of
   the bounds, which the magnitude test ``ok`` makes sure of). ``ok`` is also 0 when any of
   the terms or bounds is not finite (tested by their bits, since -ffast-math lets the
   compiler assume finite numbers), so a NaN or inf keeps the checks everywhere. exp_core
   gives exp_'s doubles inside the range (tests/native); the sweeps' sums change at round-off
   only (-ffast-math vectorises each variant's loop in its own way). One check per pass, not
   per chunk of rows: chunks of 32-128 rows cost more than the checks they save (the row loop
   is vectorised and unrolled to 64 rows). So a few far data points (exponents below -700 with
   any column) keep the checks in every pass: at the start policy on 300 random-rollout
   points, the cart pole and the double pendulum skip them in every pass, the pendubot in
   53% and the cart double pendulum in 44% (bench/results/gp-block/exp-checks-ab.txt). */
#define XLIM 700.0
#define JB 4  /* columns per pass of the sweeps */
typedef struct {
  double rmax, rmin;      /* max / min over the rows of the row terms */
  double cu[N_], cl[N_];  /* per column: the column terms of the upper / lower bound */
  int ok;                 /* every term finite, magnitudes small enough for the 8 of slack */
} bound_t;

static inline int finite_(double x) {  /* by the bits: not inf, not NaN */
  uint64_t b;
  memcpy(&b, &x, sizeof b);
  return (b & 0x7fffffffffffffffULL) < EXP_INF.u;
}

static void set_bounds(const double* Ts, const double* za, const double* zb, const double* lka,
                       const double* lkb, double ldGk, const double* A, const double* u,
                       const double* v, bound_t* bd) {
  int ok = finite_(ldGk);
  double lp = 0, lm = 0;  /* max(0, the largest disc's right end), min(0, the left ends) */
  for (int d = 0; d < D_; ++d) {
    double off = 0;
    for (int e = 0; e < D_; ++e) {
      ok &= finite_(Ts[d + e * D_]);
      if (e != d) off += fabs(Ts[d + e * D_]);
    }
    lp = fmax(lp, Ts[d + d * D_] + off);
    lm = fmin(lm, Ts[d + d * D_] - off);
  }
  /* max |u|, |v|, sum_d |A_id|, |b_jd| and the bounds' terms: their round-off */
  double mu = 0, mv = 0, ma = 0, mb = 0, mr = 0, mc = 0;
  for (casadi_int i = 0; i < N_; ++i) {
    double na = 0, nb = 0, sa = 0;
    for (int d = 0; d < D_; ++d) {
      ok &= finite_(za[i + d * N_]) & finite_(zb[i + d * N_]) & finite_(A[i + d * N_]);
      na += za[i + d * N_] * za[i + d * N_];
      nb += zb[i + d * N_] * zb[i + d * N_];
      sa += fabs(A[i + d * N_]);
      mb = fmax(mb, fabs(zb[i + d * N_]));
    }
    const double hi = lka[i] + lp * na, lo = lka[i] + lm * na;
    bd->rmax = i ? fmax(bd->rmax, hi) : hi;
    bd->rmin = i ? fmin(bd->rmin, lo) : lo;
    bd->cu[i] = lkb[i] + lp * nb - ldGk / 2;
    bd->cl[i] = lkb[i] + lm * nb - ldGk / 2;
    ok &= finite_(hi) & finite_(lo) & finite_(bd->cu[i]) & finite_(bd->cl[i]) &
          finite_(u[i]) & finite_(v[i]);
    mu = fmax(mu, fabs(u[i]));
    mv = fmax(mv, fabs(v[i]));
    ma = fmax(ma, sa);
    mr = fmax(mr, fabs(lka[i]) + (lp - lm) * na);
    mc = fmax(mc, fabs(lkb[i]) + (lp - lm) * nb + fabs(ldGk) / 2);
  }
  bd->ok = ok && mu + mv + ma * mb + mr + mc < 1e14;
}

/* whether the pass of the JB columns from j0 may skip exp_'s checks */
static inline int fast_block(const bound_t* bd, casadi_int j0) {
  double cmax = bd->cu[j0], cmin = bd->cl[j0];
  for (int q = 1; q < JB; ++q) {
    cmax = fmax(cmax, bd->cu[j0 + q]);
    cmin = fmin(cmin, bd->cl[j0 + q]);
  }
  return bd->ok && bd->rmax + cmax <= XLIM && bd->rmin + cmin >= -XLIM;
}

/* ---- the N x N kernel, forward: s = wa^T Q wb, t = sum(W * Q); sym: i <= j only.
   Like the reverse below, JB columns share each pass over the rows. ---- */
/* rows [i0, i1) of column j: cs += wa . Q_:j, ct += W_j . Q_:j */
static void fwd_rows(const double* restrict A, const double* restrict u,
                     const double* restrict wa, const double* restrict Wj,
                     const double* restrict bj, double vj, casadi_int i0, casadi_int i1,
                     double* cs, double* ct) {
  double s = 0, t = 0;
  for (casadi_int i = i0; i < i1; ++i) {
    const double e = q_entry(A + i, N_, u[i] + vj, bj);
    s += wa[i] * e;
    if (Wj) t += Wj[i] * e;
  }
  *cs += s;
  *ct += t;
}

/* rows [0, n) of the JB columns from j0 (hw: W given; guard: exp_'s checks; both inlined
   as constants) */
static inline __attribute__((always_inline)) void fwd_block_(
    const double* restrict A, const double* restrict B, const double* restrict u,
    const double* restrict v, const double* restrict wa, const double* restrict W,
    casadi_int j0, casadi_int n, double* restrict cs, double* restrict ct, const int hw,
    const int guard) {
  double b[JB][D_], vq[JB], s[JB] = {0}, t[JB] = {0};
  for (int q = 0; q < JB; ++q) {
    vq[q] = v[j0 + q];
    for (int d = 0; d < D_; ++d) b[q][d] = B[j0 + q + d * N_];
  }
  for (casadi_int i = 0; i < n; ++i) {
    double a[D_];
#pragma GCC unroll 16
    for (int d = 0; d < D_; ++d) a[d] = A[i + d * N_];
#pragma GCC unroll 8
    for (int q = 0; q < JB; ++q) {
      const double e = q_entry_(a, 1, u[i] + vq[q], b[q], guard);
      s[q] += wa[i] * e;
      if (hw) t[q] += W[i + (j0 + q) * N_] * e;
    }
  }
  for (int q = 0; q < JB; ++q) { cs[q] += s[q]; ct[q] += t[q]; }
}

/* rows [0, n) of the JB columns from j0, without exp_'s checks where the bounds allow */
static void fwd_block(const double* A, const double* B, const double* u, const double* v,
                      const double* wa, const double* W, casadi_int j0, casadi_int n,
                      double* cs, double* ct, const bound_t* bd) {
  const int fast = fast_block(bd, j0);
  if (W && fast)
    fwd_block_(A, B, u, v, wa, W, j0, n, cs, ct, 1, 0);
  else if (W)
    fwd_block_(A, B, u, v, wa, W, j0, n, cs, ct, 1, 1);
  else if (fast)
    fwd_block_(A, B, u, v, wa, 0, j0, n, cs, ct, 0, 0);
  else
    fwd_block_(A, B, u, v, wa, 0, j0, n, cs, ct, 0, 1);
}

static void kern_fwd(const double* restrict A, const double* restrict B,
                     const double* restrict u, const double* restrict v,
                     const double* restrict wa, const double* restrict wb,
                     const double* restrict W, int symm, const bound_t* bd, double* s,
                     double* t) {
  double ss = 0, tt = 0;
  for (casadi_int j0 = 0; j0 < N_; j0 += JB) {
    const int nc = N_ - j0 < JB ? (int)(N_ - j0) : JB;
    const casadi_int shared = symm ? j0 : N_;  /* rows every column of the block has */
    double cs[JB] = {0}, ct[JB] = {0};
    if (nc == JB) fwd_block(A, B, u, v, wa, W, j0, shared, cs, ct, bd);
    for (int q = 0; q < nc; ++q) {
      const casadi_int j = j0 + q;
      const double* Wj = W ? W + j * N_ : 0;
      double bj[D_];
      for (int d = 0; d < D_; ++d) bj[d] = B[j + d * N_];
      if (nc < JB) fwd_rows(A, u, wa, Wj, bj, v[j], 0, shared, cs + q, ct + q);
      if (symm) {  /* the rest of the strict upper part, then (j, j) with weight 1 */
        fwd_rows(A, u, wa, Wj, bj, v[j], j0, j, cs + q, ct + q);
        const double e = q_entry(A + j, N_, u[j] + v[j], bj);
        ss += (2 * cs[q] + wa[j] * e) * wb[j];
        if (Wj) tt += 2 * ct[q] + Wj[j] * e;
      } else {
        ss += cs[q] * wb[j];
        tt += ct[q];
      }
    }
  }
  *s = ss;
  *t = tt;
}

/* ---- its reverse: G = (sb wa wb^T + tb W) * Q (doubled above the diagonal when sym);
   ub = G 1, vb = G^T 1, Ab = G B, Bb = G^T A, wab, wbb; Wb = d t / d W (may be NULL).
   lean: Bb, wab and wbb are left zero (pair_adj), which saves D + 2 of the 2 D + 4 products
   per element besides its exponential.
   JB columns share one pass over the rows: row i's A_i is loaded, and Ab_i, ub_i and wab_i
   are updated, once per JB columns instead of once per column. ---- */
typedef struct {  /* the constants of a column j and its sums over the rows */
  double b[D_], v, swb, gv, gwb, bb[D_];
} col_t;

/* rows [i0, i1) of one column, every element weighted f (off the diagonal) */
static void col_rows(const double* restrict A, const double* restrict u,
                     const double* restrict wa, const double* restrict Wj, double ftb,
                     casadi_int i0, casadi_int i1, col_t* c, double* restrict Ab,
                     double* restrict ub, double* restrict wab, double* restrict Wbj) {
  for (casadi_int i = i0; i < i1; ++i) {
    const double e = q_entry(A + i, N_, u[i] + c->v, c->b);
    if (Wbj) Wbj[i] = ftb * e;
    const double g = (c->swb * wa[i] + (Wj ? ftb * Wj[i] : 0)) * e;
    ub[i] += g; wab[i] += c->swb * e; c->gv += g; c->gwb += wa[i] * e;
    for (int d = 0; d < D_; ++d) {
      Ab[i + d * N_] += g * c->b[d];
      c->bb[d] += g * A[i + d * N_];
    }
  }
}

/* rows [0, n) of JB columns at once (W, Wb: the columns' first, stride N). Inlined with
   constant hw (W given) and hwb (Wb given), so that the row loop has no branch and
   vectorises; the column and dimension loops unroll into registers. */
static inline __attribute__((always_inline)) void block_rows_(
    const double* restrict A, const double* restrict u, const double* restrict wa,
    const double* restrict W, double ftb, casadi_int n, col_t* restrict c,
    double* restrict Ab, double* restrict ub, double* restrict wab, double* restrict Wb,
    const int hw, const int hwb, const int guard, const int lean) {
  double b[JB][D_], v[JB], swb[JB], gv[JB] = {0}, gwb[JB] = {0}, bb[JB][D_] = {{0}};
  for (int q = 0; q < JB; ++q) {
    v[q] = c[q].v; swb[q] = c[q].swb;
    for (int d = 0; d < D_; ++d) b[q][d] = c[q].b[d];
  }
  for (casadi_int i = 0; i < n; ++i) {
    double a[D_], ab[D_] = {0}, gs = 0, es = 0;
#pragma GCC unroll 16
    for (int d = 0; d < D_; ++d) a[d] = A[i + d * N_];
#pragma GCC unroll 8
    for (int q = 0; q < JB; ++q) {
      const double e = q_entry_(a, 1, u[i] + v[q], b[q], guard);
      if (hwb) Wb[i + q * N_] = ftb * e;
      const double g = (swb[q] * wa[i] + (hw ? ftb * W[i + q * N_] : 0)) * e;
      gs += g; gv[q] += g;
      if (!lean) { es += swb[q] * e; gwb[q] += wa[i] * e; }
#pragma GCC unroll 16
      for (int d = 0; d < D_; ++d) {
        ab[d] += g * b[q][d];
        if (!lean) bb[q][d] += g * a[d];
      }
    }
    ub[i] += gs;
    if (!lean) wab[i] += es;
#pragma GCC unroll 16
    for (int d = 0; d < D_; ++d) Ab[i + d * N_] += ab[d];
  }
  for (int q = 0; q < JB; ++q) {
    c[q].gv += gv[q]; c[q].gwb += gwb[q];
    for (int d = 0; d < D_; ++d) c[q].bb[d] += bb[q][d];
  }
}
/* rows [0, n) of the JB columns from j0 (W, Wb: their first), without exp_'s checks where
   the bounds allow; lean: without Bb, wab and wbb (kern_adj) */
static void block_rows(const double* A, const double* u, const double* wa, const double* W,
                       double ftb, casadi_int j0, casadi_int n, col_t* c, double* Ab,
                       double* ub, double* wab, double* Wb, const bound_t* bd, int lean) {
  const int fast = fast_block(bd, j0);
  if (lean) {  /* Wb is not asked for with lean */
    if (!W && fast)
      block_rows_(A, u, wa, 0, ftb, n, c, Ab, ub, wab, 0, 0, 0, 0, 1);
    else if (!W)
      block_rows_(A, u, wa, 0, ftb, n, c, Ab, ub, wab, 0, 0, 0, 1, 1);
    else if (fast)
      block_rows_(A, u, wa, W, ftb, n, c, Ab, ub, wab, 0, 1, 0, 0, 1);
    else
      block_rows_(A, u, wa, W, ftb, n, c, Ab, ub, wab, 0, 1, 0, 1, 1);
  } else if (!W && fast)
    block_rows_(A, u, wa, 0, ftb, n, c, Ab, ub, wab, 0, 0, 0, 0, 0);
  else if (!W)
    block_rows_(A, u, wa, 0, ftb, n, c, Ab, ub, wab, 0, 0, 0, 1, 0);
  else if (!Wb && fast)
    block_rows_(A, u, wa, W, ftb, n, c, Ab, ub, wab, 0, 1, 0, 0, 0);
  else if (!Wb)
    block_rows_(A, u, wa, W, ftb, n, c, Ab, ub, wab, 0, 1, 0, 1, 0);
  else if (fast)
    block_rows_(A, u, wa, W, ftb, n, c, Ab, ub, wab, Wb, 1, 1, 0, 0);
  else
    block_rows_(A, u, wa, W, ftb, n, c, Ab, ub, wab, Wb, 1, 1, 1, 0);
}

static void kern_adj(const double* restrict A, const double* restrict B,
                     const double* restrict u, const double* restrict v,
                     const double* restrict wa, const double* restrict wb,
                     const double* restrict W, int symm, double sb, double tb,
                     double* restrict Ab, double* restrict Bb, double* restrict ub,
                     double* restrict vb, double* restrict wab, double* restrict wbb,
                     double* restrict Wb, const bound_t* bd, int lean) {
  const double f = symm ? 2.0 : 1.0, ftb = f * tb;
  for (casadi_int k = 0; k < N_ * D_; ++k) Ab[k] = 0;
  for (casadi_int k = 0; k < N_; ++k) { ub[k] = 0; wab[k] = 0; }
  col_t c[JB];
  for (casadi_int j0 = 0; j0 < N_; j0 += JB) {
    const int nc = N_ - j0 < JB ? (int)(N_ - j0) : JB;
    for (int q = 0; q < nc; ++q) {
      const casadi_int j = j0 + q;
      memset(c + q, 0, sizeof *c);
      for (int d = 0; d < D_; ++d) c[q].b[d] = B[j + d * N_];
      c[q].v = v[j];
      c[q].swb = f * sb * wb[j];
    }
    /* rows every column of the block has: all of them, or (sym) those above the block */
    const casadi_int shared = symm ? j0 : N_;
    if (nc == JB)
      block_rows(A, u, wa, W ? W + j0 * N_ : 0, ftb, j0, shared, c, Ab, ub, wab,
                 Wb ? Wb + j0 * N_ : 0, bd, lean);
    else
      for (int q = 0; q < nc; ++q)
        col_rows(A, u, wa, W ? W + (j0 + q) * N_ : 0, ftb, 0, shared, c + q, Ab, ub, wab,
                 Wb ? Wb + (j0 + q) * N_ : 0);
    for (int q = 0; q < nc; ++q) {
      const casadi_int j = j0 + q;
      const double* Wj = W ? W + j * N_ : 0;
      double* Wbj = Wb ? Wb + j * N_ : 0;
      col_t* cq = c + q;
      if (symm) {  /* the rest of the strict upper part, then (j, j) with weight 1 */
        col_rows(A, u, wa, Wj, ftb, j0, j, cq, Ab, ub, wab, Wbj);
        const double e = q_entry(A + j, N_, u[j] + cq->v, cq->b), swb = sb * wb[j];
        if (Wbj) {
          Wbj[j] = tb * e;
          for (casadi_int i = j + 1; i < N_; ++i) Wbj[i] = 0;
        }
        const double g = (swb * wa[j] + (Wj ? tb * Wj[j] : 0)) * e;
        ub[j] += g; wab[j] += swb * e; cq->gv += g;
        cq->gwb = f * cq->gwb + wa[j] * e;
        for (int d = 0; d < D_; ++d) {
          Ab[j + d * N_] += g * cq->b[d];
          cq->bb[d] += g * A[j + d * N_];
        }
      }
      for (int d = 0; d < D_; ++d) Bb[j + d * N_] = lean ? 0 : cq->bb[d];
      vb[j] = cq->gv;
      wbb[j] = lean ? 0 : sb * cq->gwb;
    }
  }
  if (lean)
    for (casadi_int k = 0; k < N_; ++k) wab[k] = 0;
}

/* ---- one pair's work space and results (one per pair: no sharing between threads) ---- */
typedef struct {
  double A[N_ * D_], B[N_ * D_], u[N_], v[N_];  /* za Ts, zb Ts and the exponent's row terms */
  double Ab[N_ * D_], Bb[N_ * D_], Bc[N_ * D_], ub[N_], vb[N_];
  /* shares of the shared adjoints: lk_bar of a and b, beta_bar of a and b, zeta_bar */
  double lka[N_], lkb[N_], wa[N_], wb[N_], za[N_ * D_], zb[N_ * D_];
  double bsum[D_];  /* lean: the column sums of Bc, A^T ub, which zb leaves out */
  bound_t bd;  /* where the sweeps may skip exp_'s checks */
} pair_t;
static pair_t PW[P_];
static prep_t P0;
static double Am[N_ * D_];

/* exponent terms of pair k: Q_ij = exp(u_i + v_j + A_i . zeta_b,j) */
static void pair_terms(int k, const prep_t* p, const double* T, const double* ldG, pair_t* w,
                       double* Ts) {
  const int a = PA[k], b = PB[k];
  sym(T + k * D_ * D_, Ts);
  rowmul(p->zeta[a], Ts, w->A);
  rowdot_half(w->A, p->zeta[a], p->lk[a], -ldG[k] / 2, w->u);
  if (a == b) {
    memcpy(w->B, w->A, sizeof w->A);
    for (casadi_int i = 0; i < N_; ++i) w->v[i] = w->u[i] + ldG[k] / 2;
  } else {
    rowmul(p->zeta[b], Ts, w->B);
    rowdot_half(w->B, p->zeta[b], p->lk[b], 0, w->v);
  }
  set_bounds(Ts, p->zeta[a], p->zeta[b], p->lk[a], p->lk[b], ldG[k], w->A, w->u, w->v,
             &w->bd);
}

/* ---- the pairs of one call, on n_threads threads ---- */
typedef struct {
  int adj;  /* 0: forward, 1: reverse */
  int lean;  /* reverse: only the adjoints of m, iB, ldGa, T and ldG are asked for */
  const prep_t* p;
  const double *beta, *T, *ldG, *iK;
  int want_t;  /* forward: t is needed */
  double *s, *t;  /* forward results per pair */
  double* iKb;  /* reverse */
  const double *sb, *tb;
  double *Tb, *ldGb;
  int next;  /* next position in ORDER to take */
} job_t;

static void pair_fwd(const job_t* j, int k) {
  const int a = PA[k], b = PB[k];
  double Ts[D_ * D_];
  pair_t* w = PW + k;
  pair_terms(k, j->p, j->T, j->ldG, w, Ts);
  const double* W = (j->want_t && a == b) ? j->iK + a * N_ * N_ : 0;
  kern_fwd(w->A, j->p->zeta[b], w->u, w->v, j->beta + a * N_, j->beta + b * N_, W, a == b,
           &w->bd, j->s + k, j->t + k);
}

static void pair_adj(int k, const prep_t* p, const double* beta, const double* T,
                     const double* ldG, const double* iK, double* iKb, const double* sb,
                     const double* tb, double* Tb, double* ldGb, int lean, pair_t* w);

/* block_adjK's switch for the pairs' work of a reverse: 0 the sweeps, 1 the sweeps of the
   diagonal pairs only, 2 each pair from the bases (combine_base) */
static int base_mode;
static void combine_base(int k, double s1, double s2, int have2, double* Tb, double* ldGb);

static void* take_pairs(void* arg) {
  job_t* j = arg;
  int q;
  while ((q = __atomic_fetch_add(&j->next, 1, __ATOMIC_RELAXED)) < P_) {
    const int k = ORDER[q];
    if (base_mode == 1 && PA[k] != PB[k]) continue;
    if (base_mode == 2)
      combine_base(k, j->sb ? j->sb[k] : 0, j->tb ? j->tb[PA[k]] : 0,
                   j->tb && PA[k] == PB[k], j->Tb, j->ldGb);
    else if (j->adj)
      pair_adj(k, j->p, j->beta, j->T, j->ldG, j->iK, j->iKb, j->sb, j->tb, j->Tb, j->ldGb,
               j->lean, PW + k);
    else
      pair_fwd(j, k);
  }
  return 0;
}

/* run_pairs: the caller alone here; c/gp_pool.c (appended to in-process builds, which define
   GP_BLOCK_THREADS) defines it with a thread pool */
static void run_pairs(job_t* j);
#ifndef GP_BLOCK_THREADS
static void run_pairs(job_t* j) { take_pairs(j); }
#endif

/* ---- forward of the block ---- */
static void block_fwd(const double** arg, double** res) {
  const double *X = arg[0], *m = arg[1], *beta = arg[2], *hyp = arg[3], *iB = arg[4],
               *ldGa = arg[5], *T = arg[6], *ldG = arg[7], *iK = LAT_ ? arg[8] : 0;
  prep_t* p = &P0;
  set_pairs();
  prepare(X, m, hyp, p);
  double Bs[D_ * D_];
  for (int a = 0; a < E_; ++a) {  /* mean and input-output factor */
    sym(iB + a * D_ * D_, Bs);
    rowmul(p->nu, Bs, Am);  /* Am = nu Bs */
    const double c0 = p->lsf2[a] - ldGa[a] / 2;
    double Ma = 0, y[D_] = {0};
    for (casadi_int i = 0; i < N_; ++i) {
      double qf = 0;
      for (int d = 0; d < D_; ++d) qf += Am[i + d * N_] * p->nu[i + d * N_];
      const double lb = exp(c0 - qf / 2) * beta[i + a * N_];
      Ma += lb;
      for (int d = 0; d < D_; ++d) y[d] += p->nu[i + d * N_] * lb;
    }
    if (res[0]) res[0][a] = Ma;
    if (res[1])
      for (int d = 0; d < D_; ++d) {
        double c = 0;
        for (int e = 0; e < D_; ++e) c += Bs[d + e * D_] * y[e];
        res[1][d + a * D_] = c;
      }
  }
  double s[P_], t[P_];
  job_t job = {.adj = 0, .p = p, .beta = beta, .T = T, .ldG = ldG, .iK = iK,
               .want_t = LAT_ && res[3], .s = s, .t = t};
  run_pairs(&job);
  for (int k = 0; k < P_; ++k) {
    if (res[2]) res[2][k] = s[k];
    if (LAT_ && res[3] && PA[k] == PB[k]) res[3][PA[k]] = t[k];
  }
}

/* ---- reverse of the block ---- */
static double nub[N_ * D_], zb[E_][N_ * D_], lkb[E_][N_];
static double sX[N_ * D_], sbeta[N_ * E_], shyp[(D_ + 2) * E_], siB[D_ * D_ * E_], sE[E_],
    sT[D_ * D_ * P_], sP[P_], sm[D_];

/* pair k's reverse: Tb and ldGb of k directly, its shares of the shared adjoints into w.
   lean (no adjoint of X, beta, hyp or iK asked for; the latent GP in a policy search): m is
   then the only way to zeta, and m_bar = -sum_i nu_bar_i needs only the column sums of
   zeta_b's share Bc, sum_j Bc_j = sum_ij g_ij A_i = A^T ub; w->zb leaves Bc out and
   w->bsum holds that sum (zero when not lean) */
static void pair_adj(int k, const prep_t* p, const double* beta, const double* T,
                     const double* ldG, const double* iK, double* iKb, const double* sb,
                     const double* tb, double* Tb, double* ldGb, int lean, pair_t* w) {
  const int a = PA[k], b = PB[k], symm = a == b;
  const double sbk = sb ? sb[k] : 0, tbk = (tb && symm) ? tb[a] : 0;
  double Ts[D_ * D_], Tsb[D_ * D_];
  pair_terms(k, p, T, ldG, w, Ts);
  const double* W = (LAT_ && symm) ? iK + a * N_ * N_ : 0;
  double* Wb = (LAT_ && symm && iKb) ? iKb + a * N_ * N_ : 0;
  kern_adj(w->A, p->zeta[b], w->u, w->v, beta + a * N_, beta + b * N_, W, symm, sbk, tbk,
           w->Ab, w->Bc, w->ub, w->vb, w->wa, w->wb, Wb, &w->bd, lean);
  const double *za = p->zeta[a], *zbv = p->zeta[b];
  for (int d = 0; d < D_; ++d) {
    double acc = 0;
    if (lean)
      for (casadi_int i = 0; i < N_; ++i) acc += w->ub[i] * w->A[i + d * N_];
    w->bsum[d] = acc;
  }
  double sumu = 0;
  for (casadi_int i = 0; i < N_; ++i) {
    sumu += w->ub[i];
    w->lka[i] = w->ub[i];
    w->lkb[i] = w->vb[i];
  }
  ldGb[k] = -sumu / 2;
  for (int d = 0; d < D_; ++d)
    for (casadi_int i = 0; i < N_; ++i) {
      const casadi_int id = i + d * N_;
      w->Ab[id] += 0.5 * w->ub[i] * za[id];
      w->za[id] = 0.5 * w->ub[i] * w->A[id];
      w->Bb[id] = 0.5 * w->vb[i] * zbv[id];
      w->zb[id] = 0.5 * w->vb[i] * w->B[id] + w->Bc[id];
    }
  /* A = za Ts, B = zb Ts: Ts_bar = za^T Ab + zb^T Bb; zeta_bar += Ab Ts, Bb Ts */
  for (int d = 0; d < D_; ++d)
    for (int e = 0; e < D_; ++e) {
      double acc = 0;
      const double *zad = za + d * N_, *zbd = zbv + d * N_, *Are = w->Ab + e * N_,
                   *Abe = w->Bb + e * N_;
      for (casadi_int i = 0; i < N_; ++i) acc += zad[i] * Are[i] + zbd[i] * Abe[i];
      Tsb[d + e * D_] = acc;
      const double t = Ts[d + e * D_];
      double *zad_b = w->za + d * N_, *zbd_b = w->zb + d * N_;
      for (casadi_int i = 0; i < N_; ++i) { zad_b[i] += Are[i] * t; zbd_b[i] += Abe[i] * t; }
    }
  sym(Tsb, Tb + k * D_ * D_);
}

static void block_adj(const double** arg, double** res) {
  const double *X = arg[0], *m = arg[1], *beta = arg[2], *hyp = arg[3], *iB = arg[4],
               *ldGa = arg[5], *T = arg[6], *ldG = arg[7], *iK = LAT_ ? arg[8] : 0;
  const double** seed = arg + NIN + NOUT;
  const double *Mb = seed[0], *Cb = seed[1], *sb = seed[2], *tb = LAT_ ? seed[3] : 0;
  double *Xb = res[0] ? res[0] : sX, *mb = res[1] ? res[1] : sm,
         *betab = res[2] ? res[2] : sbeta, *hypb = res[3] ? res[3] : shyp,
         *iBb = res[4] ? res[4] : siB, *ldGab = res[5] ? res[5] : sE,
         *Tb = res[6] ? res[6] : sT, *ldGb = res[7] ? res[7] : sP,
         *iKb = LAT_ ? res[8] : 0;
  prep_t* p = &P0;
  set_pairs();
  prepare(X, m, hyp, p);
  memset(nub, 0, sizeof nub);
  memset(zb, 0, sizeof zb);
  memset(lkb, 0, sizeof lkb);
  memset(betab, 0, sizeof(double) * N_ * E_);
  double iell2b[E_][D_], lsf2b[E_];
  memset(iell2b, 0, sizeof iell2b);
  memset(lsf2b, 0, sizeof lsf2b);
  double Bs[D_ * D_], Bsb[D_ * D_];
  for (int a = 0; a < E_; ++a) {  /* mean and C */
    const double Mba = Mb ? Mb[a] : 0;
    double Cba[D_];
    for (int d = 0; d < D_; ++d) Cba[d] = Cb ? Cb[d + a * D_] : 0;
    sym(iB + a * D_ * D_, Bs);
    rowmul(p->nu, Bs, Am);
    const double c0 = p->lsf2[a] - ldGa[a] / 2;
    double y[D_] = {0}, yb[D_];
    for (casadi_int i = 0; i < N_; ++i) {  /* y = nu^T lb (needed for Bs_bar) */
      double qf = 0;
      for (int d = 0; d < D_; ++d) qf += Am[i + d * N_] * p->nu[i + d * N_];
      const double lb = exp(c0 - qf / 2) * beta[i + a * N_];
      for (int d = 0; d < D_; ++d) y[d] += p->nu[i + d * N_] * lb;
    }
    for (int d = 0; d < D_; ++d) {
      double c = 0;
      for (int e = 0; e < D_; ++e) c += Bs[d + e * D_] * Cba[e];
      yb[d] = c;  /* Bs symmetric */
      for (int e = 0; e < D_; ++e) Bsb[d + e * D_] = Cba[d] * y[e];
    }
    double rsum = 0, nn[D_ * D_] = {0};
    for (casadi_int i = 0; i < N_; ++i) {
      double qf = 0, ny = 0;
      for (int d = 0; d < D_; ++d) {
        qf += Am[i + d * N_] * p->nu[i + d * N_];
        ny += p->nu[i + d * N_] * yb[d];
      }
      const double q = exp(c0 - qf / 2), be = beta[i + a * N_], lb = q * be;
      const double lbb = Mba + ny;
      betab[i + a * N_] += lbb * q;
      const double r = lbb * lb;
      rsum += r;
      for (int d = 0; d < D_; ++d) {
        nub[i + d * N_] += lb * yb[d] - r * Am[i + d * N_];
        for (int e = 0; e <= d; ++e) nn[d + e * D_] += r * p->nu[i + d * N_] * p->nu[i + e * N_];
      }
    }
    for (int d = 0; d < D_; ++d)
      for (int e = 0; e <= d; ++e) {
        Bsb[d + e * D_] -= 0.5 * nn[d + e * D_];
        if (e != d) Bsb[e + d * D_] -= 0.5 * nn[d + e * D_];
      }
    sym(Bsb, iBb + a * D_ * D_);
    lsf2b[a] += rsum;
    ldGab[a] = -rsum / 2;
  }
  const int lean = !res[0] && !res[2] && !res[3] && !iKb;
  job_t job = {.adj = 1, .lean = lean, .p = p, .beta = beta, .T = T, .ldG = ldG, .iK = iK,
               .iKb = iKb, .sb = sb, .tb = tb, .Tb = Tb, .ldGb = ldGb};
  run_pairs(&job);
  double mc[D_] = {0};  /* lean: sum_i of what zb leaves out of nu_bar (pair_adj) */
  for (int k = 0; k < P_; ++k)
    for (int d = 0; d < D_; ++d) mc[d] += PW[k].bsum[d] * p->iell2[PB[k]][d];
  for (int k = 0; k < P_; ++k) {  /* the pairs' shares, summed in pair order */
    const int a = PA[k], b = PB[k];
    const pair_t* w = PW + k;
    for (casadi_int i = 0; i < N_; ++i) {
      lkb[a][i] += w->lka[i];
      lkb[b][i] += w->lkb[i];
      betab[i + a * N_] += w->wa[i];
      betab[i + b * N_] += w->wb[i];
    }
    for (casadi_int id = 0; id < N_ * D_; ++id) {
      zb[a][id] += w->za[id];
      zb[b][id] += w->zb[id];
    }
  }
  for (int a = 0; a < E_; ++a) {  /* zeta_a = nu * iell2_a;  lk_a = lsf2_a - sum nu^2 iell2 / 2 */
    double s = 0;
    for (casadi_int i = 0; i < N_; ++i) s += lkb[a][i];
    lsf2b[a] += s;
    for (int d = 0; d < D_; ++d) {
      const double w = p->iell2[a][d];
      const double* nu = p->nu + d * N_;
      const double* z = zb[a] + d * N_;
      double acc = 0;
      for (casadi_int i = 0; i < N_; ++i) {
        nub[i + d * N_] += z[i] * w - lkb[a][i] * nu[i] * w;
        acc += z[i] * nu[i] - 0.5 * lkb[a][i] * nu[i] * nu[i];
      }
      iell2b[a][d] += acc;
    }
    for (int d = 0; d < D_; ++d) hypb[d + a * (D_ + 2)] = -2 * p->iell2[a][d] * iell2b[a][d];
    hypb[D_ + a * (D_ + 2)] = 2 * lsf2b[a];
    hypb[D_ + 1 + a * (D_ + 2)] = 0;
  }
  for (int d = 0; d < D_; ++d) {
    double s = 0;
    for (casadi_int i = 0; i < N_; ++i) { Xb[i + d * N_] = nub[i + d * N_]; s += nub[i + d * N_]; }
    mb[d] = -(s + mc[d]);
  }
}

/* ---- the reverse in K directions at once (adjK_NAME, K = 2, 4, 8) ----
   CasADi hands a reverse of n directions to adjK_ in batches of the largest K exported (8),
   the rest of n through adj1_ (or adj4_, adj2_ when it is 4 or 2). The seeds of an output
   and the adjoints of an input come as the K directions' matrices side by side.
   The lean case (a policy search's constraint Jacobian: a direction per row) uses that a
   pair's results are linear in its two seeds (sb_k, tb_a): one reverse sweep with sb = 1,
   tb = 0 per pair and one with sb = 0, tb = 1 per diagonal pair of the latent GP give every
   direction's shares as sb_k O1 + tb_a O2 (combine_base). So K directions cost about one
   direction's sweeps. Each direction then runs block_adj itself with the pairs' work taken
   from those bases (base_mode 2), so its mean/C part and sums are adj1_'s code; its numbers
   are adj1_'s to round-off. Otherwise adjK_ is K calls of adj1_'s code. */
typedef struct {  /* a pair's shares for one unit seed (pair_t's fields that lean sets) */
  double lka[N_], lkb[N_], za[N_ * D_], zb[N_ * D_], bsum[D_], Tb[D_ * D_], ldGb;
} base_t;
static base_t BASE1[P_], BASE2[P_];

static void keep_base(const double* Tb, const double* ldGb, int diag_only, base_t* out) {
  for (int k = 0; k < P_; ++k) {
    if (diag_only && PA[k] != PB[k]) continue;
    const pair_t* w = PW + k;
    base_t* b = out + k;
    memcpy(b->lka, w->lka, sizeof b->lka);
    memcpy(b->lkb, w->lkb, sizeof b->lkb);
    memcpy(b->za, w->za, sizeof b->za);
    memcpy(b->zb, w->zb, sizeof b->zb);
    memcpy(b->bsum, w->bsum, sizeof b->bsum);
    memcpy(b->Tb, Tb + k * D_ * D_, sizeof b->Tb);
    b->ldGb = ldGb[k];
  }
}

/* pair k of one direction from the bases: PW[k]'s shares, T_bar and ldG_bar of k as
   s1 BASE1 + s2 BASE2 (have2: k is diagonal and BASE2 holds its t's unit seed) */
static void combine_base(int k, double s1, double s2, int have2, double* Tb, double* ldGb) {
  pair_t* w = PW + k;
  const base_t *b1 = BASE1 + k, *b2 = BASE2 + k;
  if (!have2) s2 = 0, b2 = b1;  /* never read a basis this call did not write */
  for (casadi_int i = 0; i < N_; ++i) {
    w->lka[i] = s1 * b1->lka[i] + s2 * b2->lka[i];
    w->lkb[i] = s1 * b1->lkb[i] + s2 * b2->lkb[i];
    w->wa[i] = w->wb[i] = 0;
  }
  for (casadi_int id = 0; id < N_ * D_; ++id) {
    w->za[id] = s1 * b1->za[id] + s2 * b2->za[id];
    w->zb[id] = s1 * b1->zb[id] + s2 * b2->zb[id];
  }
  for (int d = 0; d < D_; ++d) w->bsum[d] = s1 * b1->bsum[d] + s2 * b2->bsum[d];
  for (int e = 0; e < D_ * D_; ++e) Tb[k * D_ * D_ + e] = s1 * b1->Tb[e] + s2 * b2->Tb[e];
  ldGb[k] = s1 * b1->ldGb + s2 * b2->ldGb;
}

/* entries of a dense sparsity {rows, cols, 1} (every input and output is dense) */
static casadi_int dense_nnz(const casadi_int* sp) { return sp[0] * sp[1]; }

/* direction d's pointers: the inputs, the seeds from ``seed`` (K side by side; NULL stays
   NULL) and the adjoints into ``res`` (the same) */
static void direction(const double** arg, double** res, int d, const double** seed,
                      const double** a1, double** r1) {
  memcpy(a1, arg, sizeof(double*) * (NIN + NOUT));
  for (int i = 0; i < NOUT; ++i)
    a1[NIN + NOUT + i] = seed[i] ? seed[i] + d * dense_nnz(sp_out(i)) : 0;
  for (int i = 0; i < NIN; ++i) r1[i] = res[i] ? res[i] + d * dense_nnz(sp_in(i)) : 0;
}

static void block_adjK(const double** arg, double** res, int K) {
  const double** seed = arg + NIN + NOUT;
  const double* a1[NIN + 2 * NOUT];
  double* r1[NIN];
  const int lean = !res[0] && !res[2] && !res[3] && !(LAT_ && res[8]);
  if (lean) {  /* the bases: block_adj with unit seeds, PW and T_bar, ldG_bar kept */
    double one[P_], zero[P_], *none[NIN] = {0};  /* P_ >= E_ */
    for (int k = 0; k < P_; ++k) one[k] = 1, zero[k] = 0;
    const double* unit[4] = {0, 0, one, 0};  /* seeds of M, C, s[, t] */
    memcpy(a1, arg, sizeof(double*) * (NIN + NOUT));
    memcpy(a1 + NIN + NOUT, unit, sizeof(double*) * NOUT);
    block_adj(a1, none);
    keep_base(sT, sP, 0, BASE1);
    if (LAT_ && seed[3]) {  /* t's unit seeds: the diagonal pairs only */
      const double* unit_t[4] = {0, 0, zero, one};
      memcpy(a1 + NIN + NOUT, unit_t, sizeof(double*) * NOUT);
      base_mode = 1;  /* take_pairs: skip the off-diagonal pairs */
      block_adj(a1, none);
      keep_base(sT, sP, 1, BASE2);
    }
    base_mode = 2;  /* take_pairs: each pair from the bases (combine_base) */
  }
  for (int d = 0; d < K; ++d) {
    direction(arg, res, d, seed, a1, r1);
    block_adj(a1, r1);
  }
  base_mode = 0;
}

EXPORT int NAME(const double** arg, double** res, casadi_int* iw, double* w, int mem) {
  block_fwd(arg, res);
  return 0;
}
EXPORT void CAT(NAME, _set_threads)(int n) { n_threads = n < 1 ? 1 : n; }
EXPORT casadi_int CAT(NAME, _n_in)(void) { return NIN; }
EXPORT casadi_int CAT(NAME, _n_out)(void) { return NOUT; }
EXPORT const casadi_int* CAT(NAME, _sparsity_in)(casadi_int i) { return sp_in(i); }
EXPORT const casadi_int* CAT(NAME, _sparsity_out)(casadi_int i) { return sp_out(i); }
EXPORT const char* CAT(NAME, _name_in)(casadi_int i) {
  static const char* n[] = {"X", "m", "beta", "hyp", "iB", "ldGa", "T", "ldG", "iK"};
  return n[i];
}
EXPORT const char* CAT(NAME, _name_out)(casadi_int i) {
  static const char* n[] = {"M", "C", "s", "t"};
  return n[i];
}
/* reverse: inputs, nominal outputs (not needed), seeds; outputs: one adjoint per input */
EXPORT int CAT(adj1_, NAME)(const double** arg, double** res, casadi_int* iw, double* w,
                            int mem) {
  block_adj(arg, res);
  return 0;
}
EXPORT casadi_int CAT(CAT(adj1_, NAME), _n_in)(void) { return NIN + 2 * NOUT; }
EXPORT casadi_int CAT(CAT(adj1_, NAME), _n_out)(void) { return NIN; }
EXPORT const casadi_int* CAT(CAT(adj1_, NAME), _sparsity_in)(casadi_int i) {
  if (i < NIN) return sp_in(i);
  if (i < NIN + NOUT) return sp_out_empty(i - NIN);
  return sp_out(i - NIN - NOUT);
}
EXPORT const casadi_int* CAT(CAT(adj1_, NAME), _sparsity_out)(casadi_int i) {
  return sp_in(i);
}

/* adjK_NAME: the reverse in K directions (block_adjK) */
#define ADJK(K)                                                                             \
  EXPORT int CAT(CAT(adj, K), CAT(_, NAME))(const double** arg, double** res, casadi_int* iw, \
                                           double* w, int mem) {                           \
    block_adjK(arg, res, K);                                                                \
    return 0;                                                                               \
  }                                                                                         \
  EXPORT casadi_int CAT(CAT(CAT(adj, K), CAT(_, NAME)), _n_in)(void) { return NIN + 2 * NOUT; } \
  EXPORT casadi_int CAT(CAT(CAT(adj, K), CAT(_, NAME)), _n_out)(void) { return NIN; }     \
  EXPORT const casadi_int* CAT(CAT(CAT(adj, K), CAT(_, NAME)), _sparsity_in)(casadi_int i) { \
    static casadi_int sp[NOUT][3];                                                          \
    if (i < NIN) return sp_in(i);                                                           \
    if (i < NIN + NOUT) return sp_out_empty(i - NIN);                                       \
    const casadi_int* s = sp_out(i - NIN - NOUT);                                           \
    casadi_int* t = sp[i - NIN - NOUT];                                                     \
    t[0] = s[0]; t[1] = s[1] * K; t[2] = 1;                                                 \
    return t;                                                                               \
  }                                                                                         \
  EXPORT const casadi_int* CAT(CAT(CAT(adj, K), CAT(_, NAME)), _sparsity_out)(casadi_int i) { \
    static casadi_int sp[NIN][3];                                                           \
    const casadi_int* s = sp_in(i);                                                         \
    sp[i][0] = s[0]; sp[i][1] = s[1] * K; sp[i][2] = 1;                                     \
    return sp[i];                                                                           \
  }
ADJK(2)
ADJK(4)
ADJK(8)
