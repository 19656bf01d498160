"""Maximum-likelihood fitting of a trial-level model to a per-trial curve (e.g. the adaptation
index measured on channel trials).

Measurement model: the measured value on trial n is the model's motor output plus Gaussian
noise, y_n = x_n(θ) + ε_n, ε_n ~ N(0, σ²), on the trials where a value is given (NaN elsewhere).

- Single-state and two-state models (deterministic): σ is profiled out (σ̂² = RSS/n), so the
  maximum-likelihood θ minimises the residual sum of squares; found by
  ``scipy.optimize.least_squares`` (bounded trust region) from several starting points.
- COIN (stochastic): σ = σ_m (the motor noise, as in the authors' ``objective_COIN``), and the
  likelihood is estimated over ``runs`` independent particle filters, each with its own state
  feedback noise: L(θ) ≈ (1/R) Σ_r Π_n N(y_n; x_n^r(θ), σ_m²). The runs use fixed seeds (common
  random numbers), so the estimate is a deterministic function of θ, minimised by
  ``scipy.optimize.differential_evolution`` (global) or on a grid.

A parameter in ``fixed`` is held at its value and not fitted; naming it in ``params`` too is
refused. Data that cannot inform a fit are refused before it (:class:`ConfigError`): fewer than
two measured trials, measured values without variance, no trial with an error to learn from
(every trial a channel trial, or the perturbation 0 on all others), values beyond
:data:`MAX_ABS`. The result flags (``FitResult.flags``) a fitted parameter that ends at a
bound of its search, or that no start of the search moved (the data do not depend on it).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import optimize

from motorlearn.errors import ConfigError, check_keys
from motorlearn.interrupts import raise_if_interrupted
from motorlearn.memory.coin import COIN
from motorlearn.memory.paradigm import trial_sequence
from motorlearn.memory.state_space import (
    SingleStateModel,
    StateSpaceModel,
    TwoStateModel,
    multi_rate_kernel,
)

__all__ = ["MAX_ABS", "FitResult", "coin_log_likelihood", "fit"]

MAX_ABS = 1e6
"""Largest magnitude accepted in the perturbation and the curve [units of the reference field,
typically ±1]: the models' output is in those units, and larger values overflow the likelihood."""

AT_BOUND = 1e-6
"""A fitted value within this fraction of its search range of a bound is flagged as at it."""

_STATE_SPACE: dict[str, type[StateSpaceModel]] = {"single_state": SingleStateModel,
                                                  "two_state": TwoStateModel}
COIN_DEFAULT_FIT = ("sigma_process_noise",)
"""The COIN parameters fitted when none are named (fitting all thirteen is rarely identifiable)."""


@dataclass(frozen=True)
class FitResult:
    """A maximum-likelihood fit: all parameters (fitted and fixed), which were fitted, the
    log-likelihood at the optimum, the noise s.d. σ [units of the curve], the number of measured
    trials, AIC = 2k − 2 log L and BIC = k log n − 2 log L (k counts σ for the deterministic models).
    ``fixed`` names the parameters held at a value given to the fit; ``flags`` lists, per fitted
    parameter, ``"at_lower_bound"``, ``"at_upper_bound"``, ``"did_not_move"`` (no start of the
    search moved it: the data do not inform it) or ``"no_effect"`` (COIN: the likelihood was
    the same at every value tried)."""

    model: str
    params: dict[str, Any]
    fitted: tuple[str, ...]
    log_likelihood: float
    sigma: float
    n_observations: int
    aic: float
    bic: float
    details: dict[str, Any] = field(default_factory=dict)
    fixed: tuple[str, ...] = ()
    flags: dict[str, list[str]] = field(default_factory=dict)

    def build(self):
        """The model with the fitted parameters."""
        from motorlearn.memory import build_model

        return build_model(self.model, **self.params)

    def to_dict(self) -> dict[str, Any]:
        return {"model": self.model, "params": self.params, "fitted": list(self.fitted),
                "fixed": list(self.fixed), "flags": self.flags,
                "log_likelihood": self.log_likelihood, "sigma": self.sigma,
                "n_observations": self.n_observations, "aic": self.aic, "bic": self.bic,
                "details": self.details}


def _measured(adaptation: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        y = np.asarray(adaptation, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f"adaptation: expected numbers (NaN where not measured), got {adaptation!r}") from None
    if y.shape != (n,):
        raise ConfigError(f"adaptation: expected one value per trial ({n}), got {y.shape[0]}")
    if np.any(np.isinf(y)):
        raise ConfigError("adaptation: must be finite or NaN (not measured), got an infinite value")
    _check_magnitude("adaptation", y)
    obs = np.flatnonzero(~np.isnan(y))
    if obs.size < 2:
        raise ConfigError(f"adaptation: needs at least 2 measured trials, got {obs.size}")
    if np.ptp(y[obs]) == 0.0:
        raise ConfigError(f"adaptation: has no variance (every measured trial is "
                          f"{float(y[obs[0]])!r}); no parameter can be fitted to it")
    return y, obs


def _check_magnitude(name: str, values: np.ndarray) -> None:
    big = np.flatnonzero(np.abs(np.nan_to_num(values)) > MAX_ABS)
    if big.size:
        raise ConfigError(f"{name}: trial {int(big[0]) + 1} is {float(values[big[0]])!r}, beyond "
                          f"±{MAX_ABS:g} (the units of the reference field, typically ±1)")


def _check_informative(seq) -> None:
    """Refuse a paradigm without an error to learn from: every model's output stays at 0."""
    _check_magnitude("perturbation", seq.perturbation)
    if bool(np.all(seq.channel)):
        raise ConfigError("channel: every trial is a channel trial; with no error to learn "
                          "from, no parameter can be fitted")
    if not np.any(seq.perturbation[~seq.channel] != 0.0):
        raise ConfigError("perturbation: is 0 on every trial that is not a channel trial; with "
                          "no error to learn from, no parameter can be fitted")


def _names(model_cls, params: Any, default: tuple[str, ...]) -> tuple[str, ...]:
    declared = {p.name: p for p in model_cls.PARAMETERS}
    names = tuple(default if params is None else params)
    if not names:
        raise ConfigError("params: name at least one parameter to fit")
    if len(set(names)) < len(names):
        twice = next(nm for nm in names if names.count(nm) > 1)
        raise ConfigError(f"params: {twice!r} is named twice")
    for nm in names:
        if nm not in declared:
            raise ConfigError(f"params: unknown parameter {nm!r} of {model_cls.name} (known: {', '.join(declared)})")
        if declared[nm].integer:
            raise ConfigError(f"params: {nm!r} is an integer setting, not a fittable parameter")
    return names


def fit(model: str, adaptation: Any, perturbation: Any, channel: Any = None, cues: Any = None, *,
        params: Any = None, fixed: dict[str, Any] | None = None, bounds: dict[str, tuple[float, float]] | None = None,
        method: str = "differential_evolution", runs: int = 4, seed: int = 0, grid_points: int = 9,
        maxiter: int = 20, popsize: int = 8) -> FitResult:
    """Fit ``model`` ("single_state", "two_state" or "coin") to the per-trial curve ``adaptation``
    on the paradigm (``perturbation``, ``channel``, ``cues``); see the module docstring.

    ``params`` names the parameters to fit (default: all but the fixed ones for the
    state-space models, ``COIN_DEFAULT_FIT`` for COIN); ``fixed`` holds others at a value (a
    parameter cannot be in both); ``bounds`` overrides the declared
    search bounds. COIN only: ``method`` "differential_evolution" or "grid" (``grid_points`` per
    parameter), ``runs`` particle filters per likelihood, ``seed`` their first seed,
    ``maxiter``/``popsize`` of differential evolution.
    """
    seq = trial_sequence(perturbation, channel, cues)
    y, obs = _measured(adaptation, len(seq))
    _check_informative(seq)
    fixed = dict(fixed or {})
    both = [nm for nm in (params or ()) if nm in fixed]
    if both:
        raise ConfigError(f"fix.{both[0]}: is named in params too; a parameter is either "
                          "fitted or fixed")
    if model in _STATE_SPACE:
        return _fit_state_space(_STATE_SPACE[model], seq, y, obs, params, fixed, bounds or {})
    if model == "coin":
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not (
                0 <= seed < 2**32):
            raise ConfigError(f"seed: expected an integer in [0, 2**32), got {seed!r}")
        return _fit_coin(seq, y, obs, params, fixed, bounds or {}, method, runs, seed, grid_points,
                         maxiter, popsize)
    raise ConfigError(f"model: expected one of single_state, two_state, coin, got {model!r}")


def _bounds_of(model_cls, names, bounds) -> list[tuple[float, float]]:
    declared = {p.name: p for p in model_cls.PARAMETERS}
    out = []
    for nm in names:
        lo, hi = bounds.get(nm, declared[nm].bounds)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ConfigError(f"bounds.{nm}: expected finite low < high, got ({lo!r}, {hi!r})")
        out.append((float(lo), float(hi)))
    return out


def _flags(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, names: tuple[str, ...],
           unmoved: np.ndarray | None = None) -> dict[str, list[str]]:
    """Per fitted parameter, whether it ends at a bound or was never moved (see FitResult)."""
    tol = AT_BOUND * (hi - lo)
    flags: dict[str, list[str]] = {}
    for i, nm in enumerate(names):
        f = []
        if x[i] - lo[i] <= tol[i]:
            f.append("at_lower_bound")
        if hi[i] - x[i] <= tol[i]:
            f.append("at_upper_bound")
        if unmoved is not None and unmoved[i]:
            f.append("did_not_move")
        if f:
            flags[nm] = f
    return flags


def _fit_state_space(cls, seq, y, obs, params, fixed, bounds) -> FitResult:
    declared = [p.name for p in cls.PARAMETERS]
    check_keys("fix", fixed, declared, what=f"parameter of {cls.name}")
    free = tuple(nm for nm in declared if nm not in fixed)
    if params is None and not free:
        raise ConfigError(f"fix: every parameter of {cls.name} is fixed; leave one to fit")
    names = _names(cls, params, free)
    base = {p.name: p.check(fixed.get(p.name, p.default), f"{cls.name}.") for p in cls.PARAMETERS}
    bnds = _bounds_of(cls, names, bounds)
    lo = np.array([b[0] for b in bnds])
    hi = np.array([b[1] for b in bnds])
    order = [p.name for p in cls.PARAMETERS]
    k_states = len(cls.STATE_NAMES)
    f, ch = seq.perturbation, seq.channel
    states = np.empty((len(seq), k_states))
    err = np.empty(len(seq))

    def output(theta: np.ndarray) -> np.ndarray:
        p = dict(base)
        p.update(zip(names, theta, strict=True))
        vals = [p[nm] for nm in order]
        A = np.array(vals[0::2])          # (a, b) pairs in declaration order
        B = np.array(vals[1::2])
        return multi_rate_kernel(A, B, np.zeros(k_states), f, ch, states, err)

    def residuals(theta: np.ndarray) -> np.ndarray:
        raise_if_interrupted()  # a Ctrl-C stops the fit between two evaluations
        return output(theta)[obs] - y[obs]

    starts = [np.clip([base[nm] for nm in names], lo, hi)]
    levels = [0.2, 0.5, 0.8]
    for combo in itertools.islice(itertools.product(levels, repeat=len(names)), 27):
        starts.append(lo + np.array(combo) * (hi - lo))
    best = None
    unmoved = np.ones(len(names), dtype=bool)
    for x0 in starts:
        r = optimize.least_squares(residuals, x0, bounds=(lo, hi), method="trf", x_scale="jac",
                                   xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000)
        unmoved &= np.abs(r.x - x0) <= AT_BOUND * (hi - lo)
        if best is None or r.cost < best.cost:
            best = r
    assert best is not None
    theta = best.x
    flags = _flags(theta, lo, hi, names, unmoved)
    p = dict(base)
    p.update({nm: float(v) for nm, v in zip(names, theta, strict=True)})
    pairs = ("a_fast", "b_fast", "a_slow", "b_slow")
    if (cls is TwoStateModel and p["a_fast"] > p["a_slow"]
            and all(nm in names for nm in pairs)):  # the output is symmetric in the states
        p["a_fast"], p["a_slow"] = p["a_slow"], p["a_fast"]
        p["b_fast"], p["b_slow"] = p["b_slow"], p["b_fast"]
        swap = {"a_fast": "a_slow", "a_slow": "a_fast", "b_fast": "b_slow", "b_slow": "b_fast"}
        flags = {swap[nm]: f for nm, f in flags.items()}
    n = obs.size
    rss = float(2.0 * best.cost)
    sigma = float(np.sqrt(max(rss / n, 1e-300)))
    ll = float(-0.5 * n * (np.log(2.0 * np.pi * sigma**2) + 1.0))
    k = len(names) + 1
    return FitResult(cls.name, p, names, ll, sigma, n, 2 * k - 2 * ll, k * np.log(n) - 2 * ll,
                     {"starts": len(starts), "rss": rss}, tuple(nm for nm in declared if nm in fixed),
                     flags)


def coin_log_likelihood(params: dict[str, Any], seq, y: np.ndarray, obs: np.ndarray, runs: int,
                        seed: int) -> float:
    """log (1/R) Σ_r Π_n N(y_n; x_n^r, σ_m²) over ``runs`` particle filters seeded seed, seed+1, …"""
    model = COIN(**params)
    sm = model.params["sigma_motor_noise"]
    lls = np.empty(runs)
    for r in range(runs):
        out = model.simulate(seq.perturbation, seq.channel, seq.cues, seed=seed + r).adaptation
        e = out[obs] - y[obs]
        lls[r] = -0.5 * np.sum(np.log(2.0 * np.pi * sm**2) + (e / sm) ** 2)
    mx = lls.max()
    return float(mx + np.log(np.mean(np.exp(lls - mx))))


def _fit_coin(seq, y, obs, params, fixed, bounds, method, runs, seed, grid_points, maxiter,
              popsize) -> FitResult:
    names = _names(COIN, params, COIN_DEFAULT_FIT)
    if params is None and any(nm in fixed for nm in names):
        raise ConfigError(f"fix: {names[0]} is the parameter coin fits by default; name the "
                          "parameters to fit with params")
    base = COIN(**fixed).params          # validates the fixed values
    bnds = _bounds_of(COIN, names, bounds)
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ConfigError(f"runs: expected an integer >= 1, got {runs!r}")
    cache: dict[tuple[float, ...], float] = {}

    def negll(theta: np.ndarray) -> float:
        raise_if_interrupted()  # a Ctrl-C stops the fit between two evaluations
        key = tuple(float(v) for v in theta)
        if key not in cache:
            p = dict(base)
            p.update(zip(names, key, strict=True))
            cache[key] = -coin_log_likelihood(p, seq, y, obs, runs, seed)
        return cache[key]

    if method == "grid":
        if isinstance(grid_points, bool) or not isinstance(grid_points, int) or grid_points < 2:
            raise ConfigError(f"grid_points: expected an integer >= 2, got {grid_points!r}")
        axes = [np.linspace(lo, hi, grid_points) for lo, hi in bnds]
        best_x, best_v = None, np.inf
        for pt in itertools.product(*axes):
            v = negll(np.array(pt))
            if v < best_v:
                best_x, best_v = np.array(pt), v
        theta, value = best_x, best_v
        details: dict[str, Any] = {"method": "grid", "grid_points": grid_points}
    elif method == "differential_evolution":
        r = optimize.differential_evolution(negll, bnds, maxiter=maxiter, popsize=popsize,
                                            seed=seed, polish=False, tol=1e-6, init="sobol")
        theta, value = r.x, float(r.fun)
        details = {"method": "differential_evolution", "nfev": int(r.nfev), "maxiter": maxiter,
                   "popsize": popsize}
    else:
        raise ConfigError(f"method: expected 'differential_evolution' or 'grid', got {method!r}")
    assert theta is not None
    p = dict(base)
    p.update({nm: float(v) for nm, v in zip(names, theta, strict=True)})
    lo = np.array([b[0] for b in bnds])
    hi = np.array([b[1] for b in bnds])
    flags = _flags(np.asarray(theta, dtype=float), lo, hi, names)
    if len(set(cache.values())) == 1:
        for nm in names:
            flags.setdefault(nm, []).append("no_effect")
    n = obs.size
    ll = -float(value)
    k = len(names)
    details.update({"runs": runs, "seed": seed, "evaluations": len(cache)})
    return FitResult("coin", p, names, ll, float(p["sigma_motor_noise"]), n, 2 * k - 2 * ll,
                     k * np.log(n) - 2 * ll, details, tuple(nm for nm in fixed if nm in p), flags)
