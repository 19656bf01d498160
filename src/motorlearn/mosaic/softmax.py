"""Soft-max MOSAIC (Wolpert & Kawato 1998), an :class:`InverseModel` for the simulation loop.

At every control step t, for N modules (N fixed at construction):

    l_i(t) ∝ exp(−|e_i(t)|² / 2σ²)            likelihood of module i's forward prediction error
    λ_i(t) = π_i(t) l_i(t) / Σ_j π_j(t) l_j(t) responsibility (soft-max with prior π)
    τ̂_FF(t) = Σ_i λ_i(t) τ̂_i(t)                the loop adds the PD feedback τ_FB

and every module learns in proportion to λ_i (forward model on the observed transition,
inverse model by feedback-error learning, eq. 2.5). e_i is the error of module i's prediction
of the hand's motion over the last control interval (see :mod:`motorlearn.mosaic.modules`).

The prior π comes from a "responsibility predictor". The original soft-max MOSAIC uses
contextual cues; the loop gives none, so the predictor here is temporal only:
π(t) = (1 − κ) λ(t−1) + κ/N with ``prior_mixing`` κ; κ = 1 (default) is the memoryless soft-max
of Wolpert & Kawato (1998). HMM-MOSAIC (:mod:`motorlearn.mosaic.hmm_mosaic`) replaces it by
an HMM.

σ: ``sigma_mode="fixed"`` keeps σ; ``"online"`` (default) tracks the responsibility-weighted
mean squared prediction error, σ² ← (1 − η) σ² + η Σ_i λ_i |e_i|² / d (the online form of the
EM estimate that HMM-MOSAIC computes in batch), floored at ``sigma_min``. A fixed small σ from
the start makes the first module to predict slightly better take everything before any
module has learned; a σ that follows the errors anneals the competition as the forward models
improve (HMM-MOSAIC learns σ by EM, Haruno et al. 2001; this is its online counterpart).

Dead modules (optional, ``revive_window`` > 0): competitive learning from a poor start can
leave a module that never wins anything while another module averages two contexts (EM's
classic local optimum). Every ``revive_window`` learned transitions, a module whose mean
responsibility over its whole life (since its initialisation, at least ``revive_window``
transitions) is below ``revive_usage`` is re-initialised as a split of the module with the
largest responsibility-weighted prediction error: both get the donor's parameters with
opposite relative perturbations ±``revive_spread`` of the object terms and a fresh forward
covariance (split-and-merge EM, Ueda et al. 2000). This keeps the number of modules fixed —
it only recycles an unused one. Off by default (the plain algorithm).

Compiled. Every step runs in the learner's two functions of the C contract
(``motorlearn/learning/contract.h``, in ``_softmax.pyx``), over arrays the class owns
(:meth:`SoftmaxMOSAIC.kernel_state`); the Python methods :meth:`~SoftmaxMOSAIC.feedforward` and
:meth:`~SoftmaxMOSAIC.learn` call the same functions, and the control loop calls them through
their addresses (:meth:`~SoftmaxMOSAIC.compiled_learner`), so both paths do the same
arithmetic. What needs Python — the dead-module check every ``revive_window`` transitions (a
random split) and HMM-MOSAIC's Baum-Welch every ``em_window`` errors — is a service: the learn
function returns ``LEARN_GROW`` before changing anything, the loop calls the learner's
``grow()``, which runs that part of the update in Python (:meth:`SoftmaxMOSAIC.prepare_learn`),
and the learn function then completes the update.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from motorlearn.constraints import Interval, Param
from motorlearn.learning.compiled import CompiledLearner, cached_kernels, finite_step_row, step_row
from motorlearn.learning.interface import InverseModelBase, Step
from motorlearn.mosaic._softmax import (  # the state's layouts
    F_FORGET_F,
    F_FORGET_I,
    F_KAPPA,
    F_MAX_TRACE,
    F_SIGMA2,
    F_SIGMA_MIN2,
    F_SIGMA_RATE,
    I_ELBOW,
    I_FWD_PENDING,
    I_FWD_VALID,
    I_HAS_PREV,
    I_N_BUFFERED,
    I_N_RECENT,
    I_N_SEEN,
    I_NEXT_CHECK,
    I_PREPARED,
    I_REVIVE_WINDOW,
    I_SIGMA_ONLINE,
    I_USE_HMM,
    N_F,
    N_I,
    MosaicKernels,
)
from motorlearn.mosaic.modules import N_FEATURES, LinearModules, arm_base_parameters

# --------------------------------------------------------------------------- compiled learner
# the learner's state (:meth:`SoftmaxMOSAIC.kernel_state`; the F_* and I_* layouts are
# ``_softmax.pyx``'s): par (10,), theta_f (N, 17), cov_f
# (N, 17, 17), theta_i, cov_i, log_transmat (N, N), λ (N,), sq_err (N,), Φ_act (2, 17), Φ_d,
# module commands (N, 2), τ̂_FF (2,), q_prev (2,), q̇_prev (2,), τ_act (2,), Φ scratch, the
# float parameters (F_*), the integer flags and counters (I_*), the lifetime responsibility
# mass (N,), the window's weighted errors (N,), HMM-MOSAIC's errors since the last learn
# (em_window, N) and its Baum-Welch window (em_window, N) (0 rows for soft-max MOSAIC)


def _arm_arrays(arm: object) -> tuple[np.ndarray, int]:
    try:
        par = np.asarray(arm.params_array(), dtype=np.float64)  # type: ignore[attr-defined]
        elbow = int(arm.elbow_sign)  # type: ignore[attr-defined]
    except AttributeError:
        raise ValueError(f"arm must be a TwoLinkArm, got {arm!r}") from None
    return par, elbow


_REAL = Interval(-math.inf)
"""A finite real number (the range is the constructor's check)."""


class SoftmaxMOSAIC(InverseModelBase):
    """Soft-max MOSAIC with N linear-in-parameters modules (see the module docstring).

    Parameters
    ----------
    arm:
        the :class:`~motorlearn.arm.TwoLinkArm` (its kinematics are known to the modules).
    n_modules:
        N ≥ 1, fixed.
    seed:
        seed of the forward models' random initial parameters.
    sigma:
        initial (or fixed) σ of the likelihood [m/s², hand-acceleration prediction error].
    sigma_mode:
        "online" (default) or "fixed".
    sigma_rate:
        η of the online σ² estimate, per learning step.
    sigma_min:
        floor of σ [m/s²] (the simulation is noise-free: without it σ → 0).
    prior_mixing:
        κ in [0, 1] of the temporal responsibility predictor (1 = uniform prior).
    init_arm:
        nominal arm base parameters (a1, a2, a3) [kg·m²] the forward models start from
        (default: the arm's own, perturbed per module by ``arm_spread``).
    revive_window:
        learned transitions between dead-module checks (0: never; see the module docstring).
    revive_usage:
        mean lifetime responsibility (a fraction in [0, 1)) below which a module is dead.
    revive_spread:
        relative perturbation (fraction in [0, 1)) of the object terms when a dead module is
        re-seeded as a split of the worst-explaining one.
    **module_kwargs:
        passed to :class:`~motorlearn.mosaic.modules.LinearModules` (arm_spread,
        init_object_range, prior_var_forward, prior_var_inverse, forgetting_forward, forgetting_inverse,
        max_trace).
    """

    reports_responsibilities = True
    name = "mosaic3"
    label = "MOSAIC, 3 modules"
    short = "MOSAIC"
    table = "mosaic"
    aliases = ("mosaic",)
    step_cost_s = 40e-6
    n_modules_default: ClassVar[int] = 3
    """N of the registered architecture (:meth:`from_protocol`)."""
    # the modules' parameters are LinearModules' keywords: a real number here, their ranges
    # checked by LinearModules
    parameters = (
        Param("sigma", unit="m/s²", doc="initial (or fixed) σ of the likelihood"),
        Param("sigma_mode", doc='"online" or "fixed"'),
        Param("sigma_rate", doc="η of the online σ² estimate, per learning step"),
        Param("sigma_min", unit="m/s²", doc="floor of σ"),
        Param("prior_mixing", doc="κ in [0, 1] of the temporal responsibility predictor"),
        Param("arm_spread", constraint=_REAL, doc="relative spread of the modules' initial arm parameters"),
        Param("init_object_range", constraint=_REAL, doc="range of the modules' initial object terms"),
        Param("prior_var_forward", constraint=_REAL, doc="prior variance of the forward models' parameters"),
        Param("prior_var_inverse", constraint=_REAL, doc="prior variance of the inverse models' parameters"),
        Param("forgetting_forward", constraint=_REAL, doc="forgetting factor of the forward models"),
        Param("forgetting_inverse", constraint=_REAL, doc="forgetting factor of the inverse models"),
        Param("max_trace", constraint=_REAL, doc="cap of the trace of the parameters' covariance"),
        Param("revive_window", doc="learned transitions between dead-module checks (0: never)"),
        Param("revive_usage", doc="mean responsibility below which a module is dead"),
        Param("revive_spread", doc="relative perturbation of a re-seeded module"),
    )

    use_hmm = False

    @classmethod
    def from_protocol(cls, protocol: Any, params: Mapping[str, Any], seed: int) -> Any:
        """N = :attr:`n_modules_default` modules on the protocol's arm."""
        from motorlearn.arm import TwoLinkArm

        arm = TwoLinkArm(protocol.arm.preset, shoulder=protocol.arm.shoulder)
        return cls(arm, cls.n_modules_default, seed=seed, **params)

    def __init__(
        self,
        arm: object,
        n_modules: int = 3,
        *,
        seed: int = 0,
        sigma: float = 1.0,
        sigma_mode: str = "online",
        sigma_rate: float = 1e-3,
        sigma_min: float = 1e-3,
        prior_mixing: float = 1.0,
        init_arm: np.ndarray | None = None,
        revive_window: int = 0,
        revive_usage: float = 0.02,
        revive_spread: float = 0.2,
        **module_kwargs: float,
    ) -> None:
        par, elbow = _arm_arrays(arm)
        if not (np.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be positive, got {sigma!r}")
        if sigma_mode not in ("online", "fixed"):
            raise ValueError(f"sigma_mode must be 'online' or 'fixed', got {sigma_mode!r}")
        if not (0.0 < sigma_rate <= 1.0):
            raise ValueError(f"sigma_rate must be in (0, 1], got {sigma_rate!r}")
        if not (np.isfinite(sigma_min) and 0 < sigma_min <= sigma):
            raise ValueError(f"sigma_min must be in (0, sigma={sigma}], got {sigma_min!r}")
        if not (0.0 <= prior_mixing <= 1.0):
            raise ValueError(f"prior_mixing must be in [0, 1], got {prior_mixing!r}")
        if not (isinstance(revive_window, int) and revive_window >= 0):
            raise ValueError(f"revive_window must be an integer >= 0, got {revive_window!r}")
        if not (0.0 <= revive_usage < 1.0):
            raise ValueError(f"revive_usage must be in [0, 1), got {revive_usage!r}")
        if not (0.0 <= revive_spread < 1.0):
            raise ValueError(f"revive_spread must be in [0, 1), got {revive_spread!r}")
        self._fpar = np.zeros(N_F)
        self._ipar = np.zeros(N_I, dtype=np.int64)
        self._kernels_cache: MosaicKernels | None = None
        rng = np.random.default_rng(seed)
        self._rng = rng
        self._prior_var_forward = float(module_kwargs.get("prior_var_forward", 1.0))
        if init_arm is None:
            init_arm = arm_base_parameters(par)
        self.modules = LinearModules(par, elbow, n_modules, rng, init_arm=init_arm,
                                     **module_kwargs)  # type: ignore[arg-type]
        self.n_modules = self.modules.n_modules
        self.sigma2 = float(sigma) ** 2
        self.sigma_mode = sigma_mode
        self.sigma_rate = float(sigma_rate)
        self.sigma_min2 = float(sigma_min) ** 2
        self.prior_mixing = float(prior_mixing)
        n = self.n_modules
        self.responsibilities = np.full(n, 1.0 / n)
        self.sq_err = np.zeros(n)
        self.module_commands = np.zeros((n, 2))
        self._log_transmat = np.zeros((n, n))
        self._phi_act = np.zeros((2, N_FEATURES))
        self._phi_d = np.zeros((2, N_FEATURES))
        self._phi_tmp = np.zeros((2, N_FEATURES))
        self._tau_act = np.zeros(2)
        self._tau = np.zeros(2)
        self._q_prev = np.zeros(2)
        self._qd_prev = np.zeros(2)
        self._ipar[I_ELBOW] = self.modules.elbow_sign
        self._ipar[I_USE_HMM] = int(self.use_hmm)
        self._ipar[I_SIGMA_ONLINE] = int(sigma_mode == "online" and not self.use_hmm)
        self._ipar[I_REVIVE_WINDOW] = revive_window
        self._fpar[F_FORGET_F] = self.modules.forgetting_forward
        self._fpar[F_FORGET_I] = self.modules.forgetting_inverse
        self._fpar[F_MAX_TRACE] = self.modules.max_trace
        self._recent = np.zeros((0, n))  # HMM-MOSAIC's error windows (none here)
        self._buffer = np.zeros((0, n))
        self._row = np.zeros(15)
        self._ff_out = np.zeros(2)
        self._diag = np.zeros(n)
        self.revive_window = revive_window
        self.revive_usage = float(revive_usage)
        self.revive_spread = float(revive_spread)
        self._mass = np.zeros(n)  # Σ λ_i over the module's life
        self._birth = np.zeros(n)  # learned transitions seen when module i was (re)initialised
        self._werr = np.zeros(n)  # Σ λ_i |e_i|² over the current window
        self._next_check = revive_window
        self.revivals: list[tuple[int, int]] = []

    # -- the kernels' scalars, kept in their arrays ------------------------------------------
    def _fp(index: int, doc: str) -> property:  # type: ignore[misc]
        def get(self: SoftmaxMOSAIC) -> float:
            return float(self._fpar[index])

        def put(self: SoftmaxMOSAIC, value: float) -> None:
            self._fpar[index] = value

        return property(get, put, doc=doc)

    def _ip(index: int, doc: str, kind: type = int) -> property:  # type: ignore[misc]
        def get(self: SoftmaxMOSAIC) -> int | bool:
            return kind(self._ipar[index])

        def put(self: SoftmaxMOSAIC, value: int) -> None:
            self._ipar[index] = int(value)

        return property(get, put, doc=doc)

    sigma2 = _fp(F_SIGMA2, "σ² of the likelihood [(m/s²)²].")
    sigma_rate = _fp(F_SIGMA_RATE, "η of the online σ² estimate, per learning step.")
    sigma_min2 = _fp(F_SIGMA_MIN2, "Floor of σ² [(m/s²)²].")
    prior_mixing = _fp(F_KAPPA, "κ of the temporal responsibility predictor.")
    _has_prev = _ip(I_HAS_PREV, "A previous step of this movement was seen.", bool)
    _fwd_pending = _ip(I_FWD_PENDING, "A transition awaits the forward models.", bool)
    _fwd_valid = _ip(I_FWD_VALID, "Its forward errors are all finite.", bool)
    _n_seen = _ip(I_N_SEEN, "Learned transitions so far (dead-module bookkeeping).")
    _next_check = _ip(I_NEXT_CHECK, "Learned transitions at the next dead-module check.")
    _n_recent = _ip(I_N_RECENT, "HMM-MOSAIC: forward errors since the last update.")
    _n_buffered = _ip(I_N_BUFFERED, "HMM-MOSAIC: forward errors in the Baum-Welch window.")
    del _fp, _ip

    # -- InverseModel ----------------------------------------------------------------------
    def start_movement(self) -> None:
        """The next step has no predecessor: no forward error until a transition is seen.
        The responsibilities carry over (the prior of the first step)."""
        self._has_prev = False
        self._fwd_pending = False
        self._fwd_valid = False

    def learned_state(self) -> tuple:
        """What learning changes: the modules' parameters and covariances, σ² and the
        transition matrix (the responsibilities are inference, updated by every
        :meth:`feedforward`, and carry over between movements)."""
        m = self.modules
        return (m.theta_f, m.cov_f, m.theta_i, m.cov_i, np.array([self.sigma2]),
                self._log_transmat)

    def kernel_state(self) -> tuple:
        """The arrays of the compiled learner's state (see the layout beside ``N_F``); they are
        this model's own, updated in place."""
        m = self.modules
        return (m.par, m.theta_f, m.cov_f, m.theta_i, m.cov_i, self._log_transmat,
                self.responsibilities, self.sq_err, self._phi_act, self._phi_d,
                self.module_commands, self._tau, self._q_prev, self._qd_prev, self._tau_act,
                self._phi_tmp, self._fpar, self._ipar, self._mass, self._werr, self._recent,
                self._buffer)

    def _kernels(self) -> MosaicKernels:
        """The compiled functions' state over :meth:`kernel_state` (rebuilt if an array was
        replaced)."""
        return cached_kernels(self, MosaicKernels)

    def compiled_learner(self) -> CompiledLearner:
        """This model's two functions of the C contract (:mod:`motorlearn.learning.compiled`),
        the ones :meth:`feedforward` and :meth:`learn` call; ``grow`` runs
        :meth:`prepare_learn`."""

        def grow() -> CompiledLearner:
            self.prepare_learn()
            return self.compiled_learner()

        return self._kernels().handle(grow)

    def feedforward(self, step: Step) -> np.ndarray:
        """τ̂_FF(t) = Σ λ_i τ̂_i [N·m]; updates the responsibilities from the forward errors."""
        self._kernels().feedforward(finite_step_row(step, self._row), self._ff_out, self._diag)
        return self._ff_out.copy()

    def learn(self, step: Step, target: np.ndarray) -> None:
        """Every module learns in proportion to its current responsibility."""
        finite_step_row(step, self._row)
        if self._kernels().needs_python():
            self.prepare_learn()
        self._kernels().learn(step_row(step, self._row),
                              np.ascontiguousarray(target, dtype=np.float64))

    def prepare_learn(self) -> None:
        """The part of the next update that runs in Python (the dead-module check and what
        leads to it); the learn function then completes the update."""
        if self._fwd_pending and self._fwd_valid:
            self._observe_errors(self.sq_err)
        self._ipar[I_PREPARED] = 1

    def _observe_errors(self, sq_err: np.ndarray) -> None:
        """Hook run once per learned transition: the online σ estimate, dead-module check."""
        if self.revive_window:
            self._mass += self.responsibilities
            self._werr += self.responsibilities * sq_err
            self._n_seen += 1
            if self._n_seen >= self._next_check:
                self._next_check += self.revive_window
                self._maybe_revive()
        self._update_sigma(sq_err)

    def _update_sigma(self, sq_err: np.ndarray) -> None:
        """Soft-max MOSAIC: the online σ² estimate (HMM-MOSAIC: Baum-Welch)."""
        if self.sigma_mode == "online":
            e2 = float(self.responsibilities @ sq_err) / 2.0
            s2 = (1.0 - self.sigma_rate) * self.sigma2 + self.sigma_rate * e2
            self.sigma2 = max(s2, self.sigma_min2)

    def _maybe_revive(self) -> None:
        age = self._n_seen - self._birth
        usage = np.where(age >= self.revive_window, self._mass / np.maximum(age, 1.0), np.inf)
        load = self._werr.copy()
        self._werr[:] = 0.0
        dead = int(np.argmin(usage))
        if self.n_modules < 2 or not usage[dead] < self.revive_usage:
            return
        load[dead] = -np.inf
        donor = int(np.argmax(load))
        if not load[donor] > 0:
            return
        m = self.modules
        r = self._rng.uniform(-1.0, 1.0, m.theta_f.shape[1] - 3) * self.revive_spread
        base = m.theta_f[donor].copy()
        for k, sign in ((dead, -1.0), (donor, 1.0)):
            m.theta_f[k] = base
            m.theta_f[k, 3:] *= 1.0 + sign * r
            m.cov_f[k] = np.eye(m.theta_f.shape[1]) * self._prior_var_forward
        m.theta_i[dead] = m.theta_i[donor]
        m.cov_i[dead] = m.cov_i[donor]
        self._mass[dead] = 0.0
        self._birth[dead] = self._n_seen
        self.revivals.append((dead, donor))
        self._on_revive(dead, donor)

    def _on_revive(self, dead: int, donor: int) -> None:
        """Hook for subclasses (HMM-MOSAIC resets the revived module's transitions)."""

    def __getstate__(self) -> dict[str, object]:
        """Copied and pickled without the compiled functions' state, which points into this
        model's arrays (a copy builds its own on first use)."""
        state = self.__dict__.copy()
        state["_kernels_cache"] = None
        return state

    def size(self) -> int:
        """Number of modules."""
        return self.n_modules

    def diagnostics(self) -> np.ndarray:
        """The responsibilities λ (N,) of this step."""
        return self.responsibilities.copy()

    # -- inspection ------------------------------------------------------------------------
    @property
    def sigma(self) -> float:
        """Current σ [m/s²]."""
        return math.sqrt(self.sigma2)

    def forward_parameters(self) -> np.ndarray:
        """(N, 17) forward-model parameters (order: ``modules.FEATURE_NAMES``)."""
        return self.modules.theta_f.copy()

    def inverse_parameters(self) -> np.ndarray:
        """(N, 17) inverse-model parameters."""
        return self.modules.theta_i.copy()

    def config(self) -> dict[str, object]:
        """JSON-serialisable description."""
        m = self.modules
        return {
            "architecture": type(self).__name__,
            "n_modules": self.n_modules,
            "sigma": self.sigma,
            "sigma_mode": self.sigma_mode,
            "sigma_rate": self.sigma_rate,
            "sigma_min": math.sqrt(self.sigma_min2),
            "prior_mixing": self.prior_mixing,
            "revive_window": self.revive_window,
            "n_revivals": len(self.revivals),
            "forgetting_forward": m.forgetting_forward,
            "forgetting_inverse": m.forgetting_inverse,
        }


class SoftmaxMOSAIC4(SoftmaxMOSAIC):
    """:class:`SoftmaxMOSAIC` with 4 modules: one more than the task's objects."""

    name = "mosaic4"
    label = "MOSAIC, 4 modules (1 spare)"
    short = "MOSAIC4"
    aliases = ()
    step_cost_s = 50e-6
    n_modules_default = 4
