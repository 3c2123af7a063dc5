"""Coefficients of the GP block's exp polynomial (native/c/gp_block.c, exp_).

The degree-n polynomial interpolating exp at the n + 1 Chebyshev nodes of [-h, h], h = ln2/2
(the range of the reduced argument r), solved exactly in fractions from 60-digit values of
the nodes and of exp there. Prints the coefficients rounded to double, highest first (as the
C's Horner loop reads them), and the largest relative error of those rounded coefficients,
evaluated exactly, on 2001 points of the interval (the C's Horner rounding comes on top).

    python bench/results/gp-block/exp_poly.py 11
    -> max relative error 1.7e-17 (degree 10: 3.3e-16, too coarse; Taylor 13: 4e-18)
"""

import sys
from decimal import Decimal, getcontext
from fractions import Fraction

getcontext().prec = 60


def cos(x: Decimal) -> Decimal:
    s, term, k = Decimal(0), Decimal(1), 0
    while abs(term) > Decimal(10) ** -70:
        s += term
        k += 2
        term = -term * x * x / (k * (k - 1))
    return s


def solve(A: list, b: list) -> list:
    """A x = b in exact fractions (Gaussian elimination, partial pivoting)."""
    m = len(b)
    for i in range(m):
        piv = max(range(i, m), key=lambda r: abs(A[r][i]))
        A[i], A[piv], b[i], b[piv] = A[piv], A[i], b[piv], b[i]
        for r in range(i + 1, m):
            f = A[r][i] / A[i][i]
            A[r] = [a - f * c for a, c in zip(A[r], A[i], strict=True)]
            b[r] -= f * b[i]
    x = [Fraction(0)] * m
    for i in reversed(range(m)):
        x[i] = (b[i] - sum(A[i][j] * x[j] for j in range(i + 1, m))) / A[i][i]
    return x


def main(n: int) -> None:
    pi = Decimal("3.14159265358979323846264338327950288419716939937510582097494")
    h = Decimal(2).ln() / 2
    nodes = [h * cos((2 * k + 1) * pi / (2 * (n + 1))) for k in range(n + 1)]
    coef = solve([[Fraction(x) ** j for j in range(n + 1)] for x in nodes],
                 [Fraction(x.exp()) for x in nodes])
    c = [float(x) for x in coef]
    print("c_n .. c_0:", ", ".join(repr(x) for x in reversed(c)))
    worst = Decimal(0)
    for k in range(2001):
        x = Fraction(h) * (Fraction(2 * k, 2000) - 1)
        p = Fraction(0)
        for cj in reversed(c):
            p = p * x + Fraction(cj)
        xd = Decimal(x.numerator) / Decimal(x.denominator)
        pd = Decimal(p.numerator) / Decimal(p.denominator)
        worst = max(worst, abs(pd - xd.exp()) / xd.exp())
    print(f"max relative error of the rounded coefficients: {float(worst):.2g}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 11)
