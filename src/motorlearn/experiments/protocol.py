"""The sequential protocol of section 3.3: object 1 → object 2 → object 3 → force field.

For each object (OU trajectories, eq. 3.3): the session's training trajectory is first run under
PD alone (its inputs give eq. 3.5's σ²), then ``objects.n_epochs`` epochs replay that trajectory
with learning, the PD gains ×1, ×2, ×4 for objects 1-3. After every epoch the model is evaluated
with the base gains and learning off on the session's training trajectory (as the paper's
Fig. 3, "the training results"; ``objects.evaluate_on``) and, at the end of the session, also on
a held-out OU trajectory of the same object (the paper:
"after learning, the gains were set again to their base values"). Then the force field (eq. 3.2):
``force_field.n_epochs`` epochs of ``force_field.reaches_per_epoch`` minimum-jerk reaches
(eq. 3.4) each, with learning and base gains, every reach starting at rest at the start point. Finally retention: the three held-out object trajectories
with the final network. After every session (the three objects and the field) every task is
evaluated once more with learning off: the retention matrix.

Measured (Table 3): PD alone (base gains, no model) per task, PD + model after its session, PD +
model after the force field; the reach's hand paths, perpendicular deviations, position nMSE;
RF counts after each session. Nothing here is specific to LWPR: ``model_factory`` builds any
``InverseModel``.
"""

from __future__ import annotations

import copy
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np

from motorlearn.experiments.config import Config, reach_start_end, resolve_gains
from motorlearn.experiments.metrics import (
    max_perpendicular_deviation,
    object_nmse,
    perpendicular_deviation,
    position_nmse,
)
from motorlearn.experiments.results import (
    FieldRow,
    ObjectRow,
    ProtocolResult,
    ReachResult,
    Setup,
    Timing,
)
from motorlearn.experiments.retention import retention_matrix
from motorlearn.learning.fel import FeedbackErrorLearning
from motorlearn.learning.interface import InverseModel
from motorlearn.loop import MovementRecord, run_movement

__all__ = ["build_setup", "field_session_inputs", "run_sequential_protocol"]

OBJECT_NAMES = ("object1", "object2", "object3")


def _progress(total: int, enabled: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, leave=False, unit="mv")


class _Evaluations:
    """Movements with learning off, each run on a snapshot (a deep copy) of the model and the
    plant taken when it is submitted, on ``threads`` worker threads while the caller goes on
    learning. The compiled loop releases the GIL, so an evaluation runs on another core.

    The result is the record the movement would have given in place: an evaluation with
    learning off reads the model and leaves nothing behind that a later movement reads (the
    plant is reset at the start of every movement), so the snapshot is indistinguishable from
    the original (``tests/test_pinned_numbers.py`` checks it bit for bit). ``threads`` = 0 runs
    every evaluation at once in the caller's thread."""

    def __init__(self, threads: int) -> None:
        self._pool = ThreadPoolExecutor(threads, "evaluation") if threads > 0 else None

    def submit(self, run: Callable[..., MovementRecord], plant: Any, traj: Any, ctrl: Any,
               model: InverseModel) -> Future:
        """``run(plant, traj, ctrl, model, False)``: the record of ``plant`` following ``traj``
        under ``ctrl`` + ``model`` with learning off, as a future."""
        if self._pool is None:
            fut: Future = Future()
            fut.set_result(run(plant, traj, ctrl, model, False))
            return fut
        return self._pool.submit(run, copy.deepcopy(plant), traj, ctrl, copy.deepcopy(model),
                                 False)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)


def build_setup(config: Config, seed: int | None = None) -> Setup:
    """Arm, environments, controllers and desired trajectories of the protocol (no simulation),
    a :class:`~motorlearn.experiments.results.Setup`. The trajectories depend only on the seed.
    """
    from motorlearn.arm import TwoLinkArm
    from motorlearn.control import JointPD
    from motorlearn.environment import CurlField, MassSpringDamper

    seed = config.seed if seed is None else int(seed)
    arm = TwoLinkArm(config.arm.preset, shoulder=config.arm.shoulder)
    o = config.objects
    objects = [
        MassSpringDamper(o.mass[i], o.damping[i], o.stiffness[i], rest=o.rest) for i in range(3)
    ]
    field = CurlField(config.force_field.B_c)
    kp, kd = resolve_gains(config.controller)
    base = JointPD(kp, kd)
    ss = np.random.SeedSequence(seed)
    streams = [np.random.default_rng(s) for s in ss.spawn(6)]
    dt = config.simulation.dt
    train = [ou_desired(config, o.train_duration, streams[i], arm) for i in range(3)]
    evals = [ou_desired(config, o.eval_duration, streams[3 + i], arm) for i in range(3)]
    start, end = reach_start_end(config.force_field)
    reach = reach_desired(start, end, config.force_field.duration, config.force_field.hold, dt)
    return Setup(arm=arm, objects=tuple(objects), field=field, base=base, train=tuple(train),
                 eval=tuple(evals), reach=reach, reach_start=start, reach_end=end, seed=seed)


def ou_desired(config: Config, duration: float, rng: np.random.Generator, arm: Any = None) -> Any:
    """An OU desired trajectory (eq. 3.3) for the objects, inside the configured box, with its
    velocity and acceleration inside the normalisation ranges (Table 2: ±2 m/s, ±3 m/s²)."""
    from motorlearn.trajectory import ou_trajectory

    o = config.objects
    nf = config.normalisation
    cx, cy = o.centre
    hx, hy = o.half_width
    return ou_trajectory(
        duration,
        config.simulation.dt,
        centre=np.array(o.centre),
        rho=o.rho,
        sigma=o.sigma,
        mu=o.mu,
        workspace=((cx - hx, cx + hx), (cy - hy, cy + hy)),
        rng=rng,
        arm=arm,
        tether_stiffness=o.tether_stiffness,
        tether_damping=o.tether_damping,
        velocity_limit=min(abs(v) for v in (*nf.xd, *nf.yd)),
        acceleration_limit=min(abs(v) for v in (*nf.xdd, *nf.ydd)),
    )


def reach_desired(start: np.ndarray, end: np.ndarray, duration: float, hold: float, dt: float) -> Any:
    """Minimum-jerk reach (eq. 3.4) followed by ``hold`` seconds at the target."""
    from motorlearn.trajectory import DesiredTrajectory, minimum_jerk

    tr = minimum_jerk(start, end, duration, dt)
    n_hold = round(hold / dt)
    if n_hold == 0:
        return tr
    t_extra = tr.t[-1] + dt * np.arange(1, n_hold + 1)
    z = np.zeros((n_hold, 2))
    return DesiredTrajectory(
        np.concatenate([tr.t, t_extra]),
        np.concatenate([tr.position, np.tile(tr.position[-1], (n_hold, 1))]),
        np.concatenate([tr.velocity, z]),
        np.concatenate([tr.acceleration, z]),
    )


def field_session_inputs(config: Config, rec_pd: MovementRecord, field: Any) -> np.ndarray:
    """(N, 8) inputs whose variances give eq. 3.5's σ² for the force-field session.

    ``force_field.session_inputs = "desired"``: the desired reach (p_d, v_d, a_d) with the force
    input the field would produce along it (the force the hand exerts on the field, the
    negative of eq. 3.2's [[0, B_c], [−B_c, 0]] v_d, as the model's force input) [N];
    ``"pd_reach"``: the inputs measured on the reach under PD alone (``rec_pd.x``).
    Only the variances enter eq. 3.5, so the sign convention does not change the metric.
    """
    if config.force_field.session_inputs == "pd_reach":
        return rec_pd.x
    xs = np.array(rec_pd.x, dtype=float)
    xs[:, 6:8] = -field.force_on_hand(rec_pd.v_d)
    return xs


def make_plant(config: Config, arm: Any, env: Any) -> Any:
    from motorlearn.simulation.plant import Plant

    s = config.simulation
    return Plant(arm, env, dt=s.dt, method=s.method, substeps=s.substeps)


def run_sequential_protocol(
    config: Config,
    model_factory: Callable[[Config], InverseModel],
    *,
    seed: int | None = None,
    progress: bool = True,
    threads: int = 0,
) -> ProtocolResult:
    """Run the whole protocol; see the module docstring. Returns a
    :class:`~motorlearn.experiments.results.ProtocolResult` (``to_dict()``: the document of
    ``results.json``).

    ``threads`` > 0 runs the evaluations (learning off) on that many worker threads, each on a
    snapshot of the model, while learning goes on; the results are bit-identical to
    ``threads`` = 0 (everything in order in this thread) for a model whose evaluation leaves
    no state behind, as LWPR's does. Models that carry state from one movement to the next
    without learning (e.g. an HMM's belief) need ``threads`` = 0."""
    evaluations = _Evaluations(int(threads))
    try:
        return _run_protocol(config, model_factory, seed, progress, evaluations)
    finally:
        evaluations.close()


def _run_protocol(config: Config, model_factory: Callable[[Config], InverseModel],
                  seed: int | None, progress: bool, evaluations: _Evaluations) -> ProtocolResult:
    """The body of :func:`run_sequential_protocol`."""
    seed = config.seed if seed is None else int(seed)
    t_start = time.perf_counter()
    setup = build_setup(config, seed)
    arm, base = setup.arm, setup.base
    c = config.controller
    axes = config.metrics.object_axes
    eval_ctrl = base.scaled(c.eval_gain_scale) if c.eval_gain_scale != 1.0 else base
    model = model_factory(config)
    plants = [make_plant(config, arm, env) for env in setup.objects]
    plant_ff = make_plant(config, arm, setup.field)
    n_ep, n_ff = config.objects.n_epochs, config.force_field.n_epochs
    # movements run: 6 PD-alone object evaluations, 2 PD-alone reaches (field, null), per object
    # 1 PD-alone session run + 2 per epoch + 1 held-out evaluation, 1 PD-alone field session
    # run, the training reaches, 2 evaluation reaches (field, null), 6 retention evaluations,
    # and the retention matrix's 9 evaluations of the other tasks after each object session
    total = 32 + 6 * n_ep + n_ff * config.force_field.reaches_per_epoch
    bar = _progress(total, progress, f"lonini2009 seed {seed}")
    sim_time = {"learning": 0.0, "evaluation": 0.0}
    wall = {"learning": 0.0, "evaluation": 0.0}

    fel = FeedbackErrorLearning(model, update_period=config.fel.update_period)
    sim = config.simulation

    lock = threading.Lock()  # the accounts below, kept by evaluation threads too

    def run(plant: Any, traj: Any, ctrl: Any, m: InverseModel | None, learn: bool) -> MovementRecord:
        t0 = time.perf_counter()
        # an evaluation gets a FeedbackErrorLearning of its own (learning off: it only counts)
        rec = run_movement(plant, traj, ctrl, m, learn=learn, fel=fel if learn else None,
                           force_filter_tau=sim.force_filter_tau, force_delay=sim.force_delay)
        kind = "learning" if learn else "evaluation"
        with lock:
            wall[kind] += time.perf_counter() - t0
            sim_time[kind] += len(rec) * config.simulation.dt
            bar.update(1)
        return rec

    def evaluate(plant: Any, traj: Any, m: InverseModel) -> Future:
        """An evaluation (base gains, learning off) of ``m`` as it is now, as a future."""
        return evaluations.submit(run, plant, traj, eval_ctrl, m)

    def obj_nmse(rec: MovementRecord) -> float:
        return object_nmse(rec.a_d, rec.a, axes)

    def field_nmse(rec: MovementRecord) -> float:
        return position_nmse(rec.p_d, rec.p)

    def tasks_row(done: dict[str, Future]) -> list[tuple[Future, Callable]]:
        """A row of the retention matrix: every task with learning off (the objects on their
        Table 3 trajectory, the reach in the field), reusing the evaluations in ``done``; each
        entry an evaluation and the nMSE to take of it."""
        for j, task in enumerate(OBJECT_NAMES):
            if task not in done:
                done[task] = evaluate(plants[j], setup.trajectories(primary)[j], model)
        if "force_field" not in done:
            done["force_field"] = evaluate(plant_ff, setup.reach, model)
        return [(done[t], obj_nmse) for t in OBJECT_NAMES] + [(done["force_field"], field_nmse)]

    table: dict[str, Any] = {}
    rows: list[list[tuple[Future, Callable]]] = []
    train_curves: dict[str, list[float]] = {}
    eval_runs: dict[str, list[Future]] = {}
    held: dict[str, Future] = {}
    records: dict[str, Any] = {}
    size_by_session: dict[str, Any] = {}
    primary = "train" if config.objects.evaluate_on == "training" else "eval"
    secondary = "eval" if primary == "train" else "train"
    other_key = "held_out" if primary == "train" else "training"
    for i, name in enumerate(OBJECT_NAMES):
        rec_pd = run(plants[i], setup.trajectories(primary)[i], eval_ctrl, None, False)
        rec_pd2 = run(plants[i], setup.trajectories(secondary)[i], eval_ctrl, None, False)
        table[name] = {"pd": obj_nmse(rec_pd), other_key: {"pd": obj_nmse(rec_pd2)}}
        records[f"{name}_pd"] = rec_pd
    start, end = setup.reach_start, setup.reach_end
    rec_ff_pd = run(plant_ff, setup.reach, eval_ctrl, None, False)
    records["force_field_pd"] = rec_ff_pd
    rec_null = run(make_plant(config, arm, _null()), setup.reach, eval_ctrl, None, False)
    records["null_field_pd"] = rec_null

    # learning, in order; every evaluation is submitted (a snapshot of the model as it is) and
    # read once everything has been learned
    for i, name in enumerate(OBJECT_NAMES):
        ctrl = base.scaled(c.object_gain_scale[i])
        rec_sess = run(plants[i], setup.train[i], ctrl, None, False)
        table[name]["pd_training_gains"] = obj_nmse(rec_sess)
        model.start_session(rec_sess.x)
        train_curves[name], eval_runs[name] = [], []
        for _ in range(n_ep):
            rec_tr = run(plants[i], setup.train[i], ctrl, model, True)
            train_curves[name].append(obj_nmse(rec_tr))
            eval_runs[name].append(evaluate(plants[i], setup.trajectories(primary)[i], model))
        held[name] = evaluate(plants[i], setup.trajectories(secondary)[i], model)
        size_by_session[name] = _sizes(model)
        rows.append(tasks_row({name: eval_runs[name][-1]}))

    ctrl_ff = base.scaled(c.field_gain_scale) if c.field_gain_scale != 1.0 else base
    rec_sess = run(plant_ff, setup.reach, ctrl_ff, None, False)
    model.start_session(field_session_inputs(config, rec_sess, setup.field))
    fel.update_period = config.fel.field_update_period
    by_trial, nmse_by_trial, trial_records = [], [], []
    for _ in range(n_ff * config.force_field.reaches_per_epoch):
        rec_tr = run(plant_ff, setup.reach, ctrl_ff, model, True)
        by_trial.append(max_perpendicular_deviation(rec_tr.p, start, end))
        nmse_by_trial.append(field_nmse(rec_tr))
        trial_records.append(rec_tr)
    size_by_session["force_field"] = _sizes(model)
    ff_im = evaluate(plant_ff, setup.reach, model)
    null_im = evaluate(make_plant(config, arm, _null()), setup.reach, model)
    after = {name: (evaluate(plants[i], setup.trajectories(primary)[i], model),
                    evaluate(plants[i], setup.trajectories(secondary)[i], model))
             for i, name in enumerate(OBJECT_NAMES)}
    rows.append(tasks_row({**{k: after[k][0] for k in OBJECT_NAMES}, "force_field": ff_im}))

    # the evaluations, read in order
    curves: dict[str, Any] = {}
    for name in OBJECT_NAMES:
        recs_ev = [f.result() for f in eval_runs[name]]
        eval_curve = [obj_nmse(r) for r in recs_ev]
        table[name]["pd_im"] = eval_curve[-1]
        table[name][other_key]["pd_im"] = obj_nmse(held[name].result())
        records[f"{name}_pd_im"] = recs_ev[-1]
        curves[name] = {"train_nmse": train_curves[name], "eval_nmse": eval_curve}
    rec_ff_im = ff_im.result()
    records["force_field_pd_im"] = rec_ff_im
    records["force_field_trials"] = trial_records
    table["force_field"] = {"pd": field_nmse(rec_ff_pd), "pd_im": field_nmse(rec_ff_im)}
    curves["force_field"] = {
        "train_nmse": nmse_by_trial,
        "max_perpendicular_m": by_trial,
    }
    rec_null_im = records["null_field_pd_im"] = null_im.result()
    for name in OBJECT_NAMES:
        rec_ret = after[name][0].result()
        table[name]["after_ff"] = obj_nmse(rec_ret)
        table[name][other_key]["after_ff"] = obj_nmse(after[name][1].result())
        table[name]["delta"] = table[name]["after_ff"] - table[name]["pd_im"]
        records[f"{name}_after_ff"] = rec_ret
    matrix = [[nmse(f.result()) for f, nmse in row] for row in rows]
    bar.close()

    def signed_max(rec: MovementRecord) -> float:
        d = perpendicular_deviation(rec.p, start, end)
        return float(d[np.argmax(np.abs(d))])

    reach = ReachResult(
        start_m=start.tolist(),
        end_m=end.tolist(),
        pd_max_perpendicular_m=max_perpendicular_deviation(rec_ff_pd.p, start, end),
        pd_signed_max_perpendicular_m=signed_max(rec_ff_pd),
        pd_hook_clockwise=bool(signed_max(rec_ff_pd) > 0.0),
        trained_max_perpendicular_m=max_perpendicular_deviation(rec_ff_im.p, start, end),
        max_perpendicular_by_trial_m=by_trial,
        position_nmse_by_trial=nmse_by_trial,
        null_field_pd_position_nmse=position_nmse(rec_null.p_d, rec_null.p),
        null_field_pd_im_position_nmse=position_nmse(rec_null_im.p_d, rec_null_im.p),
        pd_endpoint_error_m=float(np.linalg.norm(rec_ff_pd.p[-1] - end)),
    )
    sizes = _sizes(model)
    elapsed = time.perf_counter() - t_start
    rows = {name: ObjectRow(pd=t["pd"], pd_im=t["pd_im"], after_ff=t["after_ff"],
                            delta=t["delta"], pd_training_gains=t["pd_training_gains"],
                            other_key=other_key, other=t[other_key])
            for name, t in ((n, table[n]) for n in OBJECT_NAMES)}
    return ProtocolResult(
        seed=seed,
        objects=rows,
        force_field=FieldRow(**table["force_field"]),
        n_rfs=sizes.get("per_output"),
        size=sizes["total"],
        size_by_session=size_by_session,
        reach=reach,
        curves=curves,
        records=records,
        session_variances=getattr(model, "session_variances", None),
        timing=Timing(wall_s=elapsed, simulated_s=sim_time, wall_by_kind_s=wall),
        retention_matrix=retention_matrix(matrix, [table[k]["pd"] for k in OBJECT_NAMES]
                                          + [table["force_field"]["pd"]]),
        model=model,
        model_arm=arm,
    )


def _null() -> Any:
    from motorlearn.environment import NullField

    return NullField()


def _sizes(model: InverseModel) -> dict[str, Any]:
    per = model.n_rfs() if hasattr(model, "n_rfs") else None
    return {"total": int(model.size()), "per_output": list(per) if per is not None else None}
