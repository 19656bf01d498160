"""The paper's inverse model: LWPR(8 → 2) with Table 2's normalisation and eq. 3.5's metric.

Inputs x = (x, y, ẋ, ẏ, ẍ, ÿ, F_x, F_y) (desired hand state + measured interaction force) and
outputs τ = (τ_sho, τ_elb) are mapped to [-1, 1] by (v − mid) / half-range with the ranges of
Table 2 before they reach LWPR; centres and metrics of the RFs live in that normalised space.

At the start of every training session (:meth:`LWPRInverseModel.start_session`) the initial
distance metric becomes

    init_D = h · diag(1/σ₁², …, 1/σ₈²),  h = 0.5                          (eq. 3.5)

with σᵢ² the variance of normalised input i in that session's data recorded under PD alone,
floored at ``variance_floor`` (an input that barely varies, e.g. x in a straight forward reach,
would otherwise give an infinitely narrow RF). Following the reference library's semantics of
``init_D``, the new metric applies to the RFs created from then on; RFs allocated in earlier
sessions keep the metric they learned. This is what lets the network retain the objects while
it learns the force field: overwriting the metric of every RF would change what old RFs
represent (their activation region) without new data about their old task.

The force inputs (F_x, F_y) may be read differently (``force_metric``, ``force_sigma_max``;
the paper is silent on how eq. 3.5 treats a session whose forces are much larger than an
earlier one's). Eq. 3.5 read per session makes a heavy object's RFs as wide in F as that
object's own force spread, several times a light object's whole force range, so the heavy
object's RFs answer on the light object's inputs and the force input no longer separates the
contexts (the paper's discussion: a new task must "occupy a different space (i.e., activate
different RFs)"). ``force_metric = "narrowest"`` takes σ² of the force inputs as the smallest
seen in any session so far (no session makes RFs wider in F than an earlier one's);
``force_sigma_max`` caps σ of the force inputs at a fixed force scale [N].
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from motorlearn.learning.compiled import CompiledLearner
from motorlearn.learning.interface import InverseModelBase, Step
from motorlearn.learning.lwpr_parameters import PARAMETERS as MODEL_PARAMETERS
from motorlearn.lwpr.parameters import PARAMETERS as LWPR_PARAMETERS

__all__ = ["FORCE_INPUTS", "LWPRInverseModel"]

FORCE_INPUTS = slice(6, 8)
"""Where the interaction force (F_x, F_y) sits in the 8 inputs."""


def _centre_keys(lw: Any, output: int) -> set[bytes]:
    return {np.ascontiguousarray(c).tobytes() for c in lw.rfs(output).centers}


def _mid_half(ranges: np.ndarray, name: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    r = np.asarray(ranges, dtype=float)
    if r.shape != (n, 2) or not np.all(np.isfinite(r)) or not np.all(r[:, 1] > r[:, 0]):
        raise ValueError(f"{name}: expected ({n}, 2) finite [low, high] rows with low < high, got {r.tolist()}")
    return 0.5 * (r[:, 0] + r[:, 1]), 0.5 * (r[:, 1] - r[:, 0])


class LWPRInverseModel(InverseModelBase):
    """LWPR inverse model of arm + environment (section 2, eqs. 2.2-2.4, 3.5; Table 2).

    Parameters
    ----------
    input_ranges:
        (8, 2) [low, high] of the inputs in physical units (Table 2).
    output_ranges:
        (2, 2) [low, high] of the torques [N·m] (Table 2).
    h:
        Scale of eq. 3.5's initial metric (paper: 0.5).
    variance_floor:
        Lower bound of σᵢ² in normalised units in eq. 3.5.
    force_metric:
        σ² of the force inputs in eq. 3.5: ``"session"`` (this session's, as printed) or
        ``"narrowest"`` (the smallest over the sessions so far, this one included).
    force_sigma_max:
        Upper bound of σ of the force inputs in eq. 3.5 [N] (0: none).
    initial_D:
        init_D before the first session (scalar, normalised units); eq. 3.5 replaces it at
        every :meth:`start_session`.
    **lwpr_kwargs:
        Passed to :class:`motorlearn.lwpr.LWPR` (w_gen = 0.1 in the paper, init_alpha, update_D,
        diag_only, meta, penalty, init_lambda, final_lambda, tau_lambda, w_prune, kernel).
    """

    n_in = 8
    n_out = 2
    receptive_fields = True
    sees_force = True
    name = "lwpr"
    label = "LWPR (force input)"
    short = "LWPR"
    step_cost_s = 10e-6
    table = None
    """Its parameters are the protocol's ``[lwpr]`` and ``[normalisation]``."""

    @classmethod
    def from_protocol(cls, protocol: Any, params: Any, seed: int) -> Any:
        """:meth:`from_config` (LWPR draws no random numbers: ``seed`` is unused)."""
        return cls.from_config(protocol)

    def __init__(
        self,
        input_ranges: Any,
        output_ranges: Any,
        *,
        h: float = 0.5,
        variance_floor: float = 1e-3,
        force_metric: str = "session",
        force_sigma_max: float = 0.0,
        initial_D: float = 25.0,
        **lwpr_kwargs: Any,
    ) -> None:
        from motorlearn.lwpr import LWPR

        self._in_mid, self._in_half = _mid_half(input_ranges, "input_ranges", 8)
        self._out_mid, self._out_half = _mid_half(output_ranges, "output_ranges", 2)
        self.h = MODEL_PARAMETERS["h"].check(h)
        self.variance_floor = MODEL_PARAMETERS["variance_floor"].check(variance_floor)
        self.force_metric = MODEL_PARAMETERS["force_metric"].check(force_metric)
        self.force_sigma_max = MODEL_PARAMETERS["force_sigma_max"].check(force_sigma_max)
        self._in_scale = 1.0 / self._in_half
        self.lwpr = LWPR(8, 2, init_D=initial_D, diag_only=lwpr_kwargs.pop("diag_only", True), **lwpr_kwargs)
        self.session_variances: list[list[float]] = []
        """σ² (normalised) of every session so far, as used in eq. 3.5."""
        self._session_centres: list[list[set[bytes]]] = []
        self._prev_step: Step | None = None
        self._prev_xn = np.zeros(8)
        self._yn = np.zeros(2)

    @classmethod
    def from_config(cls, config: Any) -> LWPRInverseModel:
        """The model described by a :class:`motorlearn.experiments.config.Config`: every field
        of ``[lwpr]`` that is an LWPR hyper-parameter (``motorlearn.lwpr.parameters``) is
        passed to LWPR by name, the others are this model's own (``lwpr_parameters``)."""
        lw = config.lwpr
        names = [f.name for f in dataclasses.fields(lw)]
        own = {k: getattr(lw, k) for k in names if k in MODEL_PARAMETERS}
        lwpr = {k: getattr(lw, k) for k in names if k in LWPR_PARAMETERS}
        return cls(config.normalisation.input_ranges(), config.normalisation.output_ranges(),
                   **own, **lwpr)

    # ------------------------------------------------------------------ normalisation
    def normalise_inputs(self, x: np.ndarray) -> np.ndarray:
        """Table 2: (x − mid) / half-range, (8,) or (N, 8)."""
        return (np.asarray(x, dtype=float) - self._in_mid) * self._in_scale

    def session_metric(self, inputs: np.ndarray) -> np.ndarray:
        """The diagonal of eq. 3.5's init_D for a session's (N, 8) physical inputs."""
        xs = np.asarray(inputs, dtype=float)
        if xs.ndim != 2 or xs.shape[1] != 8 or xs.shape[0] < 2:
            raise ValueError(f"inputs: expected shape (N >= 2, 8), got {xs.shape}")
        if not np.all(np.isfinite(xs)):
            raise ValueError("inputs: contains NaN or infinite values")
        var = np.maximum(self.normalise_inputs(xs).var(axis=0), self.variance_floor)
        if self.force_sigma_max > 0.0:
            cap = (self.force_sigma_max / self._in_half[FORCE_INPUTS]) ** 2
            var[FORCE_INPUTS] = np.maximum(np.minimum(var[FORCE_INPUTS], cap), self.variance_floor)
        return self.h / var

    # ------------------------------------------------------------------ InverseModel
    def start_session(self, inputs: np.ndarray) -> None:
        """Eq. 3.5: init_D = h·diag(1/σ²) from this session's inputs (RFs created from now on);
        with ``force_metric = "narrowest"`` the force inputs' σ² is the smallest so far."""
        d = self.session_metric(inputs)
        if self.force_metric == "narrowest" and self.session_variances:
            earlier = np.min(np.asarray(self.session_variances)[:, FORCE_INPUTS], axis=0)
            d[FORCE_INPUTS] = np.maximum(d[FORCE_INPUTS], self.h / earlier)
        self.lwpr.init_D = d
        self.session_variances.append((self.h / d).tolist())
        self._session_centres.append([_centre_keys(self.lwpr, o) for o in range(2)])

    def rf_sessions(self, output: int = 0) -> np.ndarray:
        """(K,) index of the session (0 = the first :meth:`start_session`) in which each RF of
        ``output`` was created; -1 for RFs created before any session. An RF's centre never
        moves (LWPR), so it is found by its centre among those present at each session start."""
        keys = [np.ascontiguousarray(c).tobytes() for c in self.lwpr.rfs(output).centers]
        out = np.full(len(keys), -1, dtype=np.int64)
        # an RF absent at the starts of sessions 0..s and present at later ones was created
        # in session s
        for k, key in enumerate(keys):
            last = -1
            for s, snap in enumerate(self._session_centres):
                if key not in snap[output]:
                    last = s
            out[k] = last
        return out

    @property
    def input_half_ranges(self) -> np.ndarray:
        """Half-ranges of Table 2's input normalisation (8,) [physical units]."""
        return self._in_half.copy()

    @property
    def output_half_ranges(self) -> np.ndarray:
        """Half-ranges of Table 2's torque normalisation (2,) [N·m]."""
        return self._out_half.copy()

    def start_movement(self) -> None:
        """No memory across movements besides the one-step cache of the normalised input."""
        self._prev_step = None

    def feedforward(self, step: Step) -> np.ndarray:
        """τ̂_FF [N·m] (2,): the LWPR prediction (0 where no RF is trustworthy yet)."""
        xn = (step.x - self._in_mid) * self._in_scale
        self._prev_step = step
        self._prev_xn = xn
        yn = self.lwpr.predict(xn, fill_value=0.0)
        return yn * self._out_half + self._out_mid

    def learn(self, step: Step, target: np.ndarray) -> None:
        """One LWPR update with the pseudo-target of eq. 2.5 (physical units in, normalised inside)."""
        if step is self._prev_step:
            xn = self._prev_xn
        else:
            xn = (step.x - self._in_mid) * self._in_scale
        np.subtract(target, self._out_mid, out=self._yn)
        self._yn /= self._out_half
        self.lwpr.update(xn, self._yn)

    def size(self) -> int:
        """Receptive fields summed over the two outputs."""
        return int(sum(self.lwpr.n_rfs))

    def most_active_rf(self, x: np.ndarray) -> np.ndarray | None:
        """Index of the most active receptive field of the first output at each input row
        (N, 8) [physical units] (eq. 2.2: the smallest distance in the RF's metric), from
        LWPR's public state; None before the first RF."""
        if self.lwpr.n_rfs[0] == 0:
            return None
        rfs = self.lwpr.rfs(0)
        z = self.normalise_inputs(x)
        d = z[:, None, :] - np.asarray(rfs.centers)[None]
        q = np.einsum("nki,kij,nkj->nk", d, np.asarray(rfs.D), d)
        return np.argmin(q, axis=1)

    def n_rfs(self) -> tuple[int, ...]:
        """Receptive fields per output (shoulder, elbow)."""
        return tuple(int(k) for k in self.lwpr.n_rfs)

    def compiled_learner(self) -> CompiledLearner:
        """This model's two functions of the learner contract for the control loop's compiled
        path (:mod:`motorlearn.learning.compiled`; ``_lwpr_learner.pyx``): the same arithmetic
        as :meth:`feedforward` and :meth:`learn`, calling LWPR's C entry points on its
        buffers. Take a fresh one for every movement (the state changes when LWPR grows; the
        handle's ``grow`` enlarges LWPR and returns the new handle)."""
        from motorlearn.learning import _lwpr_learner as C

        owner = C.LWPRLearnerState(self.lwpr.buffers, self._in_mid, self._in_scale,
                                   self._out_mid, self._out_half)

        def grow() -> CompiledLearner:
            self.lwpr._grow()
            return self.compiled_learner()

        return CompiledLearner(C.FEEDFORWARD_ADDRESS, C.LEARN_ADDRESS, owner.address(), owner,
                               grow)
