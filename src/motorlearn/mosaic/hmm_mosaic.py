"""HMM-MOSAIC (Haruno, Wolpert & Kawato 2001): the responsibility prior from a hidden Markov model.

The modules are those of soft-max MOSAIC (:mod:`motorlearn.mosaic.modules`); the
responsibility is the HMM's filtered posterior over the module in charge,

    λ_i(t) = α_t(i) ∝ l_i(t) Σ_j α_{t-1}(j) a_ji,   l_i(t) = N(e_i(t); 0, σ² I)

(the scaled forward recursion of :mod:`motorlearn.mosaic.hmm`). The transition matrix A and σ
are learned by Baum-Welch on the prediction errors of the training data: every ``em_window``
learning steps, ``em_iterations`` EM iterations run on the window's errors |e_i(t)|² (the
modules held fixed during the window), with the expected transition counts of earlier windows
carried over (decayed by ``count_decay`` per window) so that A reflects all training seen.
Transitions are floored at ``min_transition`` (a transition never observed would otherwise get
probability 0 and the filter could never switch). Haruno et al. learn A and σ the same way,
on data in which the objects switch every 200 ms or more: trained on one context at a time,
A learns that nothing ever switches.
"""

from __future__ import annotations

import math

import numpy as np

from motorlearn.constraints import Param
from motorlearn.mosaic._softmax import I_EM_WINDOW
from motorlearn.mosaic.hmm import baum_welch_residuals
from motorlearn.mosaic.softmax import SoftmaxMOSAIC


class HMMMOSAIC(SoftmaxMOSAIC):
    """HMM-MOSAIC with N linear-in-parameters modules.

    Parameters (beyond :class:`SoftmaxMOSAIC`'s; ``sigma_mode`` and ``prior_mixing`` do not apply)
    ----------
    init_stay:
        initial a_ii per control step (off-diagonals share 1 − init_stay equally).
    em_window:
        control steps per Baum-Welch window (1 ms steps: 2000 = 2 s). The window holds the
        forward errors of every control step of the training movements, whatever the
        feedback-error update period, so the transition matrix is learned on the time step at
        which the forward recursion applies it.
    em_iterations:
        EM iterations per window.
    count_decay:
        factor applied to the carried expected transition counts per window (1 = keep all).
    transmat_prior:
        Dirichlet pseudo-count added to every transition (1 = none, hmmlearn's convention).
    prior_strength:
        pseudo-transitions per row distributed like the initial matrix (a MAP prior towards
        ``init_stay``): a module absent from the data seen so far keeps its prior row instead
        of a row estimated from no counts.
    min_transition:
        floor of every transition probability.
    learn_sigma:
        re-estimate σ by EM (else keep ``sigma``).
    """

    use_hmm = True
    name = "hmm_mosaic3"
    label = "HMM-MOSAIC, 3 modules"
    short = "HMM-MOSAIC"
    table = "hmm_mosaic"
    aliases = ("hmm_mosaic",)
    step_cost_s = 60e-6
    switching_after_sequential = True
    parameters = (*(p for p in SoftmaxMOSAIC.parameters
                    if p.name not in ("sigma_mode", "sigma_rate", "prior_mixing")),
                  Param("init_stay", doc="initial a_ii per control step"),
                  Param("em_window", doc="control steps per Baum-Welch window"),
                  Param("em_iterations", doc="EM iterations per window"),
                  Param("count_decay", doc="factor of the carried transition counts per window"),
                  Param("transmat_prior", doc="Dirichlet pseudo-count of every transition"),
                  Param("min_transition", doc="floor of every transition probability"),
                  Param("learn_sigma", doc="re-estimate σ by EM"),
                  Param("prior_strength", doc="pseudo-transitions per row towards init_stay"))

    def __init__(
        self,
        arm: object,
        n_modules: int = 3,
        *,
        init_stay: float = 0.99,
        em_window: int = 2000,
        em_iterations: int = 3,
        count_decay: float = 0.9,
        transmat_prior: float = 1.0,
        prior_strength: float = 100.0,
        min_transition: float = 1e-6,
        learn_sigma: bool = True,
        **kwargs: object,
    ) -> None:
        kwargs.setdefault("sigma_mode", "fixed")
        super().__init__(arm, n_modules, **kwargs)  # type: ignore[arg-type]
        n = self.n_modules
        if not (0.0 < init_stay <= 1.0) or (n > 1 and init_stay == 1.0):
            raise ValueError(f"init_stay must be in (0, 1), got {init_stay!r}")
        if not (isinstance(em_window, int) and em_window >= 10):
            raise ValueError(f"em_window must be an integer >= 10, got {em_window!r}")
        if not (isinstance(em_iterations, int) and em_iterations >= 1):
            raise ValueError(f"em_iterations must be an integer >= 1, got {em_iterations!r}")
        if not (0.0 <= count_decay <= 1.0):
            raise ValueError(f"count_decay must be in [0, 1], got {count_decay!r}")
        if not (transmat_prior >= 1.0):
            raise ValueError(f"transmat_prior must be >= 1, got {transmat_prior!r}")
        if not (prior_strength >= 0.0 and np.isfinite(prior_strength)):
            raise ValueError(f"prior_strength must be >= 0, got {prior_strength!r}")
        if not (0.0 <= min_transition < 1.0 / max(n, 2)):
            raise ValueError(f"min_transition must be in [0, 1/N), got {min_transition!r}")
        off = (1.0 - init_stay) / (n - 1) if n > 1 else 0.0
        self.transmat = np.full((n, n), off)
        np.fill_diagonal(self.transmat, init_stay if n > 1 else 1.0)
        self.transmat = self.transmat.copy()
        self.em_window = em_window
        self.em_iterations = em_iterations
        self.count_decay = float(count_decay)
        self.transmat_prior = float(transmat_prior)
        self.prior_strength = float(prior_strength)
        self._prior_counts = self.prior_strength * self.transmat
        self.min_transition = float(min_transition)
        self.learn_sigma = bool(learn_sigma)
        self.transition_counts = np.zeros((n, n))
        self._buffer = np.zeros((em_window, n))  # the Baum-Welch window
        self._n_buffered = 0
        self._recent = np.zeros((em_window, n))  # forward errors since the last learn()
        self._n_recent = 0
        self._ipar[I_EM_WINDOW] = em_window
        self.em_history: list[dict[str, float]] = []
        self._set_log_transmat()

    def _set_log_transmat(self) -> None:
        a = np.maximum(self.transmat, self.min_transition)
        a /= a.sum(axis=1, keepdims=True)
        self.transmat = a
        with np.errstate(divide="ignore"):
            self._log_transmat[:, :] = np.log(a)

    def start_movement(self) -> None:
        """A new movement: errors of the previous one that no learn() took are dropped."""
        super().start_movement()
        self._n_recent = 0

    # feedforward (the compiled kernel of soft-max MOSAIC) keeps every step's forward errors
    # for Baum-Welch once a transition was seen

    def prepare_learn(self) -> None:
        """The errors of every control step since the previous update go into the Baum-Welch
        window (learning is on, so they are training data), running Baum-Welch whenever it
        fills up; then soft-max MOSAIC's part (the dead-module check)."""
        for k in range(self._n_recent):
            self._buffer[self._n_buffered] = self._recent[k]
            self._n_buffered += 1
            if self._n_buffered == self.em_window:
                self.run_em()
        self._n_recent = 0
        super().prepare_learn()

    def _update_sigma(self, sq_err: np.ndarray) -> None:
        """σ and A are learned by Baum-Welch on the windows filled in :meth:`learn`."""

    def run_em(self) -> None:
        """Baum-Welch on the buffered window (A, σ), then clear the buffer."""
        if self._n_buffered < 2:
            return
        window = self._buffer[: self._n_buffered]
        n = self.n_modules
        learn = "tc" if self.learn_sigma else "t"
        _, a, var, loglik, xi_sum, _ = baum_welch_residuals(
            window, 2, np.full(n, 1.0 / n), self.transmat, self.sigma2,
            n_iter=self.em_iterations, transmat_counts=self.count_decay * self.transition_counts
            + self._prior_counts,
            transmat_prior=self.transmat_prior, min_variance=self.sigma_min2, learn=learn,
        )  # fmt: skip
        self.transition_counts = self.count_decay * self.transition_counts + xi_sum
        self.transmat = a
        self._set_log_transmat()
        self.sigma2 = max(float(var), self.sigma_min2)
        self.em_history.append(
            {"loglik": loglik, "sigma": math.sqrt(self.sigma2),
             "mean_stay": float(np.mean(np.diag(self.transmat)))}
        )  # fmt: skip
        self._n_buffered = 0

    def _on_revive(self, dead: int, donor: int) -> None:
        """The split module starts with the donor's transitions; its counts restart."""
        self.transmat[dead] = self.transmat[donor]
        self.transmat[:, dead] = self.transmat[:, donor]
        self.transmat[dead, dead] = self.transmat[donor, donor]
        self.transition_counts[dead] = 0.0
        self.transition_counts[:, dead] = 0.0
        self._set_log_transmat()

    def config(self) -> dict[str, object]:
        """JSON-serialisable description, with the learned transition matrix."""
        out = super().config()
        out.update(
            {"transmat": self.transmat.tolist(), "em_window": self.em_window,
             "em_iterations": self.em_iterations, "count_decay": self.count_decay,
             "min_transition": self.min_transition, "n_em_windows": len(self.em_history)}
        )  # fmt: skip
        return out
