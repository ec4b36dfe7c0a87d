"""Argument checks shared by every public function of :mod:`irltools` (private).

One home for the checks, so that the same argument gets the same message everywhere. The
conventions:

* a value of the wrong *kind* (a string where a number belongs, a float or a bool where an
  integer belongs, ``None`` where a model belongs) raises :class:`TypeError`;
* a value of the right kind but outside its range (negative, NaN, infinite, the wrong
  shape, not summing to one) raises :class:`ValueError`;
* every message starts with the argument's name as the caller wrote it.

Numbers are accepted as Python or NumPy scalars (``np.float32(0.01)`` is a learning rate
like ``0.01``); ``bool`` is never a number here. Nothing in this module imports a heavy
package, and :class:`irltools.mdp.TabularMDP` is imported lazily (``mdp.py`` uses these checks
itself).
"""

from __future__ import annotations

import numbers
import os
from typing import Any

import numpy as np

ROW_SUM_TOL = 1e-8
"""Largest allowed deviation of a distribution's sum (a transition row, ``p0``) from one."""


def _describe(value: Any) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})"


# --------------------------------------------------------------------------------- scalars
def _real(value: Any, name: str) -> float:
    """``value`` as a float if it is a real number (not a bool, not a string), else TypeError."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {_describe(value)}")
    return float(value)


def check_finite(value: Any, name: str) -> float:
    """A finite real number."""
    x = _real(value, name)
    if not np.isfinite(x):
        raise ValueError(f"{name} must be a finite number, got {x}")
    return x


def check_positive(value: Any, name: str) -> float:
    """A finite real number ``> 0``."""
    x = _real(value, name)
    if not np.isfinite(x) or x <= 0:
        raise ValueError(f"{name} must be positive and finite, got {x}")
    return x


def check_nonnegative(value: Any, name: str) -> float:
    """A finite real number ``≥ 0``."""
    x = _real(value, name)
    if not np.isfinite(x) or x < 0:
        raise ValueError(f"{name} must be non-negative and finite, got {x}")
    return x


def check_probability(value: Any, name: str) -> float:
    """A real number in ``[0, 1]``."""
    x = _real(value, name)
    if not 0.0 <= x <= 1.0:  # False for NaN
        raise ValueError(f"{name} must be a probability in [0, 1], got {x}")
    return x


def check_gamma(value: Any, *, allow_one: bool = False) -> float:
    """A discount factor in ``[0, 1)`` (``[0, 1]`` with ``allow_one``)."""
    x = _real(value, "gamma")
    if allow_one:
        if not 0.0 <= x <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {x}")
    elif not 0.0 <= x < 1.0:
        raise ValueError(f"gamma must be in [0, 1) for an infinite horizon, got {x}")
    return x


def check_int(value: Any, name: str, *, minimum: int | None = None) -> int:
    """An integer (Python or NumPy, not a bool), at least ``minimum`` when given."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {_describe(value)}")
    if minimum is not None and value < minimum:
        what = "a positive integer" if minimum == 1 else f"an integer ≥ {minimum}"
        raise ValueError(f"{name} must be {what}, got {int(value)}")
    return int(value)


def check_bool(value: Any, name: str) -> bool:
    """``True`` or ``False`` (Python or NumPy)."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {_describe(value)}")
    return bool(value)


def check_choice(value: Any, name: str, choices: tuple[str, ...]) -> str:
    """One of a few strings."""
    if not isinstance(value, str) or value not in choices:
        quoted = [repr(c) for c in choices]
        options = quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]
        raise ValueError(f"{name} must be {options}, got {value!r}")
    return value


def check_rng(rng: Any, name: str = "rng") -> np.random.Generator:
    """A :class:`numpy.random.Generator`."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"{name} must be a numpy.random.Generator (np.random.default_rng(seed)), "
            f"got {type(rng).__name__}"
        )
    return rng


# ---------------------------------------------------------------------------------- memory
def _total_memory() -> int:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not on Linux
        return 2**40


def _bytes(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1024
    raise AssertionError  # pragma: no cover


def check_memory(n_numbers: int, what: str, argument: str, *, itemsize: int = 8) -> None:
    """Refuse an array of ``n_numbers`` entries that would not fit in the machine's memory.

    ``what`` says what the array holds (``"V_t for every step, T × S = 10⁸ × 10⁴"``) and
    ``argument`` which argument to change.
    """
    need = int(n_numbers) * itemsize
    have = _total_memory()
    if need > have:
        raise ValueError(
            f"{argument} is too large: {what} would need {_bytes(need)}, more than this "
            f"machine's {_bytes(have)} of memory"
        )


# ---------------------------------------------------------------------------------- arrays
def as_array(value: Any, name: str) -> np.ndarray:
    """``np.asarray(value)``, with a clear error for ragged nested lists."""
    if value is None or isinstance(value, (str, bytes, dict, set)):
        raise TypeError(f"{name} must be an array, got {_describe(value)}")
    try:
        arr = np.asarray(value)
    except ValueError:
        raise ValueError(
            f"{name} must be a rectangular array (every row of the same length)"
        ) from None
    if arr.dtype == object:
        raise TypeError(f"{name} must be an array of numbers, got an array of Python objects")
    return arr


def float_array(value: Any, name: str, *, ndim: int | tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a new float array (finite entries not checked here)."""
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of numbers, got {_describe(value)}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        if "inhomogeneous" in str(exc) or "sequence" in str(exc):
            raise ValueError(
                f"{name} must be a rectangular array of numbers (every row of the same length)"
            ) from None
        raise TypeError(f"{name} must be an array of numbers, got {_describe(value)}") from None
    if ndim is not None:
        dims = (ndim,) if isinstance(ndim, int) else ndim
        if arr.ndim not in dims:
            want = " or ".join(str(d) for d in dims)
            raise ValueError(f"{name} must have {want} dimension(s), got shape {arr.shape}")
    return arr


def check_finite_array(arr: np.ndarray, name: str) -> np.ndarray:
    """Raise if ``arr`` holds NaN or ±inf, naming the first bad entry."""
    bad = ~np.isfinite(arr)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        where = idx[0] if len(idx) == 1 else idx
        raise ValueError(f"{name} contains NaN or infinite entries ({name}[{where}] = {arr[idx]})")
    return arr


def check_vector(value: Any, name: str, size: int, what: str = "") -> np.ndarray:
    """A finite float vector of shape ``(size,)``."""
    arr = float_array(value, name)
    if arr.shape != (size,):
        label = f"a {what} vector" if what else "a vector"
        raise ValueError(f"{name} must be {label} of shape ({size},), got shape {arr.shape}")
    return check_finite_array(arr, name)


def check_distribution(value: Any, name: str, size: int | None = None) -> np.ndarray:
    """A probability vector: finite, non-negative, summing to one within :data:`ROW_SUM_TOL`."""
    arr = float_array(value, name, ndim=1)
    if size is not None and arr.shape != (size,):
        raise ValueError(f"{name} must have shape (S,) = ({size},), got {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must be a non-empty probability vector")
    check_finite_array(arr, name)
    if np.any(arr < 0):
        i = int(np.argmin(arr))
        raise ValueError(f"{name} must be non-negative; {name}[{i}] = {arr[i]:g}")
    total = float(arr.sum())
    if abs(total - 1.0) > ROW_SUM_TOL:
        raise ValueError(f"{name} must sum to one, it sums to {total:.12g}")
    return arr


def check_index_array(value: Any, name: str, ndim: int) -> np.ndarray:
    """A read-only int64 copy of an integer index array with ``ndim`` dimensions."""
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of integer indices, got {_describe(value)}")
    try:
        arr = np.asarray(value)
    except ValueError:
        raise ValueError(
            f"{name} must be a rectangular array: every trajectory needs the same number of "
            "entries (ragged lists cannot form an (M, T) array)"
        ) from None
    if arr.dtype == object and arr.ndim >= 1 and arr.size and isinstance(arr.flat[0], list):
        raise ValueError(
            f"{name} must be a rectangular array: every trajectory needs the same number of "
            "entries (ragged lists cannot form an (M, T) array)"
        )
    if arr.dtype == object or not np.issubdtype(arr.dtype, np.integer):
        raise TypeError(f"{name} must be an array of integer indices, got dtype {arr.dtype}")
    if arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimensions, got shape {arr.shape}")
    out = arr.astype(np.int64, copy=True)
    out.setflags(write=False)
    return out


# ------------------------------------------------------------------------- model arguments
def check_mdp(mdp: Any, name: str = "mdp") -> Any:
    """A :class:`irltools.mdp.TabularMDP`."""
    from irltools.mdp import TabularMDP

    if not isinstance(mdp, TabularMDP):
        raise TypeError(f"{name} must be a TabularMDP, got {type(mdp).__name__}")
    return mdp


def check_p0(mdp: Any, p0: Any, name: str = "p0") -> np.ndarray:
    """A start distribution for ``mdp`` (``None``: ``mdp.p0``)."""
    if p0 is None:
        return mdp.p0
    return check_distribution(p0, name, mdp.n_states)


def check_reward(mdp: Any, reward: Any, name: str = "reward") -> np.ndarray:
    """Validate a state reward of shape ``(S,)`` and return it as a float array."""
    r = float_array(reward, name)
    if r.shape != (mdp.n_states,):
        raise ValueError(
            f"{name} must be a state reward of shape (S,) = ({mdp.n_states},), got {r.shape}"
        )
    return check_finite_array(r, name)


def check_weights(mdp: Any, weights: Any, name: str = "weights") -> np.ndarray:
    """Reward weights ``ω`` of shape ``(K,)``, finite."""
    w = float_array(weights, name)
    if w.shape != (mdp.n_features,):
        raise ValueError(f"{name} must have shape (K,) = ({mdp.n_features},), got {w.shape}")
    return check_finite_array(w, name)


def check_policy(
    mdp: Any,
    policy: Any,
    name: str = "policy",
    *,
    horizon: int | None = None,
    stationary: bool = False,
) -> np.ndarray:
    """Validate a policy and return it as a stochastic ``(S, A)`` (or ``(T−1, S, A)``) array.

    A deterministic policy may be given as integer actions of shape ``(S,)``. With
    ``horizon`` a time-indexed policy must have ``T − 1`` steps; with ``stationary`` it is
    refused.
    """
    if policy is None or isinstance(policy, (str, bytes)):
        raise TypeError(f"{name} must be an array of action probabilities, got {_describe(policy)}")
    pi = as_array(policy, name)
    S, A = mdp.n_states, mdp.n_actions
    if pi.shape == (S,) and np.issubdtype(pi.dtype, np.integer):
        if np.any((pi < 0) | (pi >= A)):
            raise ValueError(f"{name} holds actions outside 0 … {A - 1}")
        out = np.zeros((S, A))
        out[np.arange(S), pi] = 1.0
        return out
    pi = float_array(pi, name)
    if pi.ndim not in (2, 3) or pi.shape[-2:] != (S, A):
        raise ValueError(
            f"{name} must have shape (S, A) = ({S}, {A}) or (T-1, S, A), got {pi.shape}"
        )
    if not np.all(np.isfinite(pi)) or np.any(pi < 0):
        raise ValueError(f"{name} must hold finite non-negative probabilities")
    sums = pi.sum(axis=-1)
    if np.any(np.abs(sums - 1.0) > ROW_SUM_TOL):
        idx = np.unravel_index(np.argmax(np.abs(sums - 1.0)), sums.shape)
        raise ValueError(
            f"{name} rows must sum to one; row {tuple(int(i) for i in idx)} sums to "
            f"{sums[idx]:.12g}"
        )
    if pi.ndim == 3:
        if stationary:
            raise ValueError(
                f"{name} must have shape (S, A): this function needs a stationary (S, A) "
                f"policy, got shape {pi.shape}"
            )
        if horizon is not None and pi.shape[0] != horizon - 1:
            raise ValueError(
                f"a time-indexed {name} for horizon T={horizon} must have shape (T-1, S, A) = "
                f"({horizon - 1}, {S}, {A}), got {pi.shape}"
            )
    return pi


def check_horizon(
    horizon: Any, mdp: Any = None, *, per_state: int = 1, what: str = "the values V_t"
) -> int:
    """A horizon ``T ≥ 1`` (states per trajectory).

    With ``mdp``, refuse a horizon whose ``T × S × per_state`` numbers (``what``: by default
    the values ``V_t`` of every step that a backward pass keeps) would not fit in memory.
    """
    T = check_int(horizon, "horizon", minimum=1)
    if mdp is not None:
        S = mdp.n_states
        sizes = f"{T:,} steps × {S:,} states" + (f" × {per_state}" if per_state > 1 else "")
        check_memory(T * S * per_state, f"{what} of every step ({sizes} numbers)", f"horizon={T:,}")
    return T


def check_demos(demos: Any, mdp: Any = None, horizon: Any = None, name: str = "demos") -> int:
    """Demonstrations (fitting ``mdp`` when given); returns their horizon ``T``.

    A given ``horizon`` must equal the demonstrations' ``T``.
    """
    from irltools.demos import Demonstrations

    if not isinstance(demos, Demonstrations):
        raise TypeError(f"{name} must be a Demonstrations object, got {type(demos).__name__}")
    T = demos.states.shape[1]
    if horizon is not None and check_horizon(horizon) != T:
        raise ValueError(f"horizon={horizon} disagrees with demonstrations of {T} states each")
    if mdp is not None:
        demos.check_mdp(mdp)
    return T


class NonFiniteError(ValueError):
    """A computation from finite arguments overflowed (raised where the overflow happens).

    A public function lets it reach the caller as the :class:`ValueError` it is; a fit catches
    it and raises a :class:`FloatingPointError` that names its iteration and the parameter to
    lower.
    """


class OutOfRangeError(NonFiniteError):
    """A finite reward whose log partition function can leave the range of float64.

    Raised by :func:`check_log_partition_range`; ``bound`` is the bound it exceeded.
    """

    def __init__(self, message: str, bound: float) -> None:
        super().__init__(message)
        self.bound = bound


LOG_PARTITION_LIMIT = 1e300
"""Largest accepted bound ``T · (max |r| + log A)`` on ``|log Z|`` (float64 ends near 1.8e308)."""


def check_log_partition_range(
    reward: np.ndarray, horizon: int, n_actions: int, name: str = "reward"
) -> None:
    """Refuse a reward whose ``log Z`` over ``horizon`` states can leave the range of float64.

    ``|V_t(s)| ≤ T · (max_s |r(s)| + log A)`` for every step of the backward pass (of either
    model), and the same bounds ``log Z`` of the trajectory-level model, which the sampled
    ``log Ẑ`` estimates (its largest log importance weight is of that size). The exact passes
    and every fit apply this one rule, so a fit refuses an iterate exactly when the passes
    would refuse its reward.

    Raises
    ------
    OutOfRangeError
        If the bound reaches :data:`LOG_PARTITION_LIMIT` (or is not a number).
    """
    bound = horizon * (float(np.max(np.abs(reward))) + float(np.log(n_actions)))
    if not bound < LOG_PARTITION_LIMIT:
        raise OutOfRangeError(
            f"{name} is too large for horizon={horizon}: log Z can reach "
            f"T · (max |{name}| + log A) = {bound:.3g}, beyond the range of float64; "
            f"scale the {name} down",
            bound,
        )


def diverged(
    fit: str,
    step: str,
    advice: str,
    cause: BaseException | None = None,
    what: str = "the iterate",
) -> FloatingPointError:
    """The error of a fit whose iterate stopped being finite or left the range of float64.

    ``cause`` is the :class:`NonFiniteError` that stopped the fit; an :class:`OutOfRangeError`
    (a finite iterate whose ``log Z`` can overflow) is named as such, with its bound. ``what``
    names what stopped being finite (``"the objective"`` when the iterate itself is finite).
    """
    if isinstance(cause, OutOfRangeError):
        return FloatingPointError(
            f"{fit}: the iterate left the range of float64 at {step} (log Z can reach "
            f"T · (max |r| + log A) = {cause.bound:.3g}); {advice}"
        )
    return FloatingPointError(f"{fit}: {what} stopped being finite at {step}; {advice}")
