"""The registry of architectures: one entry adds an architecture to the comparison; a learner
that diverges is a result, any other error propagates."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from motorlearn.errors import ConfigError
from motorlearn.experiments import architectures as registry
from motorlearn.experiments.compare import compare_config_from_dict, make_model, run_job
from motorlearn.learning.interface import InverseModel, InverseModelBase

SHORT = Path(__file__).parent / "data" / "compare_short.toml"


class Constant(InverseModelBase):
    """τ̂_FF = a constant; ``bad`` = "nan" returns NaN, "shape" returns the wrong shape."""

    def __init__(self, value: float = 0.0, bad: str = "") -> None:
        self.value = float(value)
        self.bad = bad

    def feedforward(self, step):
        if self.bad == "nan":
            return np.full(2, np.nan)
        if self.bad == "shape":
            return np.zeros(3)
        return np.full(2, self.value)

    def learn(self, step, target):
        pass

    def size(self):
        return 1


@pytest.fixture
def toy(monkeypatch):
    entry = registry.Architecture(
        "constant", "a constant torque", "constant", "constant", frozenset({"value", "bad"}),
        lambda protocol, params, seed: Constant(**params))
    monkeypatch.setitem(registry._REGISTRY, "constant", entry)
    return entry


def _config(archs, **tables):
    import tomllib

    data = tomllib.loads(SHORT.read_text())
    data["architectures"] = archs
    data.update(tables)
    return compare_config_from_dict(data)


def test_every_registered_architecture_builds_an_inverse_model():
    cfg = _config(list(registry.names()))
    for name in registry.names():
        a = registry.get(name)
        model = make_model(name, cfg, 0)
        assert isinstance(model, InverseModel), name
        assert a.label and a.short
    assert registry.get("hmm_mosaic3").switching_after_sequential
    # capabilities are the models' own
    assert make_model("mosaic3", cfg, 0).reports_responsibilities
    assert make_model("lwpr", cfg, 0).receptive_fields
    assert not make_model("global_network", cfg, 0).reports_responsibilities


def test_one_entry_adds_an_architecture_with_its_table(toy):
    cfg = _config(["constant"], constant={"value": 0.5})
    assert cfg.params["constant"] == {"value": 0.5}
    assert make_model("constant", cfg, 0).value == 0.5
    with pytest.raises(ConfigError, match=r"constant\.colour: unknown key"):
        _config(["constant"], constant={"colour": 1})


def test_unknown_architectures_are_refused_by_name():
    with pytest.raises(registry.UnknownArchitecture, match="'mosaic9' is unknown"):
        registry.get("mosaic9")
    with pytest.raises(ConfigError, match=r"architectures: unknown 'mosaic9'"):
        _config(["mosaic9"])


def test_a_diverging_learner_is_a_result_and_a_bug_propagates(toy):
    cfg = _config(["constant"], constant={"bad": "nan"})
    cfg = dataclasses.replace(cfg, seeds=1)
    run = run_job(("constant", 7, {"cfg": cfg, "first_seed": 7}))
    assert run["sequential"]["failed"].startswith("PlantDiverged: ")
    assert run["interleaved"]["failed"].startswith("PlantDiverged: ")
    cfg = _config(["constant"], constant={"bad": "shape"})
    with pytest.raises(ValueError):
        run_job(("constant", 7, {"cfg": cfg, "first_seed": 7}))
