"""Models whose actions share successors (TabularMDP.from_successors, SharedSuccessors).

The factored products and the passes built on them must equal, up to rounding, the plain
products of the same transitions (through the stored CSR matrix, the dense array, and an
einsum over a transition array built here from the definition), on random models and on
gridworlds; threads must not change a bit; rewards of any finite scale stay finite.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from irltools.maxent import backward_pass, expected_svf, forward_pass
from irltools.mdp import SharedSuccessors, TabularMDP
from irltools.worlds import gridworld


def form(keep, slip):
    """``W = keep·I + 1·slipᵀ``."""
    return keep * np.eye(len(slip)) + np.asarray(slip)[None, :]


def random_case(rng, S, A):
    """Random successors (with repeats: several actions may reach one state) and weights."""
    succ = rng.integers(0, S, size=(S, A))
    if A > 1:
        succ[:, 1] = succ[:, 0]  # always one duplicate successor per state
    slip = rng.random(A)
    slip *= rng.uniform(0.05, 0.9) / slip.sum()
    W = form(1.0 - slip.sum(), slip)
    return succ, W


def definition(succ, W):
    """``P[s, a, s'] = Σ_b W[a, b]·[s' = succ[s, b]]``, written out entry by entry."""
    S, A = succ.shape
    P = np.zeros((S, A, S))
    for s in range(S):
        for a in range(A):
            for b in range(A):
                P[s, a, succ[s, b]] += W[a, b]
    return P


def grid_case(size, slip, mode, walls=None):
    mdp = gridworld(size, slip=slip, slip_mode=mode, walls=walls, sparse=True)
    shared = mdp.shared_successors
    return np.array(shared.successors), np.array(shared.weights), mdp


CASES = [
    ("random-7x3", lambda rng: random_case(rng, 7, 3)),
    ("random-30x4", lambda rng: random_case(rng, 30, 4)),
    ("random-12x1", lambda rng: random_case(rng, 12, 1)),
    ("grid-any", lambda rng: grid_case(6, 0.3, "any")[:2]),
    ("grid-other-walls", lambda rng: grid_case(6, 0.3, "other", np.eye(6, dtype=bool))[:2]),
    ("grid-other-0.9", lambda rng: grid_case(5, 0.9, "other")[:2]),  # keep < 0
    ("grid-no-slip", lambda rng: grid_case(5, 0.0, "any")[:2]),
    ("grid-all-slip", lambda rng: grid_case(5, 1.0, "any")[:2]),
]


def factor_every_model(monkeypatch):
    """Let expect and push use the factoring on models of any size (not only large ones)."""
    import irltools.mdp as mdp_module

    monkeypatch.setattr(mdp_module, "FACTORED_MIN_ROWS", 0)


def models(succ, W):
    """The same dynamics four ways: factored (sparse and dense storage), plain CSR, dense."""
    S = succ.shape[0]
    feats, p0 = np.eye(S), np.full(S, 1.0 / S)
    shared = TabularMDP.from_successors(succ, W, feats, p0)
    shared_dense = TabularMDP.from_successors(succ, W, feats, p0, sparse=False)
    plain = TabularMDP.from_successors(succ, W, feats, p0, kernel="sparse")
    dense = TabularMDP(shared_dense.transitions, feats, p0, kernel="dense")
    return shared, shared_dense, plain, dense


@pytest.mark.parametrize("name", [name for name, _ in CASES])
def test_factored_products_equal_the_plain_ones(name, monkeypatch):
    factor_every_model(monkeypatch)
    rng = np.random.default_rng(11)
    succ, W = dict(CASES)[name](rng)
    P = definition(succ, W)
    shared, shared_dense, plain, dense = models(succ, W)
    assert shared.shared_successors is not None and shared_dense.shared_successors is not None
    assert plain.shared_successors is None and dense.shared_successors is None
    assert_allclose(shared.dense_transitions(), P, rtol=0, atol=1e-15)
    assert_allclose(shared_dense.dense_transitions(), P, rtol=0, atol=1e-15)
    S, A = succ.shape
    for _ in range(3):
        V = rng.normal(size=S) * 5
        d = rng.random((S, A))
        E = np.einsum("sat,t->sa", P, V)
        push = np.einsum("sa,sat->t", d, P)
        for mdp in (shared, shared_dense, plain, dense):
            assert_allclose(mdp.expect(V), E, rtol=1e-12, atol=1e-12)
            assert_allclose(mdp.log_expect_exp(V), np.log(np.einsum("sat,t->sa", P, np.exp(V))))
            assert_allclose(mdp.push(d), push, rtol=1e-12, atol=1e-12)
            out = np.full((S, A), np.nan)
            assert mdp.expect(V, out=out) is out
            assert_allclose(out, E, rtol=1e-12, atol=1e-12)
            out = np.full(S, np.nan)
            assert mdp.push(d, out=out) is out
            assert_allclose(out, push, rtol=1e-12, atol=1e-12)
            rows = np.full((S - 2, A), np.nan)
            assert_allclose(mdp.expect_rows(V, 1, S - 1, rows), E[1:-1], rtol=1e-12, atol=1e-12)
        VB = rng.normal(size=(S, 2))  # several columns: through the stored transitions
        assert_allclose(shared.expect(VB), np.einsum("sat,tb->sab", P, VB), atol=1e-12)


@pytest.mark.parametrize("name", [name for name, _ in CASES])
def test_the_factoring_and_its_operators_follow_the_definition(name):
    rng = np.random.default_rng(12)
    succ, W = dict(CASES)[name](rng)
    shared = models(succ, W)[0].shared_successors
    S, A = succ.shape
    np.testing.assert_array_equal(shared.successors, succ)
    assert shared.n_states == S and shared.n_actions == A
    assert_allclose(shared.keep * np.eye(A) + shared.slip[None, :], W, rtol=0, atol=1e-15)
    counts = np.zeros((S, S))
    noise = np.zeros((S, S))
    for s in range(S):
        for b in range(A):
            counts[s, succ[s, b]] += 1
            noise[s, succ[s, b]] += shared.slip[b]
    np.testing.assert_array_equal(shared.successor_counts.toarray(), counts)
    assert_allclose(shared.noise_matrix.toarray(), noise, rtol=0, atol=1e-15)
    f = rng.normal(size=S)
    assert_allclose(shared.successor_sum(f, np.empty(S)), counts @ f, rtol=1e-13, atol=1e-13)
    assert_allclose(shared.noise(f, np.empty(S)), noise @ f, rtol=1e-13, atol=1e-13)
    assert_allclose(shared.gather(f, 0, S, np.empty((S, A))), f[succ], rtol=0, atol=0)
    for arr in (shared.successors, shared.weights, shared.slip):
        with pytest.raises(ValueError, match="read-only"):
            arr.flat[0] = 0


@pytest.mark.parametrize("name", [name for name, _ in CASES])
@pytest.mark.parametrize("scale", [1.0, 1e3])  # 1e3: some steps take the exact log route
@pytest.mark.parametrize("causal", [False, True])
@pytest.mark.parametrize("everywhere", [False, True])
def test_passes_agree_factored_dense_and_sparse(name, scale, causal, everywhere, monkeypatch):
    if everywhere:
        factor_every_model(monkeypatch)
    rng = np.random.default_rng(13)
    succ, W = dict(CASES)[name](rng)
    S = succ.shape[0]
    T = 8
    r = scale * rng.normal(size=S)
    p0 = rng.random(S)
    p0 /= p0.sum()
    ref_model = models(succ, W)[3]  # dense kernel, no factoring
    ref = backward_pass(ref_model, r, T, causal=causal)
    ref_D = forward_pass(ref_model, ref, T, p0=p0).svf
    v_tol = dict(rtol=1e-12, atol=1e-12)
    pi_tol = dict(rtol=0, atol=1e-12 if scale == 1.0 else 1e-9)
    for mdp in models(succ, W)[:3]:
        for store in (True, False):
            bp = backward_pass(mdp, r, T, causal=causal, store_policy=store)
            assert np.all(np.isfinite(bp.log_values))
            assert_allclose(bp.log_values, ref.log_values, **v_tol)
            assert_allclose(bp.policy, ref.policy, **pi_tol)
            D = expected_svf(mdp, r, T, causal=causal, p0=p0, store_policy=store)
            assert np.all(np.isfinite(D))
            assert_allclose(D, ref_D, rtol=0, atol=1e-12 if scale == 1.0 else 1e-9)


def force_threads(monkeypatch, n_threads):
    import irltools.mdp as mdp_module

    monkeypatch.setattr(mdp_module, "PARALLEL_MIN_NNZ", 1)
    monkeypatch.setattr(mdp_module, "MAX_THREADS", n_threads)
    monkeypatch.setattr(mdp_module, "_usable_cpus", lambda: n_threads)


@pytest.mark.parametrize("n_threads", [2, 3])
def test_threads_and_pieces_do_not_change_a_bit(monkeypatch, n_threads):
    import irltools.mdp as mdp_module

    factor_every_model(monkeypatch)
    rng = np.random.default_rng(14)
    mdp = gridworld(9, slip=0.3, sparse=True)
    S, A = mdp.n_states, mdp.n_actions
    V, d = rng.normal(size=S) * 5, rng.random((S, A))
    r = np.linspace(-1.0, 2.0, S)
    cases = [(s * r, c, st) for s in (1.0, 400.0) for c in (False, True) for st in (False, True)]

    def everything():
        out = [mdp.expect(V), mdp.log_expect_exp(V), mdp.push(d)]
        return out + [expected_svf(mdp, r_, 9, causal=c, store_policy=st) for r_, c, st in cases]

    one = everything()
    force_threads(monkeypatch, n_threads)
    monkeypatch.setattr(mdp_module, "SUB_BLOCK", 5)  # uneven pieces across the thread blocks
    for a, b in zip(everything(), one, strict=True):
        np.testing.assert_array_equal(a, b)


def test_gridworld_declares_its_factoring_and_keeps_it():
    mdp = gridworld(4, slip=0.3)
    shared = mdp.shared_successors
    assert shared.keep == pytest.approx(0.7, abs=1e-15)
    assert_allclose(shared.slip, 0.06, rtol=0, atol=1e-15)
    other = gridworld(4, slip=0.2, slip_mode="other").shared_successors
    assert other.keep == pytest.approx(0.75, abs=1e-15)  # 0.8 − 0.2/4
    assert mdp.with_features(np.ones((16, 1))).shared_successors is shared
    assert mdp.with_p0(np.eye(16)[3]).shared_successors is shared
    plain = TabularMDP(mdp.transitions, mdp.features, mdp.p0, n_actions=5)
    assert plain.shared_successors is None  # a plain constructor never factors


def test_only_large_models_factor_their_products_by_default():
    # (the rounding of a factored product differs from the stored matrix's in the last bits;
    # a small model's products and passes are those of the plain model, bit for bit)
    rng = np.random.default_rng(15)
    for size, factored in ((32, False), (82, True)):
        mdp = gridworld(size, slip=0.3, features="coords")
        assert mdp.factored_products == factored
        plain = TabularMDP(mdp.transitions, mdp.features, mdp.p0, n_actions=5, kernel="sparse")
        V = rng.normal(size=mdp.n_states)
        d = rng.random((mdp.n_states, 5))
        shared = mdp.shared_successors
        E = shared.keep * V[shared.successors] + (V[shared.successors] @ shared.slip)[:, None]
        same = np.array_equal(mdp.expect(V), plain.expect(V))
        assert same != factored
        assert_allclose(mdp.expect(V), E, rtol=1e-13, atol=1e-13)
        assert np.array_equal(mdp.push(d), plain.push(d)) != factored
        r = np.linspace(-1.0, 1.0, mdp.n_states)
        for causal in (False, True):
            for store in (False, True):
                D = expected_svf(mdp, r, 4, causal=causal, store_policy=store)
                D_plain = expected_svf(plain, r, 4, causal=causal, store_policy=store)
                assert np.array_equal(D, D_plain) != factored
                assert_allclose(D, D_plain, rtol=0, atol=1e-12)


BAD = [
    ("float successors", lambda: ([[0.0, 1.0], [1.0, 0.0]], np.eye(2)), TypeError, "integer"),
    ("1-D successors", lambda: ([0, 1], np.eye(2)), ValueError, "shape"),
    ("empty successors", lambda: (np.zeros((0, 2), int), np.eye(2)), ValueError, "shape"),
    ("out of range", lambda: ([[0, 2], [1, 0]], np.eye(2)), ValueError, "holds 2"),
    ("negative state", lambda: ([[0, -1], [1, 0]], np.eye(2)), ValueError, "holds -1"),
    ("weights shape", lambda: ([[0, 1], [1, 0]], np.eye(3)), ValueError, r"\(A, A\)"),
    ("weights nan", lambda: ([[0, 1], [1, 0]], [[np.nan, 0], [0, 1]]), ValueError, "NaN"),
    ("weights negative", lambda: ([[0, 1], [1, 0]], [[1.2, -0.2], [0, 1]]), ValueError, "neg"),
    ("weights rows", lambda: ([[0, 1], [1, 0]], [[0.5, 0.4], [0.4, 0.5]]), ValueError, "sum"),
    (
        "not the form",
        lambda: ([[0, 1, 2]] * 3, [[0.8, 0.1, 0.1], [0.1, 0.8, 0.1], [0.2, 0.1, 0.7]]),
        ValueError,
        "keep",
    ),
]


@pytest.mark.parametrize("case", [b[0] for b in BAD])
def test_from_successors_refuses_bad_input_by_name(case):
    _, make, error, match = next(b for b in BAD if b[0] == case)
    succ, W = make()
    n = np.asarray(succ).shape[0] if np.asarray(succ).ndim == 2 else 2
    with pytest.raises(error, match=match):
        TabularMDP.from_successors(succ, W, np.eye(max(n, 1)), np.full(max(n, 1), 1 / max(n, 1)))


def test_from_successors_checks_sparse_features_p0_and_kernel():
    succ, W = [[0, 1], [1, 0]], np.eye(2)
    with pytest.raises(TypeError, match="sparse"):
        TabularMDP.from_successors(succ, W, np.eye(2), [1.0, 0.0], sparse="yes")
    with pytest.raises(ValueError, match="features"):
        TabularMDP.from_successors(succ, W, np.eye(3), [1.0, 0.0])
    with pytest.raises(ValueError, match="p0"):
        TabularMDP.from_successors(succ, W, np.eye(2), [0.5, 0.6])
    with pytest.raises(ValueError, match="kernel"):
        TabularMDP.from_successors(succ, W, np.eye(2), [1.0, 0.0], kernel="fast")
    with pytest.raises(ValueError, match="dense transitions"):
        TabularMDP.from_successors(succ, W, np.eye(2), [1.0, 0.0], kernel="dense")
    SharedSuccessors.check_form(form(0.5, [0.25, 0.25]))  # of the form: no error
    with pytest.raises(TypeError, match="successors"):
        SharedSuccessors(np.zeros((2, 2)), np.eye(2))
    with pytest.raises(ValueError, match="weights"):
        SharedSuccessors(np.zeros((2, 2), dtype=int), np.eye(3))
