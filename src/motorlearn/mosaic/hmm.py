"""Hidden Markov model over the active module: scaled forward-backward and Baum-Welch EM.

HMM-MOSAIC (Haruno, Wolpert & Kawato 2001) replaces MOSAIC's responsibility prior by the
filtered posterior of an HMM whose hidden state is the module in charge:

    α_t(i) ∝ l_i(t) Σ_j α_{t-1}(j) a_ji                     (forward recursion)

with l_i(t) the likelihood of module i's forward-model prediction error. The transition
matrix A = (a_ij) and the emission scale σ are learned by EM (Baum-Welch; Rabiner 1989).

All recursions run in log space with per-step normalisation (the "scaled" recursion of
Rabiner 1989 §V.A, written with logarithms), so sequences of any length and likelihoods far
below the float64 range are safe. Notation, as in Rabiner:

* ``log_b`` (T, N): log emission probability of observation t under state i;
* α̂_t = α_t / Π_{s≤t} c_s sums to 1 (filtered posterior), log c_t its normaliser,
  log p(o_1..o_T) = Σ_t log c_t;
* β̂_t scaled by the same c_t, so γ_t = α̂_t β̂_t (smoothed posterior);
* ξ_t(i, j) = α̂_t(i) a_ij b_{t+1}(j) β̂_{t+1}(j) / c_{t+1}.

The kernels are compiled (``_hmm.pyx``); :class:`GaussianHMM` is a thin shell (spherical
Gaussian emissions, one variance per state or one shared variance) used to validate the
kernels against hmmlearn, and :func:`baum_welch_residuals` is the EM used by HMM-MOSAIC, where the
emission of state i at time t is a zero-mean Gaussian on module i's prediction error.
"""

from __future__ import annotations

import numpy as np

from motorlearn.mosaic._hmm import (
    forward_step,
    hmm_backward,
    hmm_expectations,
    hmm_forward,
    residual_log_emissions,
    spherical_log_emissions,
)

__all__ = [
    "GaussianHMM",
    "baum_welch_residuals",
    "forward_step",
    "hmm_backward",
    "hmm_expectations",
    "hmm_forward",
    "residual_log_emissions",
    "spherical_log_emissions",
]


# ----------------------------------------------------------------------------- helpers
def _normalise_rows(counts: np.ndarray) -> np.ndarray:
    counts = np.maximum(counts, 0.0)
    s = counts.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(s > 0, counts / np.where(s > 0, s, 1.0), 1.0 / counts.shape[-1])
    return out


def _safe_log(p: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.log(p)


# ----------------------------------------------------------------------------- validation
def _check_stochastic(name: str, p: np.ndarray, n: int, matrix: bool) -> np.ndarray:
    p = np.asarray(p, dtype=np.float64)
    shape = (n, n) if matrix else (n,)
    if p.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {p.shape}")
    if not np.all(np.isfinite(p)) or np.any(p < 0):
        raise ValueError(f"{name} must be finite and non-negative, got {p!r}")
    if not np.allclose(p.sum(axis=-1), 1.0, atol=1e-8):
        raise ValueError(f"{name} rows must sum to 1, got sums {p.sum(axis=-1)!r}")
    return p.copy()


# ----------------------------------------------------------------------------- public API
class GaussianHMM:
    """HMM with spherical Gaussian emissions, fitted by Baum-Welch.

    Parameters
    ----------
    n_states:
        number of hidden states N.
    startprob, transmat:
        initial π (N,) and transition matrix A (N, N), rows sum to 1 (a_ij = P(s_{t+1}=j | s_t=i)).
    means:
        (N, d) emission means.
    variances:
        (N,) per-state variances σ_i² ("spherical", as hmmlearn's ``covariance_type="spherical"``),
        or a scalar / (1,) for one variance shared by all states ("shared", as MOSAIC's σ).
    params:
        which parameters EM re-estimates: any of "s" (π), "t" (A), "m" (means), "c" (variances).
    transmat_prior:
        Dirichlet pseudo-count added to the expected transition counts minus one (1 = maximum
        likelihood, hmmlearn's default).
    """

    def __init__(
        self,
        startprob: np.ndarray,
        transmat: np.ndarray,
        means: np.ndarray,
        variances: np.ndarray | float,
        *,
        params: str = "stmc",
        transmat_prior: float = 1.0,
        min_variance: float = 1e-12,
    ) -> None:
        means = np.asarray(means, dtype=np.float64)
        if means.ndim != 2:
            raise ValueError(f"means must be (n_states, n_features), got shape {means.shape}")
        n = means.shape[0]
        var = np.atleast_1d(np.asarray(variances, dtype=np.float64))
        if var.shape not in ((1,), (n,)) or np.any(~np.isfinite(var)) or np.any(var <= 0):
            raise ValueError(f"variances must be positive, shape (1,) or ({n},), got {var!r}")
        if set(params) - set("stmc"):
            raise ValueError(f"params must be letters from 'stmc', got {params!r}")
        if not transmat_prior >= 0:
            raise ValueError(f"transmat_prior must be >= 0, got {transmat_prior!r}")
        self.startprob_ = _check_stochastic("startprob", startprob, n, False)
        self.transmat_ = _check_stochastic("transmat", transmat, n, True)
        self.means_ = means.copy()
        self.shared = var.shape == (1,) and n != 1
        self.variances_ = var.copy()
        self.params = params
        self.transmat_prior = float(transmat_prior)
        self.min_variance = float(min_variance)
        self.n_states = n
        self.n_features = means.shape[1]
        self.loglik_history_: list[float] = []

    def _state_variances(self) -> np.ndarray:
        return np.broadcast_to(self.variances_, (self.n_states,)).copy()

    def _log_b(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.n_features:
            raise ValueError(f"x must be (T, {self.n_features}), got shape {x.shape}")
        return spherical_log_emissions(x, self.means_, self._state_variances())

    @staticmethod
    def _split(x: np.ndarray, lengths: list[int] | None) -> list[np.ndarray]:
        if lengths is None:
            return [x]
        if sum(lengths) != len(x) or min(lengths) < 1:
            raise ValueError(f"lengths must be positive and sum to len(x)={len(x)}, got {lengths}")
        return np.split(x, np.cumsum(lengths)[:-1])

    def score(self, x: np.ndarray, lengths: list[int] | None = None) -> float:
        """Log-likelihood log p(x) [nats]."""
        total = 0.0
        for seq in self._split(np.asarray(x, dtype=np.float64), lengths):
            _, log_c = hmm_forward(
                self._log_b(seq), _safe_log(self.startprob_), _safe_log(self.transmat_)
            )
            total += float(log_c.sum())
        return total

    def filter(self, x: np.ndarray) -> np.ndarray:
        """Filtered posteriors p(s_t | x_1..x_t), (T, N): the HMM-MOSAIC responsibilities."""
        log_alpha, _ = hmm_forward(
            self._log_b(x), _safe_log(self.startprob_), _safe_log(self.transmat_)
        )
        return np.exp(log_alpha)

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        """Smoothed posteriors p(s_t | x_1..x_T), (T, N)."""
        gamma, _, _, _ = hmm_expectations(
            self._log_b(x), _safe_log(self.startprob_), _safe_log(self.transmat_)
        )
        return gamma

    def fit(
        self, x: np.ndarray, lengths: list[int] | None = None, *, n_iter: int = 10, tol: float = 0.0
    ) -> GaussianHMM:
        """Baum-Welch: ``n_iter`` E/M iterations (stops early when the gain < ``tol`` nats)."""
        x = np.asarray(x, dtype=np.float64)
        seqs = self._split(x, lengths)
        for _ in range(int(n_iter)):
            n = self.n_states
            start = np.zeros(n)
            trans = np.zeros((n, n))
            post = np.zeros(n)
            obs = np.zeros((n, self.n_features))
            obs2 = np.zeros(n)
            loglik = 0.0
            for seq in seqs:
                gamma, xi_sum, ll, _ = hmm_expectations(
                    self._log_b(seq), _safe_log(self.startprob_), _safe_log(self.transmat_)
                )
                loglik += ll
                start += gamma[0]
                trans += xi_sum
                post += gamma.sum(axis=0)
                obs += gamma.T @ seq
                obs2 += gamma.T @ np.einsum("td,td->t", seq, seq)
            self.loglik_history_.append(loglik)
            if "s" in self.params:
                self.startprob_ = _normalise_rows(start)
            if "t" in self.params:
                self.transmat_ = _normalise_rows(trans + self.transmat_prior - 1.0)
            if "m" in self.params:
                self.means_ = obs / np.maximum(post, 1e-300)[:, None]
            if "c" in self.params:
                # Σ_t γ_t(i) |x_t - μ_i|² = obs2 - 2 μ·obs + |μ|² post
                ss = obs2 - 2 * np.einsum("nd,nd->n", self.means_, obs) + (
                    self.means_**2
                ).sum(axis=1) * post
                d = self.n_features
                if self.shared:
                    var = np.array([ss.sum() / (d * post.sum())])
                else:
                    var = ss / (d * np.maximum(post, 1e-300))
                self.variances_ = np.maximum(var, self.min_variance)
            if tol > 0 and len(self.loglik_history_) > 1:
                if self.loglik_history_[-1] - self.loglik_history_[-2] < tol:
                    break
        return self


def baum_welch_residuals(
    sq_err: np.ndarray,
    dim: int,
    startprob: np.ndarray,
    transmat: np.ndarray,
    variance: float,
    *,
    n_iter: int = 5,
    transmat_counts: np.ndarray | None = None,
    transmat_prior: float = 1.0,
    min_variance: float = 1e-12,
    learn: str = "tc",
) -> tuple[np.ndarray, np.ndarray, float, float, np.ndarray, np.ndarray]:
    """Baum-Welch on forward-model prediction errors, as in HMM-MOSAIC.

    The emission of state (module) i at time t is N(e_i(t); 0, σ² I_dim) with e_i(t) module i's
    prediction error and σ shared by all modules (Haruno et al. 2001); ``sq_err`` (T, N) holds
    |e_i(t)|². ``transmat_counts`` (N, N) are expected transition counts carried over from
    earlier data (added to this window's ξ before normalising), so the transition matrix
    reflects all training seen so far. ``learn``: "t" transition matrix, "c" σ², "s" π.

    Returns (startprob, transmat, variance, log-likelihood of the last E-step, this window's
    Σ ξ (N, N), this window's γ-weighted squared error sum and sample count as (2,)).
    """
    sq_err = np.asarray(sq_err, dtype=np.float64)
    if sq_err.ndim != 2 or sq_err.shape[0] < 2:
        raise ValueError(f"sq_err must be (T >= 2, N), got shape {sq_err.shape}")
    n = sq_err.shape[1]
    pi = _check_stochastic("startprob", startprob, n, False)
    a = _check_stochastic("transmat", transmat, n, True)
    if not (np.isfinite(variance) and variance > 0):
        raise ValueError(f"variance must be positive, got {variance!r}")
    carried = np.zeros((n, n)) if transmat_counts is None else np.asarray(transmat_counts, float)
    var = float(variance)
    loglik = -np.inf
    xi_sum = np.zeros((n, n))
    ss = np.zeros(2)
    for _ in range(int(n_iter)):
        log_b = residual_log_emissions(sq_err, dim, var)
        gamma, xi_sum, loglik, _ = hmm_expectations(log_b, _safe_log(pi), _safe_log(a))
        if "s" in learn:
            pi = _normalise_rows(gamma[0])
        if "t" in learn:
            a = _normalise_rows(carried + xi_sum + transmat_prior - 1.0)
        weighted = float((gamma * sq_err).sum())
        ss = np.array([weighted, float(sq_err.shape[0])])
        if "c" in learn:
            var = max(weighted / (dim * sq_err.shape[0]), min_variance)
    return pi, a, var, float(loglik), xi_sum, ss
