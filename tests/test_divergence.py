"""A diverging fit fails clearly, whatever its step size; a sane fit is left alone.

Every fitter (maxent_irl, sampled_maxent_irl, deep_maxent_irl, sampled_deep_maxent_irl)
refuses an iterate that is not finite or whose reward the exact passes would refuse
(``T · (max |r| + log A) ≥ 1e300``: ``log Z`` could overflow), the returned one included, with
a FloatingPointError naming the fit, the step and ``lr``. The apprenticeship methods have no
step size (a QP, or a projection with ‖ω‖ bounded by the feature expectations).
"""

from __future__ import annotations

import numpy as np
import pytest

from irltools._validate import LOG_PARTITION_LIMIT, OutOfRangeError, check_log_partition_range
from irltools.deep import deep_maxent_irl, sampled_deep_maxent_irl
from irltools.demos import Demonstrations, sample_trajectories
from irltools.maxent import backward_pass, maxent_irl
from irltools.sampling import sample_estimate, sampled_maxent_irl
from irltools.worlds import gridworld

MC = gridworld(3, features="coords", p0=0)
DEMO = Demonstrations([[0, 1, 2, 5]], [[4, 4, 2]], n_states=9, n_actions=5)


def test_the_rule_is_the_exact_passes_own():
    T, A = 4, 5
    edge = LOG_PARTITION_LIMIT / T - np.log(A)  # T · (max |r| + log A) = 1e300 here
    for r in (np.array([0.0, 0.99 * edge]), np.array([-0.99 * edge, 1.0])):
        check_log_partition_range(r, T, A)
        assert np.isfinite(backward_pass(MC, np.resize(r, 9), T).log_values).all()
    for r in (np.array([0.0, 1.01 * edge]), np.array([-1.01 * edge, 0.0])):
        with pytest.raises(OutOfRangeError, match="log Z can reach") as info:
            check_log_partition_range(r, T, A)
        assert info.value.bound >= LOG_PARTITION_LIMIT
        with pytest.raises(ValueError, match="reward is too large for horizon=4"):
            backward_pass(MC, np.resize(r, 9), T)
    with pytest.raises(OutOfRangeError):
        check_log_partition_range(np.array([np.nan]), T, A)


def test_below_the_limit_the_sampled_log_partition_is_finite():
    # the bound is what makes the estimate safe: at 0.99 of it, log Ẑ is still a number
    r = np.resize([0.0, 0.99 * LOG_PARTITION_LIMIT / 4 - np.log(5)], 9)
    est = sample_estimate(MC, r, "uniform", 4, 16, rng=np.random.default_rng(0), start=0)
    assert np.isfinite(est.log_partition[0]) and np.isfinite(est.weights).all()


FITS = {
    "maxent_irl": lambda **kw: maxent_irl(MC, DEMO, **kw),
    "sampled_maxent_irl": lambda **kw: sampled_maxent_irl(
        MC, DEMO, rng=np.random.default_rng(0), n_samples=4, **kw
    ),
    "deep_maxent_irl": lambda **kw: deep_maxent_irl(MC, DEMO, hidden=(), **kw),
    "sampled_deep_maxent_irl": lambda **kw: sampled_deep_maxent_irl(
        MC, DEMO, rng=np.random.default_rng(0), hidden=(), n_samples=4, **kw
    ),
}


@pytest.mark.parametrize("fit", sorted(FITS))
@pytest.mark.parametrize("lr", [1e300, 1e306])
@pytest.mark.parametrize("n_iters", [1, 4])
def test_an_absurd_finite_lr_fails_naming_the_step_and_lr(fit, lr, n_iters):
    # n_iters=1: only the returned iterate is out of range (the hole of sampled_maxent_irl)
    with pytest.raises(FloatingPointError) as info:
        FITS[fit](lr=lr, n_iters=n_iters)
    message = str(info.value)
    assert message.startswith((f"{fit}: the iterate ", f"{fit}: the objective "))
    assert "step 1" in message or "iteration 1" in message
    assert f"lower lr (lr={lr:g})" in message


@pytest.mark.parametrize("optimizer", ["sgd", "adam"])
def test_the_sampled_fit_fails_for_either_optimizer(optimizer):
    with pytest.raises(FloatingPointError, match=r"range of float64 at iteration 1"):
        FITS["sampled_maxent_irl"](lr=1e306, n_iters=3, optimizer=optimizer)


def test_an_lr_the_exact_fit_accepts_the_sampled_fit_accepts():
    # weights of 1e20 are representable and their log Z is finite: neither fit refuses them
    exact = FITS["maxent_irl"](lr=1e20, n_iters=1)
    sampled = FITS["sampled_maxent_irl"](lr=1e20, n_iters=1)
    for res in (exact, sampled):
        assert np.all(np.isfinite(res.weights)) and np.abs(res.weights).max() > 1e19


def test_a_collapsed_effective_sample_size_is_not_an_error():
    # a sharp reward over a long horizon: one rollout of 64 carries the estimate, the variance
    # problem of chapter 7, reported by history["ess"] rather than refused
    mdp = gridworld(4, features="coords", p0=0)
    r = mdp.features @ np.array([6.0, 6.0])
    expert = backward_pass(mdp, r, 30).policy
    demos = sample_trajectories(mdp, expert, 30, 5, rng=np.random.default_rng(1))
    res = sampled_maxent_irl(
        mdp, demos, rng=np.random.default_rng(2), init=[6.0, 6.0], n_iters=3, n_samples=64
    )
    assert res.history["ess"].min() * 64 < 1.5  # an effective sample size of about one
    assert np.all(np.isfinite(res.weights))


def test_sane_fits_stay_far_inside_the_range():
    # the book's settings: the reward of every iterate is hundreds of orders of magnitude inside
    mdp = gridworld(3, slip=0.2, features="coords", p0=0)
    for res in (
        maxent_irl(mdp, DEMO, lr=0.1, n_iters=50),
        maxent_irl(MC, DEMO, optimizer="lbfgs", n_iters=100),
        sampled_maxent_irl(mdp, DEMO, rng=np.random.default_rng(3), n_iters=50),
    ):
        weights = np.asarray(res.history["weights"])
        assert 4 * (np.abs(weights @ mdp.features.T).max() + np.log(5)) < 1e10  # vs 1e300
