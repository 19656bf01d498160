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
FIELD_FALL_BOUND = 1000
"""Force field: PD alone / PD + model, at least."""
PD_HOOK_BOUND_M = 0.01
"""PD alone's maximum perpendicular deviation in the field, at least [m]."""
TRAINED_HOOK_BOUND_M = 0.002
"""The trained reach's maximum perpendicular deviation, below [m]."""
SECOND_TRIAL_BOUND = 1 / 3
"""The second training trial's hook / the first's, at most."""
RF_GOAL_FACTOR = 2
"""Receptive fields per output at the end / the paper's, at most (the goal)."""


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
    out["force_field_nmse_fall"] = {"value": fall, "bound": f">= {FIELD_FALL_BOUND}",
                                    "ok": fall >= FIELD_FALL_BOUND}
    out["pd_hook_clockwise"] = {"value": r["pd_signed_max_perpendicular_m"], "bound": "positive (right of a forward reach)",
                                "ok": bool(r["pd_hook_clockwise"])}
    out["pd_max_perpendicular_m"] = {"value": r["pd_max_perpendicular_m"],
                                     "bound": f">= {PD_HOOK_BOUND_M}",
                                     "ok": r["pd_max_perpendicular_m"] >= PD_HOOK_BOUND_M}
    out["trained_max_perpendicular_m"] = {"value": r["trained_max_perpendicular_m"],
                                          "bound": f"< {TRAINED_HOOK_BOUND_M}",
                                          "ok": r["trained_max_perpendicular_m"]
                                          < TRAINED_HOOK_BOUND_M}
    by = r["max_perpendicular_by_trial_m"]
    if len(by) >= 2:
        ratio = by[1] / by[0]
        out["second_trial_ratio"] = {"value": ratio,
                                     "bound": f"<= {SECOND_TRIAL_BOUND:.3g}",
                                     "ok": ratio <= SECOND_TRIAL_BOUND}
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
            "The two routes these tables measure (the force input separating the contexts, or "
            "the local models attributing the torque to the force) are set out in the notes "
            "at the end. Measured on this run's final network and its evaluation movements "
            "after the field:",
            "",
            attribution_markdown(diag),
        ]
    return lines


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
                  f"is at most ×{RF_GOAL_FACTOR})."]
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
        "The protocol of section 3.3: an LWPR inverse model (inputs: desired hand position, "
        "velocity, acceleration and the measured interaction force; outputs: the joint "
        "torques) trained by "
        "feedback-error learning (eq. 2.5) on object 1, object 2, object 3 (Ornstein-Uhlenbeck "
        "trajectories) and then a clockwise curl field (minimum-jerk reaches), in that order; then "
        "the objects again (retention).",
        "",
        table3_markdown(results).replace("# Table 3", "## Table 3", 1),
        *verdict_section(results),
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
        *notes_section(results),
    ]
    return "\n".join(lines)


NOTES = "report_notes.md"
"""The argument behind the reproduction's choices, the same for every run (package data of
:mod:`motorlearn.experiments`); report.md ends with it verbatim."""


def report_notes() -> str:
    """The text of :data:`NOTES` as shipped with this motorlearn."""
    from importlib.resources import files

    return files("motorlearn.experiments").joinpath(NOTES).read_text(encoding="utf-8")


def notes_section(results: dict[str, Any]) -> list[str]:
    """report.md's last section: :func:`report_notes` verbatim, its headings one level down,
    introduced as measured on other runs."""
    text = report_notes()
    body = [("#" + ln if ln.startswith("#") else ln) for ln in text.rstrip().splitlines()]
    return [
        f"The rest of this report is `motorlearn/experiments/{NOTES}` of motorlearn "
        f"{results['versions']['motorlearn']}, verbatim: the same for every run, its numbers "
        "measured on other runs (each paragraph names the keys and the command).",
        "",
        *body,
        "",
    ]


def verdict_section(results: dict[str, Any]) -> list[str]:
    """What this run reproduces of Table 3: acquisition (PD + model / PD alone against
    :data:`PD_IM_BOUND`) and retention (after FF / PD + model against
    :data:`RETENTION_BOUNDS`), in words, from this run's claims."""
    claims = results["claims"]
    objs = [f"object{i}" for i in range(1, 4)]
    acq = [claims[f"{k}_pd_im_ratio"] for k in objs]
    ret = [claims[f"{k}_retention_ratio"] for k in objs]
    paper = [PAPER_TABLE3[k]["after_ff"] / PAPER_TABLE3[k]["pd_im"] for k in objs]

    def names(idx: list[int]) -> str:
        return " and ".join(f"{i + 1}" for i in idx)

    acq_fail = [i for i, c in enumerate(acq) if not c["ok"]]
    ret_fail = [i for i, c in enumerate(ret) if not c["ok"]]
    acq_text = ("Acquisition is reproduced: " if not acq_fail else
                f"Acquisition is NOT reproduced for object{'s' * (len(acq_fail) > 1)} "
                f"{names(acq_fail)}: ")
    acq_text += ("PD + model / PD alone is " + ", ".join(f"{c['value']:.3f}" for c in acq)
                 + f" for objects 1-3 (at most {PD_IM_BOUND}).")
    ratios = ", ".join(f"{c['value']:.2f}" for c in ret)
    bounds = ", ".join(f"{RETENTION_BOUNDS[k]}" for k in objs)
    paper_text = ", ".join(f"{v:.2f}" for v in paper)
    if ret_fail:
        ret_text = (f"Retention of object{'s' * (len(ret_fail) > 1)} {names(ret_fail)} as "
                    "Table 3 reports it is NOT reproduced: ")
    else:
        ret_text = "Retention as Table 3 reports it is reproduced: "
    ret_text += (f"after FF / PD + model is {ratios} for objects 1-3, against the paper's "
                 f"{paper_text} and the bounds {bounds}.")
    if ret_fail:
        ret_text += (" The notes at the end (finding 6) give the analysis: a light object's "
                     "forces lie inside a heavy one's, so eq. 3.5's receptive fields do not "
                     "separate them by the force input.")
    return ["", "## What this run reproduces", "", acq_text, "", ret_text, ""]
