"""`motorlearn run` and `motorlearn phenomena` against hostile input: breaks that act on the
models with a notion of time, divergence as a failure, sizes bounded before anything runs,
bad input refused in one line (exit 2), and eq. 3.5's metric set per block.

The command-line cases run in subprocesses, on tiny paradigms written to ``tmp_path``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

CLI = "import sys; from motorlearn.cli import main; sys.exit(main())"

# the measures of short blocks average empty selections (what is tested here is the rule)
pytestmark = pytest.mark.filterwarnings("ignore:Mean of empty slice", "ignore:invalid value")


def motorlearn(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``motorlearn ARGS`` in a fresh process (stdout, stderr as text)."""
    return subprocess.run([sys.executable, "-c", CLI, *args], capture_output=True, text=True,
                          timeout=timeout, env={**__import__("os").environ, "MPLBACKEND": "Agg"})


def paradigm(name: str = "p", *, field: str = 'type = "curl"\nb = 15.0', reach: str = "",
             top: str = "", blocks: str | None = None, channel: str = "") -> str:
    """A paradigm file: one reach straight ahead, 0.3 s, no hold; field A; blocks."""
    if blocks is None:
        blocks = _blocks(("base", 2, "null", ""), ("A", 6, "A", ""),
                         ("washout", 3, "null", "rest_before = 0.0"))
    return (f'name = "{name}"\nseed = 1\n{top}\n[reach]\ndirections_deg = [90.0]\n'
            f"movement_time = 0.3\nhold = 0.0\n{reach}\n{channel}\n[fields.A]\n{field}\n"
            f"{blocks}")


def _blocks(*rows: tuple[str, int, str, str]) -> str:
    return "".join(f'[[block]]\nname = "{n}"\ntrials = {k}\nenvironment = "{e}"\n{x}\n'
                   for n, k, e, x in rows)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _washout(out: Path) -> list[float]:
    run = json.loads((out / "run.json").read_text())["run"]
    return [t["pe_pv"] for t in run["trials"] if t["block"] == "washout"]


# ----------------------------------------------------------------------------- breaks
@pytest.mark.parametrize("model", ["two_state", "coin"])
def test_a_600_s_break_changes_the_washout_of_the_models_with_decay(tmp_path, model):
    washouts = {}
    for rest in (0.0, 600.0):
        src = tmp_path / f"rest{rest:.0f}.toml"
        src.write_text(paradigm().replace("rest_before = 0.0", f"rest_before = {rest}"))
        out = tmp_path / f"out{rest:.0f}"
        r = motorlearn("run", str(src), "--model", model, "--out", str(out), "--quiet")
        assert r.returncode == 0, r.stderr
        washouts[rest] = _washout(out)
    # after the break less of the field is compensated: the after-effect is smaller
    assert abs(washouts[600.0][0]) < 0.5 * abs(washouts[0.0][0]), washouts
    summary = json.loads((tmp_path / "out600" / "run.json").read_text())["summary"]
    assert summary["breaks"] == [{"block": "washout", "seconds": 600.0,
                                  "trials_without_movement": 300, "applied": True}]
    assert summary["notes"] == []


def test_a_model_without_time_says_it_ignored_the_break(tmp_path):
    src = tmp_path / "p.toml"
    src.write_text(paradigm(blocks=_blocks(("base", 1, "null", ""),
                                           ("washout", 1, "null", "rest_before = 60.0"))))
    out = tmp_path / "o"
    r = motorlearn("run", str(src), "--model", "lwpr", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    note = "rest_before: ignored by lwpr (no notion of time)"
    summary = json.loads((out / "run.json").read_text())["summary"]
    assert len(summary["notes"]) == 1 and summary["notes"][0].startswith(note)
    assert summary["breaks"][0]["applied"] is False
    assert note in (out / "summary.md").read_text()


def test_a_break_is_round_T_over_the_interval_error_clamp_trials_for_two_state():
    """The rule against the two-state equations at the arm: a 61-s break at a 2-s interval
    (30.5 → 30 trials) leaves the washout exactly where 30 channel trials (e = 0, x ← A x
    each) leave it."""
    from motorlearn.memory import TwoStateModel
    from motorlearn.paradigms import paradigm_from_dict, run_paradigm

    def run(extra: list[dict]) -> np.ndarray:
        par = paradigm_from_dict({
            "name": "p", "inter_trial_interval": 2.0, "fields": {"A": {"type": "curl", "b": 15.0}},
            "reach": {"directions_deg": [90.0], "movement_time": 0.3, "hold": 0.0},
            "block": [{"name": "A", "trials": 6, "environment": "A"}, *extra,
                      {"name": "washout", "trials": 3, "environment": "null",
                       "rest_before": 61.0 if not extra else 0.0}]})
        return run_paradigm(par, TwoStateModel(), name="two_state").series("pe_pv",
                                                                           block="washout")

    rested = run([])
    clamped = run([{"name": "clamp", "trials": 30, "environment": "A", "trial_type": "channel"}])
    no_break = run([{"name": "clamp", "trials": 1, "environment": "null",
                     "trial_type": "channel"}])
    np.testing.assert_allclose(rested, clamped, rtol=1e-9, atol=1e-12)
    assert not np.allclose(rested, no_break, rtol=1e-3)


def test_state_space_rest_is_the_closed_form_decay():
    from motorlearn.memory import SingleStateModel, TwoStateModel

    m = TwoStateModel()
    for _ in range(20):
        m.update(1.0)
    x0 = m.x.copy()
    m.rest(37)
    np.testing.assert_allclose(m.x, [0.92**37 * x0[0], 0.996**37 * x0[1]], rtol=1e-12)
    s = SingleStateModel(a=0.9, b=0.1)
    s.update(1.0)
    s.rest(0)
    assert s.x[0] == 0.1
    s.rest(2**53)
    assert s.x[0] == 0.0
    with pytest.raises(ValueError, match="trials"):
        s.rest(-1)


def test_coin_rest_follows_the_generative_model_and_tends_to_the_stationary_context():
    """The states: n steps of x ← a x + d (+ noise) on the filtered distributions, iterated
    here step by step. The context: n steps of the transition matrix among the instantiated
    contexts; for a long break, the stationary distribution (the authors' stationary_trials,
    solved here as they do: (Tᵀ − I) p = 0 with Σ p = 1)."""
    from motorlearn.memory import COIN

    m = COIN(particles=20)
    m.reset(3)
    for f in [0.0] * 10 + [1.0] * 30 + [-1.0] * 10:
        m.predict()
        m.update(f)
    mu, var = m.state_filtered_mean.copy(), m.state_filtered_var.copy()
    a, d, sq2 = m.retention, m.drift, m.params["sigma_process_noise"] ** 2
    T, C, ctx = m.T.copy(), m.C.copy(), m.context.copy()
    before = m.predict()
    m.rest(25)
    for _ in range(25):
        mu, var = a * mu + d, a**2 * var + sq2
    np.testing.assert_allclose(m.state_filtered_mean, mu, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(m.state_filtered_var, var, rtol=1e-9, atol=1e-15)
    assert abs(m.predict() - before) > 1e-3
    end = m.rest(10**6)
    for p in range(20):
        c = int(C[p])
        Tp = T[p, :c, :c] / T[p, :c, :c].sum(axis=1, keepdims=True)
        A = np.vstack([Tp.T - np.eye(c), np.ones(c)])
        stationary = np.linalg.lstsq(A, np.r_[np.zeros(c), 1.0], rcond=None)[0]
        np.testing.assert_allclose(end[p, :c], stationary, atol=1e-9)
        assert np.all(end[p, c:] == 0.0)
    assert ctx.shape == m.context.shape and np.all(m.context < C)


# ----------------------------------------------------------------------------- divergence
@pytest.mark.parametrize(("case", "field", "channel", "trial_type"), [
    ("curl", 'type = "curl"\nb = 1e6', "", ""),
    ("position", 'type = "position"\nK = [[1e6, 0.0], [0.0, 1e6]]\nrest = [0.0, 0.5]', "", ""),
    ("channel", 'type = "curl"\nb = 15.0', "[channel]\nstiffness = 1e12", 'trial_type = "channel"'),
])
def test_divergence_exits_1_and_leaves_the_earlier_run(tmp_path, case, field, channel,
                                                       trial_type):
    out = tmp_path / "o"
    good = tmp_path / "good.toml"
    good.write_text(paradigm(blocks=_blocks(("base", 1, "A", ""))))
    r = motorlearn("run", str(good), "--model", "two_state", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    before = _snapshot(out)
    bad = tmp_path / "bad.toml"
    bad.write_text(paradigm("bad", field=field, channel=channel,
                            blocks=_blocks(("A", 2, "A", trial_type))))
    r = motorlearn("run", str(bad), "--model", "two_state", "--out", str(out), "--quiet")
    assert r.returncode == 1, r.stderr
    assert "the simulated arm diverged: two_state on bad, trial 0 (block 'A'" in " ".join(
        r.stderr.split())
    assert "internal error" not in r.stderr
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".o.lock", "bad.toml", "good.toml",
                                                          "o"]


def test_phenomena_exits_1_when_a_job_diverges_and_writes_nothing(tmp_path):
    """The command line in a subprocess whose built-in smith2006 has a curl of 1e6 N·s/m."""
    out = tmp_path / "ph"
    out.mkdir()
    (out / "scorecard.md").write_text("an earlier run")
    script = (
        "import sys; import motorlearn.paradigms.scorecard as sc\n"
        "from motorlearn.paradigms import paradigm_from_dict\n"
        "sc.builtin_paradigm = lambda name: paradigm_from_dict({'name': name, 'fields': "
        "{'A': {'type': 'curl', 'b': 1e6}}, 'block': [{'name': 'A', 'trials': 2, "
        "'environment': 'A'}]})\n"
        "from motorlearn.cli import main; sys.exit(main())\n")
    r = subprocess.run([sys.executable, "-c", script, "phenomena", "--models", "two_state",
                        "--paradigms", "smith2006", "--workers", "1", "--out", str(out),
                        "--quiet"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr
    assert "the simulated arm diverged: two_state on smith2006, trial 0" in " ".join(
        r.stderr.split())
    assert "internal error" not in r.stderr
    assert _snapshot(out) == {"scorecard.md": b"an earlier run"}


# ----------------------------------------------------------------------------- sizes
@pytest.mark.parametrize("trials", ["10000000", "100000000000000000000"])
def test_huge_trial_counts_are_refused_before_anything_runs(tmp_path, trials):
    src = tmp_path / "p.toml"
    src.write_text(paradigm(blocks=_blocks(("A", 1, "A", "")).replace("trials = 1",
                                                                        f"trials = {trials}")))
    r = motorlearn("run", str(src), "--model", "two_state", "--out", str(tmp_path / "o"),
                   "--quiet", timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("motorlearn run: error: block[0].trials: the run needs about ")
    assert r.stderr.count("\n") == 1 and "of memory" in r.stderr
    assert not (tmp_path / "o").exists()


def test_many_one_trial_blocks_are_validated_in_linear_time_and_refused(tmp_path):
    """120,000 one-trial blocks: validated (duplicate names found with a set, not a scan of
    the earlier ones) and refused above the trial limit well within the timeout."""
    src = tmp_path / "p.toml"
    src.write_text(paradigm(blocks="".join(
        f'[[block]]\nname = "b{i}"\ntrials = 1\nenvironment = "A"\n'
        for i in range(120_000))))
    r = motorlearn("run", str(src), "--model", "two_state", "--out", str(tmp_path / "o"),
                   "--quiet", timeout=120)
    assert r.returncode == 2, r.stderr
    assert "trials in all, above the limit of 100,000" in r.stderr
    assert r.stderr.count("\n") == 1


def test_check_paradigm_estimates_memory_and_time_linearly():
    from motorlearn.errors import InfeasibleConfig
    from motorlearn.experiments.feasibility import PARADIGM_TRIAL_BYTES, check_paradigm
    from motorlearn.paradigms import paradigm_from_dict

    def par(n: int):
        return paradigm_from_dict({"name": "p", "block": [{"name": "b", "trials": n}]})

    small, big = check_paradigm(par(100), model="lwpr"), check_paradigm(par(10_000), model="lwpr")
    assert big.memory_bytes - small.memory_bytes == pytest.approx(9_900 * PARADIGM_TRIAL_BYTES)
    assert big.run_s == pytest.approx(100 * small.run_s)
    with pytest.raises(InfeasibleConfig, match=r"^block\[0\].trials: .*--force"):
        check_paradigm(par(200_000), model="lwpr")
    assert check_paradigm(par(200_000), model="lwpr", force=True).run_s > 0
    with pytest.raises(InfeasibleConfig, match=r"^block\[0\].trials: the run needs about"):
        check_paradigm(par(200_000), model="lwpr", force=True, available=1e9)


# ----------------------------------------------------------------------------- bad input
BAD = {
    "hold": (lambda t: t.replace("hold = 0.0", "hold = 1e9"), "reach.hold: must be <= 10 s"),
    "huge_b": (lambda t: t.replace("b = 15.0", "b = 1e300"), "fields.A.b: must be within"),
    "start": (lambda t: t.replace("hold = 0.0", "hold = 0.0\nstart = [0.0, 2.0]"),
              "reach.start: [0.0, 2.0] is outside the arm's workspace"),
    "distance": (lambda t: t.replace("hold = 0.0", "hold = 0.0\ndistance = 1.5"),
                 "reach.distance: the reach from [0.0, 0.45] to [0.0, 1.95] leaves the arm's "
                 "workspace"),
    "block_start": (lambda t: t.replace('name = "A"\n', 'name = "A"\nstart = [0.9, 0.0]\n'),
                    "block[1].start: [0.9, 0.0] is outside the arm's workspace"),
    "slash": (lambda t: t.replace('name = "p"', 'name = "runs/../p"'),
              "name: must be usable as a file name"),
    "dot": (lambda t: t.replace('name = "p"', 'name = ".."'), "name: must be usable as a file"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_paradigm_values_are_refused_in_one_line(tmp_path, case):
    edit, message = BAD[case]
    src = tmp_path / "p.toml"
    src.write_text(edit(paradigm()))
    r = motorlearn("run", str(src), "--model", "two_state", "--out", str(tmp_path / "o"),
                   "--quiet")
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith(f"motorlearn run: error: {message}"), r.stderr
    assert r.stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]


ENCODINGS = {
    "latin1": ("café".encode("latin-1"), "is not UTF-8 text (byte 0xe9 at offset 11)"),
    "bom": (b"\xef\xbb\xbf", "starts with a byte-order mark (BOM)"),
}


@pytest.mark.parametrize("encoding", sorted(ENCODINGS))
@pytest.mark.parametrize("where", ["run", "run --config", "phenomena --config"])
def test_files_that_are_not_plain_utf8_are_refused_naming_the_file(tmp_path, encoding, where):
    raw, message = ENCODINGS[encoding]
    src = tmp_path / "p.toml"
    src.write_text(paradigm())
    bad = tmp_path / "bad.toml"
    if encoding == "bom":
        bad.write_bytes(raw + (src.read_bytes() if where == "run" else b"seed = 0\n"))
    else:
        bad.write_bytes(b'name = "' + raw + b'"\n')
    out = str(tmp_path / "o")
    args = {"run": ["run", str(bad)], "run --config": ["run", str(src), "--config", str(bad)],
            "phenomena --config": ["phenomena", "--models", "two_state", "--paradigms",
                                   "smith2006", "--config", str(bad)]}[where]
    r = motorlearn(*args, "--model" if where.startswith("run") else "--workers",
                   "two_state" if where.startswith("run") else "1", "--out", out, "--quiet")
    assert r.returncode == 2, r.stderr
    what = "paradigm" if where == "run" else "scorecard"
    assert r.stderr.startswith(f"motorlearn {where.split()[0]}: error: {what}: '{bad}' "
                               f"{message}"), r.stderr
    assert r.stderr.count("\n") == 1
    assert not Path(out).exists()


def test_bad_scorecard_simulation_values_are_refused(tmp_path):
    from motorlearn.errors import ConfigError
    from motorlearn.paradigms.scorecard import load_scorecard_config

    for text, key in (("[simulation]\ndt = 0.0", "simulation.dt"),
                      ("[simulation]\narm = 'octopus'", "simulation.arm"),
                      ("session = 'day'", "session")):
        cfg = tmp_path / "sc.toml"
        cfg.write_text(text + "\n")
        with pytest.raises(ConfigError, match=rf"^{key}: "):
            load_scorecard_config(cfg)


# ----------------------------------------------------------------------------- scorecard.md
def test_savings_without_a_criterion_reached_is_said_in_words():
    from motorlearn.paradigms.scorecard import markdown

    m = {"trials_to_criterion_first": None, "trials_to_criterion_second": None,
         "rate_ratio": 0.96}
    card = {"models": {"two_state": {"savings": {"measured": m, "reproduced": False}}}}
    meta = {"command": "c", "seconds": 1.0, "workers": 1, "load": "1", "seed": 0,
            "models": ["two_state"], "paradigms": ["savings"]}
    text = markdown(card, ["savings"], meta)
    assert "None" not in text
    assert "| no (neither reaches criterion, rate x0.96) |" in text
    m.update(trials_to_criterion_first=None, trials_to_criterion_second=25)
    assert "no (never -> 25 trials, rate x0.96)" in markdown(card, ["savings"], meta)


# ----------------------------------------------------------------------------- eq. 3.5
def test_per_block_metric_gives_the_same_baseline_whatever_later_blocks_define():
    """The baseline of a paradigm with and without later blocks that define and use a field
    (and reach elsewhere): the same errors, trial for trial, when eq. 3.5's metric is set per
    block; different when it is set once from the whole paradigm."""
    from motorlearn.paradigms import RunSettings, paradigm_from_dict, run_paradigm
    from motorlearn.paradigms.models import ModelSettings, build_model

    base = {"name": "baseline", "trials": 4, "environment": "null"}
    alone = {"name": "p", "reach": {"targets": 4, "movement_time": 0.4, "hold": 0.0},
             "block": [base]}
    later = {**alone, "fields": {"A": {"type": "curl", "b": 15.0}},
             "block": [base, {"name": "A", "trials": 2, "environment": "A",
                              "directions_deg": [90.0], "distance": 0.2}]}
    settings = ModelSettings.load(None)
    errors = {}
    for session in ("block", "paradigm"):
        for name, data in (("alone", alone), ("later", later)):
            run = run_paradigm(paradigm_from_dict(data), build_model("lwpr", settings, 0),
                               settings=RunSettings(session=session), name="lwpr")
            errors[session, name] = run.series("pe_pv", block="baseline")
    np.testing.assert_array_equal(errors["block", "alone"], errors["block", "later"])
    assert not np.allclose(errors["paradigm", "alone"], errors["paradigm", "later"])
