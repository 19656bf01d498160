"""Ornstein-Uhlenbeck desired trajectories (Lonini et al. 2009, eq. 3.3; Haruno et al. 2001).

    dX_t = −ρ (X_t − μ) dt + σ dW_t                                          (eq. 3.3)

is sampled with its exact discretisation on a grid of step Δ:

    X_{k+1} = μ + (X_k − μ) e^{−ρΔ} + σ √((1 − e^{−2ρΔ}) / 2ρ) ξ_k,   ξ_k ~ N(0, 1),

stationary mean μ, variance σ²/2ρ and autocorrelation e^{−ρ|lag|}.

The paper draws the desired ACCELERATION of each axis from eq. 3.3 and integrates it to
velocity and position (its Fig. 2). Integrating a stationary process twice gives a position
that wanders without bound (a random walk in velocity), so something must keep the hand in
the workspace; the paper does not say what (nor, as far as we could find, does Haruno, Wolpert
& Kawato 2001, whose objects task we could not consult in full). :func:`ou_trajectory` uses a
"tethered" second-order process, per axis,

    a = a_OU − k_p (p − c) − k_v v,      v̇ = a,  ṗ = v,

a linear system driven by the OU process: Gaussian and, for k_p, k_v > 0, stationary around
the centre c. The acceleration is held over each step (zero-order hold) and velocity and
position are integrated exactly from it, so the samples are consistent (v is the derivative of
p, a of v). Rare excursions beyond the workspace, or beyond the velocity and acceleration
ranges of Table 2, are rejected: the trajectory is generated in short segments and a segment
that leaves the admissible set is redrawn (backtracking one segment after repeated failures).
This conditions the process on staying inside, which barely changes its statistics when the
bounds are a few standard deviations away (the defaults are chosen so).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from motorlearn.trajectory._ou import ou_recursion, tethered_segment
from motorlearn.trajectory.base import DesiredTrajectory, _n_samples


def _positive(name: str, value: Any, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ValueError(
            f"{name} must be finite and {'>=' if allow_zero else '>'} 0, got {value!r}"
        )
    return v


class OrnsteinUhlenbeck:
    """The OU process of eq. 3.3: dX = −ρ(X − μ)dt + σ dW.

    Parameters
    ----------
    rho:
        Mean-reversion rate ρ > 0 [1/s] (correlation time 1/ρ).
    sigma:
        Diffusion σ ≥ 0 [units of X per √s].
    mu:
        Long-run mean μ [units of X].
    """

    def __init__(self, rho: float, sigma: float, mu: float = 0.0) -> None:
        self.rho = _positive("rho", rho)
        self.sigma = _positive("sigma", sigma, allow_zero=True)
        try:
            self.mu = float(mu)
        except (TypeError, ValueError):
            raise ValueError(f"mu must be a number, got {mu!r}") from None
        if not math.isfinite(self.mu):
            raise ValueError(f"mu must be finite, got {mu!r}")

    # -- theory ----------------------------------------------------------------------------
    @property
    def stationary_mean(self) -> float:
        """μ."""
        return self.mu

    @property
    def stationary_variance(self) -> float:
        """σ² / 2ρ."""
        return self.sigma**2 / (2.0 * self.rho)

    def autocorrelation(self, lag: Any) -> np.ndarray | float:
        """Stationary autocorrelation e^{−ρ|lag|} at lag [s]."""
        r = np.exp(-self.rho * np.abs(np.asarray(lag, dtype=np.float64)))
        return float(r) if r.ndim == 0 else r

    def transition(self, dt: float) -> tuple[float, float]:
        """(φ, s) of the exact one-step recursion X' = μ + φ(X − μ) + s ξ over dt [s]."""
        h = _positive("dt", dt)
        phi = math.exp(-self.rho * h)
        s = self.sigma * math.sqrt(-math.expm1(-2.0 * self.rho * h) / (2.0 * self.rho))
        return phi, s

    # -- sampling --------------------------------------------------------------------------
    def sample(
        self, n: int, dt: float, rng: np.random.Generator, x0: Any = None, dims: int | None = None
    ) -> np.ndarray:
        """n samples X_0 … X_{n−1} on a grid of step dt [s] (exact discretisation).

        x0: the first sample (scalar or (dims,)); None draws it from the stationary
        distribution. Returns (n,) if dims is None and x0 is a scalar/None, else (n, dims).
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {rng!r}")
        phi, s = self.transition(dt)
        if dims is not None and (
            isinstance(dims, bool) or not isinstance(dims, (int, np.integer)) or dims < 1
        ):
            raise ValueError(f"dims must be an integer >= 1 or None, got {dims!r}")
        d = 1 if dims is None else int(dims)
        if x0 is not None:
            x0a = np.asarray(x0, dtype=np.float64)
            if x0a.ndim == 1:
                if dims is not None and x0a.shape != (d,):
                    raise ValueError(f"x0 must have shape ({d},), got {x0a.shape}")
                d = x0a.shape[0]
            elif x0a.ndim != 0:
                raise ValueError(f"x0 must be a scalar or 1-D, got shape {x0a.shape}")
            if not np.all(np.isfinite(x0a)):
                raise ValueError(f"x0 must be finite, got {x0!r}")
        squeeze = dims is None and (x0 is None or np.ndim(x0) == 0)
        x = np.empty((n, d))
        if x0 is None:
            x[0] = self.mu + math.sqrt(self.stationary_variance) * rng.standard_normal(d)
        else:
            x[0] = x0a
        ou_recursion(x, phi, s, self.mu, rng.standard_normal((n - 1, d)))
        return x[:, 0] if squeeze else x

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable configuration."""
        return {"type": "OrnsteinUhlenbeck", "rho": self.rho, "sigma": self.sigma, "mu": self.mu}


def ou_trajectory(
    duration: float,
    dt: float,
    centre: Any,
    rho: float = 10.0,
    sigma: float = 4.0,
    mu: float = 0.0,
    *,
    workspace: Any = ((-0.25, 0.25), (0.0, 0.6)),
    rng: np.random.Generator,
    tether_stiffness: float = 16.0,
    tether_damping: float = 8.0,
    velocity_limit: float | None = 2.0,
    acceleration_limit: float | None = 3.0,
    arm: Any = None,
    singular_tol: float = 0.05,
    segment_duration: float = 0.05,
    max_tries: int = 100_000,
) -> DesiredTrajectory:
    """A desired hand trajectory whose acceleration per axis is driven by the OU process of
    eq. 3.3, kept inside the workspace by a tether to ``centre`` and rejection (module
    docstring). Starts at rest at ``centre`` with a_OU = μ.

    Defaults (choices; the paper gives no values): ρ = 10 s⁻¹ (correlation time 0.1 s, so the
    acceleration changes sign several times within the 0.6 s shown in Fig. 2), σ = 4 m/s^2.5
    (OU standard deviation σ/√(2ρ) = 0.89 m/s²), a critically damped tether k_p = 16 s⁻²,
    k_v = 8 s⁻¹ (ω = 4 rad/s, ζ = 1). At dt = 1 ms the stationary standard deviations of the
    desired trajectory (discrete Lyapunov equation, checked in the tests) are 0.70 m/s²
    (acceleration), 0.072 m/s (velocity) and 2.4 cm (position) per axis, so Table 2's ±3 m/s²
    is a 4.3-σ bound and a ±15 cm box a 6-σ one: rejection is rare and the statistics are
    essentially those of the unconstrained Gaussian process.

    Parameters
    ----------
    duration, dt:
        Length and step [s]; duration must be a multiple of dt.
    centre:
        (2,) tether point c [m] (shoulder frame), must lie inside ``workspace``.
    rho, sigma, mu:
        OU parameters of the acceleration driver: ρ [1/s], σ [m/s^2.5], μ [m/s²].
    workspace:
        ((x_min, x_max), (y_min, y_max)) [m] the position must stay in (default Table 2's
        ranges).
    rng:
        numpy Generator (the only source of randomness: same seed, same trajectory).
    tether_stiffness, tether_damping:
        k_p [1/s²] and k_v [1/s] of a = a_OU − k_p(p − c) − k_v v (both ≥ 0; > 0 for a
        stationary process).
    velocity_limit, acceleration_limit:
        Reject samples with |v_i| [m/s] or |a_i| [m/s²] above these (Table 2: 2 and 3);
        None disables.
    arm:
        Optional TwoLinkArm: also reject positions it cannot reach or where |sin θ₂| <
        singular_tol.
    segment_duration:
        Length [s] of the segments drawn and accepted or rejected as a whole.
    max_tries:
        Total segment draws before giving up with ValueError (the bounds are then too tight
        for the parameters).
    """
    n = _n_samples(duration, dt)
    h = float(dt)
    c = np.asarray(centre, dtype=np.float64)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise ValueError(f"centre must be a finite (2,) array [m], got {centre!r}")
    try:
        ws = np.asarray(workspace, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"workspace must be ((x_min, x_max), (y_min, y_max)), got {workspace!r}"
        ) from None
    if ws.shape != (2, 2) or not np.all(np.isfinite(ws)) or np.any(ws[:, 0] >= ws[:, 1]):
        raise ValueError(
            f"workspace must be ((x_min, x_max), (y_min, y_max)) with min < max, got {workspace!r}"
        )
    if np.any(c < ws[:, 0]) or np.any(c > ws[:, 1]):
        raise ValueError(f"centre={c.tolist()} is outside workspace={ws.tolist()}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {rng!r}")
    kp = _positive("tether_stiffness", tether_stiffness, allow_zero=True)
    kv = _positive("tether_damping", tether_damping, allow_zero=True)
    vlim = np.inf if velocity_limit is None else _positive("velocity_limit", velocity_limit)
    alim = (
        np.inf
        if acceleration_limit is None
        else _positive("acceleration_limit", acceleration_limit)
    )
    seg = max(1, round(_positive("segment_duration", segment_duration) / h))
    if isinstance(max_tries, bool) or not isinstance(max_tries, (int, np.integer)) or max_tries < 1:
        raise ValueError(f"max_tries must be an integer >= 1, got {max_tries!r}")
    ou = OrnsteinUhlenbeck(rho, sigma, mu)
    phi, s = ou.transition(h)
    if arm is not None:
        q0 = arm.inverse_kinematics(c)  # raises naming p if the centre is unreachable
        if abs(math.sin(q0[1])) < singular_tol:
            raise ValueError(
                f"centre={c.tolist()} is within singular_tol={singular_tol} of "
                "the arm's singularity"
            )

    pos = np.empty((n, 2))
    vel = np.empty((n, 2))
    acc = np.empty((n, 2))
    pos[0] = c
    vel[0] = 0.0
    acc[0] = ou.mu
    # states[i] = generator state after the first 1 + i*seg samples
    states = [np.array([ou.mu, ou.mu, 0.0, 0.0, c[0], c[1]])]
    fails = [0]
    tries = 0
    filled = 1
    while filled < n:
        if tries >= max_tries:
            raise ValueError(
                f"ou_trajectory: no admissible trajectory after max_tries="
                f"{max_tries} segment draws; workspace={ws.tolist()}, limits "
                f"(v {velocity_limit}, a {acceleration_limit}) are too tight for "
                f"rho={rho}, sigma={sigma}, tether ({kp}, {kv})"
            )
        tries += 1
        m = min(seg, n - filled)
        st = states[-1].copy()
        P = pos[filled : filled + m]
        V = vel[filled : filled + m]
        A = acc[filled : filled + m]
        tethered_segment(
            st, m, h, phi, s, ou.mu, kp, kv, c[0], c[1], rng.standard_normal((m, 2)), P, V, A
        )
        ok = (
            np.all(P >= ws[:, 0])
            and np.all(P <= ws[:, 1])
            and np.all(np.abs(V) <= vlim)
            and np.all(np.abs(A) <= alim)
        )
        if ok and arm is not None:
            ok = bool(np.all(arm.reachable(P)))
            if ok:
                q = arm.inverse_kinematics(P)
                ok = bool(np.all(np.abs(np.sin(q[:, 1])) >= singular_tol))
        if ok:
            states.append(st)
            fails.append(0)
            filled += m
        else:
            fails[-1] += 1
            if fails[-1] > 20 and len(states) > 1:  # backtrack one segment
                states.pop()
                fails.pop()
                filled -= seg
    t = h * np.arange(n)
    return DesiredTrajectory(t, pos, vel, acc)


__all__ = ["OrnsteinUhlenbeck", "ou_trajectory"]
