"""Tests of irltools.metrics.one_step_loss (book equation eq-one-step-loss, chapter 6).

References: a closed form on a two-state MDP, and the identity that sums the losses along the
policy's discounted visitation into its EVD (computed by policy evaluation and a linear solve
for the visitation, not by the function under test).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from irltools.mdp import TabularMDP
from irltools.metrics import expected_value_difference_of_policy, one_step_loss
from irltools.planning import discounted_visitation, policy_evaluation, value_iteration
from irltools.worlds import gridworld


def two_state_switch() -> TabularMDP:
    """States 0, 1; action 0 stays, action 1 switches (deterministic)."""
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = P[1, 0, 1] = 1.0
    P[0, 1, 1] = P[1, 1, 0] = 1.0
    return TabularMDP(P, np.eye(2), [0.5, 0.5])


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.9])
def test_closed_form_on_two_states(gamma):
    # r = (0, 1): V*(1) = 1/(1-γ), V*(0) = γ/(1-γ); staying in 0 or leaving 1 loses γ
    mdp, r = two_state_switch(), np.array([0.0, 1.0])
    stay, switch = np.array([0, 0]), np.array([1, 1])
    assert_allclose(one_step_loss(mdp, r, stay, gamma), [gamma, 0.0], atol=1e-9)
    assert_allclose(one_step_loss(mdp, r, switch, gamma), [0.0, gamma], atol=1e-9)
    half = np.full((2, 2), 0.5)  # half of each
    assert_allclose(one_step_loss(mdp, r, half, gamma), [gamma / 2, gamma / 2], atol=1e-9)


def test_zero_exactly_for_optimal_actions():
    mdp = gridworld(4, slip=0.2)
    r = np.random.default_rng(0).normal(size=16)
    best = value_iteration(mdp, r, 0.9)
    assert np.all(np.abs(one_step_loss(mdp, r, best.policy, 0.9)) < 1e-9)
    worst = np.eye(5)[best.Q.argmin(axis=1)]  # the worst action everywhere
    loss = one_step_loss(mdp, r, worst, 0.9)
    gap = best.Q.max(axis=1) - best.Q.min(axis=1)
    assert_allclose(loss, gap, atol=1e-9)
    assert np.all(loss[gap > 1e-6] > 0)


def random_mdp(seed: int, S: int = 4, A: int = 3) -> TabularMDP:
    gen = np.random.default_rng(seed)
    P = gen.random((S, A, S)) + 0.05
    P /= P.sum(axis=2, keepdims=True)
    p0 = gen.random(S) + 0.1
    return TabularMDP(P, np.eye(S), p0 / p0.sum())


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("gamma", [0.5, 0.9])
def test_losses_along_the_discounted_visitation_are_the_evd(seed, gamma):
    mdp = random_mdp(seed)
    gen = np.random.default_rng(10 + seed)
    r = gen.normal(size=4)
    pi = gen.random((4, 3))
    pi /= pi.sum(axis=1, keepdims=True)
    loss = one_step_loss(mdp, r, pi, gamma)
    evd = expected_value_difference_of_policy(mdp, r, pi, gamma)
    assert_allclose(discounted_visitation(mdp, pi, gamma) @ loss, evd, rtol=1e-8, atol=1e-10)
    # per start state: the gap V* − V^π is the value of the losses, collected along π
    gap = expected_value_difference_of_policy(mdp, r, pi, gamma, per_state=True)
    assert_allclose(policy_evaluation(mdp, loss, pi, gamma), gap, rtol=1e-8, atol=1e-10)
