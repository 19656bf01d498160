"""`motorlearn compare` fails loudly: a run that failed makes the command exit 1 and is named
(architecture, seed, protocol, why) on the command line, in comparison.md and in the JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import motorlearn.experiments.compare as cmp
import motorlearn.experiments.protocol as protocol
from motorlearn.cli import main
from motorlearn.errors import PlantDiverged
from motorlearn.experiments.rundir import verify_manifest
from motorlearn.mosaic.softmax import SoftmaxMOSAIC

TINY = Path(__file__).parent / "data" / "compare_tiny.toml"


@pytest.mark.parametrize("which", ["one architecture", "every run"])
def test_failed_runs_exit_1_and_are_named_everywhere(which, tmp_path, capsys, monkeypatch):
    real_seq, real_inter = protocol.run_sequential_protocol, cmp.interleaved_protocol

    def fails(model_or_arch):
        return which == "every run" or isinstance(model_or_arch, SoftmaxMOSAIC) or \
            model_or_arch == "mosaic3"

    def seq(config, factory, **kw):
        def check(c):
            m = factory(c)
            if fails(m):
                raise PlantDiverged("non-finite state at step 17 (t = 0.017 s)", step=17)
            return m
        return real_seq(config, check, **kw)

    def inter(arch, *a, **k):
        if fails(arch):
            raise PlantDiverged("non-finite state at step 3 (t = 0.003 s)", step=3)
        return real_inter(arch, *a, **k)

    monkeypatch.setattr(protocol, "run_sequential_protocol", seq)
    monkeypatch.setattr(cmp.protocols, "interleaved_protocol", inter)  # where run_job finds it
    out = tmp_path / "out"
    assert main(["compare", "--config", str(TINY), "--out", str(out), "--quiet"]) == 1
    err = " ".join(capsys.readouterr().err.split())
    n = 4 if which == "every run" else 2
    assert f"motorlearn compare: {n} of 4 protocol runs failed: " in err
    assert "mosaic3 seed 5 (sequential): PlantDiverged: non-finite state at step 17" in err
    assert "mosaic3 seed 5 (interleaved): PlantDiverged: non-finite state at step 3" in err
    assert ("lwpr seed 5" in err) == (which == "every run")
    assert "Traceback" not in err
    # the folder is complete and records the failures
    verify_manifest(out)
    md = (out / "comparison.md").read_text()
    assert f"## Failed runs\n\n{n} of 4 protocol runs failed" in md
    assert ("| MOSAIC, 3 modules (`mosaic3`) | 5 | sequential | PlantDiverged: non-finite state "
            "at step 17 (t = 0.017 s) |") in md
    res = json.loads((out / "comparison.json").read_text())
    assert {(f["architecture"], f["protocol"]) for f in res["failures"]} >= {
        ("mosaic3", "sequential"), ("mosaic3", "interleaved")}
    assert len(res["failures"]) == n
    for fig in res["meta"]["figures"]:  # comparison.md lists the figures that exist
        assert (out / fig).is_file() and fig in md
    if which == "one architecture":  # LWPR's numbers are in the tables
        lw = res["summary"]["architectures"]["lwpr"]["sequential"]["object1"]["pd_im"]
        assert lw["n"] == 1 and lw["mean"] > 0


def test_duplicate_architectures_are_refused(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY.read_text().replace('["lwpr", "mosaic3"]', '["lwpr", "mosaic3", "lwpr"]'))
    assert main(["compare", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == ("motorlearn compare: error: architectures: 'lwpr' is listed 2 times; "
                           "each architecture once (its seeds would be counted twice)")
