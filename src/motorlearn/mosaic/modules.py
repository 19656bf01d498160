"""MOSAIC modules: paired forward and inverse models, linear in the parameters of arm + object.

Choice of learner (the papers leave it open; Wolpert & Kawato 1998 used linear-in-parameters
"experts", Haruno et al. 2001 linear models of the object dynamics). The rigid-body dynamics
of the two-link arm holding a linear object F = M p̈ + B ṗ + K (p − p0) (Table 1) are linear in
their parameters:

    τ = Y(θ, θ̇, θ̈) π_arm + Jᵀ(θ) (M p̈ + B ṗ + K p − K p0) = Φ(θ, θ̇, θ̈) w        (eq. 2.1)

with π_arm = (a1, a2, a3) the three base inertial parameters of a planar two-link arm
(a1 = I1 + I2 + m1 lc1² + m2 (l1² + lc2²), a2 = m2 l1 lc2, a3 = I2 + m2 lc2²), and M, B, K full
2×2 matrices (so a module can also represent the curl field of eq. 3.2, an antisymmetric B).
Φ is (2, 17): 3 arm columns, 4 + 4 + 4 object columns J[r, k]·(p̈_c, ṗ_c, p_c) and 2 offset
columns J[r, k]. A module can therefore represent arm + any one environment of this study
exactly, and learn it by (weighted) recursive least squares, which converges in a few hundred
samples and has no step size to tune. The modules know the arm's kinematics (link lengths,
shoulder, elbow configuration: a given of MOSAIC, whose modules are built on a body schema)
but not its inertial parameters, nor any object's.

* Inverse model i: τ̂_i = Φ(θ_d, θ̇_d, θ̈_d) w_i^inv on the desired joint trajectory (analytical
  inverse kinematics of the desired Cartesian p, v, a: the first 6 of the loop's 8 inputs; the
  measured force is not an input — in MOSAIC the context comes from the responsibilities).
  Trained by feedback-error learning: weighted RLS towards the loop's pseudo-target
  τ̂_FF(t-1) + τ_FB(t) (eq. 2.5) with weight λ_i, i.e. Δw_i ∝ λ_i Φᵀ(target − τ̂_i).
* Forward model i: the same parameterisation w_i^fwd of the *actual* dynamics predicts the next
  state from the state and the command: θ̈̂_i = I_i(θ)⁻¹ (τ − h_i(θ, θ̇)), where I_i and h_i are
  the parts of Φ w_i^fwd linear in θ̈ and independent of it. Its prediction error is reported
  as the hand acceleration error e_i = J (θ̈ − θ̈̂_i) [m/s²] (the error of the predicted next
  hand velocity divided by dt). It is trained by weighted RLS on the equation error
  τ − Φ(θ, θ̇, θ̈) w_i^fwd (standard rigid-body identification), with weight λ_i.

Per control interval [t-1, t) the torque is constant (zero-order hold), θ̈ is the finite
difference (θ̇_t − θ̇_{t-1})/dt and Φ is evaluated at the interval's mid-point state.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types

from motorlearn.arm.two_link import ARM_KERNELS, ARM_KERNELS_TYPE

N_FEATURES = 17
"""Columns of the regressor Φ (2, 17): arm (3), M (4), B (4), K (4), offset (2)."""

MIN_WEIGHT = 1e-10
"""Responsibilities below this do not train a module (see :func:`weighted_rls_update`)."""

FEATURE_NAMES: tuple[str, ...] = (
    "a1", "a2", "a3",
    "M_xx", "M_xy", "M_yx", "M_yy",
    "B_xx", "B_xy", "B_yx", "B_yy",
    "K_xx", "K_xy", "K_yx", "K_yy",
    "f0_x", "f0_y",
)  # fmt: skip


@njit(cache=True)
def dynamic_features(arm, par, q1, q2, qd1, qd2, qdd1, qdd2, out):
    """Regressor Φ (2, 17) of arm + linear environment at one joint state (see module doc).

    ``arm`` is the arm's entry points (:data:`motorlearn.arm.two_link.ARM_KERNELS`, first-class
    functions); ``par`` is the arm's (10,) parameter array (only the kinematic entries are
    read).
    """
    features_at(arm[0][0](par, q1, q2, qd1, qd2), q2, qd1, qd2, qdd1, qdd2, out)


@njit(cache=True)
def features_at(t, q2, qd1, qd2, qdd1, qdd2, out):
    """:func:`dynamic_features` from the arm's terms ``t`` at (θ, θ̇) (the tuple of
    :func:`motorlearn.arm.two_link.arm_terms_entry`): Φ at several θ̈ from one evaluation."""
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    # arm: tau = Y a, Y (2, 3)
    out[0, 0] = qdd1
    out[0, 1] = 2.0 * c2 * qdd1 + c2 * qdd2 - s2 * (2.0 * qd1 * qd2 + qd2 * qd2)
    out[0, 2] = qdd2
    out[1, 0] = 0.0
    out[1, 1] = c2 * qdd1 + s2 * qd1 * qd1
    out[1, 2] = qdd1 + qdd2
    px, py, j11, j12, j21, j22, d11, d12, d21, d22 = t[0], t[1], t[2], t[3], t[4], t[5], t[6], \
        t[7], t[8], t[9]
    vx = j11 * qd1 + j12 * qd2
    vy = j21 * qd1 + j22 * qd2
    ax = j11 * qdd1 + j12 * qdd2 + d11 * qd1 + d12 * qd2
    ay = j21 * qdd1 + j22 * qdd2 + d21 * qd1 + d22 * qd2
    # Jᵀ e_r, for r = x, y: column r of Jᵀ is row r of J
    jr0 = (j11, j21)  # J[r, 0] for r = x, y
    jr1 = (j12, j22)  # J[r, 1]
    sig_a = (ax, ay)
    sig_v = (vx, vy)
    sig_p = (px, py)
    col = 3
    for sig in (sig_a, sig_v, sig_p):
        for r in range(2):
            for c in range(2):
                out[0, col] = jr0[r] * sig[c]
                out[1, col] = jr1[r] * sig[c]
                col += 1
    for r in range(2):
        out[0, col] = jr0[r]
        out[1, col] = jr1[r]
        col += 1


@njit(cache=True)
def desired_features(arm, par, elbow_sign, x, out) -> bool:
    """Φ on the desired joint trajectory from the model input x = (p_d, v_d, a_d, F) (8,):
    analytical IK, θ̇_d = J⁻¹ v_d, θ̈_d = J⁻¹ (a_d − J̇ θ̇_d). Returns False (and Φ = 0) if p_d
    is unreachable or singular."""
    l1 = par[0]
    l2 = par[1]
    dx = x[0] - par[8]
    dy = x[1] - par[9]
    c2 = (dx * dx + dy * dy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not (-1.0 < c2 < 1.0):
        out[:, :] = 0.0
        return False
    q2 = elbow_sign * math.acos(c2)
    q1 = math.atan2(dy, dx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    t = arm[0][0](par, q1, q2, 0.0, 0.0)
    j11, j12, j21, j22 = t[2], t[3], t[4], t[5]
    det = j11 * j22 - j12 * j21
    if abs(det) < 1e-9:
        out[:, :] = 0.0
        return False
    w1 = (j22 * x[2] - j12 * x[3]) / det
    w2 = (-j21 * x[2] + j11 * x[3]) / det
    t = arm[0][0](par, q1, q2, w1, w2)
    d11, d12, d21, d22 = t[6], t[7], t[8], t[9]
    r1 = x[4] - d11 * w1 - d12 * w2
    r2 = x[5] - d21 * w1 - d22 * w2
    a1 = (j22 * r1 - j12 * r2) / det
    a2 = (-j21 * r1 + j11 * r2) / det
    features_at(t, q2, w1, w2, a1, a2, out)
    return True


@njit(cache=True)
def forward_errors(arm, par, q_prev, qd_prev, q, qd, tau, dt, theta_f, sq_err, phi_act):
    """Forward-model prediction errors of all modules for the interval [t-1, t).

    Writes sq_err (N,) = |e_i|² with e_i = J (θ̈ − θ̈̂_i) the hand-acceleration error [m/s²] of
    module i's prediction, and phi_act (2, P) = Φ at the interval's mid-point with the measured
    θ̈ (the forward models' training regressor). A module whose inertia estimate is singular
    gets an infinite error.
    """
    n_mod, n_par = theta_f.shape
    qm1 = 0.5 * (q_prev[0] + q[0])
    qm2 = 0.5 * (q_prev[1] + q[1])
    wm1 = 0.5 * (qd_prev[0] + qd[0])
    wm2 = 0.5 * (qd_prev[1] + qd[1])
    acc1 = (qd[0] - qd_prev[0]) / dt
    acc2 = (qd[1] - qd_prev[1]) / dt
    phi0 = np.empty((2, n_par))
    phi1 = np.empty((2, n_par))
    phi2 = np.empty((2, n_par))
    t = arm[0][0](par, qm1, qm2, wm1, wm2)
    features_at(t, qm2, wm1, wm2, 0.0, 0.0, phi0)
    features_at(t, qm2, wm1, wm2, 1.0, 0.0, phi1)
    features_at(t, qm2, wm1, wm2, 0.0, 1.0, phi2)
    for r in range(2):
        for k in range(n_par):
            phi1[r, k] -= phi0[r, k]
            phi2[r, k] -= phi0[r, k]
            phi_act[r, k] = phi0[r, k] + acc1 * phi1[r, k] + acc2 * phi2[r, k]
    j11, j12, j21, j22 = t[2], t[3], t[4], t[5]
    for i in range(n_mod):
        # equation error eps = Φ_act w − τ, inertia I = [Φ1 w, Φ2 w]
        e0 = -tau[0]
        e1 = -tau[1]
        i00 = 0.0
        i01 = 0.0
        i10 = 0.0
        i11 = 0.0
        for k in range(n_par):
            w = theta_f[i, k]
            e0 += phi_act[0, k] * w
            e1 += phi_act[1, k] * w
            i00 += phi1[0, k] * w
            i10 += phi1[1, k] * w
            i01 += phi2[0, k] * w
            i11 += phi2[1, k] * w
        det = i00 * i11 - i01 * i10
        if not (abs(det) > 1e-12):
            sq_err[i] = np.inf
            continue
        # θ̈ − θ̈̂ = I⁻¹ (Φ_act w − τ)
        g0 = (i11 * e0 - i01 * e1) / det
        g1 = (-i10 * e0 + i00 * e1) / det
        h0 = j11 * g0 + j12 * g1
        h1 = j21 * g0 + j22 * g1
        sq_err[i] = h0 * h0 + h1 * h1


@njit(cache=True)
def module_outputs(theta, phi, out):
    """out (N, 2) = Φ w_i for every module i."""
    n_mod, n_par = theta.shape
    for i in range(n_mod):
        s0 = 0.0
        s1 = 0.0
        for k in range(n_par):
            s0 += phi[0, k] * theta[i, k]
            s1 += phi[1, k] * theta[i, k]
        out[i, 0] = s0
        out[i, 1] = s1


@njit(cache=True)
def weighted_rls_update(theta, cov, phi, y, weight, forgetting, max_trace):
    """Responsibility-weighted recursive least squares, two outputs sharing one parameter
    vector: minimises Σ_t ρ^(Σ_{s>t} λ_s) λ_t |y_t − Φ_t w|² (Ljung & Söderström 1983 with
    per-sample weights; forgetting is applied in proportion to the weight, so a module that is
    not responsible neither learns nor forgets). In place on theta (P,) and cov (P, P).
    A weight below ``MIN_WEIGHT`` (1e-10) leaves both untouched (its effect would be below
    rounding, and 1/weight would overflow). The covariance trace is capped at ``max_trace`` against
    wind-up in poorly excited directions."""
    if not (weight >= MIN_WEIGHT):
        return
    n_par = theta.shape[0]
    if forgetting < 1.0:
        f = forgetting**weight
        tr = 0.0
        for k in range(n_par):
            tr += cov[k, k]
        if tr / f <= max_trace:
            for a in range(n_par):
                for b in range(n_par):
                    cov[a, b] /= f
    # G = cov Φᵀ (P, 2); S = Φ G + I / weight (2, 2)
    g = np.zeros((n_par, 2))
    for a in range(n_par):
        for b in range(n_par):
            cab = cov[a, b]
            g[a, 0] += cab * phi[0, b]
            g[a, 1] += cab * phi[1, b]
    s00 = 1.0 / weight
    s11 = 1.0 / weight
    s01 = 0.0
    s10 = 0.0
    r0 = y[0]
    r1 = y[1]
    for k in range(n_par):
        s00 += phi[0, k] * g[k, 0]
        s01 += phi[0, k] * g[k, 1]
        s10 += phi[1, k] * g[k, 0]
        s11 += phi[1, k] * g[k, 1]
        r0 -= phi[0, k] * theta[k]
        r1 -= phi[1, k] * theta[k]
    det = s00 * s11 - s01 * s10
    if not (det > 0.0):
        return
    # K = G S⁻¹ (P, 2)
    i00 = s11 / det
    i01 = -s01 / det
    i10 = -s10 / det
    i11 = s00 / det
    kg = np.empty((n_par, 2))
    for a in range(n_par):
        kg[a, 0] = g[a, 0] * i00 + g[a, 1] * i10
        kg[a, 1] = g[a, 0] * i01 + g[a, 1] * i11
        theta[a] += kg[a, 0] * r0 + kg[a, 1] * r1
    # cov -= K Gᵀ (symmetric)
    for a in range(n_par):
        for b in range(a, n_par):
            v = cov[a, b] - (kg[a, 0] * g[b, 0] + kg[a, 1] * g[b, 1])
            cov[a, b] = v
            cov[b, a] = v


_f8 = types.float64
_f8_1 = types.float64[::1]
_f8_2 = types.float64[:, ::1]
FORWARD_ERRORS_SIGNATURE = types.none(ARM_KERNELS_TYPE, _f8_1, _f8_1, _f8_1, _f8_1, _f8_1, _f8_1,
                                      _f8, _f8_2, _f8_1, _f8_2)  # fmt: skip
DESIRED_FEATURES_SIGNATURE = types.boolean(ARM_KERNELS_TYPE, _f8_1, types.int64, _f8_1, _f8_2)
MODULE_OUTPUTS_SIGNATURE = types.none(_f8_2, _f8_2, _f8_2)
WEIGHTED_RLS_SIGNATURE = types.none(_f8_1, _f8_2, _f8_2, _f8_1, _f8, _f8, _f8)


@njit(FORWARD_ERRORS_SIGNATURE, cache=True)
def forward_errors_entry(arm, par, q_prev, qd_prev, q, qd, tau, dt, theta_f, sq_err, phi_act):
    """:func:`forward_errors` with an explicit signature (C-contiguous float64 arrays): the
    entry point other files' kernels call, as a first-class function, so that the modules'
    arithmetic stays in this file's numba cache, which numba invalidates when this file
    changes (a kernel calling it directly would keep a stale copy; see
    :mod:`motorlearn.loop.kernel`)."""
    forward_errors(arm, par, q_prev, qd_prev, q, qd, tau, dt, theta_f, sq_err, phi_act)


@njit(DESIRED_FEATURES_SIGNATURE, cache=True)
def desired_features_entry(arm, par, elbow_sign, x, out):
    """:func:`desired_features` with an explicit signature (see :func:`forward_errors_entry`)."""
    return desired_features(arm, par, elbow_sign, x, out)


@njit(MODULE_OUTPUTS_SIGNATURE, cache=True)
def module_outputs_entry(theta, phi, out):
    """:func:`module_outputs` with an explicit signature (see :func:`forward_errors_entry`)."""
    module_outputs(theta, phi, out)


@njit(WEIGHTED_RLS_SIGNATURE, cache=True)
def weighted_rls_update_entry(theta, cov, phi, y, weight, forgetting, max_trace):
    """:func:`weighted_rls_update` with an explicit signature (see
    :func:`forward_errors_entry`)."""
    weighted_rls_update(theta, cov, phi, y, weight, forgetting, max_trace)


MODULE_KERNELS = ((forward_errors_entry,), (desired_features_entry,), (module_outputs_entry,),
                  (weighted_rls_update_entry,), ARM_KERNELS)  # fmt: skip
"""The modules' entry points and the arm's, passed to MOSAIC's kernels as first-class functions
(1-tuples; see :mod:`motorlearn.loop.kernel`): forward errors, desired features, module
outputs, weighted RLS, then :data:`~motorlearn.arm.two_link.ARM_KERNELS`."""

MODULE_KERNELS_TYPE = types.Tuple((
    *(types.UniTuple(types.FunctionType(sig), 1)
      for sig in (FORWARD_ERRORS_SIGNATURE, DESIRED_FEATURES_SIGNATURE, MODULE_OUTPUTS_SIGNATURE,
                  WEIGHTED_RLS_SIGNATURE)),
    ARM_KERNELS_TYPE,
))  # fmt: skip
"""numba's type of :data:`MODULE_KERNELS`, for explicit signatures that take it."""


def arm_base_parameters(par: np.ndarray) -> np.ndarray:
    """(a1, a2, a3) [kg·m²] of the arm whose (10,) parameter array is ``par`` (module doc)."""
    l1, _l2, lc1, lc2, m1, m2, i1, i2 = (float(v) for v in par[:8])
    return np.array(
        [i1 + i2 + m1 * lc1**2 + m2 * (l1**2 + lc2**2), m2 * l1 * lc2, i2 + m2 * lc2**2]
    )


def environment_parameters(M: np.ndarray, B: np.ndarray, K: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """The 14 environment entries of w for F = M p̈ + B ṗ + K (p − rest): (M, B, K row-major,
    −K·rest)."""
    M, B, K = (np.asarray(a, dtype=np.float64).reshape(2, 2) for a in (M, B, K))
    off = -K @ np.asarray(rest, dtype=np.float64).reshape(2)
    return np.concatenate([M.ravel(), B.ravel(), K.ravel(), off])


class LinearModules:
    """N paired forward/inverse models, each a parameter vector w (17,) with an RLS covariance.

    Parameters
    ----------
    arm_params:
        the arm's (10,) parameter array (``TwoLinkArm.params_array()``); only the kinematics
        (link lengths, shoulder) are used.
    elbow_sign:
        the arm's elbow configuration for the desired inverse kinematics (+1 or −1).
    n_modules:
        N, fixed at construction (MOSAIC's defining limitation).
    rng:
        numpy Generator for the forward models' initial parameters (symmetry breaking).
    init_arm:
        (3,) nominal arm base parameters (a1, a2, a3) [kg·m²] the forward models start from,
        each module's perturbed by a factor uniform in [1 − arm_spread, 1 + arm_spread]; a
        forward model needs a positive-definite inertia to predict at all.
    init_object_range:
        the forward models' initial object M, B, K diagonals are a Latin-hypercube sample of
        [0, this]³ (kg, N·s/m, N/m), one stratum per module; off-diagonals and offsets start at 0. Inverse models start at w = 0
        (PD alone), like LWPR.
    prior_var_forward, prior_var_inverse:
        initial RLS covariance (prior variance of each parameter). Small (1) on purpose: with
        feedback-error learning the target depends on the model's own past output, and an RLS
        that jumps to fit the first samples (prior 100) destabilises the loop.
    forgetting_forward, forgetting_inverse:
        RLS forgetting factors per unit responsibility (1 = none). Forgetting in the forward
        models lets a module re-specialise as the responsibilities sharpen (online EM); the
        inverse models keep all their data by default (forgetting there winds up the covariance
        in poorly excited directions and destabilises feedback-error learning).
    """

    def __init__(
        self,
        arm_params: np.ndarray,
        elbow_sign: int,
        n_modules: int,
        rng: np.random.Generator,
        *,
        init_arm: np.ndarray,
        arm_spread: float = 0.2,
        init_object_range: float = 10.0,
        prior_var_forward: float = 1.0,
        prior_var_inverse: float = 1.0,
        forgetting_forward: float = 1.0,
        forgetting_inverse: float = 1.0,
        max_trace: float = 1e6,
    ) -> None:
        if not (isinstance(n_modules, int | np.integer) and n_modules >= 1):
            raise ValueError(f"n_modules must be an integer >= 1, got {n_modules!r}")
        par = np.asarray(arm_params, dtype=np.float64)
        if par.shape != (10,):
            raise ValueError(f"arm_params must be the arm's (10,) array, got shape {par.shape}")
        if elbow_sign not in (1, -1):
            raise ValueError(f"elbow_sign must be +1 or -1, got {elbow_sign!r}")
        for name, val in (("forgetting_forward", forgetting_forward),
                          ("forgetting_inverse", forgetting_inverse)):
            if not (0.0 < val <= 1.0):
                raise ValueError(f"{name} must be in (0, 1], got {val!r}")
        for name, val in (("prior_var_forward", prior_var_forward),
                          ("prior_var_inverse", prior_var_inverse), ("max_trace", max_trace)):
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be positive, got {val!r}")
        if not (0.0 <= arm_spread < 1.0):
            raise ValueError(f"arm_spread must be in [0, 1), got {arm_spread!r}")
        if not (init_object_range >= 0):
            raise ValueError(f"init_object_range must be >= 0, got {init_object_range!r}")
        n = int(n_modules)
        self.par = par.copy()
        self.elbow_sign = int(elbow_sign)
        self.n_modules = n
        self.forgetting_forward = float(forgetting_forward)
        self.forgetting_inverse = float(forgetting_inverse)
        self.max_trace = float(max_trace)
        init_arm = np.asarray(init_arm, dtype=np.float64).reshape(3)
        self.theta_f = np.zeros((n, N_FEATURES))
        self.theta_f[:, 0:3] = init_arm * rng.uniform(1 - arm_spread, 1 + arm_spread, (n, 3))
        # Latin-hypercube draw over [0, range]³: every stratum of M, B and K is covered by one
        # module, so no module starts far from every context (a plain uniform draw often
        # leaves one module that never wins, a "dead expert")
        diag = np.empty((n, 3))
        for j in range(3):
            diag[:, j] = (rng.permutation(n) + rng.uniform(0.0, 1.0, n)) / n * init_object_range
        for j, base in enumerate((3, 7, 11)):
            self.theta_f[:, base] = diag[:, j]
            self.theta_f[:, base + 3] = diag[:, j]
        self.cov_f = np.tile(np.eye(N_FEATURES) * prior_var_forward, (n, 1, 1))
        self.theta_i = np.zeros((n, N_FEATURES))
        self.cov_i = np.tile(np.eye(N_FEATURES) * prior_var_inverse, (n, 1, 1))

    def learn_forward(self, phi_act: np.ndarray, tau: np.ndarray, weights: np.ndarray) -> None:
        """One weighted RLS step of every forward model on (Φ_act, τ) with weights λ (N,)."""
        for i in range(self.n_modules):
            weighted_rls_update(self.theta_f[i], self.cov_f[i], phi_act, tau, float(weights[i]),
                                self.forgetting_forward, self.max_trace)

    def learn_inverse(self, phi_d: np.ndarray, target: np.ndarray, weights: np.ndarray) -> None:
        """One weighted RLS step of every inverse model towards the FEL target (eq. 2.5)."""
        for i in range(self.n_modules):
            weighted_rls_update(self.theta_i[i], self.cov_i[i], phi_d, target, float(weights[i]),
                                self.forgetting_inverse, self.max_trace)
