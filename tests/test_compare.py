"""`motorlearn compare` end to end on a short configuration, and its refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from motorlearn.cli import main
from motorlearn.experiments.compare import (
    OBJECTS,
    CompareConfigError,
    compare_config_from_dict,
    load_compare_config,
)

SHORT = Path(__file__).parent / "data" / "compare_short.toml"


@pytest.fixture(scope="module")
def result(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("compare")
    assert main(["compare", "--config", str(SHORT), "--out", str(out), "--quiet"]) == 0
    return out, json.loads((out / "comparison.json").read_text())


def test_it_writes_every_output(result):
    out, _ = result
    expected = ["comparison.json", "comparison.md", "fig_learning_curves.png",
                "fig_responsibilities.png", "fig_retention.png", "manifest.json"]
    # exactly these files: atomic writes leave no temporaries behind
    assert sorted(p.name for p in out.iterdir()) == expected
    for name in expected:
        assert (out / name).stat().st_size > 0, name
    md = (out / "comparison.md").read_text()
    assert "Sequential protocol" in md and "Interleaved protocol" in md and "Switching test" in md


def test_json_has_every_architecture_protocol_and_number(result):
    _, res = result
    cfg = load_compare_config(SHORT)
    summary = res["summary"]["architectures"]
    assert list(summary) == list(cfg.architectures)
    assert len(res["runs"]) == cfg.seeds * len(cfg.architectures)
    for arch, s in summary.items():
        for task in OBJECTS:
            for key in ("pd", "pd_im", "after_ff", "delta"):
                assert key in s["sequential"][task], (arch, task, key)
            assert set(s["interleaved"][task]) == {"pd", "pd_im"}
        assert {"pd", "pd_im"} <= set(s["sequential"]["force_field"])
        assert "size" in s["sequential"] and "wall_s" in s["sequential"]
        assert "switching" in s["interleaved"]
    for r in res["runs"]:
        if "failed" in r["sequential"] or "failed" in r["interleaved"]:
            continue
        t3 = r["sequential"]["table3"]
        # PD alone does not depend on the learner: same seed, same numbers for every architecture
        same = [x["sequential"]["table3"]["object1"]["pd"] for x in res["runs"]
                if x["seed"] == r["seed"] and "failed" not in x["sequential"]]
        assert max(same) == pytest.approx(min(same), rel=1e-12)
        assert t3["object1"]["delta"] == pytest.approx(
            t3["object1"]["after_ff"] - t3["object1"]["pd_im"])
        if r["architecture"] in ("mosaic3", "hmm_mosaic3"):
            sw = r["interleaved"]["switching"]
            assert 0.0 <= sw["selection_correct_at_window_end"] <= 1.0
            assert r["interleaved"]["model"]["size"] == 3
    assert "checks" in res["summary"]
    assert res["meta"]["versions"]["numpy"]


def test_seeds_flag_overrides_and_bad_configs_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.read_text().replace("n_movements = 1", "n_movements = -1"))
    assert main(["compare", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "interleaved.n_movements" in err
    assert not (tmp_path / "o").exists()
    assert main(["compare", "--config", str(tmp_path / "missing.toml"), "--out",
                 str(tmp_path / "o")]) == 2
    assert main(["compare", "--config", str(SHORT), "--seeds", "0", "--out",
                 str(tmp_path / "o")]) == 2


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"architectures": ["lwpr", "mosaic7"]}, "architectures"),
        ({"switching": {"window": 0.5, "dwell": [0.3, 0.8]}}, "switching.window"),
        ({"mosaic": {"sigma": -1.0}}, "mosaic"),
        ({"mosaic": {"colour": 1}}, "mosaic.colour"),
        ({"hmm_mosaic": {"init_stay": 2.0}}, "hmm_mosaic"),
        ({"interleaved": {"dwell": [0.8, 0.3]}}, "interleaved.dwell"),
        ({"interleaved": {"update_period": {"lwpr": 0}}}, "interleaved.update_period.lwpr"),
        ({"interleaved": {"update_period": {"mosaic9": 1}}}, "interleaved.update_period.mosaic9"),
        ({"interleaved": {"update_period": 5}}, "interleaved.update_period"),
        ({"protocol": {"objects": {"n_epochs": -2}}}, "protocol.objects.n_epochs"),
        ({"speed": 3}, "speed"),
    ],
)
def test_refusals_name_the_key(data, key):
    with pytest.raises(CompareConfigError, match=key.replace(".", r"\.")):
        compare_config_from_dict(data)


def test_the_default_configuration_is_valid():
    cfg = load_compare_config()
    assert cfg.seeds >= 5
    assert set(cfg.architectures) == {"lwpr", "mosaic3", "mosaic4", "hmm_mosaic3",
                                      "global_network"}
    # LWPR trains interleaved at the sequential protocol's rate; the RLS modules at every step
    assert cfg.interleaved.update_period["lwpr"] == cfg.protocol.fel.update_period
    assert cfg.interleaved.update_period["hmm_mosaic3"] == 1


def test_segmented_movement_is_the_same_physics_as_one_scheduled_movement():
    import numpy as np

    from motorlearn.experiments.compare import _schedule, run_switching_movement
    from motorlearn.experiments.protocol import build_setup, make_plant, ou_desired

    cfg = load_compare_config(SHORT)
    setup = build_setup(cfg.protocol, 3)
    rng = np.random.default_rng(0)
    traj = ou_desired(cfg.protocol, 2.0, rng)
    sched, ids = _schedule(2.0, (0.3, 0.6), setup.objects, rng)
    recs = []
    for segmented in (False, True):
        plant = make_plant(cfg.protocol, setup.arm, setup.objects[ids[0]])
        recs.append(run_switching_movement(plant, traj, setup.base, None, sched, learn=False,
                                           segmented=segmented))
    assert len(recs[0]) == len(recs[1]) == len(traj)
    np.testing.assert_array_equal(recs[0].env_index, recs[1].env_index)
    np.testing.assert_allclose(recs[1].p, recs[0].p, atol=1e-12)
    np.testing.assert_allclose(recs[1].F, recs[0].F, atol=1e-9)
