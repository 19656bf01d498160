"""The comparison's protocols for one architecture and seed: the sequential protocol's summary,
the interleaved protocol (objects switching during movements) and the switching test."""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from motorlearn.errors import PlantDiverged
from motorlearn.experiments import architectures as registry
from motorlearn.experiments.compare.config import CompareConfig, make_model
from motorlearn.experiments.results import ProtocolResult, Setup

__all__ = ["OBJECTS", "interleaved_protocol", "run_job", "run_switching_movement", "switching_test"]

OBJECTS = ("object1", "object2", "object3")


def _model_info(model: Any) -> dict[str, Any]:
    info: dict[str, Any] = {"size": int(model.size())}
    if hasattr(model, "config"):
        info["config"] = model.config()
    if hasattr(model, "n_rfs"):
        info["n_rfs"] = [int(v) for v in model.n_rfs()]
    return info


def _schedule(duration: float, dwell: tuple[float, float], envs: list[Any],
              rng: np.random.Generator) -> tuple[list[tuple[float, Any]], list[int]]:
    sched, ids = [], []
    t, cur = 0.0, int(rng.integers(3))
    while t < duration:
        sched.append((t, envs[cur]))
        ids.append(cur)
        t += float(rng.uniform(*dwell))
        cur = (cur + int(rng.integers(1, 3))) % 3
    return sched, ids


def run_switching_movement(plant: Any, traj: Any, controller: Any, model: Any,
                           schedule: list[tuple[float, Any]], *, learn: bool,
                           segmented: bool, fel: Any = None) -> Any:
    """One movement whose environment follows ``schedule``: one ``run_movement`` call with
    ``environment_schedule``, or (``segmented``) consecutive single-environment pieces with the
    plant state carried over. ``fel`` (a FeedbackErrorLearning around ``model``) sets the
    update period, as in the sequential protocol. Returns one MovementRecord (env_index =
    schedule entry)."""
    from motorlearn.loop import MovementRecord, run_movement

    if not segmented:
        return run_movement(plant, traj, controller, model, learn=learn,
                            environment_schedule=schedule, fel=fel)
    dt = float(traj.t[1] - traj.t[0])
    n = len(traj)
    starts = [min(n, max(0, math.ceil((ts - traj.t[0]) / dt - 1e-9))) for ts, _ in schedule]
    pieces = []
    for k, (i0, (_, env)) in enumerate(zip(starts, schedule, strict=True)):
        i1 = starts[k + 1] if k + 1 < len(starts) else n
        if i1 - i0 < 2:
            continue
        plant.environment = env
        rec = run_movement(plant, traj[i0:i1], controller, model, learn=learn, reset=not pieces,
                           fel=fel)
        rec.env_index[:] = k
        pieces.append(rec)
    return MovementRecord(**{f.name: np.concatenate([getattr(r, f.name) for r in pieces])
                             for f in dataclasses.fields(MovementRecord)})


def responsibilities(model: Any) -> bool:
    """The model declares that its diagnostics are its modules' responsibilities."""
    return bool(getattr(model, "reports_responsibilities", False))


def receptive_fields(model: Any) -> bool:
    """The model declares that it can name its most active receptive field
    (``most_active_rf(x)``)."""
    return bool(getattr(model, "receptive_fields", False))


def _lwpr_rf_selector(model: Any, recs: list[Any]) -> tuple[Any, dict[str, int] | None]:
    """LWPR's 'selection': each RF is owned by the object in whose evaluation movement it was most
    often the most active RF; the selection at a step is the owner of its most active RF (−1 for
    an RF never most active in any evaluation). Returns (selector, RF counts per owner)."""
    per_obj = [model.most_active_rf(r.x) for r in recs]
    if any(a is None for a in per_obj):
        return None, None
    k = int(model.n_rfs()[0])
    counts = np.zeros((3, k))
    for o, a in enumerate(per_obj):
        counts[o] += np.bincount(a, minlength=k)
    owner = np.where(counts.sum(axis=0) > 0, np.argmax(counts, axis=0), -1)

    def selector(rec: Any) -> np.ndarray:
        return owner[model.most_active_rf(rec.x)]

    return selector, {f"object{o + 1}": int(np.sum(owner == o)) for o in range(3)} | {
        "none": int(np.sum(owner < 0))}


def _responsibility_assignment(records: list[Any]) -> list[int] | None:
    """Module most responsible in each object's evaluation movement (None if no responsibilities)."""
    if not records or records[0].diagnostics.shape[1] == 0:
        return None
    return [int(np.argmax(r.diagnostics.mean(axis=0))) for r in records]


def switching_test(model: Any, setup: Setup, cfg: CompareConfig, seed: int,
                   assignment: list[int] | None, modular: bool, keep_trace: bool,
                   selector: Any = None) -> dict[str, Any]:
    """Held-out movement with unannounced object changes (no learning); see the module doc.

    The selection signal per step is argmax of the responsibilities (``modular``) or
    ``selector(record)`` (LWPR: the object that owns the most active receptive field), compared
    with ``assignment[object]``."""
    from motorlearn.experiments.metrics import object_nmse
    from motorlearn.experiments.protocol import make_plant, ou_desired
    from motorlearn.loop import run_movement

    p = cfg.protocol
    sw = cfg.switching
    rng = np.random.default_rng(np.random.SeedSequence([seed, 77]))
    traj = ou_desired(p, sw.duration, rng)
    sched, ids = _schedule(sw.duration, sw.dwell, setup.objects, rng)
    plant = make_plant(p, setup.arm, setup.objects[ids[0]])
    base = setup.base
    rec = run_movement(plant, traj, base, model, learn=False, environment_schedule=sched)
    rec_pd = run_movement(plant, traj, base, None, learn=False, environment_schedule=sched)
    dt = p.simulation.dt
    w = max(1, round(sw.window / dt))
    n = len(rec)
    starts = [math.ceil(ts / dt - 1e-9) for ts, _ in sched[1:]]
    starts = [i for i in starts if i + w <= n]
    obj_after = ids[1:1 + len(starts)]
    idx = np.concatenate([np.arange(i, i + w) for i in starts]) if starts else np.arange(0)
    out: dict[str, Any] = {
        "n_switches": len(starts),
        "window_s": sw.window,
        "pd_im_nmse_window": object_nmse(rec.a_d[idx], rec.a[idx], p.metrics.object_axes)
        if len(idx) else None,
        "pd_nmse_window": object_nmse(rec_pd.a_d[idx], rec_pd.a[idx], p.metrics.object_axes)
        if len(idx) else None,
        "pd_im_nmse_whole": object_nmse(rec.a_d, rec.a, p.metrics.object_axes),
    }
    diag = rec.diagnostics
    win = None
    if modular and assignment is not None and diag.shape[1]:
        win = np.argmax(diag, axis=1)
    elif selector is not None and assignment is not None:
        win = selector(rec)
    if win is not None and starts:
        correct_at_end, frac, lat = [], [], []
        for i0, o in zip(starts, obj_after, strict=True):
            target = assignment[o]
            seg = win[i0:i0 + w] == target
            correct_at_end.append(bool(win[i0 + w - 1] == target))
            frac.append(float(seg.mean()))
            hit = np.flatnonzero(seg)
            lat.append(float(hit[0] * dt) if hit.size else None)
        lats = [v for v in lat if v is not None]
        out.update({
            "selection_correct_at_window_end": float(np.mean(correct_at_end)),
            "selection_correct_fraction_of_window": float(np.mean(frac)),
            "selection_latency_s_median": float(np.median(lats)) if lats else None,
            "selection_never_correct": int(sum(v is None for v in lat)),
            "assignment_distinct": bool(len(set(assignment)) == len(assignment)),
        })
        if not modular:
            out["selection_signal"] = "owner object of the most active receptive field"
    elif diag.shape[1] and starts:
        lat = []
        for i0 in starts:
            ref = diag[i0 - 1] if i0 > 0 else diag[0]
            ch = np.flatnonzero(np.any(diag[i0:i0 + w] != ref, axis=1))
            lat.append(float(ch[0] * dt) if ch.size else None)
        lats = [v for v in lat if v is not None]
        out["diagnostics_change_latency_s_median"] = float(np.median(lats)) if lats else None
        out["diagnostics_unchanged_switches"] = int(sum(v is None for v in lat))
    if keep_trace:
        out["trace"] = {
            "t": rec.t[::5].tolist(), "object": np.asarray(ids)[rec.env_index][::5].tolist(),
            "responsibilities": diag[::5].tolist() if modular else [],
            "assignment": assignment,
        }
    return out


def interleaved_protocol(arch: str, cfg: CompareConfig, seed: int, setup: Setup,
                         keep_trace: bool) -> tuple[dict[str, Any], Any]:
    """Training with objects switching during movements, then per-object evaluation."""
    from motorlearn.experiments.metrics import object_nmse
    from motorlearn.experiments.protocol import make_plant, ou_desired
    from motorlearn.learning.fel import FeedbackErrorLearning
    from motorlearn.loop import run_movement

    p = cfg.protocol
    it = cfg.interleaved
    axes = p.metrics.object_axes
    model = make_model(arch, cfg, seed)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 41]))
    base = setup.base
    ctrl = base.scaled(it.gain_scale)
    plant = make_plant(p, setup.arm, setup.objects[0])
    period = it.update_period.get(arch, p.fel.update_period)
    fel = FeedbackErrorLearning(model, update_period=period)
    t0 = time.perf_counter()
    curve = []
    for k in range(it.n_movements):
        traj = ou_desired(p, it.duration, rng)
        sched, _ = _schedule(it.duration, it.dwell, setup.objects, rng)
        if k == 0:
            rec0 = run_movement(plant, traj, ctrl, None, environment_schedule=sched)
            model.start_session(rec0.x)
        rec = run_switching_movement(plant, traj, ctrl, model, sched, learn=True,
                                     segmented=it.segmented, fel=fel)
        curve.append(object_nmse(rec.a_d, rec.a, axes))
    train_wall = time.perf_counter() - t0
    ev_rng = np.random.default_rng(np.random.SeedSequence([seed, 53]))
    evals = [ou_desired(p, it.eval_duration, ev_rng) for _ in range(3)]
    res: dict[str, Any] = {"train_nmse_by_movement": curve, "train_wall_s": train_wall}
    recs = []
    for i, name in enumerate(OBJECTS):
        pl = make_plant(p, setup.arm, setup.objects[i])
        r_pd = run_movement(pl, evals[i], base, None)
        r_im = run_movement(pl, evals[i], base, model)
        recs.append(r_im)
        res[name] = {"pd": object_nmse(r_pd.a_d, r_pd.a, axes),
                     "pd_im": object_nmse(r_im.a_d, r_im.a, axes)}
        if r_im.diagnostics.shape[1] and responsibilities(model):
            res[name]["mean_responsibilities"] = r_im.diagnostics.mean(axis=0).tolist()
    modular = responsibilities(model)
    assignment = _responsibility_assignment(recs) if modular else None
    selector = None
    if receptive_fields(model):
        selector, owners = _lwpr_rf_selector(model, recs)
        if selector is not None:
            assignment = [0, 1, 2]
            res["rf_owners"] = owners
    res["assignment"] = assignment
    res["switching"] = switching_test(model, setup, cfg, seed, assignment, modular, keep_trace,
                                      selector)
    res["model"] = _model_info(model)
    return res, model


def run_job(job: tuple[str, int, dict[str, Any]]) -> dict[str, Any]:
    """One architecture × seed: sequential protocol, interleaved protocol, switching tests."""
    arch, seed, cfg_blob = job
    cfg: CompareConfig = cfg_blob["cfg"]
    from motorlearn.experiments.protocol import build_setup, run_sequential_protocol

    t0 = time.perf_counter()
    keep_trace = seed == cfg_blob["first_seed"]
    setup = build_setup(cfg.protocol, seed)
    built: list[Any] = []

    def factory(_config: Any) -> Any:
        m = make_model(arch, cfg, seed)
        built.append(m)
        return m

    try:
        seq = run_sequential_protocol(cfg.protocol, factory, seed=seed, progress=False)
    except PlantDiverged as exc:
        # a learner that drives the arm unstable (non-finite torques or states) is a result,
        # not a crash; any other error is a bug and propagates
        seq = None
        seq_error = f"{type(exc).__name__}: {exc}"
    if seq is None:
        sequential: dict[str, Any] = {"failed": seq_error}
    else:
        sequential = _sequential_summary(arch, seq, built[-1], setup, cfg, seed)
    t1 = time.perf_counter()
    try:
        inter, _ = interleaved_protocol(arch, cfg, seed, setup, keep_trace)
    except PlantDiverged as exc:
        inter = {"failed": f"{type(exc).__name__}: {exc}"}
    inter["wall_s"] = time.perf_counter() - t1
    return {"architecture": arch, "seed": seed, "sequential": sequential, "interleaved": inter,
            "wall_s": time.perf_counter() - t0}


def _sequential_summary(arch: str, seq: ProtocolResult, seq_model: Any, setup: Setup,
                        cfg: CompareConfig, seed: int) -> dict[str, Any]:
    sequential: dict[str, Any] = {
        "table3": seq.table3,
        "curves": seq.curves,
        "reach": {k: getattr(seq.reach, k) for k in ("pd_max_perpendicular_m",
                                                     "trained_max_perpendicular_m",
                                                     "max_perpendicular_by_trial_m")},
        "size": seq.size,
        "size_by_session": seq.size_by_session,
        "model": _model_info(seq_model),
        "wall_s": seq.timing.wall_s,
    }
    if responsibilities(seq_model):
        recs = seq.records
        usage = {}
        for name in OBJECTS:
            usage[f"{name}_after_session"] = recs[f"{name}_pd_im"].diagnostics.mean(0).tolist()
            usage[f"{name}_after_ff"] = recs[f"{name}_after_ff"].diagnostics.mean(0).tolist()
        usage["force_field"] = recs["force_field_pd_im"].diagnostics.mean(0).tolist()
        sequential["mean_responsibilities"] = usage
        if registry.get(arch).switching_after_sequential:
            assign = _responsibility_assignment([recs[f"{n}_after_ff"] for n in OBJECTS])
            sequential["switching"] = switching_test(seq_model, setup, cfg, seed, assign, True,
                                                     False)
            sequential["switching"]["assignment"] = assign
    return sequential
