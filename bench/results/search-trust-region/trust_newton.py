"""Trust-region Newton-CG on the shared cart-pole instance, Hessian-vector products by a
forward difference of exact gradients: J reached within a budget of evaluations.

    python bench/results/search-trust-region/trust_newton.py METHOD BUDGET STARTS [RADIUS]

METHOD is scipy's 'trust-ncg' or 'trust-krylov'; every J + gradient counts against BUDGET,
those of the Hessian-vector products included. Starts as bench/bench_policy_search.py: the
shared start and STARTS - 1 copies perturbed by 1e-6 (relative, seeded).
"""

import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # bench/
from shared_instance import perturbed_starts, shared_objective  # noqa: E402


class Spent(Exception):
    """The evaluation budget is used up."""


def search(obj, theta0, method: str, budget: int, radius: float) -> tuple[float, int]:
    n, best, last = [0], [np.inf], {}

    def vg(x):
        key = x.tobytes()
        if key in last:
            return last[key]
        if n[0] >= budget:
            raise Spent
        n[0] += 1
        J, g = obj.value_and_grad(x)
        best[0] = min(best[0], J)
        last.clear()
        last[key] = (J, g)
        return J, g

    def hessp(x, p):
        _, g = vg(x)
        norm = np.linalg.norm(p)
        if norm == 0:
            return np.zeros_like(p)
        eps = 1e-6 * max(1.0, np.linalg.norm(x)) / norm
        if n[0] >= budget:
            raise Spent
        n[0] += 1
        J2, g2 = obj.value_and_grad(x + eps * p)
        best[0] = min(best[0], J2)
        return (g2 - g) / eps

    try:
        minimize(vg, theta0, jac=True, hessp=hessp, method=method,
                 options={"maxiter": 10000, "gtol": 1e-10, "initial_trust_radius": radius})
    except Spent:
        pass
    return best[0], n[0]


def main() -> None:
    method, budget, n_starts = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    radius = float(sys.argv[4]) if len(sys.argv) > 4 else 1.0
    threadpool_limits(1)
    obj, theta0, _ = shared_objective()
    obj.value_and_grad(theta0)  # build
    for th in perturbed_starts(theta0, n_starts):
        t = time.perf_counter()
        J, n = search(obj, th, method, budget, radius)
        print(f"{method}: J {J:.3f} after {n} evaluations, {time.perf_counter() - t:.1f} s",
              flush=True)


if __name__ == "__main__":
    main()
