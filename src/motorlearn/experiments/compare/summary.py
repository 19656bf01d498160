"""Statistics over seeds, per architecture and protocol, and the comparison's claims."""

from __future__ import annotations

from typing import Any

import numpy as np

from motorlearn.experiments import architectures as registry
from motorlearn.experiments.compare.config import CompareConfig
from motorlearn.experiments.compare.protocols import OBJECTS

__all__ = ["summarise"]


def _stats(values: list[Any]) -> dict[str, Any]:
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return {"mean": None, "sd": None, "min": None, "max": None, "n": 0}
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max()), "n": int(v.size)}


def _module_use(sequential: dict[str, Any]) -> dict[str, float]:
    """Which module each context uses in the sequential protocol (most responsible module)."""
    u = sequential["mean_responsibilities"]
    after = [int(np.argmax(u[f"{n}_after_session"])) for n in OBJECTS]
    final = [int(np.argmax(u[f"{n}_after_ff"])) for n in OBJECTS]
    field_mod = int(np.argmax(u["force_field"]))
    return {"distinct_after_sessions": float(len(set(after)) == 3),
            "field_took_an_object_module": float(field_mod in after),
            "objects_whose_module_changed": float(sum(a != b for a, b in zip(after, final,
                                                                             strict=True)))}


def summarise(runs: list[dict[str, Any]], cfg: CompareConfig) -> dict[str, Any]:
    """Mean and spread over seeds, per architecture and protocol, and the comparison's claims
    (``checks``)."""
    out: dict[str, Any] = {}
    for arch in cfg.architectures:
        all_rs = [r for r in runs if r["architecture"] == arch]
        rs = [r for r in all_rs if "failed" not in r["sequential"]]
        seq: dict[str, Any] = {"n_failed": len(all_rs) - len(rs),
                               "failures": [r["sequential"]["failed"] for r in all_rs
                                            if "failed" in r["sequential"]]}
        for task in (*OBJECTS, "force_field"):
            keys = ("pd", "pd_im", "after_ff", "delta") if task != "force_field" else ("pd", "pd_im")
            seq[task] = {k: _stats([r["sequential"]["table3"][task].get(k) for r in rs]) for k in keys}
        seq["size"] = _stats([r["sequential"]["size"] for r in rs])
        seq["wall_s"] = _stats([r["sequential"]["wall_s"] for r in rs])
        seq["trained_max_perpendicular_m"] = _stats(
            [r["sequential"]["reach"]["trained_max_perpendicular_m"] for r in rs])
        if rs and "mean_responsibilities" in rs[0]["sequential"]:
            seq["modules"] = {k: _stats([_module_use(r["sequential"])[k] for r in rs]) for k in
                              ("distinct_after_sessions", "field_took_an_object_module",
                               "objects_whose_module_changed")}
        if registry.get(arch).switching_after_sequential:
            sws = [r["sequential"]["switching"] for r in rs]
            seq["switching"] = {k: _stats([s.get(k) for s in sws]) for k in (
                "pd_im_nmse_window", "pd_nmse_window", "selection_correct_at_window_end",
                "selection_correct_fraction_of_window", "selection_latency_s_median")}
            seq["switching"]["assignment_distinct"] = _stats(
                [float(s["assignment_distinct"]) if "assignment_distinct" in s else None
                 for s in sws])
        rs = [r for r in all_rs if "failed" not in r["interleaved"]]
        inter: dict[str, Any] = {"n_failed": len(all_rs) - len(rs),
                                 "failures": [r["interleaved"]["failed"] for r in all_rs
                                              if "failed" in r["interleaved"]]}
        for task in OBJECTS:
            inter[task] = {k: _stats([r["interleaved"][task][k] for r in rs]) for k in ("pd", "pd_im")}
        inter["size"] = _stats([r["interleaved"]["model"]["size"] for r in rs])
        inter["wall_s"] = _stats([r["interleaved"]["wall_s"] for r in rs])
        inter["assignment_distinct"] = _stats(
            [float(r["interleaved"]["switching"].get("assignment_distinct"))
             if "assignment_distinct" in r["interleaved"]["switching"] else None for r in rs])
        sw_keys = ("pd_im_nmse_window", "pd_nmse_window", "pd_im_nmse_whole",
                   "selection_correct_at_window_end", "selection_correct_fraction_of_window",
                   "selection_latency_s_median", "diagnostics_change_latency_s_median")
        inter["switching"] = {k: _stats([r["interleaved"]["switching"].get(k) for r in rs])
                              for k in sw_keys}
        inter["switching"]["assignment_distinct"] = inter["assignment_distinct"]
        out[arch] = {"sequential": seq, "interleaved": inter,
                     "wall_s": _stats([r["wall_s"] for r in all_rs])}
    checks: dict[str, Any] = {}
    if "lwpr" in out:
        for arch in ("mosaic3", "hmm_mosaic3"):
            if arch not in out:
                continue
            ratios = {}
            for task in OBJECTS:
                lw = out["lwpr"]["interleaved"][task]["pd_im"]["mean"]
                mo = out[arch]["interleaved"][task]["pd_im"]["mean"]
                ratios[task] = (mo / lw) if (lw and mo is not None) else None
            per_seed_ok = []
            for sd in sorted({r["seed"] for r in runs}):
                lw_r = next(r for r in runs if r["seed"] == sd and r["architecture"] == "lwpr")
                mo_r = next(r for r in runs if r["seed"] == sd and r["architecture"] == arch)
                if "failed" in lw_r["interleaved"] or "failed" in mo_r["interleaved"]:
                    per_seed_ok.append("failed" in lw_r["interleaved"]
                                       and "failed" not in mo_r["interleaved"])
                    continue
                per_seed_ok.append(all(mo_r["interleaved"][t]["pd_im"]
                                       <= 2 * lw_r["interleaved"][t]["pd_im"] for t in OBJECTS))
            checks[f"{arch}_within_2x_lwpr_interleaved"] = {
                "ratio_of_means": ratios,
                "holds_on_means": all(v is not None and v <= 2 for v in ratios.values()),
                "seeds_where_it_holds": int(sum(per_seed_ok)), "n_seeds": len(per_seed_ok)}
    if "lwpr" in out:
        # retention in the sequential protocol: after the field / right after the object's own
        # session (Table 3's after-FF / PD + model), mean over seeds, per object
        def retention(arch: str) -> dict[str, float | None]:
            seq = out[arch]["sequential"]
            res = {}
            for task in OBJECTS:
                a, b = seq[task]["after_ff"]["mean"], seq[task]["pd_im"]["mean"]
                res[task] = (a / b) if (a is not None and b) else None
            return res

        lw_ret = retention("lwpr")
        for arch in out:
            if arch == "lwpr":
                continue
            other = retention(arch)
            holds = {t: (lw_ret[t] is not None and other[t] is not None
                         and lw_ret[t] <= other[t]) for t in OBJECTS}
            checks[f"lwpr_retains_at_least_as_well_as_{arch}"] = {
                "lwpr_after_ff_over_pd_im": lw_ret, f"{arch}_after_ff_over_pd_im": other,
                "holds_by_object": holds, "holds_for_every_object": all(holds.values())}
    if "hmm_mosaic3" in out:
        v = out["hmm_mosaic3"]["interleaved"]["switching"]["selection_correct_at_window_end"]
        distinct = out["hmm_mosaic3"]["interleaved"]["assignment_distinct"]
        # "the right module" only means something when the three objects have three modules
        checks["hmm_mosaic3_selection_correct_200ms"] = {
            "mean": v["mean"], "min": v["min"],
            "fraction_of_seeds_with_one_module_per_object": distinct["mean"],
            "holds_on_mean": bool(v["mean"] is not None and v["mean"] >= 0.9
                                  and distinct["mean"] == 1.0)}
    return {"architectures": out, "checks": checks}
