"""Linear state-space models of trial-by-trial adaptation: single-state and two-state.

Single state (Thoroughman & Shadmehr 2000):

    x_n = output before trial n;  e_n = f_n − x_n;  x_{n+1} = a x_n + b e_n

Two state (Smith, Ghazizadeh & Shadmehr 2006, PLoS Biol 4:e179, eqs. 1-2 of the model):

    x_n = x_f + x_s
    e_n = f_n − x_n on field trials, e_n = 0 on channel (error-clamp) trials
    x_f ← a_f x_f + b_f e_n;   x_s ← a_s x_s + b_s e_n

with a_f < a_s and b_f > b_s (a fast process that learns and forgets quickly, a slow one that
learns and forgets slowly). A null-field trial is a field trial with f_n = 0 (e_n = −x_n).

Both are one kernel, :func:`multi_rate_kernel`, over k parallel states sharing one error.

A break of n trials without movement (:meth:`StateSpaceModel.rest`; a paradigm's
``rest_before`` of T seconds is n = round(T / inter-trial interval)) decays each state as n
trials without error would: x_i ← a_i^n x_i, the error-clamp update above (e_n = 0) applied n
times. (choice) Retention is taken to act per unit of time at the trial rate, so a break of
n trial intervals decays as much as n error-clamp trials; each state then has the time
constant τ_i = −ITI / ln a_i (two-state defaults at a 2-s interval: 24 s fast, 8.3 min slow).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from motorlearn.memory._multi_rate import multi_rate_kernel
from motorlearn.memory._params import Param, check_params, check_rest_trials
from motorlearn.memory.paradigm import trial_sequence
from motorlearn.memory.results import MemoryResult

__all__ = ["SingleStateModel", "StateSpaceModel", "TwoStateModel", "multi_rate_kernel"]


class StateSpaceModel:
    """Base of the linear models: parameters declared in ``PARAMETERS``; online and batch use.

    Online (for the arm): :meth:`reset`, then per trial :meth:`predict` (the output before the
    trial) and :meth:`update` (with the trial's perturbation, or as a channel trial).
    """

    name: ClassVar[str] = ""
    label: ClassVar[str] = ""
    """How reports name the model."""
    PARAMETERS: ClassVar[tuple[Param, ...]] = ()
    STATE_NAMES: ClassVar[tuple[str, ...]] = ()

    def __init__(self, **params: Any) -> None:
        self.params = check_params(self.PARAMETERS, params, f"{self.name}.")
        self._check_order()
        self.reset()

    def _check_order(self) -> None:
        """Constraints between parameters (none by default)."""

    # -- the rates as arrays ----------------------------------------------------------------
    def rates(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B): (k,) retention and learning rates, in the order of ``STATE_NAMES``."""
        raise NotImplementedError

    # -- online -----------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """States to zero (``seed`` is accepted for a common interface; the model is deterministic)."""
        self.x = np.zeros(len(self.STATE_NAMES))

    def predict(self, cue: int | None = None) -> float:
        """The motor output x_n before the trial (the sum of the states)."""
        return float(self.x.sum())

    def rest(self, trials: int) -> None:
        """A break of ``trials`` trials without movement: no error, so each state decays by
        its retention, x_i ← a_i^n x_i (the module docstring)."""
        n = check_rest_trials(trials)
        A, _ = self.rates()
        self.x = A ** float(n) * self.x

    def update(self, perturbation: float, channel: bool = False, cue: int | None = None) -> float:
        """One trial: e = f − x (0 on a channel trial), then each state x_i ← a_i x_i + b_i e.
        Returns e."""
        A, B = self.rates()
        e = 0.0 if channel else float(perturbation) - float(self.x.sum())
        self.x = A * self.x + B * e
        return e

    # -- batch ------------------------------------------------------------------------------
    def simulate(self, perturbation: Any, channel: Any = None, cues: Any = None,
                 seed: int | None = None) -> MemoryResult:
        """Run the paradigm from zero states; ``cues`` are validated and ignored (these models
        have no contexts); ``seed`` is accepted and unused (deterministic)."""
        seq = trial_sequence(perturbation, channel, cues)
        A, B = self.rates()
        n = len(seq)
        states = np.empty((n, A.shape[0]))
        err = np.empty(n)
        out = multi_rate_kernel(A, B, np.zeros(A.shape[0]), seq.perturbation, seq.channel, states, err)
        return MemoryResult(adaptation=out, states=states, error=err, model=self.to_dict())

    def to_dict(self) -> dict[str, Any]:
        return {"model": self.name, **self.params}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"


class SingleStateModel(StateSpaceModel):
    """Single-state model x_{n+1} = a x_n + b e_n (Thoroughman & Shadmehr 2000).

    Defaults a = 0.99, b = 0.013: a choice of this library (the values teaching
    re-implementations of Smith et al. 2006 pair with the two-state model; no paper fixes them).
    """

    name = "single_state"
    label = "single-state model"
    PARAMETERS = (
        Param("a", 0.99, 0.0, 1.0, "retention factor per trial [1]"),
        Param("b", 0.013, 0.0, 1.0, "learning rate per trial [1]"),
    )
    STATE_NAMES = ("x",)

    def __init__(self, a: float = 0.99, b: float = 0.013) -> None:
        super().__init__(a=a, b=b)

    def rates(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([self.params["a"]]), np.array([self.params["b"]])


class TwoStateModel(StateSpaceModel):
    """Two-state model of Smith, Ghazizadeh & Shadmehr (2006); see the module docstring.

    Defaults (a_f, b_f, a_s, b_s) = (0.92, 0.03, 0.996, 0.004): the values that public
    re-implementations of Smith et al.'s (2006) spontaneous-recovery simulation use (not read in
    the paper's own text here). Requires a_fast < a_slow and b_fast > b_slow (the paper's
    constraint on the two processes).
    """

    name = "two_state"
    label = "two-state model"
    PARAMETERS = (
        Param("a_fast", 0.92, 0.0, 1.0, "retention of the fast process per trial [1]"),
        Param("b_fast", 0.03, 0.0, 1.0, "learning rate of the fast process per trial [1]"),
        Param("a_slow", 0.996, 0.0, 1.0, "retention of the slow process per trial [1]"),
        Param("b_slow", 0.004, 0.0, 1.0, "learning rate of the slow process per trial [1]"),
    )
    STATE_NAMES = ("x_fast", "x_slow")

    def __init__(self, a_fast: float = 0.92, b_fast: float = 0.03, a_slow: float = 0.996,
                 b_slow: float = 0.004) -> None:
        super().__init__(a_fast=a_fast, b_fast=b_fast, a_slow=a_slow, b_slow=b_slow)

    def _check_order(self) -> None:
        from motorlearn.errors import ConfigError

        p = self.params
        if not p["a_fast"] < p["a_slow"]:
            raise ConfigError(f"two_state.a_fast: must be < a_slow = {p['a_slow']!r}, got {p['a_fast']!r}")
        if not p["b_fast"] > p["b_slow"]:
            raise ConfigError(f"two_state.b_fast: must be > b_slow = {p['b_slow']!r}, got {p['b_fast']!r}")

    def rates(self) -> tuple[np.ndarray, np.ndarray]:
        p = self.params
        return np.array([p["a_fast"], p["a_slow"]]), np.array([p["b_fast"], p["b_slow"]])
