/* A test program for an exported policy u = pi(x) (codegen/policy_c.py, policy_main_source).

   policy_main X1 ... XD      one ODE state (D numbers): prints its U actions on one line
   policy_main < states.txt   any number of states, D numbers each (spaces or newlines
                              between them): one line of U actions per state

   Actions are printed with %.17g, so they read back as the same doubles. Bad input (a word
   that is not a finite number, a wrong count) exits with code 2 and a message on stderr.

   aepilco_sym writes, before the body below: the policy's header include and the macros
   POLICY_FN (its function), POLICY_NX (D) and POLICY_NU (U). The defaults only let this file
   be compiled on its own (tests/native/). */
#ifndef POLICY_FN
#define POLICY_FN standalone_policy
#define POLICY_NX 2
#define POLICY_NU 1
void POLICY_FN(const double x[POLICY_NX], double u[POLICY_NU]);
#endif
/* BODY */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static void print_action(const double x[POLICY_NX]) {
  double u[POLICY_NU];
  POLICY_FN(x, u);
  for (int a = 0; a < POLICY_NU; ++a) printf(a ? " %.17g" : "%.17g", u[a]);
  putchar('\n');
}

/* 1 if s is a whole finite number (stored in *v), else 0. */
static int parse(const char *s, double *v) {
  char *end;
  *v = strtod(s, &end);
  return end != s && *end == '\0' && isfinite(*v);
}

int main(int argc, char **argv) {
  double x[POLICY_NX];
  if (argc > 1) {
    if (argc - 1 != POLICY_NX) {
      fprintf(stderr, "%s: expected %d state values, got %d\n"
              "usage: %s X1 ... X%d   (or the states on standard input)\n",
              argv[0], POLICY_NX, argc - 1, argv[0], POLICY_NX);
      return 2;
    }
    for (int i = 0; i < POLICY_NX; ++i) {
      if (!parse(argv[i + 1], &x[i])) {
        fprintf(stderr, "%s: state value %d is not a finite number: '%s'\n", argv[0], i + 1,
                argv[i + 1]);
        return 2;
      }
    }
    print_action(x);
    return 0;
  }
  char word[256];
  long n = 0;
  while (scanf("%255s", word) == 1) {
    if (!parse(word, &x[n % POLICY_NX])) {
      fprintf(stderr, "%s: input number %ld is not a finite number: '%s'\n", argv[0], n + 1,
              word);
      return 2;
    }
    if (++n % POLICY_NX == 0) print_action(x);
  }
  if (n % POLICY_NX != 0) {
    fprintf(stderr, "%s: read %ld numbers, not a whole number of states of %d\n", argv[0], n,
            POLICY_NX);
    return 2;
  }
  return 0;
}
