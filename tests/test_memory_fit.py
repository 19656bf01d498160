"""Fitting trial-level models by maximum likelihood: parameter recovery and the command line."""

import json

import numpy as np
import pytest

from motorlearn.cli import main
from motorlearn.errors import ConfigError
from motorlearn.memory import COIN, TwoStateModel
from motorlearn.memory.fitting import fit
from motorlearn.memory.paradigm import smith2006_spontaneous_recovery

TRUE = {"a_fast": 0.92, "b_fast": 0.03, "a_slow": 0.996, "b_slow": 0.004}


def test_two_state_parameters_are_recovered_from_a_noiseless_curve():
    f, ch = smith2006_spontaneous_recovery()
    y = TwoStateModel(**TRUE).simulate(f, ch).adaptation
    r = fit("two_state", y, f, ch)
    for k, v in TRUE.items():
        assert r.params[k] == pytest.approx(v, rel=1e-4), k


@pytest.mark.parametrize("seed", [0, 1])
def test_two_state_parameters_are_recovered_from_a_noisy_curve(seed):
    """Tolerance: with σ = 0.02 noise on all 390 trials, a_f ± 0.01, b_f ± 0.005, a_s ± 0.002,
    b_s ± 0.001, σ within 15%."""
    f, ch = smith2006_spontaneous_recovery()
    rng = np.random.default_rng(seed)
    y = TwoStateModel(**TRUE).simulate(f, ch).adaptation + rng.normal(0.0, 0.02, f.size)
    r = fit("two_state", y, f, ch)
    tol = {"a_fast": 0.01, "b_fast": 0.005, "a_slow": 0.002, "b_slow": 0.001}
    for k, v in TRUE.items():
        assert abs(r.params[k] - v) < tol[k], (k, r.params[k])
    assert r.sigma == pytest.approx(0.02, rel=0.15)
    # the two-state model explains the spontaneous-recovery curve better than one state
    s = fit("single_state", y, f, ch)
    assert r.aic < s.aic - 10


def test_fixed_parameters_stay_fixed_and_unmeasured_trials_are_skipped():
    f, ch = smith2006_spontaneous_recovery()
    y = TwoStateModel(**TRUE).simulate(f, ch).adaptation
    y[::3] = np.nan
    r = fit("two_state", y, f, ch, params=["b_fast", "b_slow"], fixed={"a_fast": 0.92, "a_slow": 0.996})
    assert r.params["a_fast"] == 0.92 and r.fitted == ("b_fast", "b_slow")
    assert r.params["b_fast"] == pytest.approx(0.03, rel=1e-4)
    assert r.n_observations == int(np.sum(~np.isnan(y)))


def test_coin_recovers_the_process_noise_on_a_short_paradigm():
    """COIN, 30 particles, 90 trials (10 null, 60 field, 20 channel), data from seed 1000 plus
    motor noise; fit σ_q on a 9-point grid over [0.002, 0.03] (step 0.0035) with 3 runs per
    likelihood (seeds 0-2). Tolerance: within one grid step of the true value."""
    f = np.r_[np.zeros(10), np.ones(60), np.zeros(20)]
    ch = np.r_[np.zeros(70, bool), np.ones(20, bool)]
    for true in (0.0055, 0.02):
        m = COIN(particles=30, sigma_process_noise=true)
        y = m.simulate(f, ch, seed=1000).adaptation + np.random.default_rng(5).normal(0, 0.0182, 90)
        r = fit("coin", y, f, ch, fixed={"particles": 30}, method="grid", grid_points=9, runs=3,
                bounds={"sigma_process_noise": (0.002, 0.03)})
        assert abs(r.params["sigma_process_noise"] - true) <= 0.0036, (true, r.params)
        assert r.fitted == ("sigma_process_noise",) and r.details["evaluations"] == 9


def test_coin_differential_evolution_runs_and_improves_on_the_bounds():
    f = np.r_[np.zeros(5), np.ones(30)]
    y = COIN(particles=10).simulate(f, seed=9).adaptation
    r = fit("coin", y, f, fixed={"particles": 10}, runs=2, maxiter=2, popsize=3,
            bounds={"sigma_process_noise": (0.002, 0.03)})
    assert 0.002 <= r.params["sigma_process_noise"] <= 0.03
    assert r.details["method"] == "differential_evolution" and r.details["nfev"] >= 3
    assert np.isfinite(r.log_likelihood)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"model": "three_state"}, r"model: expected one of"),
        ({"params": ["a_fast", "c"]}, r"params: unknown parameter 'c'"),
        ({"adaptation": [np.nan] * 5}, r"adaptation: needs at least 2 measured trials"),
        ({"adaptation": [0.0] * 4}, r"adaptation: expected one value per trial \(5\)"),
        ({"fixed": {"a_fast": 2.0}}, r"two_state\.a_fast: must be in \[0, 1\]"),
        ({"bounds": {"a_fast": (0.5, 0.4)}}, r"bounds\.a_fast: expected finite low < high"),
    ],
)
def test_bad_fit_input_is_refused_by_name(kwargs, match):
    args = {"model": "two_state", "adaptation": [0.0, 0.1, 0.2, 0.3, 0.4]}
    args.update(kwargs)
    with pytest.raises(ConfigError, match=match):
        fit(args.pop("model"), args.pop("adaptation"), [1.0] * 5, **args)
    with pytest.raises(ConfigError, match=r"method: expected"):
        fit("coin", [0.0, 0.1, 0.2], [1.0] * 3, fixed={"particles": 2}, method="newton", runs=1)


def test_motorlearn_fit_reads_a_curve_and_writes_the_fit(tmp_path, capsys):
    f, ch = smith2006_spontaneous_recovery()
    y = TwoStateModel(**TRUE).simulate(f, ch).adaptation
    lines = ["trial,perturbation,channel,adaptation"]
    for i, (fi, ci, yi) in enumerate(zip(f, ch, y, strict=True)):
        lines.append(f"{i},{'' if ci else fi},{int(ci)},{'' if i % 2 else repr(float(yi))}")
    data = tmp_path / "curve.csv"
    data.write_text("\n".join(lines) + "\n")
    out = tmp_path / "fit.json"
    assert main(["fit", "--model", "two_state", "--data", str(data), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "two_state: 195 measured trials" in printed and "a_slow" in printed
    res = json.loads(out.read_text())
    assert res["params"]["a_slow"] == pytest.approx(0.996, rel=1e-4)
    assert res["n_observations"] == 195
    out.write_text("an earlier fit\n")  # the same command again replaces the file
    assert main(["fit", "--model", "two_state", "--data", str(data), "--out", str(out)]) == 0
    assert json.loads(out.read_text()) == res
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curve.csv", "fit.json"]


@pytest.mark.parametrize(("out", "match"), [
    ("@folder", "is a directory; motorlearn fit writes a regular file"),
    ("", "--out: empty path; name the file to write"),
    ("a\0b", "contains a NUL byte"),
])
def test_motorlearn_fit_refuses_a_bad_out_before_fitting(tmp_path, capsys, out, match):
    data = tmp_path / "curve.csv"
    data.write_text("perturbation,adaptation\n1,0\n1,0.1\n1,0.2\n")
    out = str(tmp_path) if out == "@folder" else out
    assert main(["fit", "--model", "two_state", "--data", str(data), "--out", out]) == 2
    captured = capsys.readouterr()
    assert match in captured.err and captured.err.count("\n") == 1
    assert captured.out == ""  # refused before the fit
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curve.csv"]


@pytest.mark.parametrize(
    ("content", "extra", "match"),
    [
        ("perturbation,y\n1,0\n", [], "has no column 'adaptation'"),
        ("perturbation,adaptation\n1,zero\n1,0.1\n", [], "adaptation: row 2 is not a number"),
        ("perturbation,adaptation,channel\n1,0,maybe\n1,0.1,0\n", [], "channel: row 2 must be 0/1"),
        ("perturbation,adaptation\n1,0\n1,0.1\n1,0.2\n", ["--fix", "a_fast"], "fix: expected NAME=VALUE"),
    ],
)
def test_motorlearn_fit_refuses_bad_files_with_one_line(tmp_path, capsys, content, extra, match):
    data = tmp_path / "bad.csv"
    data.write_text(content)
    assert main(["fit", "--model", "two_state", "--data", str(data), *extra]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1
    assert main(["fit", "--model", "two_state", "--data", str(tmp_path / "none.csv")]) == 2
    assert "data: no such file" in capsys.readouterr().err
