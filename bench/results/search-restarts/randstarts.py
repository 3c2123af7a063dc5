"""From K random initial RBF policies (the learner's initial distribution), bfgs-wp B line searches on the shared instance."""
import sys, time, numpy as np
import aepilco_sym as ae
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.learning import optimize_policy
K, B, method = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
d = np.load("/work/shared/bench/cartpole-policy-search.npz")
obj = ae.make_objective(CARTPOLE, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10)
theta0 = obj.rbf_params(d["centres"], d["targets"], d["log_lengthscales"])
obj.value_and_grad(theta0)
Js = []
for k in range(K):
    th = obj.policy.initial_params(CARTPOLE, np.random.default_rng(100 + k))
    t = time.perf_counter()
    r = optimize_policy(obj, th, method=method, max_iter=B)
    h = np.minimum.accumulate(r.history)
    print(f"rand {k}: J0 {r.J0:.2f} -> {r.J:.3f} evals {r.n_eval} {time.perf_counter()-t:.1f} s; best after 25/50/100 evals: {h[min(24,len(h)-1)]:.2f} {h[min(49,len(h)-1)]:.2f} {h[min(99,len(h)-1)]:.2f}", flush=True)
    Js.append(r.J)
print("median", np.median(Js), "left", sum(j < 20 for j in Js), "/", K)
