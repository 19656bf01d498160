"""Retention in the continual-learning sense: the retention matrix, backward transfer, and
where the interference comes from (which sessions' RFs answer on a task, and what their local
models attribute the torque to).

The retention matrix R has one row per session (object 1, object 2, object 3, force field) and
one column per task (the same four): R[s, j] is the nMSE of task j evaluated with learning off
right after session s (objects: acceleration tracking on the Table 3 trajectory; the force
field: hand-position nMSE of the reach). Its diagonal is "PD + model" of Table 3, its last row
"after FF".

Backward transfer (Lopez-Paz & Ranzato 2017, "Gradient Episodic Memory for Continual
Learning", eq. 3 with an error instead of an accuracy): BWT = 1/(T−1) Σ_{j<T} (R[T, j] − R[j, j]),
the mean over the earlier tasks of the final error minus the error right after that task's
own session. Positive BWT is forgetting. Because the objects' errors differ by an order of
magnitude, the mean of the ratios R[T, j] / R[j, j] is given beside it (the quantity Table 3
compares: after FF / PD + model).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "SESSIONS",
    "TASKS",
    "attribution_markdown",
    "backward_transfer",
    "interference_diagnosis",
    "retention_figure",
    "retention_markdown",
    "retention_matrix",
]

SESSIONS = ("object1", "object2", "object3", "force_field")
TASKS = SESSIONS
_LABELS = ("object 1", "object 2", "object 3", "force field")


def backward_transfer(matrix: Any) -> dict[str, float]:
    """BWT of a (T, T) retention matrix of errors: mean over j < T of R[T, j] − R[j, j]
    (``difference``; > 0 is forgetting) and mean of R[T, j] / R[j, j] (``ratio``; 1 is perfect
    retention), with the per-task ratios."""
    r = np.asarray(matrix, dtype=float)
    if r.ndim != 2 or r.shape[0] != r.shape[1] or r.shape[0] < 2:
        raise ValueError(f"matrix: expected a square (T, T) array with T >= 2, got shape {r.shape}")
    t = r.shape[0] - 1
    diag = np.diag(r)[:t]
    final = r[t, :t]
    ratios = final / diag
    return {"difference": float(np.mean(final - diag)), "ratio": float(np.mean(ratios)),
            "ratio_by_task": ratios.tolist()}


def retention_matrix(rows: list[list[float]], pd_alone: list[float]) -> dict[str, Any]:
    """The ``retention_matrix`` entry of results.json from the rows measured after each session
    and the tasks' PD-alone errors."""
    m = np.asarray(rows, dtype=float)
    if m.shape != (len(SESSIONS), len(TASKS)):
        raise ValueError(f"rows: expected shape {(len(SESSIONS), len(TASKS))}, got {m.shape}")
    return {
        "rows": list(SESSIONS),
        "columns": list(TASKS),
        "values": m.tolist(),
        "pd_alone": [float(v) for v in pd_alone],
        "backward_transfer": backward_transfer(m),
    }


def retention_markdown(rm: dict[str, Any]) -> str:
    """The matrix as a markdown table, with BWT."""
    m = np.asarray(rm["values"])
    lines = [
        "| after session ↓ / task → | " + " | ".join(_LABELS) + " |",
        "|---" * (len(TASKS) + 1) + "|",
    ]
    for i, row in enumerate(m):
        cells = [(f"**{v:.4g}**" if i == j else f"{v:.4g}") for j, v in enumerate(row)]
        lines.append(f"| {_LABELS[i]} | " + " | ".join(cells) + " |")
    lines.append("| PD alone | " + " | ".join(f"{v:.4g}" for v in rm["pd_alone"]) + " |")
    b = rm["backward_transfer"]
    per = ", ".join(f"{_LABELS[j]} ×{v:.2f}" for j, v in enumerate(b["ratio_by_task"]))
    lines += [
        "",
        f"Backward transfer (Lopez-Paz & Ranzato 2017; mean over the objects of final − "
        f"just-trained nMSE, positive is forgetting): {b['difference']:+.4g}. Mean ratio final / "
        f"just-trained: {b['ratio']:.2f} ({per}).",
    ]
    return "\n".join(lines) + "\n"


def retention_figure(rm: dict[str, Any], path: str | Path) -> None:
    """Heat-map of log10 nMSE / PD alone (rows: after session, columns: task)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from motorlearn.experiments.files import atomic_savefig

    m = np.asarray(rm["values"])
    rel = m / np.asarray(rm["pd_alone"])[None, :]
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    im = ax.imshow(np.log10(rel), cmap="viridis_r", vmin=-5, vmax=0.5)
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            ax.text(j, i, f"{m[i, j]:.3g}", ha="center", va="center",
                    color="white" if np.log10(rel[i, j]) > -2.5 else "black", fontsize=9)
    ax.set_xticks(range(len(TASKS)), _LABELS)
    ax.set_yticks(range(len(SESSIONS)), [f"after {s}" for s in _LABELS])
    ax.set_xlabel("task evaluated (learning off)")
    ax.set_title("Retention matrix: nMSE (colour: log10 of nMSE / PD alone)", fontsize=10)
    fig.colorbar(im, ax=ax, label="log10(nMSE / PD alone)")
    fig.tight_layout()
    atomic_savefig(fig, Path(path))
    plt.close(fig)


def interference_diagnosis(model: Any, inputs_by_task: dict[str, np.ndarray],
                           arm: Any, centre: Any) -> dict[str, Any] | None:
    """Which sessions' RFs carry the activation on each task's inputs, and what their local
    models attribute the torque to (LWPR models only; None otherwise).

    ``inputs_by_task``: per task the (N, 8) physical inputs of an evaluation movement. For every
    task and output: the share of the total activation Σ_k w_k carried by the RFs created in
    each session (time-averaged), and per session the activation-weighted mean slope of the
    local models ∂τ̂/∂a_d and ∂τ̂/∂F (normalised units), beside the arm's own values at the
    workspace ``centre``: ∂τ/∂a = I(q) J⁻¹ (the arm's inertia alone; the object's inertia is
    then carried by F) and ∂τ/∂F = Jᵀ (eq. 2.1), in the same normalised units. A local model
    with these slopes is right for every object; one that explains the object's inertia by
    a_d is right for its own object only.
    """
    if not hasattr(model, "rf_sessions") or not hasattr(model, "lwpr"):
        return None
    q = arm.inverse_kinematics(np.asarray(centre, dtype=float))
    J = arm.jacobian(q)
    in_half, out_half = model.input_half_ranges, model.output_half_ranges
    # d τ_n / d x_n = (dτ/dx) · half_x / half_τ
    true_a = (arm.inertia(q) @ np.linalg.inv(J)) * in_half[4:6][None, :] / out_half[:, None]
    true_f = J.T * in_half[6:8][None, :] / out_half[:, None]
    n_sessions = len(model.session_variances)
    out: dict[str, Any] = {
        "sessions": list(SESSIONS[:n_sessions]),
        "arm_slope_a": true_a.tolist(),
        "arm_slope_F": true_f.tolist(),
        "rfs_by_session": [],
        "tasks": {},
    }
    labels = [model.rf_sessions(o) for o in range(2)]
    out["rfs_by_session"] = [[int(np.sum(lab == s)) for s in range(n_sessions)] for lab in labels]
    for task, x in inputs_by_task.items():
        xn = model.normalise_inputs(x)
        per_out = []
        for o in range(2):
            w = model.lwpr.activations(xn, o)  # (N, K)
            slopes, _, _ = model.lwpr.local_models(o)
            tot = w.sum(1)
            share, slope_a, slope_f = [], [], []
            for s in range(n_sessions):
                sel = labels[o] == s
                ws = w[:, sel]
                share.append(float(np.mean(ws.sum(1) / np.maximum(tot, 1e-300))))
                wk = ws.sum(0)
                if wk.sum() > 0:
                    b = (wk[:, None] * slopes[sel]).sum(0) / wk.sum()
                    slope_a.append(b[4:6].tolist())
                    slope_f.append(b[6:8].tolist())
                else:
                    slope_a.append(None)
                    slope_f.append(None)
            per_out.append({"activation_share": share, "mean_total_activation": float(tot.mean()),
                            "slope_a": slope_a, "slope_F": slope_f})
        out["tasks"][task] = per_out
    return out


def attribution_markdown(diag: dict[str, Any]) -> str:
    """The diagnosis as two markdown tables (activation shares; local-model slopes)."""
    sess = [_LABELS[SESSIONS.index(s)] for s in diag["sessions"]]
    lines = [
        "Share of the activation Σ w on each task's inputs carried by the RFs of each session "
        "(shoulder output; the elbow's is the same to within a few %), and the mean total "
        "activation:",
        "",
        "| task | " + " | ".join(f"RFs of {s}" for s in sess) + " | Σ w |",
        "|---" * (len(sess) + 2) + "|",
    ]
    for task, per in diag["tasks"].items():
        p = per[0]
        lines.append(f"| {_LABELS[SESSIONS.index(task)]} | "
                     + " | ".join(f"{v:.2f}" for v in p["activation_share"])
                     + f" | {p['mean_total_activation']:.2f} |")
    lines += [
        "",
        f"RFs per session (per output): {diag['rfs_by_session'][0]}.",
        "",
        "Slopes of the local models on object 1's inputs (activation-weighted mean, normalised "
        "units; rows: output, columns: (x, y)), beside the arm's own values, with which a local "
        "model is right for every object:",
        "",
        "| RFs of | output | ∂τ̂/∂a_d | ∂τ̂/∂F |",
        "|---|---|---|---|",
    ]
    task = "object1" if "object1" in diag["tasks"] else next(iter(diag["tasks"]))
    names = ("shoulder", "elbow")
    for o in range(2):
        lines.append(f"| the arm (I J⁻¹, Jᵀ) | {names[o]} | {_vec(diag['arm_slope_a'][o])} "
                     f"| {_vec(diag['arm_slope_F'][o])} |")
    for s, lab in enumerate(sess):
        for o in range(2):
            p = diag["tasks"][task][o]
            lines.append(f"| {lab} | {names[o]} | {_vec(p['slope_a'][s])} | {_vec(p['slope_F'][s])} |")
    return "\n".join(lines) + "\n"


def _vec(v: Any) -> str:
    if v is None:
        return "(inactive)"
    return "(" + ", ".join(f"{x:+.2f}" for x in v) + ")"
