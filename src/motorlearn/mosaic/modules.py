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

The kernels are compiled (``_modules.pyx``; C functions in ``_modules.pxd`` for the learners'
kernels) over the arm's (``motorlearn.arm._kernels``).
"""

from __future__ import annotations

import numpy as np

from motorlearn.mosaic._modules import (
    desired_features,
    dynamic_features,
    forward_errors,
    module_outputs,
    weighted_rls_update,
)

__all__ = ["FEATURE_NAMES", "MIN_WEIGHT", "N_FEATURES", "LinearModules", "arm_base_parameters",
           "desired_features", "dynamic_features", "environment_parameters", "forward_errors",
           "module_outputs", "weighted_rls_update"]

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
