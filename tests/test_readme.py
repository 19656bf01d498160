"""The README's Python examples run as written and show what they claim."""

from __future__ import annotations

import json
import re
import sys
import types
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_examples_run(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    # a module of its own, so that the classes it defines pickle (check_model pickles models)
    module = types.ModuleType("readme_examples")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    namespace = module.__dict__
    exec(compile("\n".join(blocks), str(README), "exec"), namespace)
    # the cross is learned: at (0, 0.5) the noiseless target is exp(-10·0²) = 1
    y_true = max(np.exp(0.0), np.exp(-50 * 0.25), 1.25 * np.exp(-5 * 0.25))
    assert abs(float(namespace["y_hat"][0]) - y_true) < 0.15
    assert namespace["J"].shape == (1, 2)
    assert (tmp_path / "cross.lwpr").is_file()
    # PD alone in the clockwise curl field hooks to the right by more than 1 cm
    record = namespace["record"]
    assert record.p[:, 0].max() > 0.01


def _opening() -> str:
    """The README's text before its first section, on one line."""
    text = README.read_text(encoding="utf-8").split("\n## ", 1)[0]
    return " ".join(text.split())


def _ratio_rows(results: dict) -> dict[str, list[str]]:
    """table3.md's "Ratios to PD alone" rows, cells as rendered, by task."""
    from motorlearn.experiments.report import table3_markdown

    md = table3_markdown(results).split("## Ratios to PD alone", 1)[1]
    rows = {}
    for line in md.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0].startswith("object "):
            rows[cells[0].replace(" ", "")] = cells[1:]
    return rows


def test_readme_opening_quotes_table3_of_the_default_run():
    """The opening's acquisition and retention numbers are the ones table3.md renders from
    the default run's pinned Table 3 (seed 2009), so they cannot drift from the code."""
    pinned = json.loads((Path(__file__).parent / "data" / "pinned_table3.json").read_text())
    entry = pinned["default"]
    pins = entry["pins"]
    table3 = {f"object{i}": {m: pins[f"object{i}.{m}"] for m in ("pd", "pd_im", "after_ff")}
              for i in range(1, 4)}
    table3["force_field"] = {m: pins[f"force_field.{m}"] for m in ("pd", "pd_im")}
    results = {"table3": table3, "seed": entry["seed"], "object_axes": "xy",
               "evaluate_on": "training", "n_rfs": pins["n_rfs"], "size": sum(pins["n_rfs"])}
    rows = _ratio_rows(results)
    # columns: PD + model / PD (ours, paper), after FF / PD (ours, paper),
    # after FF / PD + model (ours, paper)
    acq = [rows[f"object{i}"][0] for i in range(1, 4)]
    acq_paper = [rows[f"object{i}"][1] for i in range(1, 4)]
    ret = [rows[f"object{i}"][4] for i in range(1, 4)]
    ret_paper = [rows[f"object{i}"][5] for i in range(1, 4)]
    text = _opening()
    assert f"seed {entry['seed']}" in text
    assert (f"PD + model / PD alone is {acq[0]}, {acq[1]} and {acq[2]} for objects 1-3 "
            f"(the paper's {acq_paper[0]}, {acq_paper[1]}, {acq_paper[2]})") in text
    assert (f"after the force field / PD + model is {ret[0]} and {ret[1]} (the paper's "
            f"{ret_paper[0]} and {ret_paper[1]}, object 3 {ret[2]} against {ret_paper[2]})"
            ) in text
    assert "Objects 1 and 2 are not retained as Table 3 reports" in text
    assert "retains what it learned" not in text
