"""Tests of irltools.metrics.horizon_value (book equation eq-horizon-value, chapter 6).

References independent of the function: brute-force enumeration of every trajectory of a tiny
stochastic MDP, the geometric sum of a one-state MDP, and irltools' own policy evaluation
(T → ∞), finite-horizon backward induction and forward pass where they overlap.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from irltools.maxent import backward_pass, forward_pass
from irltools.mdp import TabularMDP
from irltools.metrics import horizon_value
from irltools.planning import finite_horizon, greedy_policy, policy_evaluation
from irltools.worlds import gridworld

S, A = 3, 2


def tiny_mdp(seed: int = 0) -> TabularMDP:
    """3 states, 2 actions, every transition row a random (full-support) distribution."""
    gen = np.random.default_rng(seed)
    P = gen.random((S, A, S)) + 0.1
    P /= P.sum(axis=2, keepdims=True)
    p0 = gen.random(S) + 0.1
    return TabularMDP(P, np.eye(S), p0 / p0.sum())


def random_policy(gen: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    pi = gen.random(shape) + 0.05
    return pi / pi.sum(axis=-1, keepdims=True)


def enumerate_value(mdp, r, policy, T, gamma, p0):
    """Σ over every (s_0, a_0, …, s_{T−1}) of its probability times Σ_t γ^t r(s_t)."""
    P = mdp.dense_transitions()
    total = 0.0
    for states in itertools.product(range(S), repeat=T):
        for actions in itertools.product(range(A), repeat=T - 1):
            prob = p0[states[0]]
            for t in range(T - 1):
                pi_t = policy[t] if policy.ndim == 3 else policy
                prob *= pi_t[states[t], actions[t]] * P[states[t], actions[t], states[t + 1]]
            total += prob * sum(gamma**t * r[s] for t, s in enumerate(states))
    return total


@pytest.mark.parametrize("gamma", [0.0, 0.7, 1.0])
@pytest.mark.parametrize("stationary", [True, False])
def test_equals_enumeration_of_every_trajectory(gamma, stationary):
    mdp = tiny_mdp()
    gen = np.random.default_rng(1)
    T = 4
    r = gen.normal(size=S)
    policy = random_policy(gen, (S, A) if stationary else (T - 1, S, A))
    ref = enumerate_value(mdp, r, policy, T, gamma, mdp.p0)
    assert_allclose(horizon_value(mdp, r, policy, T, gamma), ref, rtol=1e-12, atol=1e-12)
    # from a given start distribution
    p0 = np.array([0.0, 0.25, 0.75])
    ref = enumerate_value(mdp, r, policy, T, gamma, p0)
    assert_allclose(horizon_value(mdp, r, policy, T, gamma, p0=p0), ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("causal", [False, True])
def test_a_backward_pass_is_scored_by_its_soft_policy(causal):
    mdp = tiny_mdp(2)
    T, gamma = 4, 0.9
    r_model = np.array([0.5, -1.0, 2.0])  # the reward the soft policy was planned for
    r_judge = np.array([1.0, 0.0, -0.5])  # the reward it is judged by
    bp = backward_pass(mdp, r_model, T, causal=causal)
    ref = enumerate_value(mdp, r_judge, np.array(bp.policy), T, gamma, mdp.p0)
    assert_allclose(horizon_value(mdp, r_judge, bp, T, gamma), ref, rtol=1e-12)
    # the same pass without its stored policy (recomputed step by step) gives the same value
    lean = backward_pass(mdp, r_model, T, causal=causal, store_policy=False)
    assert_allclose(horizon_value(mdp, r_judge, lean, T, gamma), ref, rtol=1e-12)


def one_state(n_actions: int = 3) -> TabularMDP:
    return TabularMDP(np.ones((1, n_actions, 1)), np.ones((1, 1)), [1.0])


@pytest.mark.parametrize("T", [1, 2, 7, 40])
@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.9, 1.0])
def test_one_state_gives_the_geometric_sum(T, gamma):
    c = -2.5
    closed = c * T if gamma == 1.0 else c * (1.0 - gamma**T) / (1.0 - gamma)
    pi = random_policy(np.random.default_rng(T), (1, 3))
    assert_allclose(horizon_value(one_state(), [c], pi, T, gamma), closed, rtol=1e-13)


def test_tends_to_policy_evaluation_with_the_tail_bound():
    mdp = gridworld(4, slip=0.3)
    gen = np.random.default_rng(3)
    r = gen.normal(size=16)
    pi = random_policy(gen, (16, 5))
    gamma = 0.9
    v_inf = mdp.p0 @ policy_evaluation(mdp, r, pi, gamma)
    for T in (1, 5, 20, 60):
        gap = v_inf - horizon_value(mdp, r, pi, T, gamma)
        assert abs(gap) <= gamma**T * np.abs(r).max() / (1 - gamma) + 1e-12
    # after 400 states the tail is below 1e-17: the two agree to rounding
    assert_allclose(horizon_value(mdp, r, pi, 400, gamma), v_inf, rtol=1e-10, atol=1e-12)


def test_optimal_finite_horizon_policy_reaches_backward_induction():
    mdp = gridworld(3, slip=0.2, p0=4)
    r = np.linspace(-1.0, 1.0, 9)
    T, gamma = 6, 0.8
    V, Q = finite_horizon(mdp, r, T, gamma=gamma)
    pi_t = greedy_policy(Q)  # (T−1, S, A): optimal for the T-state problem
    for s in (0, 4, 8):
        assert_allclose(horizon_value(mdp, r, pi_t, T, gamma, p0=np.eye(9)[s]), V[0, s])
    # no stationary policy does better over the same T states
    stationary = greedy_policy(Q[0])
    assert horizon_value(mdp, r, stationary, T, gamma) <= mdp.p0 @ V[0] + 1e-12


def test_undiscounted_is_the_visitation_times_the_reward():
    mdp = gridworld(3, slip=0.1)
    r = np.arange(9.0)
    pi = np.full((9, 5), 0.2)
    D = forward_pass(mdp, pi, 5).svf
    assert_allclose(horizon_value(mdp, r, pi, 5, 1.0), D @ r, rtol=1e-13)
    deterministic = np.zeros(9, dtype=int)  # an (S,) integer policy: always action 0
    as_table = np.eye(5)[deterministic]
    assert horizon_value(mdp, r, deterministic, 5, 0.9) == horizon_value(mdp, r, as_table, 5, 0.9)
