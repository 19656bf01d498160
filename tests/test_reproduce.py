"""End to end: `motorlearn reproduce` on a short configuration writes every file and key."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from motorlearn.cli import main
from motorlearn.experiments.config import Config
from motorlearn.experiments.protocol import build_setup, field_session_inputs
from motorlearn.experiments.rundir import verify_manifest
from motorlearn.learning.lwpr_model import LWPRInverseModel
from motorlearn.loop import run_movement
from motorlearn.simulation.plant import Plant

SHORT = Path(__file__).parent / "data" / "short.toml"
FILES = (
    "results.json",
    "table3.md",
    "report.md",
    "fig2_desired_trajectory.png",
    "fig3_objects.png",
    "fig4_force_field.png",
    "fig5_retention.png",
    "learning_curves.png",
    "fig_retention_matrix.png",
)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "out"
    assert main(["reproduce", "--config", str(SHORT), "--out", str(out), "--seed", "11",
                 "--quiet"]) == 0
    return out


def test_all_files_written(run_dir):
    for name in FILES:
        p = run_dir / name
        assert p.is_file() and p.stat().st_size > 0, name
    for name in FILES:
        if name.endswith(".png"):
            assert (run_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # atomic writes leave no temporary files behind; the manifest lists every file
    assert sorted(p.name for p in run_dir.iterdir()) == sorted((*FILES, "manifest.json"))
    manifest = verify_manifest(run_dir)
    assert sorted(f["name"] for f in manifest["files"]) == sorted(FILES)
    assert manifest["seed"] == 11 and len(manifest["config_sha256"]) == 64


def test_results_keys(run_dir):
    res = json.loads((run_dir / "results.json").read_text())
    t = res["table3"]
    for k in ("object1", "object2", "object3"):
        assert {"pd", "pd_im", "after_ff"} <= set(t[k])
        assert t[k]["pd"] > 0
    assert {"pd", "pd_im"} <= set(t["force_field"])
    assert len(res["n_rfs"]) == 2 and all(n > 0 for n in res["n_rfs"])
    r = res["reach"]
    assert {"pd_max_perpendicular_m", "trained_max_perpendicular_m",
            "max_perpendicular_by_trial_m"} <= set(r)
    # short.toml: 1 field epoch of 2 reaches = 2 trials (one per reach)
    assert len(r["max_perpendicular_by_trial_m"]) == 2
    assert len(res["curves"]["force_field"]["train_nmse"]) == 2
    assert res["seed"] == 11 and res["config"]["seed"] == 11
    assert res["config"]["objects"]["n_epochs"] == 2
    assert {"motorlearn", "numpy", "scipy", "matplotlib", "python"} <= set(res["versions"])
    assert len(res["curves"]["object1"]["eval_nmse"]) == 2
    assert set(res["claims"]) >= {"object1_pd_im_ratio", "force_field_nmse_fall"}
    # PD alone in the field hooks clockwise (to the right of the reach)
    assert r["pd_hook_clockwise"] is True


def test_retention_matrix_agrees_with_table3(run_dir):
    """Rows: after each session; columns: the tasks. Its diagonal is Table 3's PD + model and
    its last row the after-FF column (the same evaluations), backward transfer their mean
    difference over the objects."""
    res = json.loads((run_dir / "results.json").read_text())
    rm = res["retention_matrix"]
    assert rm["rows"] == rm["columns"] == ["object1", "object2", "object3", "force_field"]
    v = np.array(rm["values"])
    assert v.shape == (4, 4) and np.all(v > 0)
    t = res["table3"]
    names = ["object1", "object2", "object3"]
    assert [v[i, i] for i in range(3)] == [t[k]["pd_im"] for k in names]
    assert v[3, :3].tolist() == [t[k]["after_ff"] for k in names]
    assert v[3, 3] == t["force_field"]["pd_im"]
    assert rm["pd_alone"] == [t[k]["pd"] for k in names] + [t["force_field"]["pd"]]
    bwt = rm["backward_transfer"]
    assert bwt["difference"] == pytest.approx(np.mean([t[k]["delta"] for k in names]))
    # before the field session the reach is not learned: near PD alone, far above after it
    assert v[0, 3] > 100 * v[3, 3]
    diag = res["interference"]
    assert diag["sessions"] == rm["rows"]
    for task in rm["columns"]:
        for per_output in diag["tasks"][task]:
            assert sum(per_output["activation_share"]) == pytest.approx(1.0)
    assert sum(diag["rfs_by_session"][0]) == res["n_rfs"][0]
    for k in ("object1", "object2", "object3"):
        assert {f"{k}_pd_im_ratio", f"{k}_retention_ratio"} <= set(res["claims"])
        c = res["claims"][f"{k}_retention_ratio"]
        assert c["value"] == pytest.approx(t[k]["after_ff"] / t[k]["pd_im"])
    assert "object1_after_ff_ratio" not in res["claims"]


def test_markdown(run_dir):
    t3 = (run_dir / "table3.md").read_text()
    assert "0.1402" in t3 and "7.16e-08" in t3  # the paper's numbers beside ours
    assert "PD + model / PD" in t3
    rep = (run_dir / "report.md").read_text()
    for name in FILES[3:]:
        assert f"({name})" in rep
    assert "Choices where the paper is silent" in rep
    assert "## Retention matrix" in rep and "Backward transfer" in rep
    assert "## Where the interference comes from" in rep and "∂τ̂/∂F" in rep


def test_same_seed_same_numbers(run_dir, tmp_path):
    out = tmp_path / "again"
    assert main(["reproduce", "--config", str(SHORT), "--out", str(out), "--seed", "11",
                 "--quiet"]) == 0
    a = json.loads((run_dir / "results.json").read_text())
    b = json.loads((out / "results.json").read_text())
    assert a["table3"] == b["table3"] and a["reach"] == b["reach"] and a["n_rfs"] == b["n_rfs"]


def test_bad_config_exits_2_before_running(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[objects]\ntrain_duration = -2.0\n")
    out = tmp_path / "never"
    assert main(["reproduce", "--config", str(bad), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "objects.train_duration" in err
    assert not out.exists()


# ---------------------------------------------- the force-field session's eq. 3.5 inputs
def _pd_reach(cfg: Config):
    setup = build_setup(cfg, 0)
    plant = Plant(setup.arm, setup.field, dt=cfg.simulation.dt)
    return setup, run_movement(plant, setup.reach, setup.base)


def test_desired_session_inputs_are_the_desired_reach_and_its_field_force():
    cfg = Config()
    setup, rec = _pd_reach(cfg)
    xs = field_session_inputs(cfg, rec, setup.field)
    np.testing.assert_array_equal(xs[:, 0:6], rec.x[:, 0:6])
    vx, vy = rec.v_d[:, 0], rec.v_d[:, 1]
    # eq. 3.2: field force on the hand B_c [vy, -vx]; the model's input is the hand's force
    np.testing.assert_allclose(xs[:, 6], -cfg.force_field.B_c * vy, atol=1e-12)
    np.testing.assert_allclose(xs[:, 7], cfg.force_field.B_c * vx, atol=1e-12)
    assert rec.x[:, 6:8].std() > 0 and not np.allclose(xs[:, 6:8], rec.x[:, 6:8])


def test_desired_session_metric_is_narrower_than_the_pd_hooks():
    """The PD-alone reach hooks by ~17 cm, so its force input varies more than along the desired
    straight reach: eq. 3.5 gives a larger D (narrower RFs) in F_y from the desired reach."""
    cfg = Config()
    setup, rec = _pd_reach(cfg)
    model = LWPRInverseModel.from_config(cfg)
    d_des = model.session_metric(field_session_inputs(cfg, rec, setup.field))
    pd_cfg = dataclasses.replace(
        cfg, force_field=dataclasses.replace(cfg.force_field, session_inputs="pd_reach"))
    xs_pd = field_session_inputs(pd_cfg, rec, setup.field)
    assert xs_pd is rec.x
    d_pd = model.session_metric(xs_pd)
    np.testing.assert_allclose(d_des[:6], d_pd[:6])
    assert d_des[7] > d_pd[7]
