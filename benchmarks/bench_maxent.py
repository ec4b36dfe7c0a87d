"""Benchmark of the MaxEnt IRL passes (issue 5, "Performance"). Prints a table; asserts nothing
about time.

Run from the repository root::

    python benchmarks/bench_maxent.py            # everything (about 12 minutes, two cores)
    python benchmarks/bench_maxent.py --quick    # skip the 1024×1024 grids

1. The reference problem: one ``expected_svf`` on a 32×32 gridworld, five actions, slip 0.3,
   ``T = 50``, against two straightforward implementations run in the same process: a dense
   one (``P`` as an ``(S, A, S)`` array, ``P @ V`` backward, ``einsum`` forward) and a sparse
   one (log-space ``log_expect_exp`` and ``scipy.special.logsumexp`` every step, the policy
   recomputed in the forward pass). Both must agree with :func:`irltools.maxent.expected_svf`.
2. 128×128, 512×512 and 1024×1024 sparse grids (``T = 50``) and the 1024×1024 grid with
   ``T = 100`` (the target: under ten seconds wall clock), each in its own subprocess and with
   ``store_policy=False`` (the policy of each step recomputed in the forward pass, as the large
   grids must): wall and CPU time, CPU time / (S·T), the number of threads a large product may
   use, and the peak memory of the call (``tracemalloc``, a separate run) next to the
   ``T × S`` doubles of ``V_t`` it must hold; times are the best of 3 runs (2 for the
   1024×1024 grids). Products with at least
   :data:`irltools.mdp.PARALLEL_MIN_NNZ` stored entries (the 512×512 and 1024×1024 grids, not
   the 128×128 one) run in up to :data:`irltools.mdp.MAX_THREADS` parallel row blocks, one per
   usable CPU; the 1024×1024, ``T = 100`` rows are repeated with one thread
   (``MAX_THREADS = 1``) for comparison. CPU time counts every thread, so with two threads it
   exceeds the wall time. The 512×512 and 1024×1024, ``T = 100`` rows are run for both
   passes, the 2008 one and the causal one (``causal=True``; target: within 1.3× of the 2008
   pass), and each with both kernels: ``shared``, the gridworld's own factoring
   (:meth:`irltools.mdp.TabularMDP.from_successors`, used from
   :data:`irltools.mdp.FACTORED_MIN_ROWS` rows on), and ``CSR``, the same model multiplied
   through its stored ``(S·A) × S`` transitions (``kernel="sparse"``, the products before the
   factoring: the "before" figures); the ratios causal / 2008 are printed at the end.
3. A full ``maxent_irl`` fit on a 10×10 grid (the chapter 4 widget's problem).

Times are the best of several runs (wall clock, ``time.perf_counter``; CPU,
``time.process_time``); the machine is shared, so expect noise of tens of per cent, and a
second busy core takes the threads' gain away.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import tracemalloc

import numpy as np
from scipy.special import logsumexp

import irltools.mdp
from irltools.demos import sample_trajectories
from irltools.maxent import backward_pass, expected_svf, maxent_irl
from irltools.mdp import TabularMDP
from irltools.worlds import gridworld

SLIP = 0.3


def best_time(f, repeat: int, number: int = 1) -> float:
    """Best wall-clock seconds per call over ``repeat`` rounds of ``number`` calls."""
    return best_times(f, repeat, number)[0]


def best_times(f, repeat: int, number: int = 1) -> tuple[float, float]:
    """Best (wall-clock, CPU) seconds per call over ``repeat`` rounds of ``number`` calls.

    CPU time (``time.process_time``) is what the process itself spent; on a shared machine it
    is the better guide, wall-clock time is what a reader waits.
    """
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(number):
            f()
        wall.append((time.perf_counter() - t0) / number)
        cpu.append((time.process_time() - c0) / number)
    return min(wall), min(cpu)


def dense_expected_svf(P: np.ndarray, r: np.ndarray, p0: np.ndarray, T: int) -> np.ndarray:
    """Straightforward dense version: ``P`` (S, A, S), ``P @ V`` backward, ``einsum`` forward."""
    V = r.copy()
    policies = []
    for _ in range(T - 1):
        m = V.max()
        Q = r[:, None] + np.log(P @ np.exp(V - m)) + m
        V = logsumexp(Q, axis=1)
        policies.append(np.exp(Q - V[:, None]))
    D = p0.copy()
    svf = D.copy()
    for pi in reversed(policies):
        D = np.einsum("s,sa,sat->t", D, pi, P)
        svf += D
    return svf


def naive_sparse_expected_svf(mdp, r: np.ndarray, T: int) -> np.ndarray:
    """Straightforward sparse version: log space every step, policy recomputed going forward."""
    V = np.empty((T, mdp.n_states))
    V[-1] = r
    for t in range(T - 2, -1, -1):
        V[t] = logsumexp(r[:, None] + mdp.log_expect_exp(V[t + 1]), axis=1)
    D = mdp.p0.copy()
    svf = D.copy()
    for t in range(T - 1):
        pi = np.exp(r[:, None] + mdp.log_expect_exp(V[t + 1]) - V[t][:, None])
        D = mdp.push(D[:, None] * pi)
        svf += D
    return svf


def grid_reward(size: int) -> np.ndarray:
    """A smooth reward with a peak, a ridge and a pit: the passes do real work."""
    rows, cols = np.divmod(np.arange(size * size), size)
    x, y = rows / max(size - 1, 1), cols / max(size - 1, 1)
    return 2.0 * np.exp(-((x - 0.8) ** 2 + (y - 0.2) ** 2) / 0.02) - 1.0 * x * y + 0.5 * y


def reference_problem() -> None:
    mdp = gridworld(32, slip=SLIP, features="coords")
    r, T = grid_reward(32), 50
    P = mdp.dense_transitions()
    ours = expected_svf(mdp, r, T)
    dense = dense_expected_svf(P, r, mdp.p0, T)
    naive = naive_sparse_expected_svf(mdp, r, T)
    err = max(np.max(np.abs(ours - dense)), np.max(np.abs(ours - naive)))
    rows = [
        ("irltools.maxent.expected_svf", lambda: expected_svf(mdp, r, T), 20, 5),
        ("  same, causal=True", lambda: expected_svf(mdp, r, T, causal=True), 20, 5),
        (
            "  same, store_policy=False (recompute π_t)",
            lambda: expected_svf(mdp, r, T, store_policy=False),
            20,
            5,
        ),
        (
            "straightforward sparse (log space each step)",
            lambda: naive_sparse_expected_svf(mdp, r, T),
            7,
            2,
        ),
        (
            "straightforward dense (P @ V, einsum)",
            lambda: dense_expected_svf(P, r, mdp.p0, T),
            5,
            1,
        ),
    ]
    times = [best_times(f, repeat, number) for _, f, repeat, number in rows]
    print("1. Reference problem: expected_svf, 32×32 grid, 5 actions, slip 0.3, T = 50")
    print(f"   max |D_irltools − D_reference| = {err:.1e}")
    print(f"   {'':<46s} {'wall':>8s}    {'CPU':>8s}   CPU ratio")
    cpu0 = times[0][1]
    for (name, *_), (wall, cpu) in zip(rows, times, strict=True):
        print(f"   {name:<46s} {wall * 1e3:8.2f} ms {cpu * 1e3:8.2f} ms {cpu / cpu0:6.1f} ×")
    print()


def one_size(size: int, T: int, max_threads: int, causal: int = 0, plain: int = 0) -> dict:
    """Run in a subprocess: time one expected_svf, then its peak traced memory.

    ``plain``: multiply through the stored (S·A) × S transitions (``kernel="sparse"``, the
    products before the gridworld declared its shared successors) instead of the factoring.
    """
    irltools.mdp.MAX_THREADS = max_threads
    mdp = gridworld(size, slip=SLIP, features="coords", sparse=True)
    if plain:
        mdp = TabularMDP(mdp.transitions, mdp.features, mdp.p0, n_actions=5, kernel="sparse")
    threads = irltools.mdp._n_blocks(mdp._flat.nnz)
    r = grid_reward(size)
    repeat = 3 if size * size * T <= 512 * 512 * 50 else 2  # best of 2 on a shared machine
    causal = bool(causal)
    D = expected_svf(mdp, r, T, causal=causal, store_policy=False)
    t, cpu = best_times(
        lambda: expected_svf(mdp, r, T, causal=causal, store_policy=False), repeat=repeat
    )
    tracemalloc.start()
    expected_svf(mdp, r, T, causal=causal, store_policy=False)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {
        "size": size,
        "S": size * size,
        "T": T,
        "causal": causal,
        "plain": bool(plain),
        "threads": threads,
        "seconds": t,
        "cpu_seconds": cpu,
        "peak_mb": peak / 2**20,
        "values_mb": T * size * size * 8 / 2**20,
        "dense_policy_mb": (T - 1) * size * size * 5 * 8 / 2**20,
        "sum_D": float(D.sum()),
    }


def scaling(sizes: list[tuple[int, int, int, int, int]]) -> None:
    print(
        "2. Sparse grids (slip 0.3, 5 actions), each in a fresh subprocess, store_policy=False\n"
        "   at every size (π_t recomputed in the forward pass: the same work per step);\n"
        f"   {irltools.mdp._usable_cpus()} usable CPU(s), products with ≥ "
        f"{irltools.mdp.PARALLEL_MIN_NNZ:,} stored entries split over the threads"
    )
    print(
        f"   {'grid':>11s} {'S':>9s} {'T':>4s} {'pass':>6s} {'kernel':>6s} {'thr':>3s} "
        f"{'wall':>9s} {'CPU':>9s} "
        f"{'CPU ns/(S·T)':>12s} {'peak MB':>8s} {'V_t MB':>7s} {'π_t MB':>7s} {'ΣD':>6s}"
    )
    cpu: dict[tuple[int, int, int, int, int], float] = {}
    for size, T, max_threads, causal, plain in sizes:
        args = [str(v) for v in (size, T, max_threads, causal, plain)]
        out = subprocess.run(
            [sys.executable, __file__, "--one", *args],
            check=True,
            capture_output=True,
            text=True,
        )
        res = json.loads(out.stdout.strip().splitlines()[-1])
        cpu[size, T, res["threads"], causal, plain] = res["cpu_seconds"]
        per = res["cpu_seconds"] / (res["S"] * res["T"]) * 1e9
        print(
            f"   {size:>5d}×{size:<5d} {res['S']:>9,d} {T:>4d} "
            f"{'causal' if causal else '2008':>6s} {'CSR' if plain else 'shared':>6s} "
            f"{res['threads']:>3d} "
            f"{res['seconds']:>8.3f}s "
            f"{res['cpu_seconds']:>8.3f}s {per:>12.1f} {res['peak_mb']:>8.0f} "
            f"{res['values_mb']:>7.0f} "
            f"{res['dense_policy_mb']:>7.0f} {res['sum_D']:>6.1f}"
        )
    print(
        "   (kernel: shared = the gridworld's factoring (TabularMDP.from_successors), CSR = the\n"
        "    same model multiplied through its stored (S·A) × S transitions, as before it;\n"
        "    thr: threads per large product; peak MB: tracemalloc peak of one call; V_t MB: the\n"
        "    T × S log-values it keeps; π_t MB: what a dense policy for every step would take,\n"
        "    never allocated here; target for 1024×1024, T = 100: under 10 s wall clock)"
    )
    print("   causal / 2008, CPU time (target: at most 1.3 at 1024×1024, T = 100):")
    for (size, T, thr, causal, plain), seconds in cpu.items():
        base = cpu.get((size, T, thr, 0, plain))
        if causal and base:
            kernel = "CSR" if plain else "shared"
            print(
                f"     {size}×{size}, T = {T}, {kernel}, {thr} thread(s): "
                f"{seconds / base:.2f}× ({seconds:.2f} s / {base:.2f} s)"
            )
    print()


def fit_10x10() -> None:
    rng = np.random.default_rng(0)
    mdp = gridworld(10, slip=0.1, p0=0)
    T, M = 20, 50
    w_true = grid_reward(10)
    expert = backward_pass(mdp, 3.0 * w_true, T).policy
    demos = sample_trajectories(mdp, expert, T, M, rng=rng)
    fit = maxent_irl(mdp, demos, lr=0.1, n_iters=100)
    t, cpu = best_times(lambda: maxent_irl(mdp, demos, lr=0.1, n_iters=100), repeat=5)
    print("3. maxent_irl on a 10×10 grid (one-hot features, slip 0.1, T = 20, M = 50 demos)")
    print(
        f"   100 Adam iterations: {t * 1e3:.0f} ms wall, {cpu * 1e3:.0f} ms CPU "
        f"({cpu / 101 * 1e3:.2f} ms CPU per gradient); "
        f"feature error {fit.history['feature_error'][0]:.2f} → "
        f"{fit.history['feature_error'][-1]:.3f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the 1024×1024 grids")
    parser.add_argument(
        "--one",
        nargs=5,
        type=int,
        metavar=("SIZE", "T", "THREADS", "CAUSAL", "PLAIN"),
        help=argparse.SUPPRESS,
    )
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one_size(*args.one)))
        return
    reference_problem()
    threads = irltools.mdp.MAX_THREADS
    sizes = [(128, 50, threads, 0, 0), (512, 50, threads, 0, 0), (512, 50, threads, 1, 0)]
    sizes += [(512, 50, threads, 0, 1), (512, 50, threads, 1, 1)]
    if not args.quick:
        for plain in (0, 1):
            if not plain:
                sizes += [(1024, 50, threads, 0, 0)]
            sizes += [(1024, 100, threads, 0, plain), (1024, 100, threads, 1, plain)]
            sizes += [(1024, 100, 1, 0, plain), (1024, 100, 1, 1, plain)]
    scaling(sizes)
    fit_10x10()


if __name__ == "__main__":
    main()
