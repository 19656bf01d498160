"""The numerical steps of COIN (Heald, Lengyel & Wolpert 2021), each a function over arrays with
the particles on the first axis (P particles, K = max_contexts + 1 context slots, the last one
the slot of a novel context).

Each function is one equation of the model; ``tests/test_memory_coin.py`` checks each against a
plain loop transcription. The Chinese-restaurant table counts are a compiled kernel
(``_crp.pyx``, the one loop that does not vectorise); everything else is NumPy over particles.
"""

from __future__ import annotations

import numpy as np
from scipy.special import log_ndtr, ndtri_exp

from motorlearn.memory._crp import _crp_table_counts

__all__ = [
    "crp_table_counts",
    "dynamics_posterior",
    "global_transition_concentration",
    "kalman_update",
    "local_cue_matrix",
    "local_transition_matrix",
    "predicted_context_probabilities",
    "sample_truncated_bivariate_normal",
    "smoothed_previous_state",
    "state_given_previous",
    "sticky_override_probability",
    "systematic_resampling",
    "truncated_standard_normal",
]


def local_transition_matrix(beta: np.ndarray, n_context: np.ndarray, alpha: float,
                            kappa: float) -> np.ndarray:
    """Expected local transition matrix of the sticky HDP (Fox et al. 2011; Heald 2021, Methods):

        π_ij ∝ α β_j + n_ij + κ δ_ij,   normalised over j, and π_ij = 0 where β_j = 0

    beta (P, K) global transition probabilities; n_context (P, K, K) transition counts i → j.
    Returns (P, K, K).
    """
    K = beta.shape[1]
    T = alpha * beta[:, None, :] + n_context + kappa * np.eye(K)[None]
    T /= T.sum(axis=2, keepdims=True)
    return T * (beta > 0)[:, None, :]


def local_cue_matrix(beta_cue: np.ndarray, n_cue: np.ndarray, alpha_cue: float,
                     beta: np.ndarray) -> np.ndarray:
    """Expected cue-emission matrix: φ_jk ∝ α_e β^e_k + n_jk over cues k, zero for contexts j
    with β_j = 0. beta_cue (P, Q), n_cue (P, K, Q), beta (P, K). Returns (P, K, Q)."""
    E = alpha_cue * beta_cue[:, None, :] + n_cue
    E = E / E.sum(axis=2, keepdims=True)
    return E * (beta > 0)[:, :, None]


def predicted_context_probabilities(T: np.ndarray, previous_context: np.ndarray,
                                    E: np.ndarray | None, cue: int | None):
    """p(c_t = j | c_{t-1}) = π_{c_{t-1} j} (the prior) and, with a cue q_t, the predicted
    probabilities p(c_t = j | q_t, c_{t-1}) ∝ π_{c_{t-1} j} φ_{j q_t}.

    Returns (prior (P, K), cue likelihood (P, K) or None, predicted (P, K))."""
    P = T.shape[0]
    prior = T[np.arange(P), previous_context, :]
    if E is None or cue is None:
        return prior, None, prior
    p_cue = E[:, :, cue]
    pred = prior * p_cue
    pred = pred / pred.sum(axis=1, keepdims=True)
    return prior, p_cue, pred


def kalman_update(state_mean: np.ndarray, state_var: np.ndarray, y: float, obs_var: float,
                  H: np.ndarray):
    """Kalman update of each context's state given feedback y, applied to the context(s) selected
    by the 0/1 mask H (the sampled context of each particle):

        k = v / (v + σ_r²);  μ' = μ + k H (y − μ);  v' = (1 − k H) v

    Returns (filtered mean, filtered variance, Kalman gains), each like ``state_mean``."""
    gain = state_var / (state_var + obs_var)
    mean = state_mean + gain * H * (y - state_mean)
    var = (1.0 - gain * H) * state_var
    return mean, var, gain


def dynamics_posterior(ss1: np.ndarray, ss2: np.ndarray, prior_mean: np.ndarray,
                       prior_precision: np.ndarray, sigma_q: float):
    """Gaussian posterior of (a_j, d_j) given the sufficient statistics of x_t = a x_{t-1} + d + w:

        Σ = (Λ₀ + S₂ / σ_q²)⁻¹,   μ = Σ (Λ₀ μ₀ + S₁ / σ_q²)

    with S₁ = Σ_t x_t [x_{t-1}, 1]ᵀ and S₂ = Σ_t [x_{t-1}, 1][x_{t-1}, 1]ᵀ. ss1 (..., 2),
    ss2 (..., 2, 2); prior_mean (2,), prior_precision (2, 2). Returns (mean (..., 2), cov (..., 2, 2)).
    """
    lam = prior_precision + ss2 / sigma_q**2
    det = lam[..., 0, 0] * lam[..., 1, 1] - lam[..., 0, 1] * lam[..., 1, 0]
    cov = np.empty_like(lam)
    cov[..., 0, 0] = lam[..., 1, 1] / det
    cov[..., 1, 1] = lam[..., 0, 0] / det
    cov[..., 0, 1] = -lam[..., 0, 1] / det
    cov[..., 1, 0] = -lam[..., 1, 0] / det
    rhs = (prior_precision @ prior_mean) + ss1 / sigma_q**2
    mean = np.einsum("...ij,...j->...i", cov, rhs)
    return mean, cov


def truncated_standard_normal(lo: np.ndarray, hi: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Inverse-CDF sample of N(0, 1) truncated to [lo, hi] from uniforms u, in log space (accurate
    far in the tails): intervals on the right are mirrored to the left. A sample that is not
    finite (beyond about 38 standard deviations) is replaced by the nearer bound."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    flip = lo > 0.0
    a = np.where(flip, -hi, lo)
    b = np.where(flip, -lo, hi)
    la = log_ndtr(a)
    lb = log_ndtr(b)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        logu = np.logaddexp(np.log1p(-u) + la, np.log(u) + lb)  # log((1-u) Φ(a) + u Φ(b))
        z = ndtri_exp(logu)
    z = np.where(np.isfinite(z), z, np.where(np.abs(a) < np.abs(b), a, b))
    z = np.clip(z, a, b)
    return np.where(flip, -z, z)


def sample_truncated_bivariate_normal(mean: np.ndarray, cov: np.ndarray, lo: float, hi: float,
                                      rng: np.random.Generator) -> np.ndarray:
    """Samples of (a, d) ~ N(mean, cov) truncated to lo ≤ a ≤ hi (d unconstrained): with the
    Cholesky factor L of cov, a = μ₁ + L₁₁ z₁, d = μ₂ + L₂₁ z₁ + L₂₂ z₂, z₁ a standard normal
    truncated to [(lo − μ₁)/L₁₁, (hi − μ₁)/L₁₁], z₂ standard normal (exact). mean (..., 2)."""
    l11 = np.sqrt(cov[..., 0, 0])
    l21 = cov[..., 1, 0] / l11
    l22 = np.sqrt(np.maximum(cov[..., 1, 1] - l21**2, 0.0))
    z1 = truncated_standard_normal((lo - mean[..., 0]) / l11, (hi - mean[..., 0]) / l11,
                                   rng.random(l11.shape))
    z2 = rng.standard_normal(l11.shape)
    out = np.empty(mean.shape)
    out[..., 0] = mean[..., 0] + l11 * z1
    out[..., 1] = mean[..., 1] + l21 * z1 + l22 * z2
    return out


def systematic_resampling(weights: np.ndarray, u: float) -> np.ndarray:
    """Indices of systematic resampling (Kitagawa 1996): particle i takes the first j whose
    cumulative weight reaches (i + u)/P, u ~ U(0, 1)."""
    P = weights.shape[0]
    cdf = np.cumsum(weights)
    cdf[-1] = max(cdf[-1], 1.0)
    idx = np.searchsorted(cdf, (np.arange(P) + u) / P, side="left")
    return np.minimum(idx, P - 1)


def crp_table_counts(alpha: np.ndarray, counts: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Number of tables m_ijk in a Chinese restaurant with concentration alpha[i, j, k] after
    counts[i, j, k] customers (Teh et al. 2006): the first customer opens a table, customer
    l + 1 opens a new one with probability α / (α + l). alpha float (A, B, C), counts int (A, B, C).
    The uniforms come from ``rng`` (one per customer after the first)."""
    counts = np.ascontiguousarray(counts, dtype=np.int64)
    u = rng.random(int(np.maximum(counts - 1, 0).sum()))
    return _crp_table_counts(np.ascontiguousarray(alpha, dtype=np.float64), counts, u)


def smoothed_previous_state(mu_prev: np.ndarray, var_prev: np.ndarray, a: np.ndarray,
                            m: np.ndarray, v: np.ndarray, mu: np.ndarray, var: np.ndarray):
    """p(x_{t-1} | y_1..t) by a lag-1 Rauch-Tung-Striebel step: with g = a σ²_{t-1|t-1} / σ²_{t|t-1},

        mean = μ_{t-1|t-1} + g (μ_{t|t} − μ_{t|t-1}),  var = σ²_{t-1|t-1} + g² (σ²_{t|t} − σ²_{t|t-1})

    (mu_prev, var_prev) filtered at t-1, (m, v) predicted and (mu, var) filtered at t."""
    g = a * var_prev / v
    return mu_prev + g * (mu - m), np.maximum(var_prev + g * (var - v) * g, 0.0)


def state_given_previous(x_prev: np.ndarray, a: np.ndarray, d: np.ndarray, sigma_q2: float,
                         y: float | None, obs_var: float, H: np.ndarray):
    """p(x_t | x_{t-1}, y_t): N(a x_{t-1} + d, σ_q²) times, for the observed context (H = 1),
    the likelihood N(y; x_t, σ_r²). Returns (mean, variance)."""
    if y is None:
        return a * x_prev + d, np.full(np.shape(x_prev), sigma_q2)
    var = 1.0 / (1.0 / sigma_q2 + H / obs_var)
    return var * ((a * x_prev + d) / sigma_q2 + H * y / obs_var), var


def sticky_override_probability(beta: np.ndarray, rho: float) -> np.ndarray:
    """Probability that a table of restaurant j serving dish j was created by the self-transition
    bias κ rather than by the global distribution (Fox et al. 2011): ρ / (ρ + β_j (1 − ρ))."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return rho / (rho + beta * (1.0 - rho))


def global_transition_concentration(m_bar: np.ndarray, C: np.ndarray, gamma: float,
                                    max_contexts: int) -> np.ndarray:
    """Dirichlet parameters of β | tables: column sums Σ_i m̄_ij (m̄_00 at least 1), and γ for the
    novel-context slot C of each particle unless max_contexts are already instantiated.
    m_bar (P, K, K) int, C (P,). Returns (P, K)."""
    m_bar = m_bar.copy()
    m_bar[:, 0, 0] = np.maximum(m_bar[:, 0, 0], 1)
    post = m_bar.sum(axis=1).astype(float)
    open_slot = C < max_contexts
    post[np.flatnonzero(open_slot), C[open_slot]] = gamma
    return post
