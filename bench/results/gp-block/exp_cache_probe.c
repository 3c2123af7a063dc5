/* Would keeping each step's exp(L) for the reverse pass pay? Compares, per element, computing
   exp (libmvec, as the GP block called it, and an inlined polynomial) with reading back a
   stored array the size of one cart-pole pass (E(E+1)/2 N^2 H = 10 * 300^2 * 40 doubles,
   288 MB) and with writing it.  Build and run with the block's flags:
     gcc -O3 -ffast-math -march=native -mprefer-vector-width=512 -funroll-loops \
         exp_cache_probe.c -o probe -lm && ./probe                                    */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}
static inline double pexp(double x) {  /* 2^n p(r), degree-13 Taylor, as exp_ in gp_block.c */
  x = fmin(fmax(x, -708.0), 709.0);
  const double n = __builtin_rint(x * 1.4426950408889634074);
  double r = fma(-n, 6.93147180369123816490e-01, x);
  r = fma(-n, 1.90821492927058770002e-10, r);
  double p = 1.0 / 6227020800.0;
  static const double c[13] = {1.0 / 479001600.0, 1.0 / 39916800.0, 1.0 / 3628800.0,
                               1.0 / 362880.0, 1.0 / 40320.0, 1.0 / 5040.0, 1.0 / 720.0,
                               1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0};
  for (int k = 0; k < 13; ++k) p = fma(p, r, c[k]);
  uint64_t b;
  memcpy(&b, &p, 8);
  b += (uint64_t)(int64_t)n << 52;
  memcpy(&p, &b, 8);
  return p;
}
__attribute__((noinline)) double sum_lib(const double* restrict x, long n) {
  double s = 0;
  for (long i = 0; i < n; ++i) s += exp(x[i]);
  return s;
}
__attribute__((noinline)) double sum_poly(const double* restrict x, long n) {
  double s = 0;
  for (long i = 0; i < n; ++i) s += pexp(x[i]);
  return s;
}
__attribute__((noinline)) double sum_read(const double* restrict x, long n) {
  double s = 0;
  for (long i = 0; i < n; ++i) s += x[i];
  return s;
}
__attribute__((noinline)) void store_lib(const double* restrict x, double* restrict y, long n) {
  for (long i = 0; i < n; ++i) y[i] = exp(x[i]);
}

int main(void) {
  const long small = 300 * 300, big = 300L * 300 * 10 * 40;
  double *x = malloc(big * 8), *y = malloc(big * 8), acc = 0, t;
  memset(y, 0, big * 8);  /* fault the pages in before timing */
  srand(1);
  for (long i = 0; i < big; ++i) x[i] = -30.0 * rand() / RAND_MAX + 0.5;
  double worst = 0;
  for (long i = 0; i < big; i += 7) {
    const double e = exp(x[i]), rel = fabs(pexp(x[i]) - e) / e;
    worst = rel > worst ? rel : worst;
  }
  printf("polynomial exp: max relative error %.2g\n", worst);
  const int R = 200;
  t = now();
  for (int r = 0; r < R; ++r) acc += sum_lib(x + r, small);
  printf("exp, libmvec, one N x N sweep (in cache)  %.3f ns per element\n", (now() - t) / R / small * 1e9);
  t = now();
  for (int r = 0; r < R; ++r) acc += sum_poly(x + r, small);
  printf("exp, inlined polynomial (in cache)        %.3f ns per element\n", (now() - t) / R / small * 1e9);
  t = now();
  for (int r = 0; r < 3; ++r) store_lib(x + r, y, big - 3);
  printf("exp stored to the 288 MB array            %.3f ns per element\n", (now() - t) / 3 / big * 1e9);
  t = now();
  for (int r = 0; r < 3; ++r) acc += sum_read(y + r, big - 3);
  printf("read back from the 288 MB array           %.3f ns per element\n", (now() - t) / 3 / big * 1e9);
  printf("(checksum %g)\n", acc);
  return 0;
}
