"""The two-link planar arm of Lonini et al. (2009), eq. 2.1.

    I(θ) θ̈ + C(θ, θ̇) θ̇ = τ − Jᵀ(θ) F                                     (eq. 2.1)

Conventions (all SI units):

* Frame: the shoulder is at ``shoulder`` (default the origin), x to the right, y forward
  (away from the body), in the horizontal plane (no gravity, no joint friction).
* Joint angles: θ₁ is the shoulder angle measured counter-clockwise from the +x axis, θ₂ the
  elbow angle relative to the upper arm (0 = arm straight), counter-clockwise positive. The
  elbow is flexed with θ₂ > 0 for the default ``elbow_sign=+1`` (a right arm seen from above,
  elbow pointing to the right/backward); ``elbow_sign=-1`` chooses the mirror solution of the
  inverse kinematics.
* F is the force the HAND EXERTS ON THE ENVIRONMENT [N]; the arm feels −F, hence "− JᵀF".
  (MotorNet adds Jᵀ·load with load the force applied *to* the hand: load = −F.)

The numerical kernels are C functions (``motorlearn/arm/_kernels.pyx``; other compiled code
cimports them from ``_kernels.pxd``) over the arm's parameters packed in a (10,) float64 array
in the order of :data:`ARM_PARAM_LAYOUT` (see :meth:`TwoLinkArm.params_array`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from motorlearn.arm._kernels import (
    coriolis_batch,
    fk_batch,
    ik_batch,
    inertia_batch,
    jacobian_batch,
    jacobian_dot_batch,
    joint_trajectory_kernel,
)
from motorlearn.arm._kernels import py_arm_coriolis as arm_coriolis
from motorlearn.arm._kernels import py_arm_fk as arm_fk
from motorlearn.arm._kernels import py_arm_inertia as arm_inertia
from motorlearn.arm._kernels import py_arm_jacobian as arm_jacobian
from motorlearn.arm._kernels import py_arm_jacobian_dot as arm_jacobian_dot
from motorlearn.arm._kernels import py_arm_terms as arm_terms

ARM_PARAM_LAYOUT: tuple[str, ...] = (
    "l1",
    "l2",
    "lc1",
    "lc2",
    "m1",
    "m2",
    "I1",
    "I2",
    "shoulder_x",
    "shoulder_y",
)
"""Order of the entries of the (10,) float64 parameter array the kernels take."""


# ----------------------------------------------------------------------------------------------
# Public classes
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ArmParameters:
    """Segment parameters of a two-link arm (SI units).

    Attributes: l1, l2 link lengths [m]; lc1, lc2 distances of each link's centre of mass from
    its proximal joint [m]; m1, m2 masses [kg]; I1, I2 moments of inertia about each link's
    centre of mass, about the vertical axis [kg·m²]; source: where the numbers come from.
    """

    l1: float
    l2: float
    lc1: float
    lc2: float
    m1: float
    m2: float
    I1: float
    I2: float
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        for name in ("l1", "l2", "lc1", "lc2", "m1", "m2", "I1", "I2"):
            value = getattr(self, name)
            try:
                fval = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"ArmParameters.{name} must be a number, got {value!r}") from None
            if not math.isfinite(fval) or fval <= 0.0:
                raise ValueError(f"ArmParameters.{name} must be finite and > 0, got {value!r}")
            object.__setattr__(self, name, fval)
        if self.lc1 > self.l1:
            raise ValueError(f"ArmParameters.lc1={self.lc1} exceeds the link length l1={self.l1}")
        if self.lc2 > self.l2:
            raise ValueError(f"ArmParameters.lc2={self.lc2} exceeds the link length l2={self.l2}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict of the parameters (SI units)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ArmParameters:
        """Inverse of :meth:`to_dict`; unknown keys raise ValueError."""
        known = {"l1", "l2", "lc1", "lc2", "m1", "m2", "I1", "I2", "source"}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"ArmParameters: unknown keys {sorted(unknown)}")
        return cls(**d)


def _as_float_array(name: str, value: Any, last: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a float array, got {value!r}") from None
    if arr.shape[arr.ndim - len(last) :] != last or arr.ndim > len(last) + 1:
        raise ValueError(
            f"{name} must have shape {last} or (N, {', '.join(map(str, last))}), "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


class TwoLinkArm:
    """Two-link planar arm, eq. 2.1: I(θ)θ̈ + C(θ,θ̇)θ̇ = τ − JᵀF (see the module docstring for
    the frame, the joint-angle and the force sign conventions).

    Parameters
    ----------
    params:
        :class:`ArmParameters` or the name of a preset in ``PRESETS`` (default
        ``"shadmehr1994"``).
    shoulder:
        (2,) shoulder position in the workspace frame [m].
    elbow_sign:
        +1 (default): inverse kinematics returns the solution with θ₂ > 0 (elbow flexed
        counter-clockwise, a right arm seen from above); −1 the mirror solution.

    Methods accept one state, shape (2,), or a batch, shape (N, 2), and return matching shapes.
    """

    def __init__(
        self,
        params: ArmParameters | str = "shadmehr1994",
        shoulder: tuple[float, float] | np.ndarray = (0.0, 0.0),
        elbow_sign: int = 1,
    ) -> None:
        if isinstance(params, str):
            from motorlearn.arm.presets import PRESETS

            if params not in PRESETS:
                raise ValueError(
                    f"params={params!r} is not a preset; choose one of {sorted(PRESETS)}"
                )
            params = PRESETS[params]
        if not isinstance(params, ArmParameters):
            raise ValueError(f"params must be ArmParameters or a preset name, got {params!r}")
        sh = _as_float_array("shoulder", shoulder, (2,))
        if sh.ndim != 1:
            raise ValueError(f"shoulder must have shape (2,), got shape {sh.shape}")
        if elbow_sign not in (1, -1):
            raise ValueError(f"elbow_sign must be +1 or -1, got {elbow_sign!r}")
        self.params: ArmParameters = params
        self.shoulder: np.ndarray = sh.copy()
        self.shoulder.setflags(write=False)
        self.elbow_sign: int = int(elbow_sign)
        self._par = np.array(
            [
                params.l1,
                params.l2,
                params.lc1,
                params.lc2,
                params.m1,
                params.m2,
                params.I1,
                params.I2,
                sh[0],
                sh[1],
            ],
            dtype=np.float64,
        )
        self._par.setflags(write=False)

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickling: restore the attributes and make the arrays read-only again."""
        self.__dict__.update(state)
        for name in ("shoulder", "_par"):
            arr = self.__dict__.get(name)
            if isinstance(arr, np.ndarray):
                arr.setflags(write=False)

    # -- configuration ---------------------------------------------------------------------
    def params_array(self) -> np.ndarray:
        """(10,) float64 copy of the parameters in the order of :data:`ARM_PARAM_LAYOUT`,
        for the compiled kernels (e.g. ``motorlearn.simulation.plant.plant_step``)."""
        return self._par.copy()

    @property
    def reach_limits(self) -> tuple[float, float]:
        """(r_min, r_max) = (|l₁ − l₂|, l₁ + l₂) [m]: distances from the shoulder the hand reaches."""
        return abs(self.params.l1 - self.params.l2), self.params.l1 + self.params.l2

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable configuration."""
        return {
            "type": "TwoLinkArm",
            "params": self.params.to_dict(),
            "shoulder": self.shoulder.tolist(),
            "elbow_sign": self.elbow_sign,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TwoLinkArm:
        """Inverse of :meth:`to_dict`."""
        return cls(
            ArmParameters.from_dict(d["params"]),
            shoulder=tuple(d["shoulder"]),
            elbow_sign=int(d.get("elbow_sign", 1)),
        )

    def __repr__(self) -> str:
        return (
            f"TwoLinkArm({self.params!r}, shoulder={tuple(self.shoulder.tolist())}, "
            f"elbow_sign={self.elbow_sign})"
        )

    # -- helpers ---------------------------------------------------------------------------
    @staticmethod
    def _batch(name: str, x: Any) -> tuple[np.ndarray, bool]:
        arr = _as_float_array(name, x, (2,))
        single = arr.ndim == 1
        return np.ascontiguousarray(arr.reshape(-1, 2)), single

    @staticmethod
    def _batch_alike(**arrays: Any) -> tuple[list[np.ndarray], bool]:
        """:meth:`_batch` of each named array; all must have the shape of the first. Returns the
        (N, 2) arrays in the order given and whether the first was a single (2,) vector."""
        out, single = [], False
        for i, (name, x) in enumerate(arrays.items()):
            arr, s = TwoLinkArm._batch(name, x)
            if i == 0:
                single = s
            out.append(arr)
        if any(arr.shape != out[0].shape for arr in out[1:]):
            names = ", ".join(arrays)
            shapes = ", ".join(str(arr.shape) for arr in out)
            raise ValueError(f"{names} must have the same shape, got {shapes}")
        return out, single

    # -- dynamics (eq. 2.1) ----------------------------------------------------------------
    def inertia(self, q: Any) -> np.ndarray:
        """Inertia matrix I(θ) [kg·m²], (2, 2) (or (N, 2, 2)); q joint angles [rad]."""
        qq, single = self._batch("q", q)
        out = inertia_batch(self._par, qq)
        return out[0] if single else out

    def coriolis(self, q: Any, qd: Any) -> np.ndarray:
        """Coriolis/centripetal matrix C(θ, θ̇) [kg·m²/s] such that C θ̇ is the velocity torque
        [N·m] of eq. 2.1; q [rad], qd [rad/s]."""
        (qq, ww), single = self._batch_alike(q=q, qd=qd)
        out = coriolis_batch(self._par, qq, ww)
        return out[0] if single else out

    # -- kinematics ------------------------------------------------------------------------
    def forward_kinematics(self, q: Any) -> np.ndarray:
        """Hand position p [m] at joint angles q [rad]."""
        qq, single = self._batch("q", q)
        out = fk_batch(self._par, qq)
        return out[0] if single else out

    def jacobian(self, q: Any) -> np.ndarray:
        """Hand Jacobian J = ∂p/∂θ [m/rad], (2, 2)."""
        qq, single = self._batch("q", q)
        out = jacobian_batch(self._par, qq)
        return out[0] if single else out

    def jacobian_dot(self, q: Any, qd: Any) -> np.ndarray:
        """Time derivative J̇ [m/(rad·s)] along joint velocities qd [rad/s]."""
        (qq, ww), single = self._batch_alike(q=q, qd=qd)
        out = jacobian_dot_batch(self._par, qq, ww)
        return out[0] if single else out

    def reachable(self, p: Any) -> np.ndarray:
        """Boolean (or (N,) boolean array): is the hand position p [m] reachable."""
        pp, single = self._batch("p", p)
        d = np.hypot(pp[:, 0] - self.shoulder[0], pp[:, 1] - self.shoulder[1])
        rmin, rmax = self.reach_limits
        out = (d >= rmin * (1 - 1e-12)) & (d <= rmax * (1 + 1e-12))
        return out[0] if single else out

    def inverse_kinematics(self, p: Any) -> np.ndarray:
        """Analytical inverse kinematics: joint angles [rad] placing the hand at p [m], with the
        elbow solution chosen by ``elbow_sign`` (θ₂ ∈ [0, π] for +1, θ₁ ∈ (−π, π]).
        Raises ValueError naming p if any position is unreachable."""
        pp, single = self._batch("p", p)
        q = ik_batch(self._par, pp, float(self.elbow_sign))
        bad = np.isnan(q[:, 0])
        if bad.any():
            i = int(np.argmax(bad))
            rmin, rmax = self.reach_limits
            d = float(np.hypot(pp[i, 0] - self.shoulder[0], pp[i, 1] - self.shoulder[1]))
            raise ValueError(
                f"p={pp[i].tolist()} (row {i}) is unreachable: its distance from the "
                f"shoulder {d:.4f} m is outside [{rmin:.4f}, {rmax:.4f}] m"
            )
        return q[0] if single else q

    def hand_state(self, q: Any, qd: Any, qdd: Any = None) -> tuple[np.ndarray, ...]:
        """Hand position p = f(θ) [m], velocity v = J θ̇ [m/s] and, if qdd [rad/s²] is given,
        acceleration a = J θ̈ + J̇ θ̇ [m/s²]."""
        (qq, ww), single = self._batch_alike(q=q, qd=qd)
        p = fk_batch(self._par, qq)
        J = jacobian_batch(self._par, qq)
        v = np.einsum("nij,nj->ni", J, ww)
        res = [p, v]
        if qdd is not None:
            (_, aa), _ = self._batch_alike(q=qq, qdd=qdd)
            Jd = jacobian_dot_batch(self._par, qq, ww)
            res.append(np.einsum("nij,nj->ni", J, aa) + np.einsum("nij,nj->ni", Jd, ww))
        if single:
            res = [r[0] for r in res]
        return tuple(res)

    def joint_trajectory(
        self, p: Any, v: Any, a: Any, singular_tol: float = 1e-2
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired joint trajectory of a desired Cartesian one (each (N, 2), SI units):
        q = IK(p), θ̇ = J⁻¹v, θ̈ = J⁻¹(a − J̇θ̇). Raises ValueError if a position is unreachable
        or the arm comes within |sin θ₂| < ``singular_tol`` of the straight-arm singularity."""
        (pp, vv, aa), _ = self._batch_alike(p=p, v=v, a=a)
        if not (0.0 <= singular_tol < 1.0):
            raise ValueError(f"singular_tol must be in [0, 1), got {singular_tol!r}")
        n = pp.shape[0]
        q = np.empty((n, 2))
        qd = np.empty((n, 2))
        qdd = np.empty((n, 2))
        bad, min_s2 = joint_trajectory_kernel(
            self._par, pp, vv, aa, float(self.elbow_sign), q, qd, qdd
        )
        if bad >= 0:
            self.inverse_kinematics(pp[bad])  # raises with the message naming p
        if min_s2 < singular_tol:
            s2 = np.abs(np.sin(q[:, 1]))
            i = int(np.argmin(s2))
            raise ValueError(
                f"p={pp[i].tolist()} (row {i}) is too close to the singularity: "
                f"|sin θ₂|={s2[i]:.3g} < singular_tol={singular_tol}"
            )
        return q, qd, qdd


__all__ = ["ARM_PARAM_LAYOUT", "ArmParameters", "TwoLinkArm", "arm_coriolis", "arm_fk",
           "arm_inertia", "arm_jacobian", "arm_jacobian_dot", "arm_terms", "ik_batch",
           "joint_trajectory_kernel"]
