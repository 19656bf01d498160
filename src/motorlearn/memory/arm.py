"""A trial-level model on the arm: its state becomes the feed-forward compensation of a field.

:class:`TrialLevelLearner` implements the loop's :class:`~motorlearn.learning.interface.InverseModel`
contract around any trial-level model (:class:`SingleStateModel`, :class:`TwoStateModel`,
:class:`COIN`), so the same paradigms, measures and scorecard apply to arm-level and trial-level
models side by side.

Feed-forward (every control step t of trial n):

    τ̂_FF(t) = I(θ_d) θ̈_d + C(θ_d, θ̇_d) θ̇_d  +  J(θ_d(t))ᵀ · x_n · F_ref(p_d(t), v_d(t), a_d(t))

the first term the arm's own inverse dynamics along the desired movement (``baseline``, a choice:
the trial-level models describe adaptation from a practised baseline whose model of the arm is
taken as exact; "none" leaves the arm to the PD loop), x_n the model's motor output before the
trial (1 = full compensation), F_ref the force the hand
must exert on the reference field ``field`` along the desired trajectory (B v_d for a curl field;
motorlearn's convention, eq. 3.1: F is the force the hand exerts on the environment, the arm feels
−F, so Jᵀ F cancels it), and θ_d the desired posture (inverse kinematics of p_d): the command
is a plan, computed from the desired movement alone.

The error signal (once per trial, after the movement): the perturbation the trial experienced,

    f̂_n = Σ_t F(t) · F_ref(p(t), v(t), a_d(t)) / Σ_t |F_ref(p(t), v(t), a_d(t))|²

the regression slope of the measured interaction force F on the reference field's force pattern
at the actual hand position and velocity (the Step carries no measured acceleration, so the
desired one stands in; it matters only for reference fields with mass). For a velocity field of
strength s, F = s B v exactly, so f̂ = s whatever the hand did: the model receives, in the units of
its trial-level paradigm, the perturbation that was applied, as the two-state model's f_n and
COIN's state feedback. A kinematic error (the lateral deviation) would fold in the PD controller's
gains and the arm's dynamics, which the trial-level models do not represent.

On channel trials (:meth:`begin_trial` with ``channel=True``) the update uses e = 0 (the
two-state convention; COIN observes no feedback); f̂ on such a trial is the regression of the
channel force on the ideal compensation, i.e. the adaptation index, kept in ``measured``.
The state is updated once per trial, when the next movement starts or at :meth:`finish_trial`,
and only if the loop trained the model during the movement (``learn=True``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from motorlearn.environment.base import Environment
from motorlearn.errors import ConfigError
from motorlearn.learning.interface import InverseModelBase, Step
from motorlearn.memory._arm_learner import FEEDFORWARD, LEARN, TrialLearnerState, trial_learner_step

__all__ = ["TrialLevelLearner", "build_arm_learner", "trial_learner_step"]


class TrialLevelLearner(InverseModelBase):
    """A trial-level memory model driving the arm's feed-forward torque (module docstring).

    Parameters
    ----------
    model:
        A trial-level model with ``reset(seed)``, ``predict(cue)`` and ``update(f, channel, cue)``.
    arm:
        The :class:`~motorlearn.arm.TwoLinkArm` (for θ_d, J and the hand's actual kinematics).
    field:
        The reference environment whose compensation a state of 1 represents (e.g. the curl field
        of the paradigm's +1 trials). None: read it from the session, :meth:`start_session`
        (a runner prepares the session's inputs with the force the reference field would
        produce along the desired reaches).
    seed:
        Seed of the model (COIN's particle filter).
    baseline:
        "inverse_dynamics" (default): the feed-forward also carries the arm's own inverse
        dynamics along the desired movement, I(θ_d) θ̈_d + C(θ_d, θ̇_d) θ̇_d (eq. 2.1 without
        the environment): the trial-level models describe adaptation from a practised baseline,
        whose internal model of the arm is taken as exact. "none": PD alone carries the arm
        (the baseline reach then deviates by the PD loop's tracking error).
    """

    n_in = 8
    n_out = 2

    def __init__(self, model: Any, arm: Any, field: Environment | None = None, *,
                 seed: int | None = None, baseline: str = "inverse_dynamics") -> None:
        if baseline not in ("inverse_dynamics", "none"):
            raise ConfigError(f"baseline: expected 'inverse_dynamics' or 'none', got {baseline!r}")
        self.baseline = baseline
        for meth in ("reset", "predict", "update"):
            if not callable(getattr(model, meth, None)):
                raise ConfigError(f"model: expected a trial-level model with {meth}(), got {type(model).__name__}")
        if field is not None and not isinstance(field, Environment):
            raise ConfigError(f"field: expected an Environment or None, got {type(field).__name__}")
        self._field_from_session = field is None
        if field is None:
            from motorlearn.environment import NullField

            field = NullField()
        self.model = model
        self.arm = arm
        self.field = field
        self._par = np.ascontiguousarray(arm.params_array(), dtype=float)
        self._elbow = float(arm.elbow_sign)
        self._acc = np.zeros(7)
        """[elbow sign, x_n, Σ F·F_ref, Σ |F_ref|², learned (0/1), steps, baseline (0/1)] of the
        current movement, shared by the Python methods and the compiled kernels."""
        self.model.reset(seed)
        self.trial = 0
        """Trials completed (state updates made or skipped)."""
        self.output = float("nan")
        """x_n, the model's motor output for the current movement."""
        self.history: list[dict[str, Any]] = []
        """Per finished trial: output x_n, measured f̂_n, channel, cue, learned."""
        self._next = {"channel": False, "cue": None}
        self._current: dict[str, Any] | None = None

    def start_session(self, inputs: np.ndarray) -> None:
        """Without a ``field`` given: the reference field is the linear one that best explains
        the session's force input, F ≈ B v_d + K (p_d − p₀), by least squares over the (N, 8)
        ``inputs`` (exact for the velocity fields and springs of the paradigms). Directions the
        session's movements do not excite are left at zero (the minimum-norm solution): the
        estimate equals the field along the desired movements, which is where the feed-forward
        uses it. A force input that is not of that form is refused. With a ``field`` given:
        nothing to prepare."""
        if not self._field_from_session:
            return
        X = np.asarray(inputs, dtype=float)
        if X.ndim != 2 or X.shape[1] != 8 or X.shape[0] < 5 or not np.all(np.isfinite(X)):
            raise ConfigError(f"inputs: expected a finite (N >= 5, 8) array, got shape {X.shape}")
        p, v, F = X[:, 0:2], X[:, 2:4], X[:, 6:8]
        A = np.column_stack([v, p, np.ones(X.shape[0])])
        coef, *_ = np.linalg.lstsq(A, F, rcond=None)
        resid = F - A @ coef
        scale = max(float(np.abs(F).max()), 1e-12)
        if float(np.abs(resid).max()) > 1e-6 * scale:
            raise ConfigError("inputs: the session's force is not linear in the desired velocity "
                              f"and position (largest residual {float(np.abs(resid).max()):.3g} N), "
                              "so it names no reference field; give field= explicitly")
        B, K, c = coef[0:2].T, coef[2:4].T, coef[4]
        if float(np.abs(F).max()) == 0.0:
            B = K = np.zeros((2, 2))
            c = np.zeros(2)
        B = np.where(np.abs(B) < 1e-9 * max(np.abs(B).max(), 1e-300), 0.0, B)
        K = np.where(np.abs(K) < 1e-9 * max(np.abs(K).max(), 1e-300), 0.0, K)
        rest = np.linalg.lstsq(K, -c, rcond=None)[0] if np.any(K) else np.zeros(2)
        self.field = Environment(0.0, B, K, rest, name="reference field (from the session)")

    def rest(self, trials: int) -> None:
        """A break of ``trials`` trials without movement before the next one: the pending
        trial's update first, then the model's own decay over the break (its ``rest``)."""
        self.finish_trial()
        rest = getattr(self.model, "rest", None)
        if not callable(rest):
            raise ConfigError(f"model: {type(self.model).__name__} has no notion of time "
                              "(no rest method)")
        rest(trials)

    def set_cue(self, cue: int) -> None:
        """The next trial's sensory cue (COIN uses it; the state-space models ignore it)."""
        self._next["cue"] = cue

    # -- the trial protocol --------------------------------------------------------------------
    def begin_trial(self, *, channel: bool = False, cue: int | None = None) -> None:
        """Declare the next movement's trial type (call before it starts): a channel trial
        (error clamp) updates with e = 0; ``cue`` is the trial's sensory cue (COIN)."""
        self._next["channel"] = bool(channel)
        if cue is not None:
            self._next["cue"] = cue

    def start_movement(self) -> None:
        """Finish the previous trial (its once-per-trial update), then ask the model for x_n."""
        self.finish_trial()
        info, self._next = self._next, {"channel": False, "cue": None}
        self.output = float(self.model.predict(info["cue"]))
        self._current = dict(info)
        self._acc[:] = (self._elbow, self.output, 0.0, 0.0, 0.0, 0.0,
                        1.0 if self.baseline == "inverse_dynamics" else 0.0)

    def finish_trial(self) -> None:
        """The once-per-trial state update from the measured f̂ (e = 0 on a channel trial);
        nothing if no movement is pending. Called by the next :meth:`start_movement`."""
        cur, self._current = self._current, None
        if cur is None:
            return
        num, den, learned = self._acc[2], self._acc[3], bool(self._acc[4])
        measured = float(num / den) if den > 0 else 0.0
        if learned:
            self.model.update(measured, channel=cur["channel"], cue=cur["cue"])
        self.history.append({"output": self.output, "measured": measured, "channel": cur["channel"],
                             "cue": cur["cue"], "learned": learned})
        self.trial += 1

    @property
    def measured(self) -> np.ndarray:
        """(n_trials,) f̂ per finished trial (the adaptation index on channel trials)."""
        return np.array([h["measured"] for h in self.history])

    @property
    def outputs(self) -> np.ndarray:
        """(n_trials,) the motor output x_n of each finished trial."""
        return np.array([h["output"] for h in self.history])

    # -- the InverseModel contract ---------------------------------------------------------------
    def feedforward(self, step: Step) -> np.ndarray:
        """τ̂_FF = J(θ_d)ᵀ x_n F_ref(p_d, v_d, a_d); also accumulates this step's regression sums."""
        if self._current is None:          # used outside a movement: behave as a first movement
            self.start_movement()
        f = self.field
        out = np.empty(2)
        num, den = trial_learner_step(self._par, self._elbow,
                                      np.ascontiguousarray(step.x, dtype=float),
                                      np.ascontiguousarray(step.q, dtype=float),
                                      np.ascontiguousarray(step.qd, dtype=float),
                                      np.ascontiguousarray(f.M, dtype=float),
                                      np.ascontiguousarray(f.B, dtype=float),
                                      np.ascontiguousarray(f.K, dtype=float),
                                      np.ascontiguousarray(f.rest, dtype=float),
                                      self.output, self._acc[6], out)
        self._acc[2] += num
        self._acc[3] += den
        self._acc[5] += 1.0
        return out

    def compiled_learner(self) -> Any:
        """This learner's two functions of the learner contract
        (``motorlearn.learning.compiled.CompiledLearner``): the same arithmetic as
        :meth:`feedforward` and :meth:`learn`, on the arrays the Python methods use, so
        :meth:`finish_trial` reads either path's sums."""
        from motorlearn.learning.compiled import CompiledLearner

        if self._current is None:
            self.start_movement()
        f = self.field
        owner = TrialLearnerState(self._par, np.array(f.M, dtype=float), np.array(f.B, dtype=float),
                                  np.array(f.K, dtype=float), np.array(f.rest, dtype=float),
                                  self._acc)
        return CompiledLearner(FEEDFORWARD, LEARN, owner.address, owner)

    def learn(self, step: Step, target: np.ndarray) -> None:
        """The per-step pseudo-target is not used: the model learns once per trial from f̂. Marks
        the movement as a training movement."""
        if self._current is not None:
            self._acc[4] = 1.0

    def size(self) -> int:
        """Number of states (1 or 2) or, for COIN, the mean number of contexts (rounded)."""
        C = getattr(self.model, "C", None)
        if C is not None:
            return round(float(np.mean(C)))
        return int(np.size(getattr(self.model, "x", 1)))

    def diagnostics(self) -> np.ndarray:
        """(1,) the motor output x_n of the current movement."""
        return np.array([self.output])


def build_arm_learner(name: str, arm: Any, field: Environment | None = None, *,
                      seed: int | None = None, baseline: str = "inverse_dynamics",
                      **params: Any) -> TrialLevelLearner:
    """The trial-level model ``name`` ("single_state", "two_state", "coin"; parameters
    ``params``) on ``arm``, compensating ``field`` (None: the session's reference field): the
    builder an architecture registry holds."""
    from motorlearn.memory import build_model

    return TrialLevelLearner(build_model(name, **params), arm, field, seed=seed, baseline=baseline)
