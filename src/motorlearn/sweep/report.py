"""A sweep's outputs beside its table: ``summary.json``, ``summary.md`` and one figure per
swept parameter (``fig_<key>.png``: each headline metric against the parameter, the mean over
the seeds with its bootstrap 95% CI as a band, one line per value of the other parameters;
the last panel is the fraction of seeds where every claim holds, with its Wilson band)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from motorlearn.experiments.files import atomic_savefig, atomic_write_text
from motorlearn.outputs import dumps_json

__all__ = ["headline_metrics", "make_figures", "summary_markdown", "write_summary"]


def headline_metrics(points: list[dict[str, Any]], headline: tuple[str, ...]) -> list[str]:
    """The metrics of ``headline`` present in the summary (else its first nine metrics)."""
    present = sorted({m for p in points for m in p["metrics"]})
    chosen = [m for m in headline if m in present]
    return chosen or present[:9]


def missing_metrics(points: list[dict[str, Any]], wanted: tuple[str, ...]) -> list[str]:
    """The metrics asked for that no ok job produced."""
    present = {m for p in points for m in p["metrics"]}
    return [m for m in wanted if m not in present]


def _label(point: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in point.items()) or "(all)"


def _g(v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def summary_markdown(summary: dict[str, Any], headline: list[str]) -> str:
    """The summary as Markdown: claims, headline metrics, failures."""
    meta, points = summary["meta"], summary["points"]
    lines = [
        "# Sweep summary", "",
        f"Job `{meta['job']}`; {meta['n_jobs']} jobs = {meta['n_points']} grid point(s) × "
        f"{len(meta['seeds'])} seeds ({_seeds_text(meta['seeds'])}); "
        f"{meta['n_ok']} ok, {meta['n_failed']} failed"
        + (f", {meta['n_refused']} refused (not run)" if meta.get("n_refused") else "")
        + f". Code {', '.join(meta['code_versions'])}. "
        f"Base configuration: {meta['source']}.", "",
    ]
    if meta["grid"]:
        lines += ["Grid:", ""] + [f"- `{k}`: {', '.join(map(str, v))}" for k, v in meta["grid"].items()]
        lines.append("")
    lines += ["Every metric: over the seeds whose job succeeded, mean, median and the bootstrap "
              "95% confidence interval of the mean (percentile bootstrap, 4000 resamples). "
              "Claims: the fraction of those seeds where the claim holds, with its Wilson 95% "
              "interval. `summary.json` has every metric; `results.parquet` every job.", ""]
    claim_names = sorted({c for p in points for c in p["claims"]}, key=lambda c: (c != "all", c))
    if claim_names:
        lines += ["## Claims: fraction of seeds where each holds", ""]
        lines.append("| grid point | n | " + " | ".join(f"`{c}`" for c in claim_names) + " |")
        lines.append("|---" * (len(claim_names) + 2) + "|")
        for p in points:
            cells = []
            for c in claim_names:
                cl = p["claims"].get(c)
                if cl is None or not cl["n"]:
                    cells.append("–")
                else:
                    lo, hi = cl["wilson95"]
                    cells.append(f"{cl['held']}/{cl['n']} [{lo:.2f}, {hi:.2f}]")
            lines.append(f"| {_label(p['point'])} | {p['n_ok']} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Metrics", ""]
    if meta.get("missing_metrics"):
        lines += ["No job produced " + ", ".join(f"`{m}`" for m in meta["missing_metrics"])
                  + " (a column of results.parquet, or a misspelt name?).", ""]
    for m in headline:
        lines += [f"### `{m}`", "", "| grid point | n | mean | median | 95% CI of the mean | min | max |",
                  "|---|---|---|---|---|---|---|"]
        for p in points:
            d = p["metrics"].get(m)
            if d is None:
                lines.append(f"| {_label(p['point'])} | 0 | – | – | – | – | – |")
                continue
            lo, hi = d["ci95"]
            extra = f" (+{d['n_nonfinite']} non-finite)" if d["n_nonfinite"] else ""
            lines.append(f"| {_label(p['point'])} | {d['n']}{extra} | {_g(d['mean'])} | "
                         f"{_g(d['median'])} | [{_g(lo)}, {_g(hi)}] | {_g(d['min'])} | {_g(d['max'])} |")
        lines.append("")
    refused = [p for p in points if p.get("n_refused")]
    if refused:
        lines += ["## Refused grid points (not run)", "",
                  "Their configuration is valid but infeasible: `motorlearn reproduce` (or "
                  "`compare`) would refuse it with the same message.", ""]
        for p in refused:
            lines.append(f"- {_label(p['point'])}: {p['n_refused']} seed(s) refused: "
                         + "; ".join(f"`{e}`" for e in p["refusals"]))
        lines.append("")
    failed = [p for p in points if p["n_failed"]]
    if failed:
        lines += ["## Failed jobs", ""]
        for p in failed:
            lines.append(f"- {_label(p['point'])}: {p['n_failed']} failed: "
                         + "; ".join(f"`{e}`" for e in p["errors"]))
        lines.append("")
    return "\n".join(lines)


def _seeds_text(seeds: list[int]) -> str:
    if seeds and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
    return ", ".join(map(str, seeds))


def write_summary(out: Path, summary: dict[str, Any], headline: list[str]) -> None:
    atomic_write_text(out / "summary.json", dumps_json(summary, indent=1) + "\n")
    atomic_write_text(out / "summary.md", summary_markdown(summary, headline))


def _file_name(key: str) -> str:
    return "fig_" + re.sub(r"[^A-Za-z0-9_.+-]", "_", key) + ".png"


def _numeric(values: list[Any]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def make_figures(out: Path, summary: dict[str, Any], headline: list[str]) -> list[str]:
    """One figure per swept parameter (see the module); returns the file names."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    grid = summary["meta"]["grid"]
    points = summary["points"]
    has_claims = any(p["claims"] for p in points)
    panels = [*headline, *(["claims: all hold"] if has_claims else [])]
    files: list[str] = []
    if not panels:  # no job succeeded: nothing to draw
        return files
    for key, values in grid.items():
        others = [k for k in grid if k != key]
        numeric = _numeric(values)
        xs = {json.dumps(v): (v if numeric else i) for i, v in enumerate(values)}
        ncol = min(3, len(panels))
        nrow = math.ceil(len(panels) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow), squeeze=False)
        lines: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
        for p in points:
            lines.setdefault(tuple(json.dumps(p["point"][k]) for k in others), []).append(p)
        for ax, panel in zip(axes.flat, panels, strict=False):
            for other, ps in lines.items():
                ps = sorted(ps, key=lambda p: xs[json.dumps(p["point"][key])])
                x, mean, lo, hi = [], [], [], []
                for p in ps:
                    if panel == "claims: all hold":
                        c = p["claims"].get("all")
                        if not c or not c["n"]:
                            continue
                        m, (a, b) = c["fraction"], c["wilson95"]
                    else:
                        d = p["metrics"].get(panel)
                        if not d or d["mean"] is None:
                            continue
                        m, (a, b) = d["mean"], d["ci95"]
                    x.append(xs[json.dumps(p["point"][key])])
                    mean.append(m)
                    lo.append(m if a is None else a)
                    hi.append(m if b is None else b)
                label = ", ".join(f"{k}={json.loads(v)}" for k, v in zip(others, other, strict=True))
                ln, = ax.plot(x, mean, "o-", ms=3, label=label or None)
                ax.fill_between(x, lo, hi, color=ln.get_color(), alpha=0.2, lw=0)
            ax.set_title(panel, fontsize=8)
            ax.set_xlabel(key, fontsize=8)
            ax.tick_params(labelsize=7)
            if not numeric:
                ax.set_xticks(range(len(values)), [str(v) for v in values], rotation=20)
            if panel != "claims: all hold":
                ys = [p["metrics"][panel]["mean"] for p in points
                      if panel in p["metrics"] and p["metrics"][panel]["mean"] is not None]
                if ys and min(ys) > 0 and max(ys) / min(ys) > 30:
                    ax.set_yscale("log")
            else:
                ax.set_ylim(-0.05, 1.05)
        for ax in list(axes.flat)[len(panels):]:
            ax.set_visible(False)
        if others:
            axes.flat[0].legend(fontsize=6)
        fig.suptitle(f"mean over seeds, band: 95% CI (bootstrap; claims: Wilson) vs {key}",
                     fontsize=9, y=1 - 0.15 / (3.2 * nrow))
        height = 3.2 * nrow  # fixed margins [in]: tight_layout costs seconds
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.5 / height, top=1 - 0.65 / height,
                            hspace=0.6, wspace=0.3)
        name = _file_name(key)
        try:
            atomic_savefig(fig, out / name)
        finally:
            plt.close(fig)
        files.append(name)
    return files
