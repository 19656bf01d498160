"""Table 3 beside the paper's, the claims check, ``report.md``, and atomic file writing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from motorlearn.experiments.files import atomic_write_text
from motorlearn.outputs import dumps_json

__all__ = [
    "PAPER_TABLE3",
    "atomic_write_text",
    "check_claims",
    "report_markdown",
    "table3_markdown",
]

PAPER_TABLE3: dict[str, dict[str, float]] = {
    "object1": {"pd": 0.1402, "pd_im": 0.0265, "after_ff": 0.0263},
    "object2": {"pd": 0.2247, "pd_im": 0.0455, "after_ff": 0.0481},
    "object3": {"pd": 0.3440, "pd_im": 0.0490, "after_ff": 0.0843},
    "force_field": {"pd": 0.0011, "pd_im": 7.16e-08},
}
"""Lonini et al. (2009), Table 3."""
PAPER_RFS = 80


def atomic_write_json(path: Path, data: Any) -> None:
    """Strict JSON (indented; a non-finite number is null, :func:`motorlearn.outputs.dumps_json`)
    written atomically."""
    atomic_write_text(path, dumps_json(data, indent=2, default=_json_default) + "\n")


def _json_default(o: Any) -> Any:
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


RETENTION_BOUNDS = {"object1": 1.5, "object2": 1.5, "object3": 2.0}
"""After the field / right after its own session, at most (Table 3: 0.99, 1.06, 1.72)."""
PD_IM_BOUND = 0.35
"""PD + model / PD alone, at most (Table 3: 0.19, 0.20, 0.14)."""


def check_claims(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The paper's quantitative claims, each with its measured value, bound and verdict:
    acquisition (PD + model / PD alone per object), retention (after the force field / right
    after the object's own session, Table 3's after-FF / PD + model), the force field's
    acquisition (nMSE fall, the hook and its disappearance, the fast second trial)."""
    t = results["table3"]
    r = results["reach"]
    out: dict[str, dict[str, Any]] = {}
    for i in range(1, 4):
        row = t[f"object{i}"]
        ratio = row["pd_im"] / row["pd"]
        out[f"object{i}_pd_im_ratio"] = {"value": ratio, "bound": f"<= {PD_IM_BOUND}",
                                         "ok": ratio <= PD_IM_BOUND}
    for i in range(1, 4):
        row = t[f"object{i}"]
        bound = RETENTION_BOUNDS[f"object{i}"]
        ratio = row["after_ff"] / row["pd_im"]
        out[f"object{i}_retention_ratio"] = {"value": ratio, "bound": f"<= {bound}",
                                             "ok": ratio <= bound}
    ff = t["force_field"]
    fall = ff["pd"] / ff["pd_im"] if ff["pd_im"] > 0 else float("inf")
    out["force_field_nmse_fall"] = {"value": fall, "bound": ">= 1000", "ok": fall >= 1000}
    out["pd_hook_clockwise"] = {"value": r["pd_signed_max_perpendicular_m"], "bound": "> 0 (right of a forward reach)",
                                "ok": bool(r["pd_hook_clockwise"])}
    out["pd_max_perpendicular_m"] = {"value": r["pd_max_perpendicular_m"], "bound": ">= 0.01",
                                     "ok": r["pd_max_perpendicular_m"] >= 0.01}
    out["trained_max_perpendicular_m"] = {"value": r["trained_max_perpendicular_m"],
                                          "bound": "< 0.002",
                                          "ok": r["trained_max_perpendicular_m"] < 0.002}
    by = r["max_perpendicular_by_trial_m"]
    if len(by) >= 2:
        ratio = by[1] / by[0]
        out["second_trial_ratio"] = {"value": ratio, "bound": "<= 1/3", "ok": ratio <= 1 / 3}
    return out


def retention_section(results: dict[str, Any]) -> list[str]:
    """report.md's retention matrix, backward transfer and interference diagnosis."""
    from motorlearn.experiments.retention import attribution_markdown, retention_markdown

    rm = results.get("retention_matrix")
    if rm is None:
        return []
    lines = [
        "## Retention matrix",
        "",
        "Every task evaluated with learning off after every session (objects: acceleration "
        f"nMSE on the {_traj_name(results)} trajectory; force field: position nMSE of the "
        "reach). The diagonal is Table 3's PD + model, the last row its after-FF column. A row "
        "says what the network still knows after that session; a column how one task fares "
        "through the sessions that follow it.",
        "",
        retention_markdown(rm),
        "![Retention matrix](fig_retention_matrix.png)",
        "",
    ]
    diag = results.get("interference")
    if diag is not None:
        lines += [
            "## Where the interference comes from",
            "",
            INTERFERENCE_TEXT,
            "",
            "Measured on this run's final network and its evaluation movements after the field:",
            "",
            attribution_markdown(diag),
        ]
    return lines


INTERFERENCE_TEXT = (
    "With the force F as an input, the arm's inverse dynamics τ = ID(q, q̇, q̈) + JᵀF are the "
    "same for every object, so a local model whose slopes are the arm's own (∂τ/∂a = I J⁻¹, "
    "∂τ/∂F = Jᵀ) is right for every object and has nothing to forget. Within one session F is "
    "nearly collinear with the desired acceleration (F ≈ m a_d + b v_d + k (p_d − p₀), the "
    "tracking error being the only part of F not explained by the desired trajectory), so the "
    "regression may explain the object's inertia by a_d instead: such a model is right for its "
    "own object only. The paper's own argument is the other route: the force input separates "
    "the contexts, so that a new task activates different RFs. The two tables below measure "
    "both routes on the final network: which sessions' RFs answer on each task, and what the "
    "local models active on object 1 attribute the torque to."
)


RETENTION_FINDINGS = [
    "6. *Retention: where object 1 is lost, and what the front of acquisition against "
    "retention looks like* (`lwpr.forget_by_activation`, `lwpr.init_lambda`, "
    "`lwpr.update_cutoff`, `normalisation.fx/fy`). Measured while choosing the configuration "
    "on the tuning seeds 2009, 1, 2, 3 (the held-out seeds 100-119 were run with a first "
    "candidate, forgetting by activation, and then with the final default; the switch back "
    "was argued on the tuning seeds' numbers below). (a) *Object 1 is lost to object 2's session, not to the field.* "
    "With the reference's forgetting (λ = 0.99 per update) the retention matrix at seed 2009 "
    "reads 0.0083 for object 1 after its own session, 0.69 after object 2's, 0.93 after "
    "object 3's and 0.36 after the field (which gives part of it back). (b) *Its own RFs are "
    "retrained, not outvoted.* The model's torque on object 1's ideal inputs (open loop, "
    "nMSE against the arm's and object's inverse dynamics) is 0.012 after object 1's session; "
    "after object 2's it is 0.61 with every RF, 0.67 with object 1's RFs alone as they are "
    "then, and 0.012 with object 1's RFs as they were at the end of their session. Object "
    "2's data reach object 1's RFs at activations of a few percent, and the reference "
    "discounts an RF's statistics by λ at every update whatever its activation: a few "
    "hundred such updates erase what the RF learned while giving it almost nothing of the "
    "new task. An update cutoff of 0.1 stops this (object 1's RFs alone after object 2: "
    "0.048 against 0.031 frozen, open loop); forgetting in proportion to the activation (λ^w) "
    "slows it (object 1 after object 2, closed loop: 0.23 against 0.69). (c) *Then the new "
    "RFs carry the interference.* With the drift stopped (cutoff 0.1), every RF together "
    "gives 0.19 on object 1 after object 2: object 2's RFs, eq. 3.5 making them about five times wider in F than "
    "object 1's whole force range, carry about half of the activation on object 1's inputs "
    "(the paper's 'different space' does not hold for a light object whose forces lie inside "
    "a heavy one's), and their local models explain part of object 2's inertia by a_d "
    "(shoulder ∂τ̂/∂a_d −0.28 against the arm's −0.19, ∂τ̂/∂F −0.58 against Jᵀ's −0.63). "
    "(d) *The attribution route is blocked by stability.* The more the regression leans on F "
    "the less there is to forget: with F normalised over ±30 N object 1 after object 2 is 1.17, "
    "±18 N 0.69, ±12 N 0.18; a 10 ms delay of the force input (which makes a_d the better "
    "predictor) 1.25. But the measured force closes a one-step loop τ̂ ← Jᵀ F(t) = Jᵀ m a(t − "
    "dt), a positive feedback of gain ≈ c m / (m + m_arm) for a share c of the inertia carried "
    "by F: close to 1 for the 8 kg object. With ±11-12 N objects 2-3 are not learned at 3 of "
    "the 4 tuning seeds (object 3 after its session 0.4-3.3 × PD alone); a low-pass filter of "
    "the force (2-5 ms) makes it worse (0.8-9.9 × PD alone at seed 2009). (e) *Protecting the "
    "objects costs the field.* The reach starts where the objects' RFs are active; the field "
    "is learned within 15 trials only by changing them. Every setting that protects them more "
    "than the default leaves the trained hook above 2 mm at some tuning seed. The front "
    "(object 1 right after its session and after the field, × PD alone, and their ratio; "
    "objects 2-3's ratios; range over the tuning seeds measured):",
    "",
    "| configuration | seeds | object 1 own | object 1 after FF | object 1 ratio | object 2 ratio | object 3 ratio | acquisition and field claims that fail |",
    "|---|---|---|---|---|---|---|---|",
    "| **reference forgetting, λ 0.99 (the default)** | 2009, 1-3 | 0.005-0.011 | 0.26-0.47 | 38-49 | 4.3-5.1 | 1.55-1.77 | none |",
    "| update_cutoff 0.01 | 2009, 1-3 | 0.008-0.020 | 0.35-0.59 | 20-49 | 2.2-5.8 | 1.43-1.53 | hook 4.0 mm at seed 2 |",
    "| forget_by_activation, λ 0.97 | 2009, 1 | 0.023-0.026 | 0.41-0.48 | 16-21 | 3.1-3.4 | 1.22-1.23 | hook 2.14 mm at 2009 |",
    "| forget_by_activation, λ 0.99 | 2009, 1-3 | 0.036-0.052 | 0.32-0.54 | 6.2-13 | 1.1-2.0 | 1.03-1.15 | hook 3.0-6.4 mm at 4 of 4, trial-2 ratio at 3 |",
    "| update_cutoff 0.1, λ 0.999 | 2009, 1-3 | 0.044-0.068 | 0.28-0.51 | 5.9-9.8 | 1.2-1.5 | 1.00-1.01 | hook 6-10 mm at 4 of 4, fall < 1000 at 3 |",
    "| forget_by_activation, F over ±12 N | 2009, 1-3 | 0.021-0.087 | 0.085-0.14 | 1.7-4.3 | 0.4-1.1 | 1.01-1.08 | objects 2-3 not learned at 3 of 4 |",
    "| force_sigma_max 2.4 N | 2009, 1-3 | 0.005-0.011 | 0.31-0.60 | 54-60 | 4.9-5.7 | 1.46-1.61 | hook 2.27 mm at seed 2, trial-2 ratio at 2; 186-214 RFs |",
    "| force_sigma_max 1.2 N | 2009, 1-3 | 0.005-0.011 | 0.85-1.23 | 83-165 | 4.1-6.8 | 1.12-1.31 | hook 2.7-15 mm at 4, fall < 1000 at 1; 374-411 RFs |",
    "| force_metric narrowest | 2009, 1-3 | 0.005-0.011 | 1.02-1.76 | 117-197 | 1.4-2.8 | 0.98-1.20 | hook 5.2-7.9 mm and trial-2 ratio at 4; 943-1071 RFs |",
    "| update_cutoff 0.1, λ 0.99 | 2009, 1-3 | 0.016-0.043 | 0.34-0.62 | 10-22 | 1.9-3.3 | 0.92-1.07 | hook 2.7-7.2 mm and trial-2 ratio at 4, fall < 1000 at 1 |",
    "| update_cutoff 0.1, force_sigma_max 2.4 N | 2009, 1-3 | 0.016-0.043 | 0.54-0.58 | 13-35 | 2.5-3.2 | 1.00-1.07 | hook 4.8-7.9 mm and trial-2 ratio at 4, fall < 1000 at 1 |",
    "| update_cutoff 0.1, force_sigma_max 1.2 N | 2009, 1-3 | 0.016-0.043 | 0.19-0.38 | 8.7-20 | 0.78-2.1 | 1.01-1.06 | hook 4.9-12 mm at 4, trial-2 ratio at 2, fall < 1000 at 1; 377-434 RFs |",
    "| add_threshold 0.95 | 2009, 1-3 | 0.004-0.005 | 0.25-0.48 | 53-109 | 0.14-8.6 | 1.02-1.47 | objects 2-3 not learned at seed 3 (1.8, 2.2 × PD alone), object 3 0.71 × PD alone at 2; hook and trial-2 ratio at 2009 |",
    "| add_threshold 0.95, update_cutoff 0.1 | 2009, 1-3 | 0.009-0.021 | 0.19-0.26 | 10-22 | 2.0-4.5 | 1.04-1.07 | hook 2.5-5.8 mm and trial-2 ratio at 4 |",
    "",
    "Also measured at seed 2009 and rejected (object 1's ratio; what fails): update_D (9.7; "
    "trial 2), w_gen 0.3 (37; 420 RFs), fel.update_period 20 (26), eq. 3.5 with p and v "
    "four times wider (17; 66 RFs, object 2 ×9.7), F four times narrower with a cutoff of "
    "0.1 (22; 353 RFs, the field), λ 0.999 alone (16; the field). *Which point is the knee.* "
    "Every setting that stops the drift lowers the ratio, but by making object 1's own "
    "session end worse (its RFs keep more of the early, large-error feedback-error targets): "
    "after the field object 1 is at 0.26-0.59 × PD alone whatever the forgetting rule, so "
    "those settings buy the ratio with acquisition and with the field's claims, not with "
    "retention. Only the force-attribution route (a narrower force normalisation) lowers "
    "what is left after the field (0.085-0.14 × PD alone), and it loses the heavy objects. "
    "The knee of acquisition against retention measured after the field is therefore the "
    "reference's forgetting, the default; forgetting by activation (λ 0.97) was the knee of "
    "the ratio and was measured on the held-out seeds too (benchmarks/README.md): object 1's "
    "ratio 6.6-35 (median 21), object 2's 0.15-4.6, the trained hook under 2 mm at 9 of 20. "
    "The paper's retention bounds (1.5, 1.5, 2) stay missed for objects 1 and 2. What blocks "
    "the rest: a light object's force range lies inside a heavy one's, so eq. 3.5's RFs cannot "
    "separate them by F, and the regression that would make separation unnecessary (inertia "
    "carried by F) makes the force loop unstable for the heavy objects.",
    "7. *Eq. 3.5 read per dimension for the force inputs* (`lwpr.force_metric`, "
    "`lwpr.force_sigma_max`; rows 7-12 of the front above). Read per session, eq. 3.5 "
    "makes object 2's RFs σ ≈ 2.5-3 N wide in F and object 3's 4.5-5.4 N, against object 1's "
    "0.6 N (seed 2009, PD-alone inputs of each session; object 1's F_x variance sits at the "
    "variance floor). Two readings that keep a heavy session's RFs from being wider in F than "
    "a light one's were measured: σ² of the force inputs the smallest over the sessions so far "
    "(`narrowest`), and σ capped at a fixed force scale (1.2 and 2.4 N; object 1's forces span "
    "about ±2 N). Neither separates the objects; both make retention worse and multiply the "
    "RFs, with or without an update cutoff of 0.1. Why, measured at seed 2009 with the cap of "
    "1.2 N and the cutoff (retention matrix: object 1 0.022 after its own session, 0.13 after "
    "object 2's, 0.27 after object 3's, 0.23 after the field): (a) *narrow RFs in F do not "
    "leave object 1's space.* Every object passes through F ≈ 0 whenever its acceleration, "
    "velocity and spring deflection are small, so the heavy sessions create RFs there too "
    "(191 and 173 new RFs per output instead of 56 and 55), and eq. 3.5 with h = 0.5 makes "
    "every RF fall to w_gen only about 3σ from its centre in every other input (w = "
    "exp(−(Δ/σ)²/4)): each RF spans its session's whole spread of desired accelerations. "
    "Object 2's RFs still carry 37% of the activation on object 1's inputs (47% at the "
    "default). (b) *A narrow RF sees too little of F to learn its slope.* The local model of "
    "an RF is fit on the data inside it; narrowed in F, that data hardly varies F "
    "independently of a_d, and the regression explains the object's inertia by a_d: object "
    "2's RFs' mean ∂τ̂/∂F on object 1's inputs is −0.32 (shoulder, x) against −0.58 at the "
    "default and Jᵀ's −0.63. Object 1's own RFs, protected by the cutoff, have −0.07: object "
    "1's session varies F by ±2 N only, so they never learn the force's effect at all and are "
    "right for object 1 alone. The separation route (narrow RFs in F) and the attribution "
    "route (wide RFs that see F vary) pull eq. 3.5's force metric in opposite directions; "
    "neither reading of it reaches the paper's retention. On the front of acquisition "
    "against retention (object 1's PD + model / PD alone against its after FF / after its "
    "session) the three readings without a cutoff are dominated by the default (the same "
    "acquisition, a worse ratio); with the cutoff only the 1.2 N cap reaches the front (8.7-20 "
    "at 0.016-0.043 × PD alone, beside forgetting by activation's 6.2-13 at 0.036-0.052), "
    "and, like every point there, it buys the ratio with acquisition and with the field: "
    "after the field object 1 is still 0.19-0.38 × PD alone. The knee stays the default, and "
    "eq. 3.5 stays as printed (`force_metric = \"session\"`, no cap).",
    "8. *More PLS projections per local model* (`lwpr.add_threshold`, the last two rows of the "
    "front). With 0.95 instead of the reference's 0.5 a local model adds projections more "
    "readily and the regression separates F from a_d better: at seed 2009 object 2's RFs' "
    "∂τ̂/∂F on object 1's inputs is −0.69 (shoulder, x; Jᵀ: −0.63, the default −0.58) and "
    "∂τ̂/∂a_d −0.12 (the arm's I J⁻¹: −0.19, the default −0.28). The attribution route then "
    "runs into the stability block of (d) above: leaning on F, the heavy objects' force loop "
    "diverges (objects 2 and 3 at seed 3: 1.8 and 2.2 × PD alone after their sessions). With "
    "the drift stopped as well (update cutoff 0.1) object 1 after the field is 0.19-0.26 × PD "
    "alone (the default 0.26-0.47) but object 1 is still lost to object 2's session (seed "
    "2009: 0.0094 after its own, 0.26 after object 2's), and the field's claims fail at every "
    "tuning seed. The default stays the reference's 0.5.",
]


def _traj_name(results: dict[str, Any]) -> str:
    return "training" if results.get("evaluate_on", "training") == "training" else "held-out"


def _f(v: float) -> str:
    if v == 0 or (1e-3 <= abs(v) < 1e4):
        return f"{v:.4f}"
    return f"{v:.3g}"


def table3_markdown(results: dict[str, Any]) -> str:
    """Our Table 3 beside the paper's, with the ratios PD + model / PD alone side by side."""
    t = results["table3"]
    lines = [
        "# Table 3: nMSE for each task, ours beside Lonini et al. (2009)",
        "",
        f"Seed {results['seed']}. Objects: acceleration tracking ({results['object_axes']} axes) "
        f"on the {_traj_name(results)} OU trajectory, base gains, learning off (results.json "
        "also holds the other trajectory's numbers). Force field: hand-position nMSE of the "
        "reach.",
        "",
        "| task | PD alone (ours) | PD alone (paper) | PD + model (ours) | PD + model (paper) "
        "| after FF (ours) | after FF (paper) | Δ (ours) | Δ (paper) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for i in range(1, 4):
        k = f"object{i}"
        o, p = t[k], PAPER_TABLE3[k]
        lines.append(
            f"| object {i} | {_f(o['pd'])} | {_f(p['pd'])} | {_f(o['pd_im'])} | {_f(p['pd_im'])} "
            f"| {_f(o['after_ff'])} | {_f(p['after_ff'])} | {o['after_ff'] - o['pd_im']:+.4f} "
            f"| {p['after_ff'] - p['pd_im']:+.4f} |"
        )
    o, p = t["force_field"], PAPER_TABLE3["force_field"]
    lines.append(
        f"| force field | {_f(o['pd'])} | {_f(p['pd'])} | {_f(o['pd_im'])} | {_f(p['pd_im'])} "
        "| | | | |"
    )
    lines += [
        "",
        "## Ratios to PD alone (the comparable quantity)",
        "",
        "| task | PD + model / PD (ours) | PD + model / PD (paper) | after FF / PD (ours) "
        "| after FF / PD (paper) | after FF / PD + model (ours) | after FF / PD + model (paper) |",
        "|---|---|---|---|---|---|---|",
    ]
    for i in range(1, 4):
        k = f"object{i}"
        o, p = t[k], PAPER_TABLE3[k]
        lines.append(
            f"| object {i} | {o['pd_im'] / o['pd']:.3f} | {p['pd_im'] / p['pd']:.3f} "
            f"| {o['after_ff'] / o['pd']:.3f} | {p['after_ff'] / p['pd']:.3f} "
            f"| {o['after_ff'] / o['pd_im']:.2f} | {p['after_ff'] / p['pd_im']:.2f} |"
        )
    o, p = t["force_field"], PAPER_TABLE3["force_field"]
    lines.append(
        f"| force field | {o['pd_im'] / o['pd']:.3g} (fall ×{o['pd'] / max(o['pd_im'], 1e-300):.0f}) "
        f"| {p['pd_im'] / p['pd']:.3g} (fall ×{p['pd'] / p['pd_im']:.0f}) | | | | |"
    )
    n = results.get("n_rfs")
    if n:
        lines += ["", f"Receptive fields at the end: {n} per output, {results['size']} in total; "
                  f"the paper reports {PAPER_RFS} (×{max(n) / PAPER_RFS:.1f} per output; the goal "
                  f"is at most ×2)."]
    else:
        lines += ["", f"Model size at the end: {results['size']} (the paper: {PAPER_RFS} RFs)."]
    return "\n".join(lines) + "\n"


def report_markdown(results: dict[str, Any], choices: list[str], config_text: str) -> str:
    """report.md: the figures, Table 3, the claims, the reach, timing, and every choice."""
    claims = results["claims"]
    r = results["reach"]
    lines = [
        "# Reproduction of Lonini et al. (2009)",
        "",
        "L. Lonini, L. Dipietro, L. Zollo, E. Guglielmelli, H. I. Krebs, \"An Internal Model for "
        "Acquisition and Retention of Motor Learning During Arm Reaching\", Neural Computation "
        "21:2009-2027 (2009). Generated by `motorlearn reproduce` "
        f"(motorlearn {results['versions']['motorlearn']}, seed {results['seed']}).",
        "",
        "The protocol of section 3.3: an LWPR inverse model (8 inputs: desired hand position, "
        "velocity, acceleration and the measured interaction force; 2 joint torques) trained by "
        "feedback-error learning (eq. 2.5) on object 1, object 2, object 3 (Ornstein-Uhlenbeck "
        "trajectories) and then a clockwise curl field (minimum-jerk reaches), in that order; then "
        "the objects again (retention).",
        "",
        table3_markdown(results).replace("# Table 3", "## Table 3", 1),
        "## The paper's claims, measured",
        "",
        "| claim | measured | bound | holds |",
        "|---|---|---|---|",
    ]
    for k, c in claims.items():
        lines.append(f"| {k} | {_f(float(c['value']))} | {c['bound']} | {'yes' if c['ok'] else 'NO'} |")
    by = ", ".join(f"{1000 * v:.2f}" for v in r["max_perpendicular_by_trial_m"])
    lines += ["", *retention_section(results)]
    lines += [
        "",
        "## The reach in the curl field",
        "",
        f"Reach from {r['start_m']} m to {r['end_m']} m. PD alone: maximum perpendicular "
        f"deviation {1000 * r['pd_max_perpendicular_m']:.1f} mm "
        f"({'clockwise' if r['pd_hook_clockwise'] else 'counter-clockwise'}), end-point error "
        f"{1000 * r['pd_endpoint_error_m']:.1f} mm. After training: "
        f"{1000 * r['trained_max_perpendicular_m']:.3f} mm. Per training trial (learning on): "
        f"{by} mm. Null field, PD alone: position nMSE {_f(r['null_field_pd_position_nmse'])}; "
        f"with the final model (whose force input is then zero): "
        f"{_f(r['null_field_pd_im_position_nmse'])}.",
        "",
        "## Figures",
        "",
        "![Fig. 2](fig2_desired_trajectory.png)",
        "",
        "*Fig. 2: desired OU acceleration, velocity and position (object 1's "
        f"{_traj_name(results)} trajectory).*",
        "",
        "![Fig. 3](fig3_objects.png)",
        "",
        "*Fig. 3: desired vs actual x acceleration, PD alone and PD + model after each session.*",
        "",
        "![Fig. 4](fig4_force_field.png)",
        "",
        "*Fig. 4: hand paths in the curl field, PD alone and after training; right: the "
        "training trials.*",
        "",
        "![Fig. 5](fig5_retention.png)",
        "",
        "*Fig. 5: retention, the objects after the force-field session.*",
        "",
        "![Learning curves](learning_curves.png)",
        "",
        "*nMSE per epoch per task, and the hook size per force-field trial.*",
        "",
        "## What can and cannot be compared with the paper",
        "",
        "The paper gives neither its arm's parameters, nor its OU parameters, session lengths, "
        "time step, the exact signals its nMSE is computed on, nor usable PD gains (eq. 3.7 as "
        "printed is indefinite). Absolute nMSE values therefore depend on choices listed below; "
        "what is comparable is the ratio PD + model / PD alone per task, the ordering of the "
        "objects, the small retention loss after the force field, the hook's direction and its "
        "disappearance after a few trials. In particular PD alone with any stable gains of the "
        "paper's magnitude hooks by centimetres in a 40 N·s/m field, which gives a position nMSE "
        "of order 1 rather than the paper's 0.0011; the paper's force-field numbers cannot come "
        "from a plain nMSE of the hand path with such gains.",
        "",
        "## Findings: what makes this architecture hard to run as printed",
        "",
        "Measured while building the reproduction (the config keys let anyone re-run them):",
        "",
        "1. *Update rate of feedback-error learning* (`fel.update_period`). LWPR fits its newest "
        "samples almost exactly, so learning at every 1 ms step adds τ_FB(t) to τ̂ at the next "
        "step: an integral action of gain ≈ K_p/dt on top of the PD loop, far above the PD's "
        "stability limit K_i < K_p K_d / I. With `update_period = 1` the acceleration nMSE of "
        "object 1 (fresh network, 2 s training trajectory) grows from 13 to 63 in five epochs "
        "while the network grows to 174 RFs per output. Updating every 10-20 steps "
        "makes learning slower than the feedback loop and it converges.",
        "2. *The measured force closes an algebraic loop* (`normalisation.fx/fy`). The force "
        "input contains the object's inertial force M p̈, which is collinear with the desired "
        "acceleration when tracking is good. LWPR's PLS splits the inertia between the two "
        "inputs in proportion to their normalised variances, and the share carried by F is the "
        "gain of the one-step loop τ̂(t) → p̈ → F(t+1) → τ̂(t+1). With Table 2's ±10 N that share "
        "approaches 1 for objects 2 and 3 (5 and 8 kg) and learning diverges (object 3, fresh "
        "network, 5 s trajectory: acceleration nMSE 7-16 over five epochs, PD alone 1.2). A "
        "wider force range keeps the loop stabler but then each RF explains inertia by the "
        "desired acceleration, which does not generalise from one object to another. Even "
        "with the default ±18 N, object 3 learned by a *fresh* network diverges (nMSE ≈ 1.5 "
        "after five 5 s epochs); in the protocol it is learned (it comes after objects 1 and "
        "2, whose RFs and metrics it starts from). This is the most fragile part of the "
        "reproduction.",
        "3. *Retention depends on that split.* Eq. 3.5 makes every RF about 1.4 σ wide in every "
        "input, σ being the spread of its own session, so the RFs of the heavy objects are as "
        "wide in F as object 1's whole force range: on object 1's trajectory the RFs created for "
        "object 2 carry as much total activation as object 1's own (1.16 vs 1.16, measured "
        "with ±30 N). Their local models are right for "
        "object 1 only if they explain the inertia through the measured force (τ ≈ … + JᵀF), "
        "i.e. only in the regime of finding 2 that is unstable for the heavy objects. With ±30 N object 1 after the field "
        "is 2.1-2.9 × PD alone at all six seeds (objects 2-3 fine); with ±22 N 0.9-1.3 ×. The "
        "force range is therefore a compromise between stable learning of objects 2-3 and "
        "retention of object 1.",
        "4. *The force field moves the input, and the reach starts inside the objects' RFs.* "
        "(Measured with the reference's forgetting, λ = 0.99 per update, before forgetting by "
        "activation became the default.) "
        "In the field the measured force follows the hand's actual velocity, so as the hook "
        "shrinks from trial to trial the network is queried where it has not been trained, "
        "and the trial sequence is non-monotonic and sensitive. The reach starts at rest at "
        "the objects' centre, where the object RFs are fully active (max activation 1.0 on "
        "the reach); with eq. 3.5's σ² taken from the PD-alone reach (a 17 cm hook: wide RFs) "
        "the session created only 4-5 new RFs per output, and with 5 single-reach trials the "
        "trained hook was below 2 mm at 2 of the seeds 2009, 1-5 (0.9-4.1 mm) and trial 2 "
        "≤ 1/3 of trial 1 at 2 of 6; at the further seeds 6-11 at none (hook 3.0-8.4 mm, "
        "ratios 0.38-0.89). Three changes, all configurable, make every claim hold at seeds "
        "2009, 1-5 (`python benchmarks/reproduce_bench.py --seeds 2009,1,2,3,4,5`: trained hook "
        "0.81-1.84 mm, trial-2 ratio 0.08-0.29, nMSE fall 23,600-98,000, object 1 after the "
        "field 0.26-0.47 × PD alone): (a) σ² of the field session from the desired reach and "
        "the force the field would produce along it (`force_field.session_inputs`), the data "
        "the session is meant to learn: narrower RFs, 17-23 new RFs per output; (b) 15 reaches "
        "(`force_field.reaches_per_epoch = 3` × 5 epochs; an object epoch is 20 s of "
        "movement, a reach 1.2 s); (c) one update every 18 control steps in the field "
        "(`fel.field_update_period`). (c) is where it is fragile: at seed 2 trials 1-2 are "
        "141/37 mm with 18 steps, 141/97 mm with 20, 141/92 mm with 22, and 18 was picked "
        "because it passes at those six seeds. On seeds not used for any choice (6-11) the "
        "same defaults give a trained hook of 0.82-1.84 mm at all six, nMSE falls of "
        "16,000-64,000, object 1 after the field 0.30-0.60 × PD alone (0.600 at seed 7, at "
        "the bound), and trial 2 ≤ 1/3 of trial 1 at 4 of 6 (ratios 0.09-0.27; 0.53 at seed 8, "
        "0.93 at seed 11, where trial 1's learning hardly carries over). The paper's "
        "'almost straight after training' is robust here; its fast second trial is not. "
        "Also measured, and rejected: an update every step (diverges), every 5 (oscillates up "
        "to 20 cm), 40 (with a lower start the first trial is already 7-30 mm, so trial 2 "
        "cannot be a third of it), λ₀ = 0.95-0.999 for the field's new RFs (worse), a "
        "feedback-error gain of 0.5 on τ_FB (worse), and starting the reach 5-10 cm closer to "
        "the body (smooth convergence to ~1 mm, but the object RFs no longer hinder trial 1, "
        "it is 7-30 mm and the trial-2 claim fails).",
        "5. *PD alone is far worse than in the paper* with any stable gains of the printed "
        "magnitude (acceleration nMSE ≈ 0.8-1.3 vs 0.14-0.34; a 17 cm hook vs a position nMSE "
        "of 0.0011), so only ratios are comparable.",
        *RETENTION_FINDINGS,
        "",
        "## Choices where the paper is silent",
        "",
    ]
    lines += [f"- {c}" for c in choices]
    t = results["timing"]
    rtf = t["real_time_factor"]
    lines += [
        "",
        "## Timing",
        "",
        f"Wall time of the protocol {t['wall_s']:.1f} s; simulated "
        f"{t['simulated_s']['learning']:.0f} s with learning "
        f"({rtf['learning'] or 0:.0f}× real time) and {t['simulated_s']['evaluation']:.0f} s "
        f"without ({rtf['evaluation'] or 0:.0f}× real time).",
        "",
        "## Configuration",
        "",
        "```toml",
        config_text.rstrip(),
        "```",
        "",
    ]
    return "\n".join(lines)
