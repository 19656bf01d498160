"""Typed results: frozen, read by attribute, to_dict() gives results.json's document, and the
protocol result takes further measurements by name."""

from __future__ import annotations

import dataclasses
import json

import pytest

from motorlearn.experiments.config import load_config
from motorlearn.experiments.protocol import build_setup
from motorlearn.experiments.results import (
    FieldRow,
    ObjectRow,
    ProtocolResult,
    ReachResult,
    Timing,
)


def _result() -> ProtocolResult:
    row = ObjectRow(pd=1.0, pd_im=0.1, after_ff=0.2, delta=0.1, pd_training_gains=0.5,
                    other_key="held_out", other={"pd": 1.1, "pd_im": 0.3, "after_ff": 0.4})
    reach = ReachResult([0.0, 0.35], [0.0, 0.55], 0.17, 0.17, True, 0.002, [0.1], [0.5], 0.01,
                        0.001, 0.02)
    return ProtocolResult(
        seed=3, objects={f"object{i}": row for i in (1, 2, 3)}, force_field=FieldRow(2.0, 1e-5),
        n_rfs=[4, 4], size=8, size_by_session={"object1": {"total": 8}}, reach=reach,
        curves={"object1": {"train_nmse": [0.5]}}, records={"x": object()},
        session_variances=None,
        timing=Timing(wall_s=2.0, simulated_s={"learning": 10.0, "evaluation": 4.0},
                      wall_by_kind_s={"learning": 0.1, "evaluation": 0.0}))


def test_to_dict_is_the_results_document():
    d = _result().to_dict()
    assert list(d) == ["seed", "table3", "n_rfs", "size", "size_by_session", "reach", "curves",
                       "session_variances", "timing"]
    assert list(d["table3"]) == ["object1", "object2", "object3", "force_field"]
    assert list(d["table3"]["object1"]) == ["pd", "held_out", "pd_training_gains", "pd_im",
                                            "after_ff", "delta"]
    assert d["timing"]["real_time_factor"] == {"learning": 100.0, "evaluation": None}
    assert d["timing"]["wall_s"] == 2.0
    assert d["reach"]["pd_hook_clockwise"] is True
    json.dumps(d)  # records stay out; everything else is JSON


def test_results_are_frozen_and_take_extras_by_name():
    r = _result()
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.seed = 4  # type: ignore[misc]
    r2 = r.with_extras(retention={"object1": [0.1, 0.2]})
    assert "retention" not in r.to_dict() and r2.to_dict()["retention"] == {"object1": [0.1, 0.2]}
    with pytest.raises(ValueError, match="'seed' is a field"):
        r.with_extras(seed=1)


def test_setup_is_typed_and_serialisable():
    s = build_setup(load_config("tests/data/short.toml"), 5)
    assert s.seed == 5 and len(s.objects) == len(s.train) == len(s.eval) == 3
    assert s.trajectories("train") is s.train
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.seed = 1  # type: ignore[misc]
    d = json.loads(json.dumps(s.to_dict()))
    assert d["train"][0]["duration_s"] == pytest.approx(2.0, abs=2e-3)
