"""`motorlearn phenomena` and `motorlearn run` write run folders: one complete run (with its
manifest) or the folder left untouched, and bad ``--out`` refused in one line before anything
runs."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

import motorlearn.paradigms.runner as runner
import motorlearn.paradigms.scorecard as sc
from motorlearn.cli import main
from motorlearn.errors import PlantDiverged
from motorlearn.experiments.rundir import verify_manifest
from motorlearn.paradigms.language import load_paradigm

# the measures of 3-trial blocks average empty selections (what is tested here is the folder)
pytestmark = pytest.mark.filterwarnings("ignore:Mean of empty slice", "ignore:invalid value")

PARADIGM = """
name = "mine"
seed = 1
[reach]
directions_deg = [90.0]
movement_time = 0.3
hold = 0.0
[fields.F]
type = "viscous"
B = [[0.0, 12.0], [-12.0, 0.0]]
[[block]]
name = "pre"
trials = 2
environment = "null"
[[block]]
name = "learn"
trials = 4
environment = "F"
probes = { type = "channel", every = 2 }
"""


def _shrunk(name: str):
    par = load_paradigm(sc.PARADIGM_DIR / f"{name}.toml")
    blocks = tuple(dataclasses.replace(b, trials=min(b.trials, 3)) for b in par.blocks)
    return dataclasses.replace(par, blocks=blocks)


@pytest.fixture
def short_paradigms(monkeypatch):
    """The built-in paradigms, 3 trials per block (what is tested is the folder, not the
    phenomena)."""
    monkeypatch.setattr(sc, "builtin_paradigm", _shrunk)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _phenomena(out: Path, *extra: str) -> int:
    return main(["phenomena", "--models", "single_state", "--paradigms", "smith2006",
                 "--workers", "1", "--out", str(out), "--quiet", *extra])


def test_phenomena_writes_one_complete_run_and_replaces_it_whole(tmp_path, short_paradigms):
    out = tmp_path / "sc"
    assert _phenomena(out) == 0
    manifest = verify_manifest(out)
    names = {f["name"] for f in manifest["files"]}
    assert names == {"scorecard.json", "scorecard.md", "runs.json", "fig_smith2006.png"}
    assert manifest["command"] == "motorlearn phenomena" and manifest["seed"] == 0
    card = json.loads((out / "scorecard.json").read_text())
    assert set(card["models"]["single_state"]) == {"spontaneous_recovery"}
    (out / "fig_smith2006.png").unlink()  # a second run replaces the folder whole
    assert _phenomena(out) == 0
    verify_manifest(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".sc.lock", "sc"]


def test_a_failing_phenomena_run_leaves_the_earlier_run_untouched(tmp_path, short_paradigms,
                                                                   monkeypatch, capsys):
    out = tmp_path / "sc"
    assert _phenomena(out) == 0
    before = _snapshot(out)

    def fail(*a, **k):
        raise RuntimeError("a job failed")

    monkeypatch.setattr(sc, "run_jobs", fail)
    assert _phenomena(out) == 1
    assert "internal error: RuntimeError: a job failed" in capsys.readouterr().err
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".sc.lock", "sc"]  # no staging left


@pytest.mark.parametrize("command", ["phenomena", "run"])
@pytest.mark.parametrize(("case", "out", "message"), [
    ("a foreign folder", "@foreign", "does not hold a motorlearn run"),
    ("an existing file", "@file", "exists and is not a folder"),
    ("empty", "", "--out: empty path"),
    ("under a file", "@file/sub", "Not a directory"),
])
def test_bad_out_is_refused_in_one_line_before_anything_runs(command, case, out, message,
                                                             tmp_path, capsys, monkeypatch):
    def boom(*a, **k):
        raise AssertionError("ran although --out should have been refused")

    monkeypatch.setattr(sc, "run_jobs", boom)
    monkeypatch.setattr(runner, "run_movement", boom, raising=False)
    (tmp_path / "file").write_text("x")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "thesis.tex").write_text("keep me")
    src = tmp_path / "mine.toml"
    src.write_text(PARADIGM)
    before = sorted(p.name for p in tmp_path.iterdir())
    target = out.replace("@", f"{tmp_path}/")
    argv = (["phenomena", "--models", "lwpr", "--paradigms", "smith2006"] if command == "phenomena"
            else ["run", str(src), "--model", "lwpr"])
    assert main([*argv, "--out", target, "--quiet"]) == 2, case
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err, err
    assert err.startswith(f"motorlearn {command}: error: --out")
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "foreign" / "thesis.tex").read_text() == "keep me"


def test_run_writes_a_run_folder_and_a_failing_run_leaves_it_untouched(tmp_path, monkeypatch,
                                                                      capsys):
    src = tmp_path / "mine.toml"
    src.write_text(PARADIGM)
    out = tmp_path / "r"
    assert main(["run", str(src), "--model", "two_state", "--out", str(out), "--quiet"]) == 0
    manifest = verify_manifest(out)
    assert {f["name"] for f in manifest["files"]} == {"run.json", "summary.md", "fig_mine.png"}
    assert manifest["command"] == "motorlearn run"
    before = _snapshot(out)

    def diverge(*a, **k):
        raise PlantDiverged("state non-finite at step 5 (t = 0.005 s)", step=5)

    import motorlearn.paradigms.figures as figures

    monkeypatch.setattr(figures, "paradigm_figure", diverge)  # fails after run.json is staged
    assert main(["run", str(src), "--model", "two_state", "--out", str(out), "--quiet"]) == 1
    assert "the simulated arm diverged" in capsys.readouterr().err
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".r.lock", "mine.toml", "r"]


def test_unknown_model_names_list_the_known_ones_in_one_line(tmp_path, capsys):
    src = tmp_path / "mine.toml"
    src.write_text(PARADIGM)
    assert main(["run", str(src), "--model", "mosaic9", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("motorlearn run: error: --model: unknown model 'mosaic9' (known: "
                          "lwpr, lwpr_no_force, mosaic, mosaic4, hmm_mosaic, global_network, "
                          "single_state, two_state, coin)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.toml"]
