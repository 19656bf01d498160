"""report.md states no number the run did not compute.

The report is rendered three times: from a run's results, from the same results with every
number perturbed, and from the same results with the report's declared constants (the paper's
Table 3, its RF count, the claims' bounds) perturbed. A number that stays in the text through
all three is a literal in the code, not a result or a declared constant. Section, equation,
table, figure and object labels, literature citations, the configuration block (the run's TOML,
built from the configuration) and the notes (report_notes.md, the same for every run and
introduced as measured on other runs) are left out. The choices the report lists are checked
the same way against the configuration they are built from.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from motorlearn.experiments import report
from motorlearn.experiments.config import load_config, resolve_gains
from motorlearn.experiments.reproduce import choices_made, reproduction_results
from motorlearn.outputs import dumps_json

SHORT = Path(__file__).parent / "data" / "short.toml"
CITATIONS = ("Lonini et al. (2009)", "21:2009-2027 (2009)", "Lopez-Paz & Ranzato 2017")
LABEL = re.compile(r"\b(?:[Ee]qs?\.|Tables?|Figs?\.|Figures|section|objects?|findings?|"
                   r"motorlearn)\s+[\d.]+(?:\s*(?:-|–|,|and)\s*[\d.]+)*")
NUMBER = re.compile(r"(?<![\w.])\d+(?:[.,]\d+)*(?:e[-+]?\d+)?")


@pytest.fixture(scope="module")
def results() -> dict:
    _, public = reproduction_results(load_config(SHORT, seed=5))
    return json.loads(dumps_json(public))


def _numbers(text: str) -> list[str]:
    text = text.split("```toml", 1)[0] + text.split("```toml", 1)[1].split("```", 1)[1]
    text = text.split("The rest of this report is `motorlearn/experiments/", 1)[0]
    for c in CITATIONS:
        text = text.replace(c, "")
    return NUMBER.findall(LABEL.sub("LABEL", text))


def _perturbed(node, rng):
    if isinstance(node, dict):
        return {k: _perturbed(v, rng) for k, v in node.items()}
    if isinstance(node, list):
        return [_perturbed(v, rng) for v in node]
    if isinstance(node, bool) or node is None or isinstance(node, str):
        return node
    if isinstance(node, int):
        return node + int(rng.integers(1, 5))
    # scaled and moved away from 0, so that a ratio and a number printed as 0.00 change too
    return node * float(rng.uniform(1.25, 1.6)) + float(np.copysign(0.05, node))


def _render(results: dict) -> str:
    return report.report_markdown(results, [], "seed = 1\n")


def test_every_number_in_report_md_comes_from_the_results_or_a_declared_constant(
        results, monkeypatch):
    base = _render(results)
    # two perturbations, so that a ratio printed to two digits that one leaves unchanged by
    # chance is not taken for a literal
    moved = _render(_perturbed(results, np.random.default_rng(0)))
    moved2 = _render(_perturbed(results, np.random.default_rng(2)))
    rng = np.random.default_rng(1)
    monkeypatch.setattr(report, "PAPER_TABLE3", _perturbed(report.PAPER_TABLE3, rng))
    monkeypatch.setattr(report, "PAPER_RFS", report.PAPER_RFS + 7)
    monkeypatch.setattr(report, "RETENTION_BOUNDS",
                        {k: v + 0.25 for k, v in report.RETENTION_BOUNDS.items()})
    monkeypatch.setattr(report, "PD_IM_BOUND", 0.4)
    monkeypatch.setattr(report, "FIELD_FALL_BOUND", 2000)
    monkeypatch.setattr(report, "PD_HOOK_BOUND_M", 0.02)
    monkeypatch.setattr(report, "TRAINED_HOOK_BOUND_M", 0.003)
    monkeypatch.setattr(report, "SECOND_TRIAL_BOUND", 0.25)
    monkeypatch.setattr(report, "RF_GOAL_FACTOR", 3)
    constants = copy.deepcopy(results)
    constants["claims"] = report.check_claims(constants)
    declared = _render(constants)
    a, b, b2, c = (_numbers(t) for t in (base, moved, moved2, declared))
    assert len(a) == len(b) == len(b2) == len(c) > 50  # the same sentences, all seen
    fixed = [(i, x) for i, (x, y, y2, z) in enumerate(zip(a, b, b2, c, strict=True))
             if x == y == y2 == z]
    assert not fixed, f"numbers in report.md that neither the results nor a constant set: {fixed}"


def test_report_says_whether_retention_is_reproduced_with_the_runs_ratios(results):
    objs = [f"object{i}" for i in range(1, 4)]
    text = _render(results)
    ratios = ", ".join(f"{results['claims'][f'{k}_retention_ratio']['value']:.2f}" for k in objs)
    assert f"after FF / PD + model is {ratios} for objects 1-3" in text
    bounds = ", ".join(str(report.RETENTION_BOUNDS[k]) for k in objs)
    assert f"the bounds {bounds}" in text

    missed = copy.deepcopy(results)
    for i, k in enumerate(objs):
        missed["table3"][k]["after_ff"] = missed["table3"][k]["pd_im"] * (9.0 if i < 2 else 1.2)
    missed["claims"] = report.check_claims(missed)
    text = _render(missed)
    assert "Retention of objects 1 and 2 as Table 3 reports it is NOT reproduced" in text
    assert "after FF / PD + model is 9.00, 9.00, 1.20 for objects 1-3" in text

    kept = copy.deepcopy(results)
    for k in objs:
        kept["table3"][k]["after_ff"] = kept["table3"][k]["pd_im"]
    kept["claims"] = report.check_claims(kept)
    text = _render(kept)
    assert "Retention as Table 3 reports it is reproduced" in text
    assert "as Table 3 reports it is NOT reproduced" not in text


def test_report_ends_with_the_notes_verbatim(results):
    text = _render(results)
    notes = report.report_notes()
    assert "## Findings" in notes and "Where the interference comes from" in notes
    tail = text.split("The rest of this report is `motorlearn/experiments/report_notes.md`", 1)[1]
    body = [ln for ln in tail.splitlines()[2:] if ln]
    expected = [("#" + ln if ln.startswith("#") else ln) for ln in notes.splitlines() if ln]
    assert body == expected


CHOICE_CONSTANTS = {
    "1994",           # the cited arm parameters (Shadmehr & Mussa-Ivaldi 1994)
    "7.7", "77.7",    # eigenvalues of eq. 3.7's printed K_p
    "10",             # the printed off-diagonals over 10; Table 2's ±10 N
    "2", "3",         # Table 2's 2 m/s and 3 m/s²
    "1", "2.5",       # units (1/s, m/s^2.5), the 1 ms step, t-1, a loop gain approaching 1
    "0",              # the paper's zero filter and delay; a zero torque without a trusted RF
    "0.001",          # the reference library's update cutoff
}
"""The numbers the choices state that no configuration value sets: units, the paper's printed
values and the reference library's."""


def _perturbed_config(cfg):
    def move(v):
        if isinstance(v, bool) or v is None or isinstance(v, str):
            return v
        if isinstance(v, int):
            return v + 1
        if isinstance(v, float):
            return v * 1.37 + 0.05
        if isinstance(v, tuple | list):
            return type(v)(move(x) for x in v)
        return v

    sections = {}
    for f in dataclasses.fields(cfg):
        sec = getattr(cfg, f.name)
        if not dataclasses.is_dataclass(sec):
            sections[f.name] = move(sec)
            continue
        keep = {"force_sigma_max"}  # 0 means no cap: another sentence, not another number
        sections[f.name] = dataclasses.replace(sec, **{
            g.name: move(getattr(sec, g.name)) for g in dataclasses.fields(sec)
            if g.name not in keep})
    return dataclasses.replace(cfg, **sections)


def test_every_number_in_the_choices_comes_from_the_configuration():
    """The choices report.md lists (choices_made) state the configured values: a number that
    stays when every configured number changes is a unit, a printed value of the paper or
    the reference library's (CHOICE_CONSTANTS), never a figure of some run."""
    cfg = load_config()
    a = _numbers_plain(" ".join(choices_made(cfg)))
    b = _numbers_plain(" ".join(choices_made(_perturbed_config(cfg))))
    assert len(a) == len(b) > 40
    fixed = {x for x, y in zip(a, b, strict=True) if x == y}
    gains = {f"{v:g}" for m in resolve_gains(cfg.controller) for v in np.ravel(m)}
    assert fixed - CHOICE_CONSTANTS - {f"{float(g):.1f}" for g in gains} - gains == set()


def _numbers_plain(text: str) -> list[str]:
    return NUMBER.findall(LABEL.sub("LABEL", text))
