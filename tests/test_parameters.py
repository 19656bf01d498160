"""Parameters are declared once: LWPR, its scikit-learn estimator and the configuration
refuse the same values with the same message; the same for integrators and PD gains."""

from __future__ import annotations

import copy
import dataclasses
import inspect
import math

import numpy as np
import pytest

from motorlearn.constraints import Interval
from motorlearn.errors import ConfigError
from motorlearn.experiments.config import Config, LWPRConfig, config_from_dict, config_to_dict
from motorlearn.learning.lwpr_parameters import PARAMETERS as MODEL_PARAMETERS
from motorlearn.lwpr import LWPR
from motorlearn.lwpr.parameters import PARAMETERS

INTERVALS = {k: p.constraint for k, p in PARAMETERS.items() if isinstance(p.constraint, Interval)}


def _outside(c: Interval) -> list[float]:
    """Values just outside the interval (and an infinite one)."""
    bad = [math.inf]
    bad.append(c.low if c.closed in ("right", "neither") else c.low - 0.5)
    if math.isfinite(c.high):
        bad.append(c.high if c.closed in ("left", "neither") else c.high + 0.5)
    return bad


def _config_with(section: str, key: str, value) -> dict:
    d = copy.deepcopy(config_to_dict(Config()))
    d[section][key] = value
    return d


def _message(exc: BaseException) -> str:
    return str(exc).split(": ", 1)[1] if isinstance(exc, ConfigError) else str(exc)


@pytest.mark.parametrize("name", sorted(INTERVALS))
def test_lwpr_estimator_and_config_refuse_the_same_values_alike(name):
    from motorlearn.lwpr import LWPRRegressor

    fields = {f.name for f in dataclasses.fields(LWPRConfig)}
    X, y = np.zeros((3, 2)), np.zeros(3)
    for bad in _outside(INTERVALS[name]):
        with pytest.raises(ValueError, match=name) as core:
            LWPR(2, 1, **{name: bad})
        with pytest.raises(ValueError, match=name) as est:
            LWPRRegressor(**{name: bad}).fit(X, y)
        assert str(est.value) == str(core.value)
        if name in fields:
            with pytest.raises(ConfigError, match=rf"^lwpr\.{name}: ") as cfg:
                config_from_dict(_config_with("lwpr", name, bad if math.isfinite(bad) else 1e308 * 10))
            if math.isfinite(bad):
                assert _message(cfg.value) == str(core.value)
    LWPR(2, 1, **{name: PARAMETERS[name].default})  # the default is inside


def test_every_lwpr_section_key_is_declared_by_its_model():
    for f in dataclasses.fields(LWPRConfig):
        assert f.name in PARAMETERS or f.name in MODEL_PARAMETERS, f.name


def test_the_estimator_spells_out_the_declared_parameters_and_defaults():
    from motorlearn.lwpr import LWPRRegressor
    from motorlearn.lwpr.estimator import _CORE_PARAMS

    sig = inspect.signature(LWPRRegressor.__init__).parameters
    assert _CORE_PARAMS == tuple(PARAMETERS)
    for name, p in PARAMETERS.items():
        assert sig[name].default == p.default, name
    assert set(LWPR(2, 1).get_params()) == set(PARAMETERS)


def test_w_prune_above_one_is_refused_before_anything_runs(tmp_path, capsys):
    """The key reaches the user: exit 2, the message names lwpr.w_prune and its bound."""
    from motorlearn.cli import main

    cfg = tmp_path / "bad.toml"
    cfg.write_text("[lwpr]\nw_prune = 1.5\n")
    out = tmp_path / "out"
    assert main(["reproduce", "--config", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "lwpr.w_prune" in err and "(0.0, 1.0]" in err and "1.5" in err
    assert not out.exists() or not any(out.iterdir())


def test_integrator_names_are_the_plants():
    from motorlearn.arm import TwoLinkArm
    from motorlearn.environment import NullField
    from motorlearn.simulation import METHODS, Plant

    for m in METHODS:
        assert config_from_dict(_config_with("simulation", "method", m)).simulation.method == m
    with pytest.raises(ValueError) as plant:
        Plant(TwoLinkArm(), NullField(), method="leapfrog")
    with pytest.raises(ConfigError, match=r"^simulation\.method: ") as cfg:
        config_from_dict(_config_with("simulation", "method", "leapfrog"))
    assert _message(cfg.value) == str(plant.value)


def test_gains_are_checked_by_the_controllers_rule():
    from motorlearn.control import JointPD

    d = copy.deepcopy(config_to_dict(Config()))
    kp, kd = [[20.0, 40.0], [40.0, 50.0]], [[2.0, 0.4], [0.4, 5.0]]
    d["controller"]["Kp"], d["controller"]["Kd"] = kp, kd
    with pytest.raises(ValueError) as ctrl:
        JointPD(kp, kd)
    with pytest.raises(ConfigError, match=r"^controller\.Kp: ") as cfg:
        config_from_dict(d)
    assert _message(cfg.value) == str(ctrl.value)
