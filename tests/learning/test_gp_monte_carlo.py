"""Monte Carlo through the GP (learning/gp_monte_carlo.py) against moment matching where that
is exact to the test's precision: a constant action (the RBF policy with zero targets), so
the state stays Gaussian up to the mild trig augmentation of a 0.1 rad start spread. Then the
sampled mean and variance of x_1..x_3 are moment matching's (blocks/gp_moments.py) to within
Monte Carlo error; the GP's noise adds sn^2 to the first step's variance; and the shares
outside the bounds count what they say."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import aepilco_sym as ae
from aepilco_sym.learning.gp_monte_carlo import gp_rollouts, outside_shares
from aepilco_sym.problems import CARTPOLE

DATA = Path(__file__).parents[1] / "data" / "cartpole-policy-search.npz"
N, STEPS = 20000, 3


@pytest.fixture(scope="module")
def still():
    """The shared instance's GP and 10-centre policy with zero targets (u = 0 everywhere),
    its moment-matched breakdown over 3 steps, and the latent and noisy samples (common
    random numbers)."""
    d = np.load(DATA)
    obj = ae.make_objective(CARTPOLE, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10,
                            H=STEPS, noisy_input=False)
    theta = obj.rbf_params(d["centres"], 0 * d["targets"], d["log_lengthscales"])
    xs = [gp_rollouts(CARTPOLE, obj.gp, obj.policy, theta, N, np.random.default_rng(3),
                      obs_noise_std=0.0, noise=noise, steps=STEPS) for noise in (False, True)]
    return obj, theta, obj.breakdown(theta), xs


def test_the_samples_have_moment_matching_s_mean_and_variance(still):
    obj, _, b, (latent, _) = still
    assert latent.shape == (N, STEPS + 1, CARTPOLE.n_state)
    for t in range(1, STEPS + 1):
        mean, var = latent[:, t].mean(0), latent[:, t].var(0)
        mm_var = np.diag(b["Sigma"][t - 1])
        assert np.all(np.abs(mean - b["M"][t - 1]) < 4 * np.sqrt(var / N))
        # 4 standard errors of a sample variance, plus 1 % for the augmentation's bias
        assert np.all(np.abs(var / mm_var - 1) < 4 * np.sqrt(2 / N) + 0.01)


def test_the_gp_noise_adds_its_variance(still):
    obj, _, _, (latent, noisy) = still
    sn2 = np.exp(2 * obj.gp.hyp[obj.gp.D + 1])
    extra = noisy[:, 1].var(0) - latent[:, 1].var(0)  # same draws: the difference is sn^2's
    assert extra == pytest.approx(sn2, rel=0.2)


def test_same_generator_same_samples_and_the_policy_acts(still):
    obj, theta, _, _ = still
    d = np.load(DATA)
    push = obj.rbf_params(d["centres"], d["targets"], d["log_lengthscales"])
    runs = [gp_rollouts(CARTPOLE, obj.gp, obj.policy, th, 50, np.random.default_rng(3),
                        steps=STEPS) for th in (theta, theta, push)]
    assert np.array_equal(runs[0], runs[1])
    assert np.array_equal(runs[2][:, 0], runs[0][:, 0])  # same starts
    assert not np.allclose(runs[2][:, STEPS], runs[0][:, STEPS])  # other actions


def test_outside_shares_count_steps_and_rollouts():
    cons = CARTPOLE.constraint_set([("x", -0.2, 0.2)])
    xs = np.zeros((4, 3, CARTPOLE.n_state))  # 4 rollouts, steps 0..2
    xs[0, 1, 0] = 0.3   # rollout 0 outside at step 1
    xs[1, 2, 0] = -0.25  # rollout 1 at step 2
    xs[2, 0, 0] = 0.5   # the start does not count
    per_step, some = outside_shares(cons, CARTPOLE, xs)
    assert per_step.shape == (2, 1)
    assert per_step[:, 0].tolist() == [0.25, 0.25]
    assert some == 0.5


@pytest.mark.parametrize("kw, word", [({"n": 0}, "n"), ({"obs_noise_std": -1.0}, "-1.0"),
                                      ({"steps": 0}, "steps"), ({"rng": 3}, "rng")])
def test_bad_input_is_named(still, kw, word):
    obj, theta, _, _ = still
    args = {"n": 5, "rng": np.random.default_rng(0), **kw}
    with pytest.raises(ValueError, match=word):
        gp_rollouts(CARTPOLE, obj.gp, obj.policy, theta, **args)
