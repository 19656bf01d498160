"""A fixed, exact compensator: the reference against which the measures are checked.

:class:`IdealCompensator` is an :class:`~motorlearn.learning.interface.InverseModel` that never
learns: its feed-forward torque is the exact inverse dynamics of the arm coupled to a given
environment along the desired trajectory,

    τ̂_FF = I(θ_d) θ̈_d + C(θ_d, θ̇_d) θ̇_d + Jᵀ(θ_d) F_env(p_d, ṗ_d, p̈_d)        (eq. 2.1)

(θ_d from the analytical inverse kinematics of the desired hand state). With the environment
the plant really has, PD + this model tracks the desired trajectory up to the zero-order hold;
with the null field it is a subject adapted to the arm alone. It gives the measures their known
answers: an adaptation index of 1 for the compensator of the field and about 0 for the arm
alone, and the mirror-image after-effect of a catch trial.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from motorlearn.learning.interface import InverseModelBase, Step

__all__ = ["IdealCompensator"]


class IdealCompensator(InverseModelBase):
    """Exact inverse dynamics of ``arm`` + ``environment`` along the desired state (no
    learning). ``environment``: an :class:`~motorlearn.environment.Environment` (None: the arm
    alone)."""

    def __init__(self, arm: Any, environment: Any = None) -> None:
        from motorlearn.environment import NullField

        self.arm = arm
        self.environment = environment if environment is not None else NullField()
        self._par = np.ascontiguousarray(arm.params_array(), dtype=float)
        e = self.environment
        self._env = tuple(np.ascontiguousarray(m, dtype=float) for m in (e.M, e.B, e.K, e.rest))
        self._elbow = float(arm.elbow_sign)
        self._p = np.zeros((1, 2))
        self._v = np.zeros((1, 2))
        self._a = np.zeros((1, 2))
        self._q = np.zeros((1, 2))
        self._qd = np.zeros((1, 2))
        self._qdd = np.zeros((1, 2))

    def feedforward(self, step: Step) -> np.ndarray:
        from motorlearn.arm.two_link import joint_trajectory_kernel
        from motorlearn.simulation.plant import inverse_dynamics_batch

        x = step.x
        self._p[0] = x[0:2]
        self._v[0] = x[2:4]
        self._a[0] = x[4:6]
        bad, _ = joint_trajectory_kernel(self._par, self._p, self._v, self._a, self._elbow,
                                         self._q, self._qd, self._qdd)
        if bad >= 0:
            raise ValueError(f"x: desired hand position {x[0:2].tolist()} is out of reach")
        M, B, K, rest = self._env
        return inverse_dynamics_batch(self._par, M, B, K, rest, self._q, self._qd, self._qdd)[0]

    def learn(self, step: Step, target: np.ndarray) -> None:
        """A fixed compensator does not learn."""

    def size(self) -> int:
        return 0
