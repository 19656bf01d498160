"""The model contract: every registered model passes motorlearn.testing.check_model, the suite
fails on a model that breaks it, and the registry refuses an incomplete declaration."""

from __future__ import annotations

import numpy as np
import pytest

import motorlearn
from motorlearn.constraints import Interval, Param
from motorlearn.experiments import architectures as registry
from motorlearn.learning import InverseModelBase
from motorlearn.testing import ContractError, check_model


@pytest.mark.parametrize("name", registry.builtin_names())
def test_every_builtin_model_passes_the_contract_suite(name):
    check_model(registry.get(name).model_class())


class Linear(InverseModelBase):
    """A least-mean-squares linear model on x: small and correct."""

    name = "linear"
    label = "linear (LMS)"
    step_cost_s = 5e-6
    parameters = (Param("rate", 1e-3, Interval(0.0, 1.0, "right"), "", "LMS step size"),)

    def __init__(self, rate: float = 1e-3) -> None:
        self.rate = self.parameters[0].check(rate)
        self.w = np.zeros((2, 8))

    def feedforward(self, step):
        if not np.isfinite(step.x).all():
            raise ValueError("step.x must be finite")
        return self.w @ step.x

    def learn(self, step, target):
        if not np.isfinite(step.x).all():
            raise ValueError("step.x must be finite")
        self.w += self.rate * np.outer(np.asarray(target) - self.w @ step.x, step.x)

    def size(self):
        return 1


def test_a_small_correct_model_passes():
    check_model(Linear, params={"rate": 1e-2})


class LearnsWhenPredicting(Linear):
    def feedforward(self, step):
        out = super().feedforward(step)
        self.w += 1e-6  # changes what it predicts with learning off
        return out


class TakesNaN(Linear):
    def feedforward(self, step):
        return self.w @ np.nan_to_num(step.x)

    def learn(self, step, target):
        self.w += 1e-3 * np.outer(np.asarray(target) - self.w @ np.nan_to_num(step.x),
                                  np.nan_to_num(step.x))


class Unseeded(Linear):
    def __init__(self, rate: float = 1e-3) -> None:
        super().__init__(rate)
        self.w = np.random.default_rng().normal(size=(2, 8)) * 1e-3


class AnyRate(Linear):
    parameters = (Param("rate"),)  # no declared default or constraint: the constructor's

    def __init__(self, rate=None) -> None:  # ... which checks nothing
        self.rate = rate
        self.w = np.zeros((2, 8))


@pytest.mark.parametrize(("cls", "check", "message"), [
    (LearnsWhenPredicting, "learning_off", "learning off"),
    (TakesNaN, "nan_input", "feedforward accepted an input with a NaN"),
    (Unseeded, "seed", "two models of seed 3"),
    (AnyRate, "bad_parameter", "rate accepted every one"),
])
def test_the_suite_fails_a_model_that_breaks_the_contract(cls, check, message):
    check_model(Linear, checks=(check,))
    with pytest.raises(ContractError, match=message):
        check_model(cls, checks=(check,))


def test_an_incomplete_declaration_is_refused_naming_the_attribute():
    class NoCost(Linear):
        step_cost_s = None

    with pytest.raises(ValueError, match=r"NoCost\.step_cost_s: expected the wall time"):
        registry.declared(NoCost)
    with pytest.raises(ContractError, match="step_cost_s"):
        check_model(NoCost)

    class NoName(Linear):
        name = ""

    with pytest.raises(ValueError, match=r"NoName\.name"):
        registry.declared(NoName)

    class Level(Linear):
        level = "movement"

    with pytest.raises(ValueError, match=r"Level\.level: expected \"arm\" or \"trial\""):
        registry.declared(Level)


def test_a_model_of_another_contract_version_is_refused():
    class Old(Linear):
        contract_version = motorlearn.__contract_version__ + 1

    with pytest.raises(ValueError, match="contract_version: written for learner contract "
                       f"version {motorlearn.__contract_version__ + 1}"):
        registry.declared(Old)

    class Current(Linear):
        contract_version = motorlearn.__contract_version__

    assert registry.declared(Current).step_cost_s == 5e-6


def test_the_contract_version_is_the_c_headers():
    from motorlearn.learning import _contract
    from motorlearn.learning.compiled import CONTRACT_VERSION

    assert motorlearn.__contract_version__ == CONTRACT_VERSION == _contract.CONTRACT_VERSION


def test_declared_parameters_drive_the_table_checks():
    arch = registry.declared(Linear)
    assert arch.table == "linear" and arch.keys == {"rate"}
    assert registry.check_params(arch, {"rate": 0.5}) == {"rate": 0.5}
    with pytest.raises(ValueError, match=r"^linear\.rate must be in \(0\.0, 1\.0\], got 2$"):
        registry.check_params(arch, {"rate": 2})
    with pytest.raises(ValueError, match=r"^linear\.rate: expected a finite number"):
        registry.check_params(arch, {"rate": "fast"})
    with pytest.raises(ValueError, match=r"^linear\.speed: unknown key \(known: rate\)"):
        registry.check_params(arch, {"speed": 1})


def test_the_step_cost_comes_from_the_declaration():
    from motorlearn.experiments.feasibility import step_cost

    for name in registry.builtin_names():
        assert step_cost(name) == registry.get(name).model_class().step_cost_s
    assert step_cost("mosaic") == step_cost("mosaic3")  # the scorecard's name of mosaic3
