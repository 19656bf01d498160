"""The comparison's figures (they read the results only)."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np

from motorlearn.experiments import architectures as registry
from motorlearn.experiments.compare.protocols import OBJECTS
from motorlearn.experiments.files import atomic_savefig

__all__ = ["make_figures"]


def make_figures(runs: list[dict[str, Any]], summary: dict[str, Any], out: Path) -> list[str]:
    """Retention bars, responsibilities around switches, learning curves (reads results only)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = summary["architectures"]
    archs = list(a)
    files = []
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
    width = 0.8 / max(len(archs), 1)
    for j, task in enumerate(OBJECTS):
        ax = axes[j]
        for k, arch in enumerate(archs):
            t = a[arch]["sequential"][task]
            for m, key in enumerate(("pd_im", "after_ff")):
                s = t[key]
                if s["mean"] is None:
                    continue
                x = k + (m - 0.5) * width * 0.9 * len(archs) / 2.2
                ax.bar(x, s["mean"], width=0.35, yerr=s["sd"], color=f"C{k}",
                       alpha=1.0 if m == 0 else 0.45, capsize=2)
        pd_means = [a[x]["sequential"][task]["pd"]["mean"] for x in archs]
        pd_means = [v for v in pd_means if v is not None]
        if pd_means:
            ax.axhline(pd_means[0], color="k", ls=":", lw=1)
        ax.set_yscale("log")
        ax.set_xticks(range(len(archs)), [registry.get(x).short for x in archs], rotation=30, fontsize=7)
        ax.set_title(f"{task}: after its session (solid) / after the field (pale)", fontsize=8)
    axes[0].set_ylabel("acceleration nMSE (dotted: PD alone)")
    fig.tight_layout()
    atomic_savefig(fig, out / "fig_retention.png", bbox_inches="tight")
    plt.close(fig)
    files.append("fig_retention.png")

    traces = [(r["architecture"], r["interleaved"]["switching"]["trace"]) for r in runs
              if "trace" in r["interleaved"].get("switching", {})
              and r["interleaved"]["switching"]["trace"]["responsibilities"]]
    if traces:
        fig, axes = plt.subplots(len(traces), 1, figsize=(10, 2.2 * len(traces)), sharex=True, squeeze=False)
        for ax, (arch, tr) in zip(axes[:, 0], traces, strict=True):
            t = np.array(tr["t"])
            lam = np.array(tr["responsibilities"])
            obj = np.array(tr["object"])
            edges = np.flatnonzero(np.diff(obj)) + 1
            bounds = [0, *edges.tolist(), len(t) - 1]
            for i0, i1 in itertools.pairwise(bounds):
                ax.axvspan(t[i0], t[i1], color=("0.95", "0.85", "0.72")[obj[i0]], lw=0)
            for i in range(lam.shape[1]):
                ax.plot(t, lam[:, i], lw=1, label=f"module {i}")
            assign = tr["assignment"] or []
            ax.set_title(f"{registry.get(arch).label}; shading: object 1 / 2 / 3 (light to dark); "
                         f"module assigned to objects 1-3: {assign}", fontsize=8)
            ax.set_ylabel("λ")
        axes[0, 0].legend(fontsize=6, ncol=5, loc="upper right")
        axes[-1, 0].set_xlabel("time [s] (objects change unannounced)")
        fig.tight_layout()
        atomic_savefig(fig, out / "fig_responsibilities.png", bbox_inches="tight")
        plt.close(fig)
        files.append("fig_responsibilities.png")

    fig, axes = plt.subplots(1, 5, figsize=(16, 3.4))
    first = {r["architecture"]: r for r in runs if r["seed"] == min(x["seed"] for x in runs)}
    for k, arch in enumerate(archs):
        r = first[arch]
        if "failed" in r["sequential"] or "failed" in r["interleaved"]:
            continue
        for j, task in enumerate(OBJECTS):
            c = r["sequential"]["curves"][task]["eval_nmse"]
            axes[j].semilogy(range(1, len(c) + 1), c, "o-", color=f"C{k}", label=registry.get(arch).label)
            axes[j].set_title(f"sequential, {task}", fontsize=8)
        ff = r["sequential"]["curves"]["force_field"]["train_nmse"]
        axes[3].semilogy(range(1, len(ff) + 1), ff, "o-", color=f"C{k}")
        axes[3].set_title("sequential, force field (position nMSE per reach)", fontsize=8)
        ic = r["interleaved"]["train_nmse_by_movement"]
        axes[4].semilogy(range(1, len(ic) + 1), ic, "o-", color=f"C{k}")
        axes[4].set_title("interleaved training movements", fontsize=8)
    axes[0].set_ylabel("nMSE")
    for ax in axes:
        ax.set_xlabel("epoch / movement")
    if axes[0].get_legend_handles_labels()[0]:  # no line when every run failed
        axes[0].legend(fontsize=6)
    fig.tight_layout()
    atomic_savefig(fig, out / "fig_learning_curves.png", bbox_inches="tight")
    plt.close(fig)
    files.append("fig_learning_curves.png")
    return files
