"""``motorlearn reproduce``: the whole of Lonini et al. (2009) in one command.

Writes into the output directory (each file atomically): ``results.json``, ``table3.md``,
``fig2_desired_trajectory.png``, ``fig3_objects.png``, ``fig4_force_field.png``,
``fig5_retention.png``, ``learning_curves.png``, ``fig_retention_matrix.png`` and ``report.md``.
"""

from __future__ import annotations

import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np

from motorlearn.experiments.config import (
    Config,
    config_to_dict,
    load_config,
    resolve_gains,
)

__all__ = ["RETENTION_FIGURE", "choices_made", "output_files", "reproduction_results",
           "run_from_cli", "run_reproduction", "versions"]

RETENTION_FIGURE = "fig_retention_matrix.png"


def versions() -> dict[str, str]:
    """Versions of motorlearn, the libraries a run depends on, and Python."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for dist in ("motorlearn", "numpy", "scipy", "matplotlib", "tqdm", "scikit-learn"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    out["python"] = platform.python_version()
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def config_toml(cfg: Config) -> str:
    """The full configuration as TOML text (loads back to the same Config)."""
    d = config_to_dict(cfg)
    lines = [f"seed = {d.pop('seed')}"]
    for section, values in d.items():
        lines += ["", f"[{section}]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in values.items()]
    return "\n".join(lines) + "\n"


def choices_made(cfg: Config) -> list[str]:
    """Every choice made where the paper is silent, with the configured values."""
    o, ff, lw, c, s = cfg.objects, cfg.force_field, cfg.lwpr, cfg.controller, cfg.simulation
    nf = cfg.normalisation
    kp, kd = resolve_gains(c)
    source = f"`{c.gains}`" if c.Kp is None else "explicit gains"
    gains_text = (f"{source}: K_p = {np.round(kp, 6).tolist()} N·m/rad, K_d = "
                  f"{np.round(kd, 6).tolist()} N·m·s/rad")
    force_var = ("each session's own, as printed" if lw.force_metric == "session"
                 else "the smallest over the sessions so far")
    force_cap = f"σ capped at {lw.force_sigma_max} N" if lw.force_sigma_max > 0 else "no cap"
    return [
        f"Arm: `{cfg.arm.preset}` segment parameters (Shadmehr & Mussa-Ivaldi 1994, the "
        "experiment the paper's force field follows), shoulder at "
        f"{list(cfg.arm.shoulder)} m, x right, y forward, elbow-flexed IK solution.",
        f"Integration: {s.method}, fixed step {s.dt} s ({s.substeps} sub-step), torque held "
        "over each step; the object's mass coupled exactly into the arm's dynamics.",
        f"PD gains: the printed eq. 3.7 matrices are indefinite (eigenvalues of K_p −7.7 and "
        f"77.7) and unstable; we use {gains_text} (`lonini2009_stable` is the printed values "
        "with the off-diagonals divided by 10, the nearest positive-definite reading of a "
        "dropped decimal point). Training gains "
        f"×{list(c.object_gain_scale)} for objects 1-3, ×{c.field_gain_scale} in the field; "
        f"every evaluation (PD alone and PD + model) with ×{c.eval_gain_scale} (the paper: base "
        "values after learning).",
        f"OU trajectories (eq. 3.3): ρ = {o.rho} 1/s, σ = {o.sigma} m/s^2.5, μ = {o.mu} m/s² "
        "drive the acceleration of each axis; the position is kept in the box "
        f"{list(o.centre)} ± {list(o.half_width)} m by a tether a = a_OU − k_p (p − c) − k_v v "
        f"(k_p = {o.tether_stiffness} 1/s², k_v = {o.tether_damping} 1/s) and rejection of "
        "rare excursions (also beyond Table 2's 2 m/s and 3 m/s²). Trajectories start at rest "
        "at the centre.",
        f"Sessions: one object epoch replays the same {o.train_duration} s training trajectory "
        f"({o.n_epochs} epochs); each object is evaluated on a different {o.eval_duration} s "
        "OU trajectory (held out), learning off. The force-field session is "
        f"{ff.n_epochs} epochs of {ff.reaches_per_epoch} reaches "
        f"({ff.n_epochs * ff.reaches_per_epoch} trials; one trial = one reach, "
        f"{ff.duration + ff.hold:g} s of movement against an object epoch's "
        f"{o.train_duration:g} s). Before each session its training movement "
        "is run under PD alone; for the objects those inputs give eq. 3.5's σ², for the force "
        + ("field the desired reach with the force input the field would produce along it "
           "(F = B_c-rotated v_d), i.e. the data the session is meant to learn, rather than "
           "the PD-alone reach, whose hook makes the RFs wide and lets the session create "
           "few new RFs (`force_field.session_inputs`; the notes' finding 4)."
           if ff.session_inputs == "desired" else
           "field the inputs of the PD-alone reach (`force_field.session_inputs`)."),
        f"Objects' spring rest point p0 = {list(o.rest)} m (the OU centre).",
        f"Table 3's object numbers are measured on the `{o.evaluate_on}` trajectory (the "
        "paper's Fig. 3 shows 'the training results'); results.json also holds the other one "
        "(`held_out` or `training`), a different OU sample of the same length.",
        f"Feedback-error learning updates LWPR once every {cfg.fel.update_period} control "
        "steps. Updating at every 1 ms step makes the network, which fits its newest samples "
        "almost exactly, add τ_FB(t) to τ̂ at the next step: an integral action of gain "
        "K_p/dt on top of the PD loop, far above the PD's stability limit, and learning "
        "diverges (the notes' finding 1). In the "
        f"force-field session the update period is {cfg.fel.field_update_period} steps "
        "(`fel.field_update_period`): there the trial sequence depends sensitively on it "
        "(the notes' finding 4).",
        f"Force normalisation: F_x, F_y in {list(nf.fx)} N instead of Table 2's [-10, 10] N. "
        "The measured force contains the object's inertial force M p̈, collinear with the "
        "desired acceleration when tracking is good; LWPR's PLS then "
        "attributes the inertia partly to F, and the one-step loop τ̂ → p̈ → F → τ̂ has a gain "
        "equal to that fraction: with ±10 N it approaches 1 for objects 2 and 3 and "
        "feedback-error learning diverges (the notes' finding 2), with a wide range the model explains "
        "inertia by the desired acceleration, which does not generalise across objects and "
        "costs retention of object 1. The value is the compromise (findings 2-3).",
        f"The force fed to the model is the raw measured force (low-pass τ = "
        f"{s.force_filter_tau} s, sensory delay {s.force_delay} s: both configurable, both "
        "0 as the paper describes).",
        f"Reach: minimum-jerk, {ff.distance} m in {ff.duration} s from {list(ff.start)} m "
        f"in direction {ff.direction_deg}° (straight forward, away from the body), "
        f"{ff.hold} s hold; every trial starts at rest at the start point. B_c = {ff.B_c} "
        "N·s/m clockwise (eq. 3.2).",
        f"nMSE (section 4: MSE / variance of the target values): objects, acceleration "
        f"tracking pooled over {cfg.metrics.object_axes} axes, target a_d(t), actual = the hand "
        "acceleration produced over [t, t + dt); force field, hand position pooled over both "
        "axes, target p_d(t), over the whole reach.",
        f"LWPR: inputs and outputs normalised with Table 2 (v − mid)/half-range; w_gen = "
        f"{lw.w_gen}; eq. 3.5 with h = {lw.h} and σ² floored at {lw.variance_floor} "
        "(normalised units; x does not vary in a forward reach); the per-session init_D "
        "applies to the RFs created from then on (the reference library's semantics; old RFs "
        "keep their learned metric, which retention needs). Other parameters: "
        f"init_alpha = {lw.init_alpha}, update_D = {lw.update_D}, diag_only = {lw.diag_only}, "
        f"meta = {lw.meta}, penalty = {lw.penalty}, λ: {lw.init_lambda} → {lw.final_lambda} "
        f"(τ = {lw.tau_lambda}), w_prune = {lw.w_prune}, kernel = {lw.kernel}, add_threshold = "
        f"{lw.add_threshold} (a PLS projection is added below it), update cutoff "
        f"{lw.update_cutoff} (the reference's 0.001). The feed-forward torque is 0 where no "
        "RF is trustworthy yet.",
        f"Eq. 3.5's σ² of the force inputs: {force_var}, {force_cap} (`lwpr.force_metric`, "
        "`lwpr.force_sigma_max`; the narrower readings lose more of object 1 and multiply the "
        "RFs: the notes' finding 7).",
        ("Forgetting by activation (this library's; `lwpr.forget_by_activation`): an update at "
         "activation w discounts an RF's statistics by λ^w instead of λ, so that an RF that "
         "later sessions' data reach at a low activation is not emptied of its own session "
         "(under the reference's forgetting object 2's session erases object 1: the notes' "
         "finding 6). "
         f"λ₀ = {lw.init_lambda} then gives an RF at w ≈ 1/3 the memory λ₀ = 0.99 gives every "
         "RF under the reference's rule."
         if lw.forget_by_activation else
         "Forgetting: the reference's (λ per update, whatever the activation; "
         "`lwpr.forget_by_activation = false`)."),
        "Feedback-error learning: the sample of step t-1 is trained with τ̂_FF(t-1) + τ_FB(t) "
        "(eq. 2.5) before τ̂_FF(t) is predicted; the last step of a movement is not trained "
        "(its τ_FB lies after the trajectory).",
        "The measured interaction force fed to the model at t is the force the hand exerts on "
        "the environment at t (F = M p̈ + B ṗ + K (p − p0); for the curl field the negative of "
        "the field's force on the hand), evaluated at the end of the previous step.",
    ]


EVALUATION_THREADS = 1
"""Threads that run the reproduction's evaluations (learning off, on snapshots of the model)
beside the learning; 0 runs every movement in order in one thread. The results are
bit-identical either way. One thread is the default because on an idle 2-core machine it
shortens the protocol without slowing the learning movements; on a loaded machine it gains
nothing. ``benchmarks/reproduce_bench.py`` measures the protocol's wall time and the learning
movements' real-time factor."""


def reproduction_results(config: Config, *, progress: bool = False) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run the protocol with the LWPR model; no file is written.

    Returns ``(res, public)``: the protocol's results with the movement records (for the
    figures), and the document ``results.json`` holds (no records; the configuration, the
    choices and the figure names added). A sweep job stores ``public`` as its results.
    """
    from motorlearn.experiments.figures import FIGURE_FILES
    from motorlearn.experiments.protocol import run_sequential_protocol
    from motorlearn.experiments.report import check_claims
    from motorlearn.experiments.retention import interference_diagnosis
    from motorlearn.learning.lwpr_model import LWPRInverseModel

    result = run_sequential_protocol(config, LWPRInverseModel.from_config, progress=progress,
                                     threads=EVALUATION_THREADS)
    recs = result.records
    result = result.with_extras(interference=interference_diagnosis(
        result.model,
        {**{f"object{i}": recs[f"object{i}_after_ff"].x for i in range(1, 4)},
         "force_field": recs["force_field_pd_im"].x},
        result.model_arm, config.objects.centre))
    res = result.to_dict()
    res["records"] = recs
    res["object_axes"] = config.metrics.object_axes
    res["evaluate_on"] = config.objects.evaluate_on
    res["versions"] = versions()
    res["claims"] = check_claims(res)
    public = {k: v for k, v in res.items() if k != "records"}
    public["config"] = config_to_dict(config)
    public["choices"] = choices_made(config)
    public["figures"] = [*FIGURE_FILES, RETENTION_FIGURE]
    return res, public


def run_reproduction(config: Config, out: str | Path, *, progress: bool = True) -> dict[str, Any]:
    """Run the protocol with the LWPR model and write every output file into ``out``."""
    from motorlearn.experiments.figures import make_figures
    from motorlearn.experiments.report import (
        atomic_write_json,
        atomic_write_text,
        report_markdown,
        table3_markdown,
    )
    from motorlearn.experiments.retention import retention_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res, public = reproduction_results(config, progress=progress)
    make_figures(res, out, config.objects.figure_window)
    retention_figure(res["retention_matrix"], out / RETENTION_FIGURE)
    choices = public["choices"]
    atomic_write_json(out / "results.json", public)
    atomic_write_text(out / "table3.md", table3_markdown(res))
    atomic_write_text(out / "report.md", report_markdown(res, choices, config_toml(config)))
    return res


def output_files() -> tuple[str, ...]:
    """The files ``motorlearn reproduce`` writes (besides ``manifest.json``)."""
    from motorlearn.experiments.figures import FIGURE_FILES

    return ("results.json", "table3.md", "report.md", *FIGURE_FILES, RETENTION_FIGURE)


def run_from_cli(args: Any) -> int:
    """Entry point of ``motorlearn reproduce`` (args.config, args.out, args.seed, args.quiet,
    args.force).

    Before anything runs: the configuration (:class:`ConfigError`), its feasibility
    (:class:`~motorlearn.errors.InfeasibleConfig`) and the output folder
    (:class:`~motorlearn.errors.OutputFolderError`). The run is written into a staging
    folder beside ``--out`` and swapped in complete (:mod:`motorlearn.experiments.rundir`).
    Errors propagate to :func:`motorlearn.cli.main`, which maps them to exit codes."""
    from motorlearn.experiments.feasibility import check_reproduce
    from motorlearn.experiments.rundir import RunFolder

    cfg = load_config(args.config, seed=args.seed)
    estimate = check_reproduce(cfg, force=bool(getattr(args, "force", False)))
    # the files take under 1 MiB; refuse a disk with less than 2 MiB free
    folder = RunFolder(args.out, command="reproduce", outputs=output_files(),
                       min_free_bytes=2 * 2**20)
    progress = not args.quiet  # tqdm also reports sensibly when stderr is a file or a pipe
    with folder as staging:
        if progress:
            print(f"motorlearn reproduce: {estimate.summary()}; writing {args.out}",
                  file=sys.stderr)
        res = run_reproduction(cfg, staging, progress=progress)
        folder.commit(seed=res["seed"], config=config_to_dict(cfg),
                      extra={"estimate": estimate.to_dict()})
    if not args.quiet:
        bad = [k for k, c in res["claims"].items() if not c["ok"]]
        t = res["table3"]
        print(f"motorlearn reproduce: wrote {args.out} (seed {res['seed']}, "
              f"{res['timing']['wall_s']:.1f} s)")
        for i in range(1, 4):
            row = t[f"object{i}"]
            print(f"  object {i}: nMSE PD {row['pd']:.4f}  PD+model {row['pd_im']:.4f}  "
                  f"after FF {row['after_ff']:.4f}")
        print(f"  force field: nMSE PD {t['force_field']['pd']:.3g}  PD+model "
              f"{t['force_field']['pd_im']:.3g};  RFs {res['n_rfs']}")
        print("  claims: all hold" if not bad else f"  claims NOT met: {', '.join(bad)}")
    return 0
