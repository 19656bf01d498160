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

Numerical kernels are numba functions over float64 arrays; the arm's parameters are packed in
a (10,) array in the order of :data:`ARM_PARAM_LAYOUT` (see :meth:`TwoLinkArm.params_array`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numba import njit, types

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
# Scalar kernels (shared with the plant integrator in motorlearn.simulation.plant)
# ----------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def arm_fk(par, q1, q2):
    """Hand position (x, y) [m] at joint angles q1, q2 [rad]."""
    c1 = math.cos(q1)
    s1 = math.sin(q1)
    c12 = math.cos(q1 + q2)
    s12 = math.sin(q1 + q2)
    return par[8] + par[0] * c1 + par[1] * c12, par[9] + par[0] * s1 + par[1] * s12


@njit(cache=True, inline="always")
def arm_jacobian(par, q1, q2):
    """Entries (J11, J12, J21, J22) of the hand Jacobian ∂p/∂θ [m/rad]."""
    l1 = par[0]
    l2 = par[1]
    c1 = math.cos(q1)
    s1 = math.sin(q1)
    c12 = math.cos(q1 + q2)
    s12 = math.sin(q1 + q2)
    return -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12


@njit(cache=True, inline="always")
def arm_jacobian_dot(par, q1, q2, qd1, qd2):
    """Entries of dJ/dt [m/(rad·s)] at joint angles q [rad] and velocities qd [rad/s]."""
    l1 = par[0]
    l2 = par[1]
    c1 = math.cos(q1)
    s1 = math.sin(q1)
    c12 = math.cos(q1 + q2)
    s12 = math.sin(q1 + q2)
    w12 = qd1 + qd2
    return (
        -l1 * c1 * qd1 - l2 * c12 * w12,
        -l2 * c12 * w12,
        -l1 * s1 * qd1 - l2 * s12 * w12,
        -l2 * s12 * w12,
    )


@njit(cache=True, inline="always")
def arm_inertia(par, q2):
    """Entries (I11, I12, I22) of the symmetric inertia matrix I(θ) [kg·m²] (eq. 2.1)."""
    l1 = par[0]
    lc1 = par[2]
    lc2 = par[3]
    m1 = par[4]
    m2 = par[5]
    a1 = par[6] + par[7] + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2)
    a2 = m2 * l1 * lc2
    a3 = par[7] + m2 * lc2 * lc2
    c2 = math.cos(q2)
    return a1 + 2.0 * a2 * c2, a3 + a2 * c2, a3


@njit(cache=True, inline="always")
def arm_coriolis(par, q2, qd1, qd2):
    """Entries (C11, C12, C21, C22) of C(θ, θ̇) [kg·m²/s] with C θ̇ the Coriolis/centripetal
    torque (eq. 2.1); this C makes İ − 2C skew-symmetric."""
    h = par[5] * par[0] * par[3] * math.sin(q2)
    return -h * qd2, -h * (qd1 + qd2), h * qd1, 0.0


# ----------------------------------------------------------------------------------------------
# Batch kernels over (N, 2) arrays
# ----------------------------------------------------------------------------------------------
@njit(cache=True)
def fk_batch(par, q):
    out = np.empty((q.shape[0], 2))
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1] = arm_fk(par, q[i, 0], q[i, 1])
    return out


@njit(cache=True)
def jacobian_batch(par, q):
    out = np.empty((q.shape[0], 2, 2))
    for i in range(q.shape[0]):
        out[i, 0, 0], out[i, 0, 1], out[i, 1, 0], out[i, 1, 1] = arm_jacobian(par, q[i, 0], q[i, 1])
    return out


@njit(cache=True)
def jacobian_dot_batch(par, q, qd):
    out = np.empty((q.shape[0], 2, 2))
    for i in range(q.shape[0]):
        j = arm_jacobian_dot(par, q[i, 0], q[i, 1], qd[i, 0], qd[i, 1])
        out[i, 0, 0], out[i, 0, 1], out[i, 1, 0], out[i, 1, 1] = j
    return out


@njit(cache=True)
def inertia_batch(par, q):
    out = np.empty((q.shape[0], 2, 2))
    for i in range(q.shape[0]):
        m11, m12, m22 = arm_inertia(par, q[i, 1])
        out[i, 0, 0] = m11
        out[i, 0, 1] = m12
        out[i, 1, 0] = m12
        out[i, 1, 1] = m22
    return out


@njit(cache=True)
def coriolis_batch(par, q, qd):
    out = np.empty((q.shape[0], 2, 2))
    for i in range(q.shape[0]):
        c = arm_coriolis(par, q[i, 1], qd[i, 0], qd[i, 1])
        out[i, 0, 0], out[i, 0, 1], out[i, 1, 0], out[i, 1, 1] = c
    return out


@njit(cache=True)
def ik_batch(par, p, elbow_sign):
    """Analytical inverse kinematics; rows that are unreachable are NaN."""
    l1 = par[0]
    l2 = par[1]
    out = np.empty((p.shape[0], 2))
    for i in range(p.shape[0]):
        dx = p[i, 0] - par[8]
        dy = p[i, 1] - par[9]
        c2 = (dx * dx + dy * dy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if c2 > 1.0 + 1e-12 or c2 < -1.0 - 1e-12 or not (c2 == c2):
            out[i, 0] = np.nan
            out[i, 1] = np.nan
            continue
        c2 = min(1.0, max(-1.0, c2))
        q2 = elbow_sign * math.acos(c2)
        q1 = math.atan2(dy, dx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        if q1 > math.pi:
            q1 -= 2.0 * math.pi
        elif q1 <= -math.pi:
            q1 += 2.0 * math.pi
        out[i, 0] = q1
        out[i, 1] = q2
    return out


@njit(cache=True)
def joint_trajectory_kernel(par, p, v, a, elbow_sign, q, qd, qdd):
    """Desired joint trajectory from a Cartesian one: q = IK(p), qd = J⁻¹v,
    qdd = J⁻¹(a − J̇ qd). Writes q, qd, qdd (N, 2); returns the index of the first
    unreachable row (or −1) and the minimum |sin θ₂| met (distance from the singularity)."""
    qq = ik_batch(par, p, elbow_sign)
    min_s2 = np.inf
    for i in range(p.shape[0]):
        if qq[i, 0] != qq[i, 0]:
            return i, min_s2
        q1 = qq[i, 0]
        q2 = qq[i, 1]
        s2 = abs(math.sin(q2))
        if s2 < min_s2:
            min_s2 = s2
        j11, j12, j21, j22 = arm_jacobian(par, q1, q2)
        det = j11 * j22 - j12 * j21
        w1 = (j22 * v[i, 0] - j12 * v[i, 1]) / det
        w2 = (-j21 * v[i, 0] + j11 * v[i, 1]) / det
        d11, d12, d21, d22 = arm_jacobian_dot(par, q1, q2, w1, w2)
        r1 = a[i, 0] - d11 * w1 - d12 * w2
        r2 = a[i, 1] - d21 * w1 - d22 * w2
        q[i, 0] = q1
        q[i, 1] = q2
        qd[i, 0] = w1
        qd[i, 1] = w2
        qdd[i, 0] = (j22 * r1 - j12 * r2) / det
        qdd[i, 1] = (-j21 * r1 + j11 * r2) / det
    return -1, min_s2


# ----------------------------------------------------------------------------------------------
# Entry points for other files' kernels (first-class functions)
# ----------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def arm_terms(par, q1, q2, qd1, qd2):
    """Every term of eq. 2.1 at one state: (p_x, p_y, J11, J12, J21, J22, J̇11, J̇12, J̇21, J̇22,
    I11, I12, I22, C11, C12, C21, C22), as :func:`arm_fk`, :func:`arm_jacobian`,
    :func:`arm_jacobian_dot`, :func:`arm_inertia` and :func:`arm_coriolis` return them."""
    px, py = arm_fk(par, q1, q2)
    j11, j12, j21, j22 = arm_jacobian(par, q1, q2)
    d11, d12, d21, d22 = arm_jacobian_dot(par, q1, q2, qd1, qd2)
    i11, i12, i22 = arm_inertia(par, q2)
    c11, c12, c21, c22 = arm_coriolis(par, q2, qd1, qd2)
    return (px, py, j11, j12, j21, j22, d11, d12, d21, d22, i11, i12, i22,
            c11, c12, c21, c22)  # fmt: skip


_f8 = types.float64
ARM_TERMS_SIGNATURE = types.UniTuple(_f8, 17)(types.float64[::1], _f8, _f8, _f8, _f8)
IK_SIGNATURE = types.float64[:, ::1](types.float64[::1], types.float64[:, ::1], _f8)


@njit(ARM_TERMS_SIGNATURE, cache=True)
def arm_terms_entry(par, q1, q2, qd1, qd2):
    """:func:`arm_terms` with an explicit signature ((10,) C-contiguous float64 parameters,
    float64 angles [rad] and velocities [rad/s]): the entry point other files' kernels call,
    as a first-class function. numba caches a kernel together with copies of the kernels it
    calls directly, keyed on its own file only; called through this pointer, the arm's
    arithmetic stays in this file's cache, which numba invalidates when this file changes
    (see :mod:`motorlearn.loop.kernel`). One call computes every term once (the trigonometric
    functions of θ₁ and θ₁ + θ₂ are shared)."""
    return arm_terms(par, q1, q2, qd1, qd2)


@njit(IK_SIGNATURE, cache=True)
def ik_entry(par, p, elbow_sign):
    """:func:`ik_batch` with an explicit signature (see :func:`arm_terms_entry`); the elbow
    sign ±1 is a float64 (the product with it rounds as with an integer)."""
    return ik_batch(par, p, elbow_sign)


ARM_KERNELS = ((arm_terms_entry,), (ik_entry,))
"""The arm's entry points, passed to other files' kernels as first-class functions (1-tuples:
numba types a 1-tuple of an explicitly typed function as a first-class function):
``arm_kernels[0][0]`` is :func:`arm_terms_entry`, ``arm_kernels[1][0]`` :func:`ik_entry`."""

warnings.filterwarnings("ignore", message="First-class function type", module="numba")
ARM_KERNELS_TYPE = types.Tuple((types.UniTuple(types.FunctionType(ARM_TERMS_SIGNATURE), 1),
                                types.UniTuple(types.FunctionType(IK_SIGNATURE), 1)))  # fmt: skip
"""numba's type of :data:`ARM_KERNELS` (``numba.typeof(ARM_KERNELS)``), for explicit
signatures that take it."""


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


__all__ = ["ARM_KERNELS", "ARM_KERNELS_TYPE", "ARM_PARAM_LAYOUT", "ArmParameters", "TwoLinkArm",
           "arm_terms_entry", "ik_entry"]
