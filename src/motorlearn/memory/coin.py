"""COIN, the contextual-inference model of motor learning (Heald, Lengyel & Wolpert 2021,
Nature 600:489-493, Methods; the authors' MATLAB ``COIN.m``, github jamesheald/COIN, read for the
equations; this implementation is written from them).

Generative model (per trial t):

- contexts c_t follow a sticky hierarchical Dirichlet process: global probabilities
  β ~ GEM(γ) (stick breaking, truncated at ``max_contexts``), local transition rows
  π_i ~ DP(α + κ, (α β + κ δ_i)/(α + κ)), κ = α ρ/(1 − ρ);
- each context j has a linear-Gaussian state x_t^j = a_j x_{t-1}^j + d_j + w, w ~ N(0, σ_q²),
  with (a_j, d_j) ~ N((μ_a, 0), diag(λ_a, λ_d)⁻¹) truncated to 0 ≤ a_j ≤ 1;
- the state feedback y_t = x_t^{c_t} + v, v ~ N(0, σ_r²), σ_r² = σ_s² + σ_m²;
- a sensory cue q_t is emitted by the context from φ_j ~ DP(α_e, β^e), β^e ~ GEM(γ_e).

Inference is a particle filter over (contexts, states, parameters), as in the authors' code:
per trial (1) predict the context from the previous one (and the cue), (2) predict every
context's state, (3) the motor output is Σ_j p(c_t = j | q_t) E[x_t^j], averaged over particles,
(4) weight the particles by the predictive likelihood p(y_t, q_t) and resample systematically,
(5) sample c_t from the responsibilities, (6) Kalman-update the sampled context's state,
(7) sample x_{t-1}, x_t (a lag-1 smoother) and add them to the sufficient statistics of
(a_j, d_j), (8) sample β and β^e by the Chinese restaurant franchise (table counts, the
sticky override of Fox et al. 2011) and (a_j, d_j) from their truncated bivariate normal posterior.

On channel trials no state feedback is observed (the authors' NaN perturbation): no Kalman
update, and particles are resampled only on the cue (if there are cues).

A break of n trials without movement (:meth:`COIN.rest`; a paradigm's ``rest_before`` of T
seconds is n = round(T / inter-trial interval)) runs the generative model n trials forward
with nothing observed and nothing learned: every context's state distribution follows its
own dynamics n times (mean a^n μ + d (1 − a^n)/(1 − a), variance a^{2n} v + σ_q² (1 − a^{2n})/
(1 − a²)), and the context at the end of the break is drawn from n steps of the local
transition matrix among the contexts instantiated so far. As n grows the states tend to their
stationary distributions and the context to the transition matrix's stationary distribution:
the limit the authors' ``stationary_trials`` sets after a working-memory task (their
example ``modelling_working_memory.m``, after Keisler & Shadmehr 2010). (choice) No new
context is opened during a break (nothing is experienced there); the trial after it may
open one as any trial does.

Departures from the authors' code, all deliberate and listed here:

- no measurement-bias inference (``infer_bias`` is off by default there too);
- no ``stationary_trials`` (working-memory resets) and no explicit/implicit split;
- context labels are the order of creation within each particle; results average over particles
  by label without the authors' optimal relabelling (which only their plots use);
- a sampled retention is kept below 1 − 1e-9 so that a novel context's stationary state
  (d/(1 − a), σ_q²/(1 − a²)) stays finite.

Default parameters: Heald et al. (2021) Table S1 (A), as in ``COIN.m``'s property defaults.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from motorlearn.errors import ConfigError
from motorlearn.memory._coin_kernels import (
    crp_table_counts,
    dynamics_posterior,
    global_transition_concentration,
    kalman_update,
    local_cue_matrix,
    local_transition_matrix,
    predicted_context_probabilities,
    sample_truncated_bivariate_normal,
    smoothed_previous_state,
    state_given_previous,
    sticky_override_probability,
    systematic_resampling,
)
from motorlearn.memory._params import Param, check_params, check_rest_trials
from motorlearn.memory.paradigm import trial_sequence
from motorlearn.memory.results import MemoryResult

__all__ = ["COIN"]

_A_MAX = 1.0 - 1e-9


class COIN:
    """The COIN model; see the module docstring. Parameters are those of ``PARAMETERS``.

    Online use (the arm): :meth:`reset`, then per trial :meth:`predict` (motor output before the
    trial) and :meth:`update` (the trial's perturbation, or a channel trial). Batch use:
    :meth:`simulate`. Reproducible from ``seed``.
    """

    name: ClassVar[str] = "coin"
    label: ClassVar[str] = "COIN"
    PARAMETERS: ClassVar[tuple[Param, ...]] = (
        Param("sigma_process_noise", 0.0089, 0.0, 1.0, "σ_q, process noise s.d. [field units]",
              open_low=True, fit_bounds=(0.001, 0.05)),
        Param("sigma_sensory_noise", 0.03, 0.0, 1.0, "σ_s, sensory noise s.d. [field units]",
              open_low=True, fit_bounds=(0.005, 0.1)),
        Param("sigma_motor_noise", 0.0182, 0.0, 1.0, "σ_m, motor noise s.d. [field units]",
              open_low=True, fit_bounds=(0.005, 0.1)),
        Param("prior_mean_retention", 0.9425, 0.0, 1.0, "μ_a, prior mean of each context's retention [1]",
              fit_bounds=(0.8, 1.0)),
        Param("prior_precision_retention", 837.1**2, 0.0, 1e12, "λ_a, prior precision of the retention [1]",
              open_low=True, fit_bounds=(1e2, 1e7)),
        Param("prior_precision_drift", 1.2227e3**2, 0.0, 1e12, "λ_d, prior precision of the drift [field units⁻²]",
              open_low=True, fit_bounds=(1e2, 1e7)),
        Param("gamma_context", 0.1, 0.0, 1e3, "γ, top-level concentration of the context HDP [1]",
              open_low=True, fit_bounds=(0.01, 10.0)),
        Param("alpha_context", 8.955, 0.0, 1e4, "α, concentration of the context transitions [1]",
              open_low=True, fit_bounds=(0.1, 50.0)),
        Param("rho_context", 0.2501, 0.0, 1.0, "ρ = κ/(α + κ), normalised self-transition bias [1]",
              open_high=True, fit_bounds=(0.0, 0.99)),
        Param("gamma_cue", 0.1, 0.0, 1e3, "γ_e, top-level concentration of the cue DP [1]",
              open_low=True, fit_bounds=(0.01, 10.0)),
        Param("alpha_cue", 25.0, 0.0, 1e4, "α_e, concentration of the cue emissions [1]",
              open_low=True, fit_bounds=(0.1, 100.0)),
        Param("particles", 100, 1, 100_000, "number of particles", integer=True),
        Param("max_contexts", 10, 1, 1000, "maximum number of contexts (stick-breaking truncation)",
              integer=True),
    )

    def __init__(self, **params: Any) -> None:
        self.params = check_params(self.PARAMETERS, params, "coin.")
        self.reset()

    # ------------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {"model": self.name, **self.params}

    def __repr__(self) -> str:
        return "COIN(" + ", ".join(f"{k}={v!r}" for k, v in self.params.items()) + ")"

    @property
    def kappa(self) -> float:
        """κ = α ρ / (1 − ρ), the self-transition bias."""
        p = self.params
        return p["alpha_context"] * p["rho_context"] / (1.0 - p["rho_context"])

    @property
    def sigma_observation(self) -> float:
        """σ_r = sqrt(σ_s² + σ_m²)."""
        p = self.params
        return float(np.hypot(p["sigma_sensory_noise"], p["sigma_motor_noise"]))

    # ------------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, *, n_cues: int = 0) -> None:
        """Start from the prior: one context slot open (trial 1 is a self-transition of context 0),
        parameters sampled from the prior, states at their stationary distribution. ``n_cues``
        pre-allocates the cue slots (more are added when new cues appear)."""
        p = self.params
        P, K = p["particles"], p["max_contexts"] + 1
        self.rng = np.random.default_rng(seed)
        self.t = 0
        self.C = np.zeros(P, dtype=np.int64)                 # instantiated contexts per particle
        self.context = np.zeros(P, dtype=np.int64)           # context sampled on the last trial
        self.n_context = np.zeros((P, K, K), dtype=np.int64)  # transition counts i → j
        self.beta = np.zeros((P, K))                          # global transition probabilities
        self.beta[:, 0] = 1.0
        self.ss1 = np.zeros((P, K, 2))                        # Σ x_t [x_{t-1}, 1]
        self.ss2 = np.zeros((P, K, 2, 2))                     # Σ [x_{t-1}, 1][x_{t-1}, 1]ᵀ
        self._cue_labels: dict[Any, int] | None = None        # raw cue → 0, 1, ... (None: no cues)
        self.Q = 0
        q_cap = max(int(n_cues), 1) + 1
        self.n_cue = np.zeros((P, K, q_cap), dtype=np.int64)
        self.beta_cue = np.zeros((P, q_cap))
        self.beta_cue[:, 0] = 1.0
        self._prior_mean = np.array([p["prior_mean_retention"], 0.0])
        self._prior_precision = np.diag([p["prior_precision_retention"], p["prior_precision_drift"]])
        self._update_transition_matrix()
        self._update_cue_matrix()
        self._sample_dynamics()
        a, d = self.retention, self.drift
        self.state_filtered_mean = d / (1.0 - a)
        self.state_filtered_var = p["sigma_process_noise"] ** 2 / (1.0 - a**2)
        self._pending: dict[str, Any] | None = None

    # -- the parameter-sampling steps ----------------------------------------------------------
    def _update_transition_matrix(self) -> None:
        p = self.params
        self.T = local_transition_matrix(self.beta, self.n_context, p["alpha_context"], self.kappa)

    def _update_cue_matrix(self) -> None:
        self.E = local_cue_matrix(self.beta_cue, self.n_cue, self.params["alpha_cue"], self.beta)

    def _sample_dynamics(self) -> None:
        mean, cov = dynamics_posterior(self.ss1, self.ss2, self._prior_mean, self._prior_precision,
                                       self.params["sigma_process_noise"])
        ad = sample_truncated_bivariate_normal(mean, cov, 0.0, 1.0, self.rng)
        self.retention = np.minimum(ad[..., 0], _A_MAX)
        self.drift = ad[..., 1]
        self.dynamics_mean, self.dynamics_cov = mean, cov

    def _sample_global_transitions(self) -> None:
        """β | n by the Chinese restaurant franchise with the sticky override (Fox et al. 2011)."""
        p = self.params
        K = self.beta.shape[1]
        alpha, rho, kappa = p["alpha_context"], p["rho_context"], self.kappa
        conc = alpha * self.beta[:, None, :] + kappa * np.eye(K)[None]
        m = crp_table_counts(conc, self.n_context, self.rng)
        m_bar = m.copy()
        if rho > 0.0:
            diag = np.einsum("pii->pi", m)                     # m_jj
            prob = np.where(diag > 0, sticky_override_probability(self.beta, rho), 0.0)
            override = self.rng.binomial(diag, np.clip(prob, 0.0, 1.0))
            idx = np.arange(K)
            m_bar[:, idx, idx] = diag - override
        post = global_transition_concentration(m_bar, self.C, p["gamma_context"], p["max_contexts"])
        self.beta = _dirichlet(post, self.rng)

    def _sample_global_cues(self) -> None:
        p = self.params
        conc = np.broadcast_to(p["alpha_cue"] * self.beta_cue[:, None, :], self.n_cue.shape)
        m = crp_table_counts(conc, self.n_cue, self.rng)
        post = m.sum(axis=1).astype(float)
        post[:, self.Q] = p["gamma_cue"]
        self.beta_cue = _dirichlet(post, self.rng)

    # -- cues ------------------------------------------------------------------------------------
    def _cue_index(self, cue: int | None) -> int | None:
        """The 0-based label of ``cue`` (labels in order of first appearance); a cue not seen in
        an update yet gets the next free label, committed by :meth:`update`.

        Trials without a cue in a run that has cues emit one more label, "no cue". A run that
        starts without cues and meets its first cue on a later trial switches to cues then: the
        earlier trials count as having emitted "no cue" from the context each particle visited
        (their counts are exact; those trials' particle weights are not revisited)."""
        if cue is not None and self._cue_labels is None:
            self._start_cues()
        if self._cue_labels is None:
            return None
        key: Any = None
        if cue is not None:
            if isinstance(cue, bool) or not float(cue).is_integer():
                raise ConfigError(f"cue: expected an integer, got {cue!r}")
            key = int(cue)
        q = self._cue_labels.get(key, len(self._cue_labels))
        if q + 1 >= self.beta_cue.shape[1]:                    # keep a novel-cue slot
            grow = q + 2 - self.beta_cue.shape[1]
            self.beta_cue = np.pad(self.beta_cue, ((0, 0), (0, grow)))
            self.n_cue = np.pad(self.n_cue, ((0, 0), (0, 0), (0, grow)))
            self._update_cue_matrix()
        return q

    def _start_cues(self) -> None:
        """Switch on cue emissions (see :meth:`_cue_index`)."""
        self._cue_labels = {}
        if self.t == 0:
            return
        P = self.beta.shape[0]
        visits = self.n_context.sum(axis=1)                    # times each context was current
        self._cue_labels[None] = 0                             # type: ignore[index]
        self.n_cue[:, :, 0] = visits
        b = self.rng.beta(1.0, self.params["gamma_cue"], size=P)
        self.beta_cue[:, 1] = self.beta_cue[:, 0] * (1.0 - b)
        self.beta_cue[:, 0] = self.beta_cue[:, 0] * b
        self.Q = 1
        self._sample_global_cues()
        self._update_cue_matrix()

    # -- a break ---------------------------------------------------------------------------------
    def rest(self, trials: int) -> np.ndarray:
        """A break of ``trials`` trials without movement (the module docstring): the filtered
        state distributions move n steps forward and the current context is drawn from n
        steps of the transition matrix among the instantiated contexts. Returns (P, K) each
        particle's probabilities of the context at the end of the break. Before the first
        trial (states at their stationary distribution, one context slot) nothing changes."""
        n = check_rest_trials(trials)
        P, K = self.beta.shape
        self._pending = None
        if n == 0 or self.t == 0:
            return np.eye(K)[self.context]
        sq2 = self.params["sigma_process_noise"] ** 2
        a, d = self.retention, self.drift
        an = a ** float(n)
        self.state_filtered_mean = an * self.state_filtered_mean + d * (1.0 - an) / (1.0 - a)
        self.state_filtered_var = an**2 * self.state_filtered_var + sq2 * (1.0 - an**2) / (1.0 - a**2)
        made = np.arange(K)[None, :] < self.C[:, None]
        T = self.T * made[:, None, :] * made[:, :, None]
        rows = T.sum(axis=2, keepdims=True)
        T = np.where(rows > 0, T / np.where(rows > 0, rows, 1.0), np.eye(K)[None])
        end = np.linalg.matrix_power(T, n)[np.arange(P), self.context]
        end = end / end.sum(axis=1, keepdims=True)
        u = self.rng.random(P)
        self.context = np.minimum((u[:, None] > np.cumsum(end, axis=1)).sum(axis=1), K - 1)
        return end

    # -- one trial ---------------------------------------------------------------------------------
    def predict(self, cue: int | None = None) -> float:
        """Steps 1-3: the predicted context and state distributions; returns the motor output
        Σ_j p(c_t = j | q_t) E[x_t^j] averaged over particles (before the trial's feedback)."""
        p = self.params
        q = self._cue_index(cue)
        prior, p_cue, pred = predicted_context_probabilities(
            self.T, self.context, self.E if q is not None else None, q)
        a, d = self.retention, self.drift
        m = a * self.state_filtered_mean + d
        v = a**2 * self.state_filtered_var + p["sigma_process_noise"] ** 2
        rows = np.arange(m.shape[0])
        novel = self.C                                         # slot of a novel context
        m[rows, novel] = d[rows, novel] / (1.0 - a[rows, novel])
        v[rows, novel] = p["sigma_process_noise"] ** 2 / (1.0 - a[rows, novel] ** 2)
        output = float(np.sum(pred * m) / m.shape[0])
        self._pending = {"q": q, "cue": cue, "prior": prior, "p_cue": p_cue, "pred": pred, "m": m, "v": v,
                         "output": output}
        return output

    def update(self, perturbation: float, channel: bool = False, cue: int | None = None) -> float:
        """Steps 4-8 for the trial last predicted (calls :meth:`predict` first if needed): the
        state feedback y = perturbation + sensory + motor noise (none on a channel trial).
        Returns the prediction error y − motor output (NaN on a channel trial)."""
        if self._pending is None:
            self.predict(cue)
        st = self._pending
        assert st is not None
        if cue is not None and st["cue"] != cue:
            raise ConfigError(f"cue: the trial was predicted with cue {st['cue']!r}, updated with {cue!r}")
        self._pending = None
        p = self.params
        rng = self.rng
        P, K = self.beta.shape
        rows = np.arange(P)
        q = st["q"]
        observed = not channel
        sq2 = p["sigma_process_noise"] ** 2
        sr2 = self.sigma_observation**2
        m, v = st["m"], st["v"]
        y = np.nan
        with np.errstate(divide="ignore"):
            log_pc = np.log(st["prior"])
            if st["p_cue"] is not None:
                log_pc = log_pc + np.log(st["p_cue"])
            if observed:
                y = (float(perturbation) + p["sigma_sensory_noise"] * rng.standard_normal()
                     + p["sigma_motor_noise"] * rng.standard_normal())
                fv = v + sr2
                log_pc = log_pc - 0.5 * (np.log(2 * np.pi * fv) + (y - m) ** 2 / fv)
        log_w = _logsumexp(log_pc, axis=1)                     # log p(y_t, q_t) per particle
        resp = np.exp(log_pc - log_w[:, None])
        if observed or q is not None:
            w = np.exp(log_w - _logsumexp(log_w, axis=0))
            idx = systematic_resampling(w, float(rng.random()))
        else:
            idx = rows
        # resample the particles
        previous_context = self.context[idx]
        resp = resp[idx]
        m, v = m[idx], v[idx]
        C = self.C[idx]
        self.beta = self.beta[idx]
        self.n_context = self.n_context[idx]
        mu_prev = self.state_filtered_mean[idx]
        var_prev = self.state_filtered_var[idx]
        a, d = self.retention[idx], self.drift[idx]
        self.ss1, self.ss2 = self.ss1[idx], self.ss2[idx]
        if q is not None:
            self.beta_cue = self.beta_cue[idx]
            self.n_cue = self.n_cue[idx]
        self.responsibilities = resp
        self.predicted_probabilities = st["pred"][idx]

        # (5) sample the context; a novel one breaks the next stick
        u = rng.random(P)
        context = np.minimum((u[:, None] > np.cumsum(resp, axis=1)).sum(axis=1), K - 1)
        new = context >= C
        C = C + new
        brk = np.flatnonzero(new & (C < p["max_contexts"]))
        if brk.size:
            b = rng.beta(1.0, p["gamma_context"], size=brk.size)
            c = context[brk]
            self.beta[brk, c + 1] = self.beta[brk, c] * (1.0 - b)
            self.beta[brk, c] = self.beta[brk, c] * b
        if q is not None and q == self.Q:
            assert self._cue_labels is not None
            self._cue_labels[None if st["cue"] is None else int(st["cue"])] = q
            self.Q += 1
            b = rng.beta(1.0, p["gamma_cue"], size=P)
            self.beta_cue[:, self.Q] = self.beta_cue[:, self.Q - 1] * (1.0 - b)
            self.beta_cue[:, self.Q - 1] = self.beta_cue[:, self.Q - 1] * b

        # (6) Kalman update of the sampled context's state
        H = np.zeros((P, K))
        H[rows, context] = 1.0
        if observed:
            mu, var, _ = kalman_update(m, v, y, sr2, H)
        else:
            mu, var = m, v

        # (7) sample x_{t-1} (lag-1 smoother) and x_t, accumulate the sufficient statistics
        sm, sv = smoothed_previous_state(mu_prev, var_prev, a, m, v, mu, var)
        x_prev = sm + np.sqrt(sv) * rng.standard_normal((P, K))
        xm, xv = state_given_previous(x_prev, a, d, sq2, y if observed else None, sr2, H)
        x_t = xm + np.sqrt(xv) * rng.standard_normal((P, K))
        self.n_context[rows, previous_context, context] += 1
        if q is not None:
            self.n_cue[rows, context, q] += 1
        if self.t > 0:
            seen = self.n_context.sum(axis=2) > 0
            self.ss1[..., 0] += x_t * x_prev * seen
            self.ss1[..., 1] += x_t * seen
            self.ss2[..., 0, 0] += x_prev**2 * seen
            self.ss2[..., 0, 1] += x_prev * seen
            self.ss2[..., 1, 0] += x_prev * seen
            self.ss2[..., 1, 1] += seen

        self.context, self.C = context, C
        self.state_filtered_mean, self.state_filtered_var = mu, var
        self.t += 1
        # (8) sample the parameters
        self._sample_global_transitions()
        self._update_transition_matrix()
        if q is not None:
            self._sample_global_cues()
            self._update_cue_matrix()
        self._sample_dynamics()
        return float(y - st["output"]) if observed else float("nan")

    # -- batch ----------------------------------------------------------------------------------------
    def simulate(self, perturbation: Any, channel: Any = None, cues: Any = None,
                 seed: int | None = None) -> MemoryResult:
        """Run the paradigm from the prior; ``adaptation`` is the motor output before each trial
        (mean over particles). Also returns each context's responsibility and predicted
        probability per trial (mean over particles, contexts by order of creation)."""
        seq = trial_sequence(perturbation, channel, cues)
        self.reset(seed, n_cues=seq.n_cues)
        n = len(seq)
        K = self.params["max_contexts"] + 1
        out = np.empty(n)
        err = np.empty(n)
        states = np.full((n, K), np.nan)
        resp = np.empty((n, K))
        pred = np.empty((n, K))
        n_ctx = np.empty(n)
        for i in range(n):
            cue = None if seq.cues is None else int(seq.cues[i])
            out[i] = self.predict(cue)
            m = self._pending["m"]  # type: ignore[index]
            made = np.arange(K)[None, :] < self.C[:, None]
            cnt = made.sum(axis=0)
            with np.errstate(invalid="ignore"):
                states[i] = np.where(cnt > 0, (m * made).sum(axis=0) / np.maximum(cnt, 1), np.nan)
            err[i] = self.update(float(seq.perturbation[i]), bool(seq.channel[i]), cue)
            resp[i] = self.responsibilities.mean(axis=0)
            pred[i] = self.predicted_probabilities.mean(axis=0)
            n_ctx[i] = self.C.mean()
        return MemoryResult(adaptation=out, states=states, error=err, responsibilities=resp,
                            predicted_probabilities=pred, n_contexts=n_ctx, model=self.to_dict())


def _logsumexp(x: np.ndarray, axis: int) -> np.ndarray:
    m = np.max(x, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.squeeze(m, axis=axis) + np.log(np.sum(np.exp(x - m), axis=axis))


def _dirichlet(conc: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Rows ~ Dirichlet(conc) via normalised gammas; zero concentration gives zero probability."""
    g = rng.standard_gamma(np.maximum(conc, 0.0)) * (conc > 0)
    s = g.sum(axis=1, keepdims=True)
    # a row whose gammas all underflow (tiny concentrations): put the mass on its largest entry
    bad = (s[:, 0] <= 0)
    if np.any(bad):
        g[bad] = 0.0
        g[bad, np.argmax(conc[bad], axis=1)] = 1.0
        s = g.sum(axis=1, keepdims=True)
    return g / s
