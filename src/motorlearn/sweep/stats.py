"""Statistics over seeds: bootstrap confidence intervals of the mean, Wilson intervals of a
fraction, and the per-grid-point summary of a sweep's rows.

- Percentile bootstrap (Efron & Tibshirani 1993, ch. 13): the mean of ``n`` values resampled
  with replacement :data:`BOOTSTRAP_RESAMPLES` times; the CI is the 2.5 and 97.5 percentiles of
  those means. The resampling generator is seeded (:data:`BOOTSTRAP_SEED`), so a summary is
  reproducible from its table.
- Wilson score interval (Wilson 1927) of ``k`` successes in ``n`` trials:
  (p̂ + z²/2n ± z √(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n), z = 1.96; it stays inside [0, 1] and
  is not degenerate at k = 0 or k = n, unlike the normal approximation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_SEED",
    "bootstrap_ci",
    "describe",
    "summarise_rows",
    "wilson_interval",
]

BOOTSTRAP_RESAMPLES = 4000
BOOTSTRAP_SEED = 20090
Z95 = 1.959963984540054


def bootstrap_ci(values: Sequence[float], *, level: float = 0.95,
                 resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """Percentile-bootstrap CI of the mean of ``values`` (NaN, NaN for fewer than 2 values)."""
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(resamples, x.size))].mean(axis=1)
    a = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [a, 1.0 - a])
    return (float(lo), float(hi))


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of the fraction k/n (NaN, NaN when n = 0)."""
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def describe(values: Sequence[float]) -> dict[str, Any]:
    """n, mean, median, bootstrap 95% CI of the mean, min and max of the finite values
    (``n_nonfinite`` counts the others: an infinite ratio, a NaN)."""
    x = np.asarray([v for v in values if v is not None], dtype=float)
    fin = x[np.isfinite(x)]
    out: dict[str, Any] = {"n": int(fin.size), "n_nonfinite": int(x.size - fin.size)}
    if fin.size == 0:
        return out | {"mean": None, "median": None, "ci95": [None, None], "min": None, "max": None}
    lo, hi = bootstrap_ci(fin)
    return out | {
        "mean": float(fin.mean()), "median": float(np.median(fin)),
        "ci95": [None if math.isnan(lo) else lo, None if math.isnan(hi) else hi],
        "min": float(fin.min()), "max": float(fin.max()),
    }


def _is_metric(name: str, values: list[Any]) -> bool:
    if name.startswith(("config.", "versions.", "timing.")):
        return False
    present = [v for v in values if v is not None]
    return bool(present) and all(isinstance(v, int | float) and not isinstance(v, bool)
                                 for v in present)


def summarise_rows(rows: list[dict[str, Any]], grid_keys: Sequence[str]) -> list[dict[str, Any]]:
    """Per grid point: its values, the seeds, failures and refusals (``refused`` rows: the
    point's configuration is infeasible, it was not run), every metric described over the ok
    rows (:func:`describe`), and each claim (a ``claims.<name>.ok`` column) as the fraction of
    ok seeds where it holds with its Wilson 95% interval; ``all``: every claim at once."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(r.get(k) for k in grid_keys), []).append(r)
    out = []
    for point, rs in groups.items():
        ok = [r for r in rs if r.get("status") == "ok"]
        refused = [r for r in rs if r.get("status") == "refused"]
        names = sorted({k for r in ok for k in r})
        metrics, claims = {}, {}
        for name in names:
            values = [r.get(name) for r in ok]
            if name.startswith("claims.") and name.endswith(".ok"):
                held = [v for v in values if isinstance(v, bool)]
                k, n = sum(held), len(held)
                lo, hi = wilson_interval(k, n)
                claims[name[len("claims."):-len(".ok")]] = {
                    "held": k, "n": n, "fraction": k / n if n else None,
                    "wilson95": [None if math.isnan(lo) else lo, None if math.isnan(hi) else hi]}
            elif _is_metric(name, values):
                metrics[name] = describe(values)
        if claims:
            every = [all(r.get(f"claims.{c}.ok") is True for c in claims) for r in ok]
            lo, hi = wilson_interval(sum(every), len(every))
            claims = {"all": {"held": sum(every), "n": len(every),
                              "fraction": sum(every) / len(every) if every else None,
                              "wilson95": [None if math.isnan(lo) else lo,
                                           None if math.isnan(hi) else hi]}} | claims
        out.append({
            "point": dict(zip(grid_keys, point, strict=True)),
            "seeds": sorted(r["seed"] for r in rs),
            "n_ok": len(ok),
            "n_failed": len(rs) - len(ok) - len(refused),
            "n_refused": len(refused),
            "errors": sorted({r.get("error") or "" for r in rs
                              if r.get("status") not in ("ok", "refused")}),
            "refusals": sorted({r.get("error") or "" for r in refused}),
            "wall_s": describe([r.get("wall_s") for r in ok]),
            "metrics": metrics,
            "claims": claims,
        })
    return out
