"""Velocity-dependent force fields (Lonini et al. 2009, eq. 3.2) and the null field.

Eq. 3.2 prints the force the field applies ON the hand:

    [F_x, F_y]ᵀ_on hand = [[0, B_c], [−B_c, 0]] [ẋ, ẏ]ᵀ,   B_c = 40 N·s/m,

which rotates the velocity by −90°: clockwise (moving forward, +y, the hand is pushed to the
right, +x). In motorlearn's convention F is the force the hand exerts on the environment, so
F = −(that) and the environment's damping matrix is B = [[0, −B_c], [B_c, 0]]; M = K = 0.
The field is skew-symmetric and does no work: Fᵀv = 0.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from motorlearn.constraints import Interval
from motorlearn.environment.base import Environment

_ANY_REAL = Interval(-math.inf, closed="both")


class CurlField(Environment):
    """Clockwise curl field of eq. 3.2 with coefficient ``B_c`` [N·s/m] (default 40).

    Force on the hand [[0, B_c], [−B_c, 0]] v; ``B`` (force by the hand) is its negative.
    A negative B_c gives the counter-clockwise field.
    """

    def __init__(self, B_c: float = 40.0) -> None:
        b = _ANY_REAL.check("B_c", B_c)
        by_hand = np.array([[0.0, -b], [b, 0.0]])  # = −[[0, B_c], [−B_c, 0]]
        super().__init__(0.0, by_hand, 0.0, (0.0, 0.0), name=f"curl field B_c={b:g}")
        self.B_c = b

    def force_on_hand(self, v: Any) -> np.ndarray:
        """The force of eq. 3.2 as printed, applied by the field ON the hand [N] (= −F)."""
        v = np.asarray(v, dtype=np.float64)
        return -(v @ self.B.T)

    def _params(self) -> dict[str, Any]:
        return {"B_c": self.B_c, "direction": "clockwise" if self.B_c >= 0 else "counter-clockwise"}


class NullField(Environment):
    """No environment: F = 0 (M = B = K = 0)."""

    def __init__(self) -> None:
        super().__init__(0.0, 0.0, 0.0, (0.0, 0.0), name="null field")


__all__ = ["CurlField", "NullField"]
