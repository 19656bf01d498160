"""Joint-space PD feedback controller, Lonini et al. (2009) eqs. 3.6-3.7.

    τ_FB = K_p (θ_d − θ) + K_d (θ̇_d − θ̇)                                  (eq. 3.6)

The gains printed in eq. 3.7 (from Berniker 2000), K_p = [[20, 40], [40, 50]] N·m/rad and
K_d = [[2, 4], [4, 5]] N·m·s/rad, are indefinite (eigenvalues −7.7 and 77.7; −0.77 and 7.77):
PD control of a two-link arm with them is unstable, so they cannot be what the authors ran.
They are kept in ``GAIN_PRESETS["printed_eq_3_7"]`` for reference; :class:`JointPD` refuses
any gain matrix whose symmetric part is not positive definite.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from motorlearn.control._pd import py_pd_torque as pd_torque

GAIN_PRESETS: dict[str, dict[str, Any]] = {
    "printed_eq_3_7": {
        "Kp": [[20.0, 40.0], [40.0, 50.0]],
        "Kd": [[2.0, 4.0], [4.0, 5.0]],
        "source": "Lonini et al. 2009 eq. 3.7 as printed (from Berniker 2000); INDEFINITE, "
        "refused by JointPD",
    },
    "lonini2009_stable": {
        "Kp": [[20.0, 4.0], [4.0, 50.0]],
        "Kd": [[2.0, 0.4], [0.4, 5.0]],
        "source": "eq. 3.7 with the off-diagonal terms divided by 10 (a plausible typo "
        "reading; positive definite); motorlearn's default",
    },
    "shadmehr1994": {
        "Kp": [[15.0, 6.0], [6.0, 16.0]],
        "Kd": [[2.3, 0.9], [0.9, 2.4]],
        "source": "Shadmehr & Mussa-Ivaldi 1994 joint stiffness K and viscosity V (printed "
        "with negative sign as restoring matrices), N·m/rad and N·m·s/rad",
    },
}
"""Named (K_p [N·m/rad], K_d [N·m·s/rad]) pairs with their source."""


class PositiveDefiniteGain:
    """The declared constraint of a PD gain (eq. 3.6): a finite 2×2 matrix (or a scalar, for
    s·I₂) whose symmetric part is positive definite; ``check`` returns it read-only."""

    def check(self, name: str, value: Any) -> np.ndarray:
        return _gain(name, value)


def _gain(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 2x2 array, got {value!r}") from None
    if arr.ndim == 0:
        arr = float(arr) * np.eye(2)
    if arr.shape != (2, 2) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite 2x2 array, got {value!r}")
    eig = np.linalg.eigvalsh(0.5 * (arr + arr.T))
    if eig.min() <= 0.0:
        raise ValueError(
            f"{name}={arr.tolist()} is not positive definite: the eigenvalues of "
            f"its symmetric part are {eig.tolist()} (PD control with it is "
            "unstable)"
        )
    arr.setflags(write=False)
    return arr


GAIN_CONSTRAINT = PositiveDefiniteGain()
"""The constraint JointPD and the configuration's gains (controller.Kp, Kd, presets) check."""


class JointPD:
    """Joint-space PD controller τ_FB = K_p (θ_d − θ) + K_d (θ̇_d − θ̇) (eq. 3.6).

    Parameters
    ----------
    Kp:
        (2, 2) stiffness gain [N·m/rad] (or a scalar for Kp·I₂).
    Kd:
        (2, 2) damping gain [N·m·s/rad].

    Both must have a positive definite symmetric part (ValueError otherwise, naming the matrix
    and its eigenvalues). The gains are read-only; :meth:`scaled` returns a new controller.
    """

    def __init__(self, Kp: Any, Kd: Any) -> None:
        self.Kp = _gain("Kp", Kp)
        self.Kd = _gain("Kd", Kd)
        self._out = np.zeros(2)

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickling: restore the attributes and make the arrays read-only again."""
        self.__dict__.update(state)
        for name in ("Kp", "Kd"):
            arr = self.__dict__.get(name)
            if isinstance(arr, np.ndarray):
                arr.setflags(write=False)

    @classmethod
    def from_preset(cls, name: str) -> JointPD:
        """A controller from ``GAIN_PRESETS[name]``."""
        if name not in GAIN_PRESETS:
            raise ValueError(
                f"name={name!r} is not a gain preset; choose one of {sorted(GAIN_PRESETS)}"
            )
        g = GAIN_PRESETS[name]
        return cls(g["Kp"], g["Kd"])

    def torque(self, q_d: Any, qd_d: Any, q: Any, qd: Any) -> np.ndarray:
        """τ_FB [N·m] (2,) from desired/actual joint angles [rad] and velocities [rad/s]."""
        args = []
        for label, v in (("q_d", q_d), ("qd_d", qd_d), ("q", q), ("qd", qd)):
            a = np.ascontiguousarray(v, dtype=np.float64)
            if a.shape != (2,):
                raise ValueError(f"{label} must have shape (2,), got {a.shape}")
            args.append(a)
        out = np.empty(2)
        pd_torque(self.Kp, self.Kd, args[0], args[1], args[2], args[3], out)
        return out

    def scaled(self, k: float) -> JointPD:
        """A controller with both gains multiplied by k > 0 (the paper uses ×2 for object 2 and
        ×4 for object 3 during training)."""
        try:
            kf = float(k)
        except (TypeError, ValueError):
            raise ValueError(f"k must be a number, got {k!r}") from None
        if not math.isfinite(kf) or kf <= 0.0:
            raise ValueError(f"k must be finite and > 0, got {k!r}")
        return JointPD(self.Kp * kf, self.Kd * kf)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable configuration."""
        return {"type": "JointPD", "Kp": self.Kp.tolist(), "Kd": self.Kd.tolist()}

    def __repr__(self) -> str:
        return f"JointPD(Kp={self.Kp.tolist()}, Kd={self.Kd.tolist()})"


__all__ = ["GAIN_CONSTRAINT", "GAIN_PRESETS", "JointPD", "pd_torque"]
