"""Parameter constraints, declared once and checked everywhere from the declaration.

Modelled on scikit-learn's ``_parameter_constraints``: a table maps each parameter's name to
a constraint object; the estimator (or class) checks its arguments against the table, and the
configuration derives its section's checks from the same table, so that every bound is written
once. ``check(name, value)`` returns the value converted for use and raises ``ValueError``
naming the parameter and the value; callers that read a configuration re-raise it as a
:class:`~motorlearn.errors.ConfigError` under the key's full name.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Boolean", "Integer", "Interval", "Options", "Param", "Widths", "fmt"]


def fmt(value: Any) -> str:
    """``repr(value)``, shortened to 200 characters."""
    r = repr(value)
    return r if len(r) <= 200 else r[:200] + "..."


@dataclass(frozen=True)
class Interval:
    """A finite real number in [low, high] with the ends open or closed as in scikit-learn:
    ``closed`` is "left", "right", "both" or "neither"."""

    low: float
    high: float = math.inf
    closed: str = "neither"

    def check(self, name: str, value: Any) -> float:
        if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
            raise ValueError(f"{name} must be a real number, got {fmt(value)}")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {fmt(value)}")
        low_open = self.closed in ("right", "neither")
        high_open = self.closed in ("left", "neither") and math.isfinite(self.high)
        lo_ok = v > self.low if low_open else v >= self.low
        hi_ok = v < self.high if high_open else v <= self.high
        if not (lo_ok and hi_ok):
            raise ValueError(f"{name} must be in {self}, got {fmt(value)}")
        return v

    def __str__(self) -> str:
        lb = "(" if self.closed in ("right", "neither") else "["
        rb = ")" if self.closed in ("left", "neither") and math.isfinite(self.high) else "]"
        return f"{lb}{self.low}, {self.high}{rb}"


@dataclass(frozen=True)
class Integer:
    """A Python or numpy integer ≥ ``minimum`` (bool refused)."""

    minimum: int = 1

    def check(self, name: str, value: Any) -> int:
        if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral) or (
                int(value) < self.minimum):  # fmt: skip
            raise ValueError(f"{name} must be an integer >= {self.minimum}, got {fmt(value)}")
        return int(value)


@dataclass(frozen=True)
class Boolean:
    """True or False (also numpy bools and the integers 0 and 1)."""

    def check(self, name: str, value: Any) -> bool:
        if isinstance(value, bool | np.bool_):
            return bool(value)
        if isinstance(value, numbers.Integral) and int(value) in (0, 1):
            return bool(value)
        raise ValueError(f"{name} must be a bool, got {fmt(value)}")


@dataclass(frozen=True)
class Options:
    """One of a set of strings (compared ignoring case when ``ignore_case``)."""

    values: tuple[str, ...]
    ignore_case: bool = False

    def check(self, name: str, value: Any) -> str:
        v = value.lower() if self.ignore_case and isinstance(value, str) else value
        if not isinstance(v, str) or v not in self.values:
            choices = " or ".join(repr(x) for x in self.values)
            raise ValueError(f"{name} must be {choices}, got {fmt(value)}")
        return v


@dataclass(frozen=True)
class Widths:
    """A non-empty list of positive integers (layer widths); returned as a tuple."""

    def check(self, name: str, value: Any) -> tuple[int, ...]:
        if (not isinstance(value, list | tuple) or not value
                or not all(isinstance(x, int) and not isinstance(x, bool) and x > 0
                           for x in value)):
            raise ValueError(f"{name}: expected a list of positive layer widths, "
                             f"got {fmt(value)}")
        return tuple(value)


@dataclass(frozen=True)
class Param:
    """One declared parameter of a model: its ``name`` (the key of the model's configuration
    table and of its constructor), ``default``, ``constraint`` (an object with
    ``check(name, value)``, as the ones above; None: the constructor checks it), ``unit``
    and a one-line ``doc``."""

    name: str
    default: Any = None
    """None: the constructor's default."""
    constraint: Any = None
    unit: str = ""
    doc: str = ""

    def check(self, value: Any, prefix: str = "") -> Any:
        """``value`` checked and converted; ValueError naming ``prefix + name`` otherwise."""
        if self.constraint is None:
            return value
        return self.constraint.check(f"{prefix}{self.name}", value)
