"""Tests of irltools.envs.run_episodes: episodes of a real Gymnasium environment under a
time-indexed policy, against a hand-made environment and against the exact model."""

import gymnasium as gym
import numpy as np
import pytest

from irltools.envs import from_gymnasium, run_episodes
from irltools.maxent import backward_pass, forward_pass


class Corridor:
    """States 0 … 3 in a row; action 1 moves right, action 0 stays; reward 1 on entering the
    last state, which ends the episode."""

    class _Space:
        def __init__(self, n):
            self.n = n

    observation_space, action_space = _Space(4), _Space(2)

    def __init__(self):
        self.resets, self.seeds = 0, []

    def reset(self, seed=None):
        self.resets += 1
        self.seeds.append(seed)
        self.s = 0
        return 0, {}

    def step(self, a):
        self.s = min(self.s + a, 3)
        done = self.s == 3
        return self.s, float(done), done, False, {}


def test_by_hand_on_a_corridor():
    always_right = np.tile([0.0, 1.0], (4, 1))
    env = Corridor()
    rng = np.random.default_rng(0)
    demos, returns = run_episodes(env, lambda t: always_right, 6, 2, seed=5, rng=rng)
    # reach the end in three moves, then stay there (the episode has ended)
    assert demos.states.tolist() == [[0, 1, 2, 3, 3, 3]] * 2
    assert demos.actions.tolist() == [[1, 1, 1, 1, 1]] * 2
    assert returns.tolist() == [1.0, 1.0]  # the reward counts once, not after the end
    assert env.seeds == [5, None, None] and env.resets == 3  # seeded once, one reset each
    assert (demos.n_states, demos.n_actions) == (4, 2)
    # every step draws one action, ended or not: the generator moved by n·(T−1) draws
    ref = np.random.default_rng(0)
    for _ in range(2 * 5):
        ref.choice(2, p=[0.0, 1.0])
    assert rng.random() == ref.random()


def test_time_indexed_policy_is_asked_per_step():
    stay_then_right = [np.tile([1.0, 0.0], (4, 1)), np.tile([0.0, 1.0], (4, 1))]
    demos, returns = run_episodes(
        Corridor(), lambda t: stay_then_right[t % 2], 5, 1, seed=0, rng=np.random.default_rng(1)
    )
    assert demos.actions.tolist() == [[0, 1, 0, 1]]
    assert demos.states.tolist() == [[0, 0, 1, 1, 2]] and returns.tolist() == [0.0]


def test_success_rate_matches_the_exact_model_on_slippery_frozenlake():
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=True)
    model = from_gymnasium(env)
    goal = 15  # the bottom-right cell of the 4x4 map
    T = 40
    features = np.eye(model.mdp.n_states)[:, [goal]]
    lake = model.mdp.with_features(features)
    bp = backward_pass(lake, 3.0 * features[:, 0], T, causal=True)
    exact = forward_pass(lake, bp, T).per_step[-1, goal]
    n = 1500
    demos, returns = run_episodes(env, bp.policy_at, T, n, seed=3, rng=np.random.default_rng(2))
    se = np.sqrt(exact * (1 - exact) / n)
    assert abs(returns.mean() - exact) < 4 * se  # the environment behaves as its model
    assert np.array_equal(returns, (demos.states[:, -1] == goal).astype(float))
    env.close()


def test_bad_inputs():
    env = Corridor()
    pi = np.tile([0.5, 0.5], (4, 1))
    with pytest.raises(TypeError, match=r"rng must be a numpy\.random\.Generator"):
        run_episodes(env, lambda t: pi, 3, 1, seed=0, rng=0)
    with pytest.raises(ValueError, match="horizon"):
        run_episodes(env, lambda t: pi, 0, 1, seed=0, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="n must be"):
        run_episodes(env, lambda t: pi, 3, 0, seed=0, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"policy_at\(0\) must have shape \(S, A\) = \(4, 2\)"):
        run_episodes(env, lambda t: pi[:, :1], 3, 1, seed=0, rng=np.random.default_rng(0))
