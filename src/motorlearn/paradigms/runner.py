"""Run a paradigm on an arm-level architecture: every trial through the one control loop.

Per trial (a :class:`~motorlearn.paradigms.trials.TrialSpec`): the desired movement is a
minimum-jerk reach (eq. 3.4) from the start to the target in the movement time, then the hold;
the plant's environment is the trial's (the block's field; the null field in a catch trial; a
:class:`~motorlearn.environment.ForceChannel` along the reach line in a channel trial); the arm
starts at rest at the start; and :func:`motorlearn.simulation.run_movement` runs PD +
the model with feedback-error learning on, as in every trial of the human experiments (people
learn in catch and channel trials too). The record is reduced at once to a
:class:`TrialResult` (the measures of :mod:`motorlearn.paradigms.measures`), so a paradigm of
hundreds of trials keeps kilobytes, not the full signals.

Sessions (eq. 3.5, LWPR's initial metric; a no-op for the other models), by
:attr:`RunSettings.session`:

- ``"block"`` (default): before the first trial of each block, from that block's own inputs:
  the desired reaches of its trials with the force each trial's environment would produce
  along them (the block's field on normal trials; none on catch trials, which turn the field
  off, and on channel trials, whose walls push only off the line). Lonini et al. (2009) set
  σ² "at the beginning of each training session" from that session's input data; a block is
  the paradigm's unit of one condition, and the learner's prior comes from the block it is
  in, so a field or a reach of a later block does not shape the metric of an earlier one.
- ``"paradigm"``: once, before the first trial, from the desired reaches to every target of
  the paradigm with the force of the paradigm's reference field (its first field, or
  ``measures.reference_field``) along them: one session prepared for the field to be learned.

Breaks (``rest_before``): a model with a notion of time has a ``rest(trials)`` method, and a
break of T seconds is handed to it as round(T / ``inter_trial_interval``) trials without
movement (:meth:`~motorlearn.paradigms.language.Paradigm.rest_trials`; the rule of each model
is in its ``rest``). A model without one (the arm-level architectures: no decay over time) is
not told; the run records that the break was ignored (``ParadigmRun.notes``, the summary and
``run.json``). One with ``set_cue(value)`` is told the context cue before each trial (the
arm-level architectures have no cue input, and the scorecard says so). A trial-level memory
model (single-state, two-state, COIN) runs on the arm inside
:class:`~motorlearn.memory.arm.TrialLevelLearner`, compensating the reference field; it is
told before each trial whether it is a channel trial and its cue (the cue values of the
paradigm numbered 0, 1, ... in order of first appearance).

A trial whose plant diverges ends the run (``ParadigmRun.diverged_at``, and the cause in
``diverged``); the command line reports it as a failed run (:func:`raise_if_diverged`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motorlearn.errors import ConfigError, PlantDiverged, RunFailed
from motorlearn.paradigms import measures as M
from motorlearn.paradigms.language import NULL, Paradigm
from motorlearn.paradigms.trials import TrialSpec, expand

__all__ = ["PATH_SAMPLES", "SESSIONS", "ParadigmRun", "RunSettings", "TrialResult",
           "check_reachable", "raise_if_diverged", "run_paradigm"]

PATH_SAMPLES = 40
"""Samples of each trial's perpendicular-deviation profile kept for figures and the
mirror-image comparison (time-normalised over the reach)."""


SESSIONS = ("block", "paradigm")
"""When eq. 3.5's metric is set: before each block from its inputs, or once per paradigm."""


@dataclass(frozen=True)
class RunSettings:
    """The loop's fixed parts: arm preset, PD gains, step [s], FEL update period [steps], and
    ``session``: when eq. 3.5's metric is set (:data:`SESSIONS`; the module docstring)."""

    arm_preset: str = "shadmehr1994"
    gains: str = "lonini2009_stable"
    dt: float = 1e-3
    update_period: int = 10
    session: str = "block"


@dataclass(frozen=True)
class TrialResult:
    """The measures of one trial (SI units; deviations signed, + to the left of the reach).

    pe_pv: perpendicular error at peak velocity [m]; max_pe: signed maximum perpendicular
    error [m]; path: perpendicular deviation at PATH_SAMPLES instants over the reach [m];
    adaptation_index: on channel trials, the regression of the lateral force on the ideal
    compensating force of the reference field (NaN otherwise); channel_max_dev: on channel
    trials, the largest |perpendicular deviation| [m]; lateral_force_peak: on channel trials,
    the lateral force at peak speed [N]; ff_norm: RMS feed-forward torque [N·m].
    """

    spec: TrialSpec
    pe_pv: float
    max_pe: float
    path: tuple[float, ...]
    adaptation_index: float = float("nan")
    channel_max_dev: float = float("nan")
    lateral_force_peak: float = float("nan")
    ff_norm: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        d = {k: v for k, v in self.__dict__.items() if k != "spec"}
        d["path"] = list(self.path)
        d.update(self.spec.__dict__)
        return d


@dataclass
class ParadigmRun:
    """All trials of one paradigm on one model."""

    paradigm: Paradigm
    model: str
    trials: list[TrialResult] = field(default_factory=list)
    diverged_at: int | None = None
    diverged: str | None = None
    """Where (block, environment) and why the plant diverged in trial ``diverged_at`` (None:
    it did not)."""
    seconds: float = 0.0
    breaks: list[dict[str, Any]] = field(default_factory=list)
    """Per break (``rest_before`` > 0): block, seconds, trials without movement, and whether
    the model was told (``applied``)."""
    notes: list[str] = field(default_factory=list)
    """What the run did not do that the paradigm asks for (a break the model ignores)."""

    def select(self, block: str | None = None, kind: str | None = None,
               context: int | None = None, direction: float | None = None) -> list[TrialResult]:
        """The trials matching every given filter, in order."""
        out = []
        for r in self.trials:
            s = r.spec
            if block is not None and s.block != block:
                continue
            if kind is not None and s.kind != kind:
                continue
            if context is not None and s.context != context:
                continue
            if direction is not None and not np.isclose(s.direction_deg, direction):
                continue
            out.append(r)
        return out

    def series(self, attr: str, **filters: Any) -> np.ndarray:
        return np.array([getattr(r, attr) for r in self.select(**filters)], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        return {"paradigm": self.paradigm.name, "model": self.model,
                "diverged_at": self.diverged_at, "diverged": self.diverged,
                "seconds": self.seconds, "breaks": self.breaks, "notes": self.notes,
                "trials": [t.to_dict() for t in self.trials]}


def _trajectory(spec: TrialSpec, dt: float) -> Any:
    """Minimum-jerk reach (eq. 3.4) then ``hold`` seconds at the target."""
    from motorlearn.trajectory import DesiredTrajectory, minimum_jerk

    tr = minimum_jerk(spec.start, spec.target, spec.movement_time, dt)
    if round(spec.hold / dt) > 0:
        tr = tr.then(DesiredTrajectory.hold(spec.target, spec.hold, dt))
    return tr


def _environments(paradigm: Paradigm) -> dict[str, Any]:
    from motorlearn.environment import NullField

    envs = {name: f.build() for name, f in paradigm.fields.items()}
    envs[NULL] = NullField()
    return envs


def _session_inputs(trials: list[TrialSpec], force_env: Callable[[TrialSpec], Any], arm: Any,
                    dt: float) -> np.ndarray:
    """(N, 8) the desired reaches of ``trials`` (each distinct one once), with the force of
    ``force_env(trial)`` along them (None: no force)."""
    from motorlearn.loop import desired_record

    rows = []
    seen = set()
    for s in trials:
        env = force_env(s)
        key = (s.start, s.target, s.movement_time, s.hold, id(env))
        if key in seen:
            continue
        seen.add(key)
        tr = _trajectory(s, dt)
        q_d, qd_d, _ = arm.joint_trajectory(tr.position, tr.velocity, tr.acceleration)
        rec = desired_record(tr.t, tr.position, tr.velocity, tr.acceleration, q_d, qd_d)
        x = rec.x.copy()
        if env is not None:
            x[:, 6:8] = env.force(tr.position, tr.velocity, np.zeros_like(tr.velocity))
        rows.append(x)
    return np.concatenate(rows)


def check_reachable(paradigm: Paradigm, arm: Any) -> None:
    """Every reach of ``paradigm`` inside the workspace of ``arm`` (a
    :class:`~motorlearn.arm.TwoLinkArm`): the start, each target and the straight line
    between them within the annulus of the arm's reach limits around the shoulder; else
    ConfigError naming the key (``reach.start``, ``block[2].distance``, ...)."""
    rmin, rmax = arm.reach_limits
    sh = np.asarray(arm.shoulder, dtype=float)
    base = paradigm.reach

    def key(i: int, b: Any, name: str) -> str:
        return "reach." + name if getattr(b.reach, name) == getattr(base, name) \
            else f"block[{i}].{name}"

    def dist(p: Any) -> float:
        return float(np.hypot(p[0] - sh[0], p[1] - sh[1]))

    limits = f"the arm reaches {rmin:.3f} to {rmax:.3f} m from the shoulder at {sh.tolist()}"
    for i, b in enumerate(paradigm.blocks):
        r = b.reach
        if not rmin <= dist(r.start) <= rmax:
            raise ConfigError(f"{key(i, b, 'start')}: {list(r.start)} is outside the arm's "
                              f"workspace ({dist(r.start):.3f} m from the shoulder; {limits})")
        reaches = list(r.targets())
        if b.probes is not None and b.probes.directions_deg is not None:
            from dataclasses import replace

            reaches += replace(r, directions_deg=b.probes.directions_deg, target=None).targets()
        for t, _ in reaches:
            s0 = np.asarray(r.start, dtype=float)
            d = t - s0
            u = float(np.clip(np.dot(sh - s0, d) / max(float(np.dot(d, d)), 1e-300), 0.0, 1.0))
            near = dist(s0 + u * d)
            if dist(t) > rmax or near < rmin:
                name = "target" if r.target is not None else "distance"
                raise ConfigError(
                    f"{key(i, b, name)}: the reach from {list(r.start)} to "
                    f"{np.round(t, 4).tolist()} leaves the arm's workspace ({limits})")


def raise_if_diverged(runs: list[ParadigmRun]) -> None:
    """RunFailed naming every run whose plant diverged: model, paradigm, trial, block and
    cause (the command line exits 1; nothing of the run is kept)."""
    bad = [r for r in runs if r.diverged_at is not None]
    if not bad:
        return
    parts = [f"{r.model} on {r.paradigm.name}, trial {r.diverged_at} ({r.diverged})"
             for r in bad]
    raise RunFailed(
        "the run failed: the simulated arm diverged: " + "; ".join(parts) + ". The field or "
        "the channel may be too stiff for the PD loop at this step, or the learned "
        "feed-forward drove it unstable. Nothing was written; the output folder was left as "
        "it was.")


def summarise_trial(spec: TrialSpec, rec: Any, reference: Any) -> TrialResult:
    """The measures of one recorded trial (``reference``: the field of the ideal force)."""
    n_reach = min(len(rec), max(2, round(spec.movement_time / float(rec.t[1] - rec.t[0])) + 1))
    p = rec.p
    perp = M.perpendicular_deviation(p, spec.start, spec.target)
    idx = np.linspace(0, n_reach - 1, PATH_SAMPLES).round().astype(int)
    kw: dict[str, Any] = {}
    if spec.kind == "channel":
        lat = M.lateral_force(rec.F, spec.start, spec.target)
        kw["channel_max_dev"] = float(np.abs(perp).max())
        kw["lateral_force_peak"] = float(lat[M.peak_speed_index(rec.v)])
        if reference is not None:
            ideal = M.ideal_lateral_force(reference, p, rec.v, spec.start, spec.target)
            kw["adaptation_index"] = M.adaptation_index(lat, ideal)
    return TrialResult(
        spec=spec,
        pe_pv=M.perpendicular_error_at_peak_velocity(p, rec.v, spec.start, spec.target),
        max_pe=M.max_perpendicular_error(p[:n_reach], spec.start, spec.target),
        path=tuple(float(v) for v in perp[idx]),
        ff_norm=float(np.sqrt(np.mean(rec.tau_ff ** 2))),
        **kw,
    )


def run_paradigm(paradigm: Paradigm, model: Any, *, settings: RunSettings = RunSettings(),
                 name: str = "model", seed: int | None = None,
                 progress: Callable[[int], None] | None = None) -> ParadigmRun:
    """Run every trial of ``paradigm`` on ``model`` (an InverseModel, or None for PD alone)."""
    from motorlearn.arm import TwoLinkArm
    from motorlearn.control import JointPD
    from motorlearn.environment import ForceChannel
    from motorlearn.learning.fel import FeedbackErrorLearning
    from motorlearn.loop import run_movement
    from motorlearn.simulation import Plant

    t0 = time.perf_counter()
    trials = expand(paradigm, seed)
    envs = _environments(paradigm)
    ref_name = paradigm.reference_field or next(
        (t.field for t in trials if t.field != NULL), None)
    reference = envs[ref_name] if ref_name is not None else None
    arm = TwoLinkArm(settings.arm_preset)
    ctrl = JointPD.from_preset(settings.gains)
    plant = Plant(arm, envs[NULL], dt=settings.dt)
    fel = None
    from motorlearn.memory.arm import TrialLevelLearner
    from motorlearn.paradigms.trial_level import is_trial_level

    takes_rest = callable(getattr(model, "rest", None))
    if model is not None and is_trial_level(model):
        if reference is None:
            raise ConfigError(f"paradigm {paradigm.name!r}: a trial-level model needs a field "
                              "to compensate (measures.reference_field)")
        model = TrialLevelLearner(model, arm, reference,
                                  seed=paradigm.seed if seed is None else seed)
    if settings.session not in SESSIONS:
        raise ConfigError(f"session: expected one of {', '.join(SESSIONS)}, "
                          f"got {settings.session!r}")
    by_block: dict[int, list[TrialSpec]] = {}
    for s in trials:
        by_block.setdefault(s.block_index, []).append(s)

    def block_force(s: TrialSpec) -> Any:
        return envs[s.field] if s.kind == "normal" and s.field != NULL else None

    cue_labels: dict[float, int] = {}
    if model is not None:
        if settings.session == "paradigm":
            model.start_session(_session_inputs(trials, lambda s: reference, arm, settings.dt))
        fel = FeedbackErrorLearning(model, update_period=settings.update_period)
    run = ParadigmRun(paradigm=paradigm, model=name)
    for spec in trials:
        if spec.rest_before > 0:
            n = paradigm.rest_trials(spec.rest_before)
            run.breaks.append({"block": spec.block, "seconds": spec.rest_before,
                               "trials_without_movement": n, "applied": takes_rest})
            if takes_rest:
                model.rest(n)
            else:
                run.notes.append(f"rest_before: ignored by {name} (no notion of time): the "
                                 f"{spec.rest_before:g}-s break before block {spec.block!r}")
        if model is not None and settings.session == "block" and spec.trial_in_block == 0:
            model.start_session(_session_inputs(by_block[spec.block_index], block_force, arm,
                                                settings.dt))
        if spec.cue is not None and hasattr(model, "set_cue"):
            model.set_cue(spec.cue)
        if hasattr(model, "begin_trial"):
            cue = None if spec.cue is None else cue_labels.setdefault(spec.cue, len(cue_labels))
            model.begin_trial(channel=spec.kind == "channel", cue=cue)
        if spec.kind == "channel":
            env = ForceChannel(spec.start, spec.target, paradigm.channel.stiffness,
                               paradigm.channel.damping)
        elif spec.kind == "catch":
            env = envs[NULL]
        else:
            env = envs[spec.field]
        plant.environment = env
        try:
            rec = run_movement(plant, _trajectory(spec, settings.dt), ctrl, model,
                               learn=model is not None, fel=fel)
            if not np.all(np.isfinite(rec.p)):
                raise PlantDiverged(f"trial {spec.index}: non-finite hand position")
        except PlantDiverged as exc:
            where = f"environment {spec.field!r}" if spec.kind == "normal" else \
                f"a {spec.kind} trial"
            run.diverged_at = spec.index
            run.diverged = f"block {spec.block!r}, {where}: {exc}"
            break
        run.trials.append(summarise_trial(spec, rec, reference))
        if progress is not None:
            progress(1)
    if hasattr(model, "finish_trial"):
        model.finish_trial()
    run.seconds = time.perf_counter() - t0
    return run
