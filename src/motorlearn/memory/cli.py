"""``motorlearn fit``: fit a trial-level model to a per-trial curve read from a CSV file.

The CSV has a header and one row per trial, with the columns

- ``perturbation`` (required): the field's strength on the trial (+1, −1, 0, ...); empty or NaN
  marks a channel trial;
- ``adaptation`` (required): the measured curve (e.g. the adaptation index); empty or NaN where
  it was not measured;
- ``channel`` (optional): 1/0 or true/false for error-clamp trials;
- ``cue`` (optional): an integer sensory cue per trial (COIN).

The fit is printed as a table and written as JSON (``--out``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from motorlearn.errors import ConfigError

__all__ = ["add_fit_arguments", "read_curve", "run_fit"]


def add_fit_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``motorlearn fit``."""
    from motorlearn.memory import MODELS

    p.add_argument("--model", required=True, choices=sorted(MODELS), help="the model to fit")
    p.add_argument("--data", required=True, help="CSV with columns perturbation, adaptation "
                                                 "[, channel, cue], one row per trial")
    p.add_argument("--params", default=None,
                   help="comma-separated parameters to fit (default: all for the state-space "
                        "models, sigma_process_noise for coin)")
    p.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE",
                   help="hold a parameter at a value (repeatable)")
    p.add_argument("--method", default="differential_evolution",
                   choices=["differential_evolution", "grid"], help="coin: the global optimiser")
    p.add_argument("--runs", type=int, default=4, help="coin: particle filters per likelihood")
    p.add_argument("--seed", type=int, default=0, help="coin: seed of the first run and of the optimiser")
    p.add_argument("--out", dest="out_file", default=None,
                   help="write the fit as JSON to this file (replaced atomically if it exists)")


def _float(cell: str, column: str, row: int) -> float:
    s = cell.strip()
    if s == "" or s.lower() == "nan":
        return math.nan
    try:
        return float(s)
    except ValueError:
        raise ConfigError(f"{column}: row {row} is not a number: {cell!r}") from None


def read_curve(path: str | Path) -> dict[str, Any]:
    """Read the CSV described in the module docstring into arrays (perturbation, channel,
    cues or None, adaptation)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"data: no such file {str(path)!r}")
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        cols = [c.strip() for c in (reader.fieldnames or [])]
        for need in ("perturbation", "adaptation"):
            if need not in cols:
                raise ConfigError(f"data: {str(path)!r} has no column {need!r} (columns: {', '.join(cols) or 'none'})")
        rows = [{(k or "").strip(): (v or "") for k, v in r.items()} for r in reader]
    if not rows:
        raise ConfigError(f"data: {str(path)!r} has no trials")
    f = np.array([_float(r["perturbation"], "perturbation", i + 2) for i, r in enumerate(rows)])
    y = np.array([_float(r["adaptation"], "adaptation", i + 2) for i, r in enumerate(rows)])
    ch = np.isnan(f)
    if "channel" in cols:
        for i, r in enumerate(rows):
            v = r["channel"].strip().lower()
            if v in ("1", "true", "yes"):
                ch[i] = True
            elif v not in ("0", "false", "no", ""):
                raise ConfigError(f"channel: row {i + 2} must be 0/1 or true/false, got {r['channel']!r}")
    cues = None
    if "cue" in cols:
        vals = [_float(r["cue"], "cue", i + 2) for i, r in enumerate(rows)]
        if any(math.isnan(v) or v != round(v) for v in vals):
            raise ConfigError("cue: every row needs an integer cue")
        cues = np.array(vals, dtype=np.int64)
    return {"perturbation": np.where(ch, 0.0, f), "channel": ch, "cues": cues, "adaptation": y}


def _fixed(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"fix: expected NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ConfigError(f"fix.{name.strip()}: expected a number, got {value!r}") from None
    return out


def _out_file(raw: str) -> Path:
    """``--out``, checked before the fit: a file to write (its folder is made), not a folder."""
    if raw.strip() == "" or "\0" in raw:
        raise ConfigError(f"--out: {raw!r} is not a file name")
    out = Path(raw)
    if out.is_dir():
        raise ConfigError(f"--out: {raw!r} is a folder; name the JSON file to write the fit to")
    return out


def run_fit(args: argparse.Namespace) -> int:
    """Run ``motorlearn fit``; returns 0. Bad input raises ConfigError (exit 2 through the
    command line's error path, with a one-line message)."""
    from motorlearn.memory.fitting import fit

    out = None if args.out_file is None else _out_file(args.out_file)
    data = read_curve(args.data)
    params = None if args.params is None else [s.strip() for s in args.params.split(",") if s.strip()]
    kwargs: dict[str, Any] = {}
    if args.model == "coin":
        kwargs = {"method": args.method, "runs": args.runs, "seed": args.seed}
    result = fit(args.model, data["adaptation"], data["perturbation"], data["channel"],
                 data["cues"], params=params, fixed=_fixed(args.fix), **kwargs)
    print(f"{result.model}: {result.n_observations} measured trials, log-likelihood "
          f"{result.log_likelihood:.3f}, sigma {result.sigma:.4g}, AIC {result.aic:.2f}, BIC {result.bic:.2f}")
    for name, value in result.params.items():
        mark = "fitted" if name in result.fitted else "fixed"
        print(f"  {name:28s} {value:<14.6g} {mark}")
    if out is not None:
        from motorlearn.experiments.files import atomic_write_text
        from motorlearn.interrupts import raise_if_interrupted

        out.parent.mkdir(parents=True, exist_ok=True)
        raise_if_interrupted()  # (a Ctrl-C a finaliser swallowed: the old file stays)
        atomic_write_text(out, json.dumps(result.to_dict(), indent=2) + "\n")
        print(f"wrote {out}")
    return 0
