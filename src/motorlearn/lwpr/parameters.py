"""Validation of LWPR hyper-parameters and inputs at the public boundary.

Every function raises ``ValueError`` whose message names the parameter and the offending
value, and returns float64 arrays / Python scalars ready for the kernels. Nothing here
touches model state, so a refused call changes nothing.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from motorlearn.constraints import Boolean, Interval, Options


class ArrayParameter:
    """An array-valued hyper-parameter whose check needs the model's dimensions: ``kind`` is
    "metric" (init_D: a scalar s·I, an (n,) diagonal or an (n, n) symmetric positive definite
    matrix; diagonal when diag_only), "rates" (init_alpha: a positive scalar or (n, n)) or
    "scales" (norm_in / norm_out: a positive scalar or one per dimension)."""

    def __init__(self, kind: str) -> None:
        self.kind = kind

    def check(self, name: str, value: Any, n: int = 1, diag_only: bool = True) -> Any:
        if self.kind == "metric":
            return check_init_D(value, n, diag_only)
        if self.kind == "rates":
            return check_init_alpha(value, n)
        return check_positive_vector(name, value, n)

    def __repr__(self) -> str:
        return f"ArrayParameter({self.kind!r})"


@dataclass(frozen=True)
class Parameter:
    """One LWPR hyper-parameter: its default and its constraint."""

    default: Any
    constraint: Any


_INF = math.inf
# The hyper-parameters of LWPR, declared once: LWPR's constructor and setters, the
# scikit-learn estimator (LWPRRegressor) and the configuration's [lwpr] section all check
# against this table. Names and defaults are the reference library's (lwpr 1.2.x), except
# where noted. To add one: an entry here, a slot in _layout's HP_* block, the setter.
PARAMETERS: dict[str, Parameter] = {
    "init_D": Parameter(25.0, ArrayParameter("metric")),
    "init_alpha": Parameter(50.0, ArrayParameter("rates")),
    "w_gen": Parameter(0.1, Interval(0.0, 1.0, "both")),
    # The reference C code uses 1.0 (pruning can never fire, since w ≤ 1); its documentation
    # and the MATLAB version use 0.9. We take 0.9: overlapping RFs then get merged as the
    # LWPR/RFWR papers describe, instead of accumulating (a listed weak spot of the C code).
    "w_prune": Parameter(0.9, Interval(0.0, 1.0, "right")),
    "diag_only": Parameter(True, Boolean()),
    "update_D": Parameter(True, Boolean()),
    "meta": Parameter(False, Boolean()),
    "meta_rate": Parameter(250.0, Interval(0.0, _INF, "neither")),
    "penalty": Parameter(1e-6, Interval(0.0, _INF, "left")),
    "init_lambda": Parameter(0.999, Interval(0.0, 1.0, "right")),
    "final_lambda": Parameter(0.99999, Interval(0.0, 1.0, "right")),
    "tau_lambda": Parameter(0.9999, Interval(0.0, 1.0, "right")),
    "init_S2": Parameter(1e-10, Interval(0.0, _INF, "neither")),
    "add_threshold": Parameter(0.5, Interval(0.0, _INF, "neither")),
    # this library's (the reference has no such rule): an RF whose metric has collapsed,
    # some |M_ii| below collapse_ratio × the pivot of init_D's Cholesky factor, is removed.
    # Off by default: on the rule suite 0.01 lost 7% nMSE on the 7-DOF inverse dynamics (an
    # RF that learned to ignore an input is what the rule removes; benchmarks/README.md)
    "collapse_ratio": Parameter(0.0, Interval(0.0, 1.0, "left")),
    # "motorlearn": this library's rules (its documented departures from the reference);
    # "reference": the reference library's rules (lwpr 1.2.6), reproduced to the last bits
    "rules": Parameter("motorlearn", Options(("motorlearn", "reference"))),
    # robust update (this library's): residual threshold in units of the RF's own error
    # scale beyond which an update is down-weighted; 0 switches it off
    "robust": Parameter(0.0, Interval(0.0, _INF, "left")),
    # the reference hard-codes it (lwpr_aux_update_one: w > 0.001)
    "update_cutoff": Parameter(0.001, Interval(0.0, 1.0, "left")),
    # this library's: discount by λ^w instead of λ (False: the reference's forgetting)
    "forget_by_activation": Parameter(False, Boolean()),
    "kernel": Parameter("gaussian", Options(("gaussian", "bisquare"), ignore_case=True)),
    "norm_in": Parameter(1.0, ArrayParameter("scales")),
    "norm_out": Parameter(1.0, ArrayParameter("scales")),
}

DEFAULTS: dict[str, Any] = {k: p.default for k, p in PARAMETERS.items()}
"""The defaults of :data:`PARAMETERS`."""


def check_parameter(name: str, value: Any, **dims: Any) -> Any:
    """``value`` checked against the declared constraint of hyper-parameter ``name``
    (``dims``: n, diag_only for the array-valued ones); ValueError naming it otherwise."""
    return PARAMETERS[name].constraint.check(name, value, **dims)


KERNELS = {"gaussian": 0, "bisquare": 1}
KERNEL_NAMES = {0: "gaussian", 1: "bisquare"}


def _fmt(value: Any) -> str:
    r = repr(value)
    return r if len(r) <= 200 else r[:200] + "..."


def check_int(name: str, value: Any, minimum: int = 1) -> int:
    """A Python or numpy integer ≥ minimum (bool refused)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {_fmt(value)}")
    v = int(value)
    if v < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {_fmt(value)}")
    return v


def check_real(name: str, value: Any, *, low: float, high: float = np.inf,
               low_open: bool = True, high_open: bool = False) -> float:  # fmt: skip
    """A finite real scalar in the interval (low, high] (openness configurable)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {_fmt(value)}")
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {_fmt(value)}")
    lo_ok = v > low if low_open else v >= low
    hi_ok = v < high if high_open else v <= high
    if not (lo_ok and hi_ok):
        lb = "(" if low_open else "["
        rb = ")" if high_open else "]"
        raise ValueError(f"{name} must be in {lb}{low}, {high}{rb}, got {_fmt(value)}")
    return v


def check_bool(name: str, value: Any) -> bool:
    """True/False (also numpy bools and the integers 0/1)."""
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, numbers.Integral) and int(value) in (0, 1):
        return bool(value)
    raise ValueError(f"{name} must be a bool, got {_fmt(value)}")


def check_kernel(value: Any) -> int:
    """'gaussian' or 'bisquare' (case-insensitive) → kernel code."""
    return KERNELS[check_parameter("kernel", value)]


def check_rules(value: Any) -> int:
    """'motorlearn' or 'reference' → rules code."""
    from ._layout import RULES

    return RULES[check_parameter("rules", value)]


def _as_float_array(name: str, value: Any) -> np.ndarray:
    if isinstance(value, str | bytes):
        raise ValueError(f"{name} must be numeric, got {_fmt(value)}")
    try:
        a = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise ValueError(f"{name} must be numeric, got {_fmt(value)}") from exc
    if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype == np.bool_):
        raise ValueError(f"{name} must be numeric, got {_fmt(value)}")
    if np.iscomplexobj(a):
        raise ValueError(f"{name} must be real, got {_fmt(value)}")
    return a.astype(np.float64)


def check_positive_vector(name: str, value: Any, n: int) -> np.ndarray:
    """A positive finite scalar (broadcast) or (n,) vector → (n,) float64."""
    a = _as_float_array(name, value)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got {_fmt(value)}")
    if not np.all(np.isfinite(a)) or not np.all(a > 0):
        raise ValueError(f"{name} must be positive and finite, got {_fmt(value)}")
    return a


def check_init_D(value: Any, n: int, diag_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """init_D as scalar (s·I), (n,) diagonal or (n, n) symmetric positive definite.

    Returns (D, M) with M the upper-triangular Cholesky factor, D = MᵀM.
    With diag_only the matrix must be diagonal.
    """
    a = _as_float_array("init_D", value)
    if a.ndim == 0:
        a = np.eye(n) * float(a)
    elif a.ndim == 1:
        if a.shape != (n,):
            raise ValueError(f"init_D must be a scalar, ({n},) or ({n}, {n}), got {_fmt(value)}")
        a = np.diag(a)
    if a.shape != (n, n):
        raise ValueError(f"init_D must be a scalar, ({n},) or ({n}, {n}), got {_fmt(value)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"init_D must be finite, got {_fmt(value)}")
    scale = max(float(np.max(np.abs(a))), 1e-300)
    if not np.allclose(a, a.T, rtol=1e-10, atol=1e-12 * scale):
        raise ValueError(f"init_D must be symmetric, got {_fmt(value)}")
    a = 0.5 * (a + a.T)
    if diag_only and np.any(a[~np.eye(n, dtype=bool)] != 0.0):
        raise ValueError(f"init_D must be diagonal when diag_only=True, got {_fmt(value)}")
    try:
        L = np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        raise ValueError(f"init_D must be positive definite, got {_fmt(value)}") from None
    if not np.all(np.isfinite(L)) or not np.all(np.diag(L) > 0):
        raise ValueError(f"init_D must be positive definite, got {_fmt(value)}")
    M = np.ascontiguousarray(L.T)
    if diag_only:
        M = np.diag(np.sqrt(np.diag(a)))
    return np.ascontiguousarray(a), M


def check_init_alpha(value: Any, n: int) -> np.ndarray:
    """init_alpha as a positive scalar (every entry) or (n, n) positive matrix."""
    a = _as_float_array("init_alpha", value)
    if a.ndim == 0:
        a = np.full((n, n), float(a))
    if a.shape != (n, n):
        raise ValueError(f"init_alpha must be a scalar or ({n}, {n}), got {_fmt(value)}")
    if not np.all(np.isfinite(a)) or not np.all(a > 0):
        raise ValueError(f"init_alpha must be positive and finite, got {_fmt(value)}")
    return np.ascontiguousarray(a)


def _check_vector(value: Any, n: int, name: str, scalar_ok: bool) -> np.ndarray:
    """``value`` → C-contiguous float64 (n,), finite; a scalar when ``scalar_ok`` and n == 1."""
    a = _as_float_array(name, value)
    if scalar_ok and a.ndim == 0 and n == 1:
        a = a.reshape(1)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got shape {a.shape}: {_fmt(value)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {_fmt(value)}")
    return np.ascontiguousarray(a)


def check_x(value: Any, n: int, name: str = "x") -> np.ndarray:
    """One input sample → C-contiguous float64 (n,), finite."""
    return _check_vector(value, n, name, scalar_ok=False)


def check_y(value: Any, n_out: int, name: str = "y") -> np.ndarray:
    """One target sample → float64 (n_out,); a scalar is accepted when n_out == 1."""
    return _check_vector(value, n_out, name, scalar_ok=True)


def check_X(value: Any, n: int, name: str = "X") -> np.ndarray:
    """A batch of inputs → C-contiguous float64 (N, n), finite."""
    a = _as_float_array(name, value)
    if a.ndim != 2 or a.shape[1] != n:
        raise ValueError(f"{name} must have shape (N, {n}), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.isfinite(a))[0, 0])
        raise ValueError(f"{name} must be finite, row {bad} is {_fmt(a[bad].tolist())}")
    return np.ascontiguousarray(a)


def check_Y(value: Any, n_out: int, N: int, name: str = "Y") -> np.ndarray:
    """A batch of targets → float64 (N, n_out); (N,) accepted when n_out == 1."""
    a = _as_float_array(name, value)
    if a.ndim == 1 and n_out == 1:
        a = a.reshape(-1, 1)
    if a.shape != (N, n_out):
        raise ValueError(f"{name} must have shape ({N}, {n_out}), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.isfinite(a))[0, 0])
        raise ValueError(f"{name} must be finite, row {bad} is {_fmt(a[bad].tolist())}")
    return np.ascontiguousarray(a)
