"""Feasibility of a valid configuration, checked before anything runs.

Three checks, each raising :class:`~motorlearn.errors.InfeasibleConfig` (a ``ConfigError``)
whose message names the key, the value and the estimate:

* **Stability of the PD loop** with the arm, each object and the field, at the gains each
  session uses. The plant's dynamics are linearised at rest at the task's positions (central
  differences of the coupled forward dynamics, eqs. 2.1 and 3.1, around the static torque),
  giving ẋ = A x + B τ for x = (δθ, δθ̇). The configured integrator with its sub-steps is
  applied to that linear system exactly (RK4's polynomial, or the semi-implicit Euler map),
  with τ = −K_p δθ − K_d δθ̇ (eq. 3.6) held over each control step, as the loop does: the
  loop is refused when the spectral radius of that one-step map exceeds 1 (or when the
  linearisation is not finite). Positive-definite gains make the continuous loop stable
  whatever the curl field (it does no work); what goes wrong is the sampled loop: K_p = 1e12
  or B_c = 1e4 N·s/m at dt = 1 ms. The learned feed-forward can still destabilise a stable PD
  loop; that shows as :class:`~motorlearn.errors.PlantDiverged` during the run.
* **Memory**: the samples held at once (desired trajectories, the recorded movements the
  figures need, the force-field trials), from the durations, dt and the counts, against the
  memory available (``MemAvailable``). Refused without appeal: more than the machine has
  cannot run.
* **Run time**: simulated seconds × (per-step cost of the learner + sub-steps × the cost of
  one integration sub-step), with per-step costs on the fast side of what
  ``benchmarks/compare_bench.py`` measures on a 2-core machine (constants below), so that the
  estimate is a lower bound. Counts above
  :data:`COUNT_LIMITS` or an estimate above :data:`MAX_RUN_HOURS` are refused unless
  ``force`` (``--force``).

The thresholds are choices (the sources are silent): they are module constants here and are
listed in the README.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from motorlearn.errors import InfeasibleConfig

__all__ = [
    "COUNT_LIMITS",
    "MAX_RUN_HOURS",
    "PARADIGM_TRIAL_BYTES",
    "Estimate",
    "available_memory",
    "check_compare",
    "check_paradigm",
    "check_reproduce",
    "closed_loop_radius",
    "format_bytes",
    "format_duration",
]

MAX_RUN_HOURS = 24.0
"""Estimated run times above this are refused unless ``--force``."""

COUNT_LIMITS: dict[str, int] = {
    "objects.n_epochs": 1000,
    "force_field.n_epochs": 1000,
    "force_field.reaches_per_epoch": 1000,
    "simulation.substeps": 1000,
    "seeds": 1000,
    "interleaved.n_movements": 10_000,
    "paradigm.trials": 100_000,
}
"""Upper bounds of the counts (``--force`` runs above them)."""

MAX_SUBSTEPS_HARD = 2**31 - 1
"""The compiled kernels count sub-steps in a machine integer: above this, refused always."""

PD_STEP_COST_S = 0.3e-6
"""Wall time of one control step of a PD-alone movement in compiled code [s]; a learner's
own cost is its class's declared ``step_cost_s``."""
SUBSTEP_COST_S = 0.15e-6
"""Wall time of one RK4 integration sub-step of the coupled plant [s]."""

RECORD_FLOATS = 36
"""8-byte values per control step of a MovementRecord (t, 13 pairs, 8 inputs, env index)."""
TRAJECTORY_FLOATS = 11
"""8-byte values per sample of a desired trajectory (t, p, v, a and the joint targets)."""
BASE_MEMORY = 400 * 2**20
"""Python, NumPy, SciPy and matplotlib loaded, with the compiled core (an upper bound) [bytes]."""
RUN_SUMMARY_BYTES = 200_000
"""What `compare` keeps of one architecture × seed after it finished (curves, trace) [bytes]."""
PARADIGM_TRIAL_BYTES = 6 * 1024
"""What a paradigm run holds per trial at its peak: the trial's spec and measures, their dict
and JSON text for ``run.json`` (an upper bound of what tracemalloc shows) [bytes]."""
PARADIGM_TRIAL_COST_S = 3e-3
"""Wall time of one paradigm trial outside the control steps (its trajectory, inverse
kinematics, measures; a lower bound on a 2-core machine) [s]."""


@dataclass(frozen=True)
class Estimate:
    """What a run will need: ``memory_bytes`` at peak, ``run_s`` wall seconds, the largest
    spectral radius of the sampled PD loop (< 1: stable) and where it is reached."""

    memory_bytes: float
    run_s: float
    radius: float
    radius_where: str

    def summary(self) -> str:
        """One line for the user: "estimated 12 s and 480 MiB"."""
        return (f"estimated {format_duration(self.run_s)} (at least) and "
                f"{format_bytes(self.memory_bytes)} of memory")

    def to_dict(self) -> dict[str, Any]:
        return {"memory_bytes": self.memory_bytes, "run_s": self.run_s,
                "pd_loop_spectral_radius": self.radius, "pd_loop_worst_case": self.radius_where}


def step_cost(name: str) -> float:
    """The declared wall time of one control step of architecture ``name`` [s]
    (``step_cost_s`` of its class); InfeasibleConfig when its entry declares none."""
    from motorlearn.experiments import architectures as registry

    cost = registry.get(name).step_cost_s
    if cost is None:
        raise InfeasibleConfig(f"{name}: its model declares no step_cost_s (the wall time of "
                               "one control step the run-time estimate needs)")
    return cost


def _is_trial_level(name: str) -> bool:
    from motorlearn.memory import MODELS

    return name in MODELS


# ----------------------------------------------------------------------------- formatting
def format_bytes(n: float) -> str:
    """1.5 GiB, 14.6 TiB, ... (binary units)."""
    if not math.isfinite(n):
        return "more than can be counted"
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if n < 1024 or unit == "EiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{n:.0f} B"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


def format_duration(s: float) -> str:
    """3 s, 12 min, 5.2 h, 19,000 h, ..."""
    if not math.isfinite(s) or s > 1e15:
        return "longer than can be counted"
    if s < 1:
        return "under 1 s"
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    h = s / 3600
    return f"{h:.2g} h" if h < 100 else f"{h:,.0f} h"


def available_memory() -> float:
    """Bytes of memory available to a new process (``MemAvailable``; total RAM elsewhere)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        import os

        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


# ----------------------------------------------------------------------------- stability
def _linearise(plant: Any, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A (4, 4), B (4, 2)) of ẋ = A x + B δτ around rest at q0 under the static torque."""
    tau0 = plant.inverse_dynamics(q0, np.zeros(2), np.zeros(2))
    pts_q, pts_w, pts_t = [], [], []
    hq, hw = 1e-6, 1e-6
    ht = 1e-6 * (1.0 + float(np.max(np.abs(tau0))))
    for j in range(2):
        e = np.eye(2)[j]
        for s in (1.0, -1.0):
            pts_q.append(q0 + s * hq * e)
            pts_w.append(np.zeros(2))
            pts_t.append(tau0)
    for j in range(2):
        e = np.eye(2)[j]
        for s in (1.0, -1.0):
            pts_q.append(q0)
            pts_w.append(s * hw * e)
            pts_t.append(tau0)
    for j in range(2):
        e = np.eye(2)[j]
        for s in (1.0, -1.0):
            pts_q.append(q0)
            pts_w.append(np.zeros(2))
            pts_t.append(tau0 + s * ht * e)
    acc = plant.forward_dynamics(np.array(pts_q), np.array(pts_w), np.array(pts_t))
    d = (acc[0::2] - acc[1::2])  # 6 central differences, (6, 2)
    a_q = (d[0:2] / (2 * hq)).T
    a_w = (d[2:4] / (2 * hw)).T
    b = (d[4:6] / (2 * ht)).T
    A = np.zeros((4, 4))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = a_q
    A[2:4, 2:4] = a_w
    B = np.zeros((4, 2))
    B[2:4] = b
    return A, B


def _substep_map(A: np.ndarray, B: np.ndarray, h: float, method: str) -> np.ndarray:
    """(6, 6) map of one integration sub-step of h seconds on z = (x, τ), τ held."""
    Z = np.zeros((6, 6))
    Z[0:4, 0:4] = A
    Z[0:4, 4:6] = B
    if method == "rk4":  # RK4 on a linear autonomous system: the degree-4 Taylor polynomial
        hz = h * Z
        term = np.eye(6)
        out = np.eye(6)
        for k in range(1, 5):
            term = term @ hz / k
            out = out + term
        return out
    # semi-implicit Euler: v' = v + h (A_q q + A_v v + B τ); q' = q + h v'
    m = np.eye(6)
    m[2:4, :] = np.eye(6)[2:4] + h * Z[2:4]
    out = np.eye(6)
    out[2:4] = m[2:4]
    out[0:2] = np.eye(6)[0:2] + h * out[2:4]
    return out


def closed_loop_radius(plant: Any, q0: np.ndarray, Kp: np.ndarray, Kd: np.ndarray,
                       dt: float, substeps: int, method: str) -> float:
    """Spectral radius of the one-control-step map of the linearised plant under PD control
    (τ = −K_p δθ − K_d δθ̇ held over dt); ``inf`` when the linearisation is not finite."""
    with np.errstate(all="ignore"):
        A, B = _linearise(plant, q0)
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
            return math.inf
        step = np.linalg.matrix_power(_substep_map(A, B, dt / substeps, method), int(substeps))
        if not np.all(np.isfinite(step)):
            return math.inf
        K = np.hstack([Kp, Kd])
        phi = step[0:4, 0:4] - step[0:4, 4:6] @ K
        if not np.all(np.isfinite(phi)):
            return math.inf
        return float(np.max(np.abs(np.linalg.eigvals(phi))))


def _stability(protocol: Any, extra_object_scales: tuple[float, ...] = ()) -> tuple[float, str]:
    """Worst spectral radius over every (environment, gain scale, position) the protocol uses;
    raises InfeasibleConfig above 1."""
    from motorlearn.arm import TwoLinkArm
    from motorlearn.environment import CurlField, MassSpringDamper, NullField
    from motorlearn.experiments.config import reach_start_end, resolve_gains
    from motorlearn.simulation.plant import Plant

    s, o, ff, c = protocol.simulation, protocol.objects, protocol.force_field, protocol.controller
    arm = TwoLinkArm(protocol.arm.preset, shoulder=protocol.arm.shoulder)
    kp, kd = resolve_gains(c)
    start, end = reach_start_end(ff)
    reach_pts = [start, 0.5 * (start + end), end]
    centre = np.array(o.centre, dtype=float)
    cases: list[tuple[str, Any, float, list[np.ndarray], str]] = []
    for i in range(3):
        try:
            env = MassSpringDamper(o.mass[i], o.damping[i], o.stiffness[i], rest=o.rest)
        except ValueError as exc:
            raise InfeasibleConfig(f"objects: object {i + 1}: {exc}") from None
        scales = {c.object_gain_scale[i]: f"controller.object_gain_scale[{i}]",
                  c.eval_gain_scale: "controller.eval_gain_scale"}
        for k in extra_object_scales:
            scales.setdefault(k, "interleaved.gain_scale")
        for k, key in scales.items():
            cases.append((f"object {i + 1}", env, k, [centre], key))
    try:
        field = CurlField(ff.B_c)
    except ValueError as exc:
        raise InfeasibleConfig(f"force_field.B_c: {exc}") from None
    for k, key in ((c.field_gain_scale, "controller.field_gain_scale"),
                   (c.eval_gain_scale, "controller.eval_gain_scale")):
        cases.append(("the curl field", field, k, reach_pts, key))
    cases.append(("the null field", NullField(), c.eval_gain_scale, reach_pts,
                  "controller.eval_gain_scale"))
    worst, where = 0.0, ""
    for name, env, k, pts, key in cases:
        plant = Plant(arm, env, dt=s.dt, method=s.method, substeps=1)
        for p in pts:
            q0 = arm.inverse_kinematics(np.asarray(p, dtype=float))
            r = closed_loop_radius(plant, q0, k * kp, k * kd, s.dt, s.substeps, s.method)
            label = f"{name} at {np.round(p, 3).tolist()} m with gains × {k:g} ({key})"
            if not r < 1.0:
                culprit = _stability_culprit(arm, env, name, q0, protocol, k * kp, k * kd, key)
                shown = (f"multiplies errors by up to {r:.3g} per control step (needs < 1)"
                         if math.isfinite(r) else "overflows (not finite)")
                raise InfeasibleConfig(
                    f"{culprit}: the PD loop diverges with {label}: the linearised loop "
                    f"{shown} at simulation.dt = {s.dt:g} s, {s.substeps} sub-step(s), "
                    f"{s.method}")
            if r > worst:
                worst, where = r, label
    return worst, where


def _stability_culprit(arm: Any, env: Any, env_name: str, q0: np.ndarray, protocol: Any,
                       Kp: np.ndarray, Kd: np.ndarray, scale_key: str) -> str:
    """The key to name for an unstable case: the gains if the loop is unstable without the
    environment too, else the environment's parameter whose removal makes it stable."""
    from motorlearn.environment import CurlField, MassSpringDamper, NullField
    from motorlearn.simulation.plant import Plant

    s, o, c = protocol.simulation, protocol.objects, protocol.controller

    def stable(e: Any) -> bool:
        pl = Plant(arm, e, dt=s.dt, method=s.method, substeps=1)
        return closed_loop_radius(pl, q0, Kp, Kd, s.dt, s.substeps, s.method) < 1.0

    gains = "controller.Kp/controller.Kd" if c.Kp is not None else "controller.gains"
    if scale_key != "controller.eval_gain_scale" or c.eval_gain_scale != 1.0:
        gains = f"{gains} × {scale_key}"
    if not stable(NullField()):
        return f"{gains} (with simulation.dt)"
    if isinstance(env, CurlField):
        return "force_field.B_c"
    if isinstance(env, MassSpringDamper) and env_name.startswith("object "):
        i = int(env_name.split()[1]) - 1
        m, b, k = o.mass[i], o.damping[i], o.stiffness[i]
        for key, trial in ((f"objects.stiffness[{i}]", (m, b, 0.0)),
                           (f"objects.damping[{i}]", (m, 0.0, k)),
                           (f"objects.mass[{i}]", (0.0, b, k))):
            if stable(MassSpringDamper(*trial, rest=o.rest)):
                return key
        return f"objects.mass[{i}]/objects.damping[{i}]/objects.stiffness[{i}]"
    return gains


# ----------------------------------------------------------------------------- size and time
def _steps(duration: float, dt: float) -> float:
    return duration / dt + 1.0


def _protocol_size(p: Any, dt: float | None = None) -> dict[str, Any]:
    """Samples and simulated steps of the sequential protocol, per contributing key (at
    ``dt``, default the configured one)."""
    o, ff, s = p.objects, p.force_field, p.simulation
    dt = s.dt if dt is None else dt
    n_tr, n_ev = _steps(o.train_duration, dt), _steps(o.eval_duration, dt)
    n_reach = _steps(ff.duration + ff.hold, dt)
    trials = float(ff.n_epochs) * float(ff.reaches_per_epoch)
    n_primary = n_tr if o.evaluate_on == "training" else n_ev
    # held at once: 6 desired trajectories, 9 object records for the figures, 2 working
    # records, every force-field trial and 4 more reach records
    held = {
        "objects.train_duration": 3 * n_tr * TRAJECTORY_FLOATS
        + (9 * (n_primary if o.evaluate_on == "training" else 0) + 2 * n_tr) * RECORD_FLOATS,
        "objects.eval_duration": 3 * n_ev * TRAJECTORY_FLOATS
        + 9 * (n_primary if o.evaluate_on == "held_out" else 0) * RECORD_FLOATS,
        # every trial's record is kept (the figures and the per-trial curves read them)
        "force_field.n_epochs/force_field.reaches_per_epoch/force_field.duration":
            (trials + 4) * n_reach * RECORD_FLOATS + n_reach * TRAJECTORY_FLOATS,
    }
    learn_steps = 3 * float(o.n_epochs) * n_tr + trials * n_reach
    pd_steps = 3 * (n_tr + 2 * n_ev) + 4 * n_reach
    eval_steps = 3 * float(o.n_epochs) * n_primary + 3 * (3 * n_ev + 2 * n_tr) + 2 * n_reach
    return {"held": held, "learn_steps": learn_steps, "pd_steps": pd_steps,
            "eval_steps": eval_steps, "n_reach": n_reach}


def _check_counts(counts: dict[str, float], run_s: float, force: bool) -> None:
    if force:
        return
    for key, value in counts.items():
        limit = COUNT_LIMITS.get(key)
        if limit is not None and value > limit:
            raise InfeasibleConfig(
                f"{key}: {value:g} is above the limit of {limit:,} (estimated run time "
                f"{format_duration(run_s)}); --force runs it anyway")
    if run_s > MAX_RUN_HOURS * 3600:
        key = max(counts, key=lambda k: counts[k] / COUNT_LIMITS.get(k, 1)) if counts else "config"
        raise InfeasibleConfig(
            f"{key}: the run would take about {format_duration(run_s)} (estimated; more than "
            f"{MAX_RUN_HOURS:g} h); --force runs it anyway")


def _check_memory(held_at: Any, dt: float, extra: float = 0.0,
                  available: float | None = None) -> float:
    """Refuse when the samples held at once (``held_at(dt)``: values per contributing key)
    need more memory than is available; names the key that contributes most, or
    ``simulation.dt`` when the run would fit at a 1 ms step."""
    held = held_at(dt)
    total = BASE_MEMORY + 8.0 * sum(held.values()) + extra
    avail = available_memory() if available is None else available
    if not total <= avail:
        at_1ms = BASE_MEMORY + 8.0 * sum(held_at(1e-3).values()) + extra
        key = "simulation.dt" if dt < 1e-3 and at_1ms <= avail else max(held, key=held.get)
        raise InfeasibleConfig(
            f"{key}: the run needs about {format_bytes(total)} of memory at simulation.dt = "
            f"{dt:g} s, more than the {format_bytes(avail)} available")
    return total


MIN_HALF_RANGE = 1e-6
"""Smallest half-range of a normalisation interval [SI units: µm, µm/s, µm/s², µN, µN·m]:
below it a physical value of order 1 is a normalised input of order 1e6 or more, and the
squared distances of LWPR's kernels (eq. 2.2) and eq. 3.5's variances overflow."""


def _check_hard(p: Any) -> None:
    """Values each valid on its own that cannot run (always refused)."""
    import dataclasses

    s = p.simulation
    if s.substeps > MAX_SUBSTEPS_HARD:
        raise InfeasibleConfig(
            f"simulation.substeps: at most {MAX_SUBSTEPS_HARD:,}, got {s.substeps}")
    n = p.normalisation
    for f in dataclasses.fields(n):
        v = getattr(n, f.name)
        if isinstance(v, tuple) and len(v) == 2 and 0.5 * (v[1] - v[0]) < MIN_HALF_RANGE:
            raise InfeasibleConfig(
                f"normalisation.{f.name}: half-range {0.5 * (v[1] - v[0]):.3g} of {list(v)} "
                f"is below {MIN_HALF_RANGE:g}; the normalised inputs would overflow")
    if p.force_field.distance < MIN_HALF_RANGE:
        raise InfeasibleConfig(
            f"force_field.distance: {p.force_field.distance:g} m is below {MIN_HALF_RANGE:g} m; "
            "the reach would have no direction")
    shortest = min(p.objects.train_duration, p.objects.eval_duration, p.force_field.duration)
    if s.force_delay > shortest:
        raise InfeasibleConfig(
            f"simulation.force_delay: {s.force_delay:g} s is longer than the shortest movement "
            f"({shortest:g} s); the model would never see the measured force")
    if p.lwpr.variance_floor > 1.0:
        raise InfeasibleConfig(
            f"lwpr.variance_floor: at most 1 (the variance of an input normalised to "
            f"[-1, 1]), got {p.lwpr.variance_floor!r}; above it eq. 3.5's metric h/σ² "
            "no longer depends on the data and tends to 0")


def _check_trajectories(p: Any) -> None:
    """Draw the protocol's desired trajectories (no simulation): an OU process the box and the
    velocity/acceleration limits cannot hold is refused now, not after the first session."""
    from motorlearn.experiments.protocol import build_setup

    try:
        build_setup(p)
    except ValueError as exc:
        raise InfeasibleConfig(
            f"objects.sigma/objects.rho/objects.half_width: cannot draw the desired "
            f"trajectories: {exc}") from None


def check_reproduce(config: Any, *, force: bool = False, available: float | None = None) -> Estimate:
    """Feasibility of ``motorlearn reproduce`` with ``config`` (a validated Config)."""
    _check_hard(config)
    size = _protocol_size(config)
    s = config.simulation
    mem = _check_memory(lambda dt: _protocol_size(config, dt)["held"], s.dt, available=available)
    per_sub = s.substeps * SUBSTEP_COST_S
    lwpr = step_cost("lwpr")
    run_s = (size["learn_steps"] * (lwpr + per_sub)
             + size["eval_steps"] * (0.5 * lwpr + per_sub)
             + size["pd_steps"] * (PD_STEP_COST_S + per_sub))
    counts = {"objects.n_epochs": config.objects.n_epochs,
              "force_field.n_epochs": config.force_field.n_epochs,
              "force_field.reaches_per_epoch": config.force_field.reaches_per_epoch,
              "simulation.substeps": s.substeps}
    _check_counts(counts, run_s, force)
    radius, where = _stability(config)
    _check_trajectories(config)
    return Estimate(mem, run_s, radius, where)


def check_compare(cfg: Any, *, force: bool = False, available: float | None = None) -> Estimate:
    """Feasibility of ``motorlearn compare`` with ``cfg`` (a validated CompareConfig)."""
    p = cfg.protocol
    _check_hard(p)
    s = p.simulation
    it, sw = cfg.interleaved, cfg.switching
    for key, lo in (("interleaved.dwell", it.dwell[0]), ("switching.dwell", sw.dwell[0])):
        if lo < 2 * s.dt:
            raise InfeasibleConfig(
                f"{key}: the shortest dwell {lo:g} s is shorter than 2 control steps "
                f"(simulation.dt = {s.dt:g} s); every object would be held for less than a step")
    if sw.window < s.dt:
        raise InfeasibleConfig(
            f"switching.window: {sw.window:g} s is shorter than one control step "
            f"(simulation.dt = {s.dt:g} s)")
    size = _protocol_size(p)
    n_it, n_ev_it = _steps(it.duration, s.dt), _steps(it.eval_duration, s.dt)
    n_sw = _steps(sw.duration, s.dt)
    jobs = float(cfg.seeds) * len(cfg.architectures)

    def held_at(dt: float) -> dict[str, float]:
        held = dict(_protocol_size(p, dt)["held"])
        m_it, m_sw = _steps(it.duration, dt), _steps(sw.duration, dt)
        held["interleaved.duration"] = 3 * m_it * RECORD_FLOATS + m_it * TRAJECTORY_FLOATS
        held["switching.duration"] = 2 * m_sw * RECORD_FLOATS + m_sw * TRAJECTORY_FLOATS
        per_proc = {k: v * min(cfg.processes, max(jobs, 1.0)) for k, v in held.items()}
        per_proc["seeds"] = jobs * RUN_SUMMARY_BYTES / 8.0  # each finished run's results
        return per_proc

    mem = _check_memory(held_at, s.dt, available=available)
    per_sub = s.substeps * SUBSTEP_COST_S
    total = 0.0
    for arch in cfg.architectures:
        cost = step_cost(arch)
        learn = size["learn_steps"] + float(it.n_movements) * n_it
        evals = size["eval_steps"] + 3 * n_ev_it + 2 * n_sw
        pd = size["pd_steps"] + 3 * n_ev_it + n_sw + n_it
        total += (learn * (cost + per_sub) + evals * (0.5 * cost + per_sub)
                  + pd * (PD_STEP_COST_S + per_sub))
    run_s = total * float(cfg.seeds) / max(1, min(cfg.processes, 2))
    counts = {"seeds": cfg.seeds, "objects.n_epochs": p.objects.n_epochs,
              "force_field.n_epochs": p.force_field.n_epochs,
              "force_field.reaches_per_epoch": p.force_field.reaches_per_epoch,
              "interleaved.n_movements": it.n_movements, "simulation.substeps": s.substeps}
    _check_counts(counts, run_s, force)
    radius, where = _stability(p, extra_object_scales=(it.gain_scale,))
    _check_trajectories(p)
    return Estimate(mem, run_s, radius, where)


# ----------------------------------------------------------------------------- paradigms
def _paradigm_held(paradigm: Any, dt: float, session: str) -> dict[str, float]:
    """8-byte values a paradigm run holds at once, per contributing key: every trial's
    measures, one trial's record and desired trajectory, and one session's inputs (eq. 3.5:
    the distinct reaches of the largest block, or of the paradigm)."""
    held: dict[str, float] = {}
    n_trials = 0.0
    longest, longest_key = 0.0, "reach.hold"
    distinct_total = 0.0
    for i, b in enumerate(paradigm.blocks):
        r = b.reach
        n_trials += float(b.trials)
        steps = _steps(r.movement_time + r.hold, dt)
        if steps > longest:
            longest = steps
            longest_key = (f"block[{i}].hold" if r.hold >= r.movement_time
                           else f"block[{i}].movement_time")
        n_dirs = (1 if r.target is not None else len(r.directions_deg)) + (
            len(b.probes.directions_deg) if b.probes is not None
            and b.probes.directions_deg is not None else 0)
        distinct = min(float(b.trials), n_dirs * (1.0 + len(b.contexts))) * steps * 8
        distinct_total += distinct
        held[f"block[{i}].trials"] = float(b.trials) * PARADIGM_TRIAL_BYTES / 8.0
        if session == "block":
            held["session"] = max(held.get("session", 0.0), distinct)
    if session != "block":
        held["session"] = distinct_total
    held[longest_key] = held.get(longest_key, 0.0) + longest * (RECORD_FLOATS
                                                                 + TRAJECTORY_FLOATS)
    return held


def check_paradigm(paradigm: Any, *, model: str, dt: float = 1e-3, session: str = "block",
                   force: bool = False, available: float | None = None) -> Estimate:
    """Size of ``motorlearn run`` of ``paradigm`` (a validated Paradigm) on ``model`` at the
    control step ``dt`` [s]: the memory held at once (refused always when above what is
    available, naming the block whose trials or the key whose duration contributes most) and
    the run time (refused above :data:`COUNT_LIMITS` ``paradigm.trials`` or
    :data:`MAX_RUN_HOURS` unless ``force``). Linear in the number of blocks."""
    mem = _check_memory(lambda h: _paradigm_held(paradigm, h, session), dt,
                        available=available)
    trials = 0.0
    steps = 0.0
    for b in paradigm.blocks:
        trials += float(b.trials)
        steps += float(b.trials) * _steps(b.reach.movement_time + b.reach.hold, dt)
    cost = PD_STEP_COST_S if _is_trial_level(model) else step_cost(model)
    run_s = steps * (cost + SUBSTEP_COST_S) + trials * PARADIGM_TRIAL_COST_S
    if not force:
        limit = COUNT_LIMITS["paradigm.trials"]
        if trials > limit:
            i = max(range(len(paradigm.blocks)), key=lambda k: paradigm.blocks[k].trials)
            raise InfeasibleConfig(
                f"block[{i}].trials: the paradigm has {trials:,.0f} trials in all, above the "
                f"limit of {limit:,} (estimated run time {format_duration(run_s)}); --force "
                "runs it anyway")
        if run_s > MAX_RUN_HOURS * 3600:
            raise InfeasibleConfig(
                f"paradigm: the run would take about {format_duration(run_s)} (estimated; "
                f"more than {MAX_RUN_HOURS:g} h); --force runs it anyway")
    return Estimate(mem, run_s, float("nan"), "not checked (the run reports a divergence)")
