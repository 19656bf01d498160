"""comparison.md: the tables of the comparison (mean ± sd over seeds) and its claims."""

from __future__ import annotations

import json
from typing import Any

from motorlearn.experiments import architectures as registry
from motorlearn.experiments.compare.config import CompareConfig
from motorlearn.experiments.compare.protocols import OBJECTS

__all__ = ["failures_markdown", "write_markdown"]


def _fmt(s: dict[str, Any] | None, digits: int = 3) -> str:
    if not s or s.get("mean") is None:
        return "–"
    m, sd = s["mean"], s["sd"]
    return f"{m:.{digits}g} ± {sd:.1g}" if s["n"] > 1 else f"{m:.{digits}g}"


def write_markdown(summary: dict[str, Any], cfg: CompareConfig, meta: dict[str, Any],
                   failures: list[dict[str, Any]] | None = None) -> str:
    """comparison.md: the failed runs, if any, then the tables (mean ± sd over seeds)."""
    a = summary["architectures"]
    lines = [
        "# LWPR vs MOSAIC, HMM-MOSAIC and a global network",
        "",
        f"Seeds: {meta['seeds']}; wall time {meta['wall_s']:.0f} s on {meta['processes']} processes. "
        "nMSE: acceleration tracking (objects) or hand position (force field), mean ± sd over seeds.",
        "",
        *failures_markdown(failures or [], meta.get("n_runs", 0)),
        "## Sequential protocol (object 1 → 2 → 3 → force field, then retention)",
        "",
        "| architecture | task | PD alone | PD + model | after force field | Δ |",
        "|---|---|---|---|---|---|",
    ]
    for arch, r in a.items():
        for task in (*OBJECTS, "force_field"):
            t = r["sequential"][task]
            lines.append(f"| {registry.get(arch).label} | {task} | {_fmt(t['pd'])} | {_fmt(t['pd_im'])} | "
                         f"{_fmt(t.get('after_ff'))} | {_fmt(t.get('delta'))} |")
    lines += ["", "| architecture | model size (modules / RFs / weights) | trained max. perpendicular deviation [m] | wall [s] |",
              "|---|---|---|---|"]
    for arch, r in a.items():
        s = r["sequential"]
        lines.append(f"| {registry.get(arch).label} | {_fmt(s['size'])} | {_fmt(s['trained_max_perpendicular_m'])} | {_fmt(s['wall_s'])} |")
    mod_rows = [(arch, r["sequential"]["modules"]) for arch, r in a.items()
                if "modules" in r["sequential"]]
    if mod_rows:
        lines += ["", "Modules in the sequential protocol (most responsible module per context; "
                  "mean over seeds):", "",
                  "| architecture | one module per object after the sessions | the field took an object's module | objects whose module changed after the field |",
                  "|---|---|---|---|"]
        for arch, m in mod_rows:
            lines.append(f"| {registry.get(arch).label} | {_fmt(m['distinct_after_sessions'])} | "
                         f"{_fmt(m['field_took_an_object_module'])} | {_fmt(m['objects_whose_module_changed'])} |")
    lines += ["", "## Interleaved protocol (objects switch during movements)", "",
              "| architecture | object | PD alone | PD + model |", "|---|---|---|---|"]
    for arch, r in a.items():
        for task in OBJECTS:
            t = r["interleaved"][task]
            lines.append(f"| {registry.get(arch).label} | {task} | {_fmt(t['pd'])} | {_fmt(t['pd_im'])} |")
    lines += ["", f"## Switching test ({cfg.switching.window * 1000:.0f} ms after each unannounced change)", "",
              "| architecture | training | nMSE in window PD+model | PD alone | right module at window end | fraction of window right | latency [s] | one module per object |",
              "|---|---|---|---|---|---|---|---|"]
    for arch, r in a.items():
        rows = [("interleaved", r["interleaved"]["switching"])]
        if "switching" in r["sequential"]:
            rows.append(("sequential", r["sequential"]["switching"]))
        for kind, s in rows:
            lat = s.get("selection_latency_s_median") or s.get("diagnostics_change_latency_s_median")
            lines.append(f"| {registry.get(arch).label} | {kind} | {_fmt(s['pd_im_nmse_window'])} | {_fmt(s['pd_nmse_window'])} | "
                         f"{_fmt(s.get('selection_correct_at_window_end'))} | {_fmt(s.get('selection_correct_fraction_of_window'))} | {_fmt(lat)} | "
                         f"{_fmt(s.get('assignment_distinct'))} |")
    lines += ["", "Selection: for MOSAIC / HMM-MOSAIC the module with the largest responsibility vs the "
              "module most responsible in the new object's evaluation movement; for LWPR the object "
              "that owns the most active receptive field (the RF most often most active in that "
              "object's evaluation). The simulation is noise-free, so a forward model that is exact "
              "identifies its object within one control step.", "",
              "## The comparison's claims", ""]
    for k, v in summary["checks"].items():
        lines.append(f"- `{k}`: {json.dumps(v)}")
    figures = meta.get("figures", ["fig_retention.png", "fig_responsibilities.png",
                                   "fig_learning_curves.png"])
    lines += ["", f"Figures: {', '.join(figures)}.", ""]
    return "\n".join(lines)


def failures_markdown(failures: list[dict[str, Any]], n_runs: int) -> list[str]:
    """The "Failed runs" section of comparison.md (empty when none failed)."""
    if not failures:
        return []
    lines = ["## Failed runs", "",
             f"{len(failures)} of {n_runs} protocol runs failed; the tables below leave them "
             "out (\"–\": no run of that architecture and protocol succeeded).", "",
             "| architecture | seed | protocol | why |", "|---|---|---|---|"]
    for f in failures:
        why = " ".join(str(f["reason"]).split()).replace("|", "\\|")
        lines.append(f"| {registry.get(f['architecture']).label} (`{f['architecture']}`) | "
                     f"{f['seed']} | {f['protocol']} | {why} |")
    return [*lines, ""]
