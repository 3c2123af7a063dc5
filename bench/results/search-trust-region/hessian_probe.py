"""The shape of J near the shared instance's start and near the plateau point bfgs-wp reaches.

Usage (repository root):  python bench/results/search-trust-region/hessian_probe.py

At the shared start and at the end of bfgs-wp's 150 line searches from it, prints the
gradient norm, the extreme eigenvalues of the Hessian (central differences of the exact
gradient, step 1e-5 relative, symmetrised) and J along the four most negative curvature
directions (signed to descend) at steps 0.01 .. 3. Then 60 more line searches of bfgs-wp
from the plateau point in coordinates scaled by |H|^-1/2 (eigenvalues floored at 1): BFGS
with the eigen-modified Newton matrix as its start.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # bench/: shared_instance
from shared_instance import shared_objective  # noqa: E402

from aepilco_sym.learning.bfgs import PRESETS, bfgs_wolfe  # noqa: E402
from aepilco_sym.learning.optimizer import optimize_policy  # noqa: E402

STEPS = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0)


def hessian(obj, th: np.ndarray) -> np.ndarray:
    n = th.size
    H = np.empty((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1e-5 * max(1.0, abs(th[i]))
        H[:, i] = (obj.value_and_grad(th + e)[1] - obj.value_and_grad(th - e)[1]) / (2 * e[i])
    return 0.5 * (H + H.T)


def probe(obj, th: np.ndarray, name: str) -> np.ndarray:
    J, g = obj.value_and_grad(th)
    H = hessian(obj, th)
    w, V = np.linalg.eigh(H)
    print(f"{name}: J {J:.3f}, |g| {np.linalg.norm(g):.3g}, eigenvalues "
          f"{np.array2string(w[:4], precision=1)} .. {np.array2string(w[-3:], precision=1)}")
    for k in range(4):
        v = V[:, k] if g @ V[:, k] <= 0 else -V[:, k]
        print(f"  along eigenvector {k} ({w[k]:.1f}): "
              + " ".join(f"{a:g}: {obj.value_and_grad(th + a * v)[0]:.2f}" for a in STEPS))
    return H


def main() -> None:
    obj, th0, _ = shared_objective()
    probe(obj, th0, "shared start")
    res = optimize_policy(obj, th0, method="bfgs-wp", max_iter=150)
    H = probe(obj, res.theta, f"after bfgs-wp's 150 line searches ({res.n_eval} evaluations)")
    w, V = np.linalg.eigh(H)
    A = V / np.sqrt(np.maximum(np.abs(w), 1.0))  # theta = theta_p + A y

    def fg(y):
        J, g = obj.value_and_grad(res.theta + A @ y)
        return J, A.T @ g

    trace = []
    _, f, it, _ = bfgs_wolfe(fg, np.zeros(th0.size), 60, PRESETS["bfgs-wp"],
                             stop=lambda i, f: trace.append(f) and False)
    print(f"60 more line searches, Newton-scaled start: J {f:.3f}; every 10th: "
          + " ".join(f"{v:.2f}" for v in trace[::10]))


if __name__ == "__main__":
    main()
