"""``motorlearn fit``: fit a trial-level model to a per-trial curve read from a CSV file.

The CSV has a header and one row per trial, with the columns

- ``perturbation`` (required): the field's strength on the trial (+1, −1, 0, ...); empty on
  a channel trial (which, without a ``channel`` column, makes it one);
- ``adaptation`` (required): the measured curve (e.g. the adaptation index); empty or NaN where
  it was not measured;
- ``channel`` (optional): 1/0 or true/false for error-clamp trials;
- ``cue`` (optional): an integer sensory cue per trial (COIN).

The file is UTF-8 (a byte-order mark is allowed). A file that is not, a row with more or fewer
cells than the header, a column named twice, a perturbation written ``nan`` (or empty on a
trial whose ``channel`` is 0), and values the fit refuses (:mod:`motorlearn.memory.fitting`)
are refused with one line naming the row or column. The fit is printed as a table, each
parameter marked fitted or fixed and flagged when it ends at a bound of its search or no start
moved it, and written as strict JSON (``--out``: a regular file or a new name, checked before
the fit; see :func:`motorlearn.outputs.check_output_file`).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from motorlearn.errors import ConfigError
from motorlearn.outputs import check_output_file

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
                   help="hold a parameter at a value, not fitted (repeatable; not with the "
                        "same name in --params)")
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


def _channel(cell: str, row: int) -> bool:
    """A ``channel`` cell: 1/0 or true/false (any case; 1.0 and 0.0 too); anything else refused."""
    v = cell.strip().lower()
    if v in ("true", "false"):
        return v == "true"
    try:
        x = float(v)
    except ValueError:
        x = math.nan
    if x not in (0.0, 1.0):
        raise ConfigError(f"channel: row {row} must be 0/1 or true/false, got {cell!r}")
    return x == 1.0


def _read_rows(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header (stripped) and the (line number, cells) of every non-empty row; a
    ConfigError for a file that is not UTF-8 CSV or whose rows do not match the header."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"data: {str(path)!r} is not UTF-8 text (byte {exc.object[exc.start]:#04x}"
                          f" at offset {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"data: cannot read {str(path)!r}: {exc.strerror or exc}") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        lines = [(reader.line_num, row) for row in reader if row]
    except csv.Error as exc:
        raise ConfigError(f"data: {str(path)!r} line {reader.line_num}: {exc}") from None
    if not lines:
        raise ConfigError(f"data: {str(path)!r} is empty (no header)")
    header = [c.strip() for c in lines[0][1]]
    seen: set[str] = set()
    for c in header:
        if c in seen:
            raise ConfigError(f"data: {str(path)!r} names the column {c!r} twice")
        seen.add(c)
    for line, row in lines[1:]:
        if len(row) != len(header):
            raise ConfigError(f"data: {str(path)!r} line {line} has {len(row)} "
                              f"cell{'' if len(row) == 1 else 's'}, the header has {len(header)}")
    return header, lines[1:]


def read_curve(path: str | Path) -> dict[str, Any]:
    """Read the CSV described in the module docstring into arrays (perturbation, channel,
    cues or None, adaptation)."""
    path = Path(path)
    if not path.is_file():
        what = "no such file" if not path.exists() else "not a regular file"
        raise ConfigError(f"data: {what} {str(path)!r}")
    cols, lines = _read_rows(path)
    for need in ("perturbation", "adaptation"):
        if need not in cols:
            raise ConfigError(f"data: {str(path)!r} has no column {need!r} (columns: {', '.join(cols) or 'none'})")
    rows = [(line, dict(zip(cols, cells, strict=True))) for line, cells in lines]
    if not rows:
        raise ConfigError(f"data: {str(path)!r} has no trials")
    y = np.array([_float(r["adaptation"], "adaptation", i) for i, r in rows])
    ch = np.array([_channel(r["channel"], i) if "channel" in cols else False for i, r in rows])
    f = np.empty(len(rows))
    for k, (i, r) in enumerate(rows):
        cell = r["perturbation"].strip()
        if cell.lower() == "nan":
            raise ConfigError(f"perturbation: row {i} is NaN; leave it empty on a channel trial")
        if cell == "":
            if "channel" in cols and not ch[k]:
                raise ConfigError(f"perturbation: row {i} is empty but its channel is "
                                  f"{r['channel']!r}; give the field's strength")
            ch[k] = True
            f[k] = 0.0
        else:
            f[k] = _float(cell, "perturbation", i)
    from motorlearn.memory.fitting import MAX_ABS

    for name, values in (("perturbation", f), ("adaptation", y)):
        big = np.flatnonzero(np.abs(np.nan_to_num(values)) > MAX_ABS)
        if big.size:
            raise ConfigError(f"{name}: row {rows[big[0]][0]} is {float(values[big[0]])!r}, "
                              f"beyond ±{MAX_ABS:g} (the units of the reference field, "
                              "typically ±1)")
    cues = None
    if "cue" in cols:
        vals = [_float(r["cue"], "cue", i) for i, r in rows]
        if any(math.isnan(v) or v != round(v) for v in vals):
            raise ConfigError("cue: every row needs an integer cue")
        cues = np.array(vals, dtype=np.int64)
    return {"perturbation": np.where(ch, 0.0, f), "channel": ch, "cues": cues, "adaptation": y}


def _fixed(items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    given: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ConfigError(f"fix: expected NAME=VALUE, got {item!r}")
        if name in given:
            raise ConfigError(f"fix.{name}: given twice ({given[name]!r} and {value!r})")
        given[name] = value
        try:
            v = float(value)
        except ValueError:
            raise ConfigError(f"fix.{name}: expected a number, got {value!r}") from None
        if not math.isfinite(v):
            raise ConfigError(f"fix.{name}: must be finite, got {value!r}")
        out[name] = v
    return out


_FLAG_MEANING = {
    "at_lower_bound": "the best value may lie beyond the search's limit",
    "at_upper_bound": "the best value may lie beyond the search's limit",
    "did_not_move": "no start of the search moved it; the data do not inform it",
    "no_effect": "the likelihood was the same at every value tried",
}


def _label(name: str, result: Any) -> str:
    mark = "fitted" if name in result.fitted else "fixed" if name in result.fixed else "default"
    flags = [f.replace("_", " ") for f in result.flags.get(name, ())]
    return mark + (f" ({', '.join(flags)})" if flags else "")


def run_fit(args: argparse.Namespace) -> int:
    """Run ``motorlearn fit``; returns 0. Bad input raises ConfigError (exit 2 through the
    command line's error path, with a one-line message); so does an ``--out`` that is not a
    regular file or a new name (OutputPathError), before the data are read."""
    from motorlearn.memory.fitting import fit

    out = None if args.out_file is None else check_output_file(args.out_file, "--out",
                                                               "motorlearn fit")
    if args.seed < 0 or args.seed >= 2**32:
        raise ConfigError(f"--seed: expected an integer in [0, 2**32), got {args.seed}")
    if args.runs < 1:
        raise ConfigError(f"--runs: expected an integer >= 1, got {args.runs}")
    fixed = _fixed(args.fix)
    params = None if args.params is None else [s.strip() for s in args.params.split(",") if s.strip()]
    for nm in params or ():
        if nm in fixed:
            raise ConfigError(f"--fix {nm}: is named in --params too; a parameter is either "
                              "fitted or fixed")
    data = read_curve(args.data)
    kwargs: dict[str, Any] = {}
    if args.model == "coin":
        kwargs = {"method": args.method, "runs": args.runs, "seed": args.seed}
    result = fit(args.model, data["adaptation"], data["perturbation"], data["channel"],
                 data["cues"], params=params, fixed=fixed, **kwargs)
    print(f"{result.model}: {result.n_observations} measured trials, log-likelihood "
          f"{result.log_likelihood:.3f}, sigma {result.sigma:.4g}, AIC {result.aic:.2f}, BIC {result.bic:.2f}")
    for name, value in result.params.items():
        print(f"  {name:28s} {value:<14.6g} {_label(name, result)}")
    for flag in dict.fromkeys(f for fs in result.flags.values() for f in fs):
        print(f"  ({flag.replace('_', ' ')}: {_FLAG_MEANING[flag]})")
    if out is not None:
        from motorlearn.interrupts import raise_if_interrupted
        from motorlearn.outputs import write_json

        out.parent.mkdir(parents=True, exist_ok=True)
        raise_if_interrupted()  # (a Ctrl-C a finaliser swallowed: the old file stays)
        write_json(out, result.to_dict(), indent=2, option="--out", writer="motorlearn fit")
        print(f"wrote {args.out_file}")
    return 0
