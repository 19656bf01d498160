"""Parameter declarations: each model lists its parameters once, with bounds and meaning; the
constructor, the fitting code and the command line all read the same declaration."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from motorlearn.errors import ConfigError, check_keys

__all__ = ["Param", "check_params", "check_rest_trials"]


@dataclass(frozen=True)
class Param:
    """One model parameter: ``low`` ≤ value ≤ ``high`` (strict where ``open_low``/``open_high``),
    ``default``, the ``fit_bounds`` a fit searches within, and a one-line ``doc`` with units."""

    name: str
    default: float
    low: float
    high: float
    doc: str
    open_low: bool = False
    open_high: bool = False
    fit_bounds: tuple[float, float] | None = None
    integer: bool = False

    def check(self, value: Any, prefix: str = "") -> float:
        """The value as a float (int if ``integer``), or a ConfigError naming the parameter."""
        key = f"{prefix}{self.name}"
        if isinstance(value, bool):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{key}: expected a number, got {value!r}") from None
        if not math.isfinite(v):
            raise ConfigError(f"{key}: must be finite, got {value!r}")
        if self.integer and v != round(v):
            raise ConfigError(f"{key}: must be an integer, got {value!r}")
        too_low = v <= self.low if self.open_low else v < self.low
        too_high = v >= self.high if self.open_high else v > self.high
        if too_low or too_high:
            lo = "(" if self.open_low else "["
            hi = ")" if self.open_high else "]"
            raise ConfigError(f"{key}: must be in {lo}{self.low:g}, {self.high:g}{hi}, got {value!r}")
        return round(v) if self.integer else v

    @property
    def bounds(self) -> tuple[float, float]:
        """Bounds for fitting: ``fit_bounds`` or the declared range."""
        return self.fit_bounds if self.fit_bounds is not None else (self.low, self.high)


def check_params(declared: tuple[Param, ...], given: dict[str, Any], prefix: str) -> dict[str, Any]:
    """Validate ``given`` against ``declared`` (unknown names refused) and fill in defaults."""
    names = {p.name for p in declared}
    check_keys(prefix.rstrip("."), given, names, what="parameter")
    return {p.name: p.check(given.get(p.name, p.default), prefix) for p in declared}


def check_rest_trials(trials: Any) -> int:
    """The length of a break in trials without movement: an integer >= 0 (ConfigError)."""
    if isinstance(trials, bool) or not isinstance(trials, int | np.integer) or trials < 0:
        raise ConfigError(f"trials: expected an integer >= 0 (trials without movement), "
                          f"got {trials!r}")
    return int(trials)
