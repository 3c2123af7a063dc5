import sys, time, os
sys.path.insert(0, "/work/main/bench")
import numpy as np
from threadpoolctl import threadpool_limits
threadpool_limits(1)
from rollout_data import random_data
from aepilco_sym.gp.model import fit_gp
from aepilco_sym.gp import GaussianProcess
from aepilco_sym.problems import get_problem
import aepilco_sym as ae
from timing import best_time
system = sys.argv[1] if len(sys.argv) > 1 else "cartpole"
n = int(sys.argv[2]) if len(sys.argv) > 2 else 300
path = f"/tmp/prof/gp_{system}_{n}.npz"
p = get_problem(system)
if not os.path.exists(path):
    X, Y = random_data(p, n, np.random.default_rng(0))
    gp = fit_gp(X, Y, seed=0, n_inducing=max(n, p.n_inducing))
    np.savez(path, X=gp.X, beta=gp.beta, iK=gp.iK, hyp=gp.hyp)
d = np.load(path)
gp = GaussianProcess(d["X"], d["beta"], d["iK"], d["hyp"])
obj = ae.make_objective(p, None, None, gp=gp)
theta = obj.initial_params()
buf = np.random.default_rng(1).standard_normal(gp.E * (gp.E + 1) // 2 * gp.N ** 2)
out = np.empty_like(buf)
fl = obj.H * best_time(lambda: np.exp(buf, out=out), 5)
jg = best_time(lambda: obj.value_and_grad(theta), int(os.environ.get("REP", 10)))
j = 0.0
print(f"threads {os.environ.get('AEPILCO_THREADS')} J {1e3*j:.1f} ms JG {1e3*jg:.1f} ms floor {1e3*fl:.1f} ms ratio {jg/fl:.2f}")
if len(sys.argv) > 3:
    t = time.time()
    while time.time() - t < float(sys.argv[3]):
        obj.value_and_grad(theta)
