"""The paradigm language, its expansion into trials, the runner, the models table, the
scorecard and the two command-line jobs."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from motorlearn.errors import ConfigError
from motorlearn.paradigms import expand, load_paradigm, paradigm_from_dict, run_paradigm
from motorlearn.paradigms.scorecard import PARADIGM_DIR

BUILTIN = sorted(p for p in PARADIGM_DIR.glob("*.toml") if p.stem != "scorecard")


def _minimal(**block):
    return {"name": "p", "fields": {"A": {"type": "curl", "b": 15.0}},
            "block": [{"name": "b0", "trials": 4, "environment": "A", **block}]}


def test_every_builtin_paradigm_loads_and_names_its_scaling():
    names = {p.stem for p in BUILTIN}
    assert {"shadmehr1994", "smith2006", "savings", "interference", "interference_naive",
            "dual_adaptation", "dual_adaptation_cued", "generalisation"} <= names
    for path in BUILTIN:
        par = load_paradigm(path)
        assert par.name == path.stem
        assert par.notes.startswith("scaled down")
        assert len(expand(par)) == par.n_trials


def test_shadmehr_paradigm_is_the_papers_structure():
    par = load_paradigm(PARADIGM_DIR / "shadmehr1994.toml")
    assert [b.name for b in par.blocks] == ["baseline", "learning", "washout"]
    assert par.fields["A"].B == ((-10.1, -11.2), (-11.2, 11.1))
    trials = expand(par)
    learning = [t for t in trials if t.block == "learning"]
    assert {t.direction_deg for t in learning} == {0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0,
                                                   315.0}
    assert sum(t.kind == "catch" for t in learning) == 20
    # each cycle of 8 visits every target once, in a random order
    first = [t.direction_deg for t in trials[:8]]
    assert sorted(first) == sorted({t.direction_deg for t in trials})
    assert first != sorted(first)
    # environment of the field, also in catch trials (the field that is switched off)
    assert {t.field for t in learning} == {"A"}


@pytest.mark.parametrize(("data", "key"), [
    ({"block": [{"name": "b", "trials": 3}]}, "name: required"),
    (_minimal(trials=0), "block[0].trials"),
    (_minimal(environment="C"), "block[0].environment"),
    (_minimal(trial_type="clamp"), "block[0].trial_type"),
    (_minimal(movement_time=-1.0), "block[0].movement_time"),
    (_minimal(probes={"type": "catch"}), "block[0].probes"),
    (_minimal(probes={"type": "catch", "every": 1}), "block[0].probes.every"),
    (_minimal(probes={"type": "channel", "fraction": 1.5}), "block[0].probes.fraction"),
    (_minimal(probes={"type": "bogus", "every": 3}), "block[0].probes.type"),
    (_minimal(target=[0.0, 0.55], targets=8), "block[0].target"),
    (_minimal(start=[0.0]), "block[0].start"),
    (_minimal(colour="red"), "block[0].colour"),
    (_minimal(contexts=[{"environment": "A"}], environment="A"), "block[0].contexts"),
    ({**_minimal(), "fields": {"A": {"type": "viscous"}}}, "fields.A.B"),
    ({**_minimal(), "fields": {"A": {"type": "viscous", "B": [[1, 2], [3]]}}}, "fields.A.B[1]"),
    ({**_minimal(), "fields": {"A": {"type": "object", "index": 4}}}, "fields.A.index"),
    ({**_minimal(), "fields": {"null": {"type": "curl", "b": 1.0}}}, "fields.null"),
    ({**_minimal(), "measures": {"reference_field": "Z"}}, "measures.reference_field"),
    ({**_minimal(), "channel": {"stiffness": 0.0}}, "channel.stiffness"),
    ({**_minimal(), "seed": -1}, "seed"),
    ({**_minimal(cue=1.0), "block": [{"name": "b0", "trials": 2, "cue": 1.0},
                                     {"name": "b1", "trials": 2}]}, "block[1].cue"),
])
def test_bad_paradigms_are_refused_naming_the_key(data, key):
    with pytest.raises(ConfigError) as info:
        paradigm_from_dict(data)
    assert str(info.value).startswith(key)
    assert "\n" not in str(info.value)


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_paradigm(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = ")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_paradigm(bad)


def test_expansion_is_reproducible_and_places_probes():
    par = paradigm_from_dict({
        "name": "p", "seed": 3, "fields": {"A": {"type": "curl", "b": 15.0}},
        "reach": {"directions_deg": [90.0]},
        "block": [
            {"name": "every", "trials": 10, "environment": "A", "cue": 0.0,
             "probes": {"type": "channel", "every": 5}},
            {"name": "frac", "trials": 20, "environment": "A", "cue": 0.0,
             "probes": {"type": "catch", "fraction": 0.25, "directions_deg": [0.0, 180.0]}},
            {"name": "ctx", "trials": 8, "context_order": "alternate",
             "contexts": [{"environment": "A", "cue": 1.0}, {"environment": "null", "cue": -1.0}]},
            {"name": "rest", "trials": 2, "rest_before": 60.0, "target": [0.1, 0.45], "cue": 0.0},
        ]})
    t = expand(par)
    assert t == expand(par)  # same seed, same trials
    assert expand(par, seed=4) != t
    every = [x for x in t if x.block == "every"]
    assert [x.trial_in_block for x in every if x.kind == "channel"] == [4, 9]
    frac = [x for x in t if x.block == "frac"]
    probes = [x for x in frac if x.kind == "catch"]
    assert len(probes) == 5 and all(x.trial_in_block > 0 for x in probes)
    assert {x.direction_deg for x in probes} == {0.0, 180.0}
    assert {x.direction_deg for x in frac if x.kind == "normal"} == {90.0}
    ctx = [x for x in t if x.block == "ctx"]
    assert [x.context for x in ctx] == [0, 1] * 4
    assert [x.cue for x in ctx] == [1.0, -1.0] * 4
    assert [x.field for x in ctx] == ["A", "null"] * 4
    rest = [x for x in t if x.block == "rest"]
    assert [x.rest_before for x in rest] == [60.0, 0.0]
    assert rest[0].target == (0.1, 0.45) and rest[0].direction_deg == pytest.approx(0.0)
    assert par.reference_field == "A"  # channel trials default to the first field used


def test_random_context_order_is_balanced():
    par = paradigm_from_dict({
        "name": "p", "fields": {"A": {"type": "curl", "b": 15.0}, "B": {"type": "curl", "b": -15.0}},
        "block": [{"name": "d", "trials": 40,
                   "contexts": [{"environment": "A"}, {"environment": "B"}]}]})
    ctx = [x.context for x in expand(par)]
    assert ctx.count(0) == ctx.count(1) == 20
    assert ctx != [0, 1] * 20


def test_a_catch_trial_turns_the_field_off_in_exactly_that_trial():
    """PD alone (no learning, so trials are independent): the catch trial moves exactly as in
    the null field and its neighbours exactly as in the field."""
    par = paradigm_from_dict({
        "name": "p", "fields": {"A": {"type": "curl", "b": 15.0}},
        "reach": {"directions_deg": [90.0], "movement_time": 0.4, "hold": 0.0},
        "block": [{"name": "null", "trials": 1, "environment": "null"},
                  {"name": "field", "trials": 6, "environment": "A",
                   "probes": {"type": "catch", "every": 3}}]})
    run = run_paradigm(par, None)
    kinds = [r.spec.kind for r in run.trials]
    assert kinds == ["normal", "normal", "normal", "catch", "normal", "normal", "catch"]
    null_pe = run.trials[0].pe_pv
    field_pe = run.trials[1].pe_pv
    assert abs(field_pe - null_pe) > 1e-3  # the field perturbs
    for r in run.trials[1:]:
        assert r.pe_pv == (null_pe if r.spec.kind == "catch" else field_pe)


def test_channel_trials_of_a_run_hold_the_hand_and_report_the_index():
    par = paradigm_from_dict({
        "name": "p", "fields": {"A": {"type": "viscous", "B": [[-10.1, -11.2], [-11.2, 11.1]]}},
        "reach": {"directions_deg": [0.0, 90.0, 225.0], "movement_time": 0.5, "hold": 0.0,
                  "order": "given"},
        "block": [{"name": "c", "trials": 3, "environment": "A", "trial_type": "channel"}]})
    run = run_paradigm(par, None)
    for r in run.trials:
        assert r.channel_max_dev < 1e-3
        assert abs(r.adaptation_index) < 0.2  # PD alone does not compensate the field
        assert np.isfinite(r.lateral_force_peak)


def test_lwpr_without_force_is_a_six_input_network_blind_to_force():
    from motorlearn.arm import TwoLinkArm
    from motorlearn.control import JointPD
    from motorlearn.environment import CurlField
    from motorlearn.learning.fel import FeedbackErrorLearning
    from motorlearn.learning.interface import Step
    from motorlearn.loop import run_movement
    from motorlearn.paradigms.models import ModelSettings, build_model
    from motorlearn.simulation import Plant
    from motorlearn.trajectory import minimum_jerk

    settings = ModelSettings.load()
    arm = TwoLinkArm("shadmehr1994")
    ctrl = JointPD.from_preset("lonini2009_stable")
    reach = minimum_jerk((0.0, 0.45), (0.0, 0.55), 0.4, 1e-3)
    recs, models = [], []
    for compiled in (True, False):
        m = build_model("lwpr_no_force", settings, 0)
        assert m.lwpr.n_in == 6
        plant = Plant(arm, CurlField(15.0), dt=1e-3)
        fel = FeedbackErrorLearning(m, update_period=10)
        recs.append(run_movement(plant, reach, ctrl, m, learn=True, fel=fel,
                                 compiled_ok=compiled))
        models.append(m)
    # the compiled kernel and the per-step path give the same movement and the same network
    assert np.array_equal(recs[0].tau_ff, recs[1].tau_ff)
    assert models[0].size() == models[1].size() > 0
    x = recs[0].x[200].copy()
    q = recs[0].q[200]
    a = models[0].feedforward(Step(x=x, q=q, qd=q, tau_prev=np.zeros(2), dt=1e-3))
    x[6:8] += (7.0, -5.0)
    b = models[0].feedforward(Step(x=x, q=q, qd=q, tau_prev=np.zeros(2), dt=1e-3))
    assert np.array_equal(a, b)
    full = build_model("lwpr", settings, 0)
    assert full.lwpr.n_in == 8
    # its receptive fields live in the 6-D desired-state space: the comparison's RF ownership
    # reads them from 8-wide inputs
    idx = models[0].most_active_rf(recs[0].x)
    assert idx.shape == (len(recs[0].x),)
    assert 0 <= idx.min() and idx.max() < models[0].n_rfs()[0]
    moved = recs[0].x.copy()
    moved[:, 6:8] += 50.0
    np.testing.assert_array_equal(models[0].most_active_rf(moved), idx)


def test_the_scorecard_builds_every_arm_level_model_through_the_registry(monkeypatch):
    from motorlearn.experiments import architectures as registry
    from motorlearn.learning.interface import InverseModel, InverseModelBase
    from motorlearn.paradigms.models import (
        ModelSettings,
        UnknownModel,
        build_model,
        describe,
        model_names,
    )
    from motorlearn.paradigms.trial_level import is_trial_level

    settings = ModelSettings.load()
    names = model_names()
    for name in ("lwpr", "lwpr_no_force", "mosaic", "hmm_mosaic", "global_network",
                 "single_state", "two_state", "coin"):
        assert name in names
    # mosaic is the registry's 3-module MOSAIC, hmm_mosaic its 3-module HMM-MOSAIC
    assert build_model("mosaic", settings, 0).n_modules == 3
    assert describe("mosaic").label == registry.get("mosaic3").label
    assert type(build_model("hmm_mosaic", settings, 0)).__name__ == "HMMMOSAIC"
    sees = {}
    for name in names:
        info = describe(name)
        model = build_model(name, settings, 0)
        assert info.label
        if info.level == "arm":
            assert isinstance(model, InverseModel), name
            assert info.label == registry.get(name).label
            assert info.sees_force == type(model).sees_force
            sees[name] = info.sees_force
        else:
            assert is_trial_level(model)
    assert sees["lwpr"] and sees["global_network"]
    assert not sees["lwpr_no_force"] and not sees["mosaic"] and not sees["hmm_mosaic"]
    with pytest.raises(UnknownModel, match=r"unknown model 'x' \(known: lwpr, lwpr_no_force, "):
        build_model("x", settings, 0)

    # adding an architecture is one registry entry: the scorecard then knows and builds it
    class Zero(InverseModelBase):
        def feedforward(self, step):
            return np.zeros(2)

        def learn(self, step, target):
            pass

        def size(self):
            return 0

    entry = registry.Architecture("zero", "zero torque", "zero", None, frozenset(),
                                  lambda protocol, params, seed: Zero())
    monkeypatch.setitem(registry._REGISTRY, "zero", entry)
    assert "zero" in model_names()
    assert isinstance(build_model("zero", settings, 0), Zero)
    assert describe("zero").label == "zero torque" and not describe("zero").sees_force


def _shrunk(name: str, max_trials: int = 16):
    par = load_paradigm(PARADIGM_DIR / f"{name}.toml")
    blocks = tuple(dataclasses.replace(b, trials=min(b.trials, max_trials)) for b in par.blocks)
    return dataclasses.replace(par, blocks=blocks)


def test_scorecard_scores_every_phenomenon_from_short_runs(tmp_path):
    from motorlearn.paradigms.figures import paradigm_figure
    from motorlearn.paradigms.models import ModelSettings, build_model
    from motorlearn.paradigms.phenomena import PARADIGMS_OF
    from motorlearn.paradigms.runner import RunSettings
    from motorlearn.paradigms.scorecard import markdown, score
    from motorlearn.paradigms.signatures import PHENOMENA, SIGNATURES

    settings = ModelSettings.load()
    names = sorted({p for ps in PARADIGMS_OF.values() for p in ps})
    runs = {}
    for n in names:
        par = _shrunk(n, 24 if n in ("shadmehr1994", "generalisation") else 12)
        runs[n] = run_paradigm(par, build_model("lwpr", settings, 0),
                               settings=RunSettings(update_period=10), name="lwpr")
    card = score({"lwpr": runs}, list(PHENOMENA))
    entry = card["models"]["lwpr"]
    assert list(entry) == list(PHENOMENA)
    for ph, e in entry.items():
        assert set(e) >= {"measured", "human", "reproduced", "paradigm"}
        assert e["paradigm"] == PARADIGMS_OF[ph][0]
        assert e["human"]["source"] and e["human"]["compared"]
        assert isinstance(e["reproduced"], bool)
        assert e["reproduced"] == SIGNATURES[ph].verdict(e["measured"])
    json.dumps(card)  # serialisable
    md = markdown(card, list(PHENOMENA), {"command": "c", "seconds": 1.0, "workers": 1,
                                          "load": "0", "seed": 0, "models": ["lwpr"],
                                          "paradigms": names})
    assert "| LWPR (force input) |" in md
    assert "| `lwpr` | LWPR (force input) | arm (learned step by step) | yes |" in md
    out = paradigm_figure(runs["smith2006"].paradigm, {"lwpr": runs["smith2006"]},
                          tmp_path / "fig.png")
    assert out.stat().st_size > 1000


def test_verdicts_follow_the_stated_tolerances():
    from motorlearn.paradigms.signatures import SIGNATURES

    v = {k: s.verdict for k, s in SIGNATURES.items()}
    assert v["learning_curve"]({"remaining": 0.2, "perturbation_ratio": 3.0})
    assert not v["learning_curve"]({"remaining": 0.4, "perturbation_ratio": 3.0})
    assert not v["learning_curve"]({"remaining": 0.1, "perturbation_ratio": 1.5})
    assert v["after_effects"]({"catch_ratio": 0.8, "catch_path_correlation": -0.9})
    assert not v["after_effects"]({"catch_ratio": 0.1, "catch_path_correlation": -0.9})
    assert v["savings"]({"trials_to_criterion_first": 8, "trials_to_criterion_second": 3,
                         "rate_ratio": 1.0})
    assert not v["savings"]({"trials_to_criterion_first": 3, "trials_to_criterion_second": 3,
                             "rate_ratio": 1.1})
    assert v["savings"]({"trials_to_criterion_first": None, "trials_to_criterion_second": 25,
                         "rate_ratio": 0.5})  # only the second exposure reaches the criterion
    assert not v["savings"]({"trials_to_criterion_first": 4, "trials_to_criterion_second": None,
                             "rate_ratio": 0.5})
    assert v["anterograde_interference"]({"early_ratio": 1.5})
    assert not v["anterograde_interference"]({"early_ratio": 1.0})
    rec = {"end_of_a": 0.8, "end_of_b": 0.05, "rebound": 0.2, "peak": 0.25}
    assert v["spontaneous_recovery"](rec)
    assert not v["spontaneous_recovery"]({**rec, "end_of_b": -0.8})  # B overshot to B
    assert not v["spontaneous_recovery"]({**rec, "peak": 4.0})  # not a rebound toward A
    assert v["dual_adaptation"]({"learned_uncued": 0.1, "learned_cued": 0.8})
    assert not v["dual_adaptation"]({"learned_uncued": 0.9, "learned_cued": 0.9})
    assert v["generalisation"]({"normalised_at_45": 0.7, "normalised_beyond_90": 0.1})
    assert not v["generalisation"]({"normalised_at_45": 1.0, "normalised_beyond_90": 0.9})
    assert not v["generalisation"]({"normalised_at_45": float("nan"), "normalised_beyond_90": 0})


def test_motorlearn_run_writes_measures_and_figure(tmp_path):
    from motorlearn.cli import main

    src = tmp_path / "mine.toml"
    src.write_text("""
name = "mine"
seed = 1
[reach]
directions_deg = [45.0, 135.0, 90.0]
movement_time = 0.4
hold = 0.0
[fields.F]
type = "viscous"
B = [[0.0, 12.0], [-12.0, 0.0]]
[[block]]
name = "pre"
trials = 3
environment = "null"
[[block]]
name = "learn"
trials = 9
environment = "F"
probes = { type = "channel", every = 3, directions_deg = [45.0, 90.0, 135.0] }
""")
    out = tmp_path / "out"
    assert main(["run", str(src), "--model", "lwpr", "--out", str(out), "--quiet"]) == 0
    data = json.loads((out / "run.json").read_text())
    assert len(data["run"]["trials"]) == 12
    assert data["summary"]["blocks"]["learn"]["channel"]["n"] == 3
    assert "generalisation" in data["summary"]
    assert (out / "fig_mine.png").stat().st_size > 1000
    assert "| learn (channel) | 3 |" in (out / "summary.md").read_text()


def test_cli_refuses_bad_names_with_one_line(tmp_path, capsys):
    from motorlearn.cli import main

    assert main(["phenomena", "--models", "nope", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("motorlearn phenomena: error: --models: unknown model 'nope'")
    assert "\n" not in err
    assert main(["phenomena", "--paradigms", "nope", "--out", str(tmp_path), "--quiet"]) == 2
    assert "unknown paradigm 'nope'" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "none.toml"), "--quiet"]) == 2
    assert list(Path(tmp_path).iterdir()) == []  # nothing written


def test_readme_paradigm_example_is_valid():
    import re
    import tomllib

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    blocks = [b for b in re.findall(r"```toml\n(.*?)```", readme, re.S) if "[[block]]" in b]
    assert blocks
    par = paradigm_from_dict(tomllib.loads(blocks[0]))
    assert [b.name for b in par.blocks] == ["baseline", "learning", "washout"]
    assert sum(t.kind == "channel" for t in expand(par)) == 16


def test_trial_level_model_on_the_arm_channel_force_is_its_output():
    """The two-state model on the arm: its output x_n scales the field's compensation, so a
    channel trial's adaptation index is x_n; the field errors shrink as x grows."""
    from motorlearn.paradigms.models import ModelSettings, build_model

    par = paradigm_from_dict({
        "name": "p", "fields": {"A": {"type": "curl", "b": 15.0}},
        "reach": {"directions_deg": [90.0], "movement_time": 0.4, "hold": 0.0},
        "block": [{"name": "null", "trials": 2, "environment": "null"},
                  {"name": "A", "trials": 30, "environment": "A",
                   "probes": {"type": "channel", "every": 5}}]})
    model = build_model("two_state", ModelSettings.load(), 0)
    run = run_paradigm(par, model, name="two_state")
    field = np.abs(run.series("pe_pv", block="A", kind="normal"))
    assert field[-1] < 0.8 * field[0]
    # the outputs the model had on each trial, from an independent simulation of the same
    # trial sequence (perturbation 1 in the field, e = 0 on channel trials)
    from motorlearn.memory import TwoStateModel

    kinds = [r.spec.kind for r in run.trials]
    f = np.array([0.0 if r.spec.field == "null" else 1.0 for r in run.trials])
    ref = TwoStateModel().simulate(f, np.array([k == "channel" for k in kinds])).adaptation
    ch = [i for i, k in enumerate(kinds) if k == "channel"]
    ai = np.array([run.trials[i].adaptation_index for i in ch])
    assert ai == pytest.approx(ref[ch], abs=0.03)
    assert ai[-1] > ai[0] > 0.0


@pytest.mark.slow
def test_scorecard_jobs_on_the_sweep_engine_match_the_serial_run():
    from motorlearn.paradigms.scorecard import load_scorecard_config, run_jobs

    cfg = load_scorecard_config()
    par = _shrunk("savings", 4)
    jobs = [("lwpr", par, cfg), ("lwpr_no_force", par, cfg)]
    serial = run_jobs(jobs, 1)
    parallel = run_jobs(jobs, 2)
    for a, b in zip(serial, parallel, strict=True):
        assert a.model == b.model
        assert [t.pe_pv for t in a.trials] == [t.pe_pv for t in b.trials]
