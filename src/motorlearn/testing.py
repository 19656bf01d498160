"""The contract suite of a model: :func:`check_model` runs it on a model class.

Every built-in model passes it (``tests/test_model_contract.py``); a plugin's author runs it on
theirs (``motorlearn.testing.check_model(MyModel)`` in their own tests). Each check raises
:class:`ContractError` (an ``AssertionError``) naming the check and the model. The movements
are short (``duration`` s of an Ornstein-Uhlenbeck reach on the comparison's arm and first
object), so the suite takes seconds.
"""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

__all__ = ["CHECKS", "ContractError", "check_model"]

_RECORD_FIELDS = ("q", "qd", "tau_ff", "tau_fb", "x", "diagnostics")


class ContractError(AssertionError):
    """A model that breaks the contract (the message names the check)."""


class _Scenario:
    """The protocol, arm, plant, PD controller and a short desired trajectory."""

    def __init__(self, duration: float) -> None:
        from motorlearn.experiments.config import config_from_dict
        from motorlearn.experiments.protocol import build_setup, make_plant, ou_desired

        self.protocol = config_from_dict({})
        setup = build_setup(self.protocol, 0)
        self.trajectory = ou_desired(self.protocol, duration, np.random.default_rng(0))
        self.controller = setup.base.scaled(4.0)
        self._make_plant = lambda: make_plant(self.protocol, setup.arm, setup.objects[0])
        self.session_inputs = self.run(None).x

    def run(self, model: Any, *, learn: bool = False, compiled_ok: bool = True) -> Any:
        from motorlearn.loop import run_movement

        return run_movement(self._make_plant(), self.trajectory, self.controller, model,
                            learn=learn, compiled_ok=compiled_ok)


def _same(a: Any, b: Any, what: str) -> None:
    for key in _RECORD_FIELDS:
        x, y = np.asarray(getattr(a, key)), np.asarray(getattr(b, key))
        if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
            raise ContractError(f"{what}: the records differ in {key}")


def _trained(cls: type, sc: _Scenario, params: Mapping[str, Any], seed: int = 0) -> Any:
    m = cls.from_protocol(sc.protocol, params, seed)
    m.start_session(sc.session_inputs)
    sc.run(m, learn=True)
    return m


def check_seed(cls: type, sc: _Scenario, params: Mapping[str, Any]) -> None:
    """The same seed gives the same record twice."""
    a, b = (cls.from_protocol(sc.protocol, params, 3) for _ in range(2))
    for m in (a, b):
        m.start_session(sc.session_inputs)
    _same(sc.run(a, learn=True), sc.run(b, learn=True), "seed: two models of seed 3")


def check_copies(cls: type, sc: _Scenario, params: Mapping[str, Any]) -> None:
    """A deep copy and a pickled copy of a trained model predict as the model does."""
    m = _trained(cls, sc, params)
    deep, pickled = copy.deepcopy(m), pickle.loads(pickle.dumps(m))
    ref = sc.run(m)
    _same(ref, sc.run(deep), "copy: copy.deepcopy of a trained model")
    _same(ref, sc.run(pickled), "copy: a pickled trained model")


def check_bad_parameter(cls: type, sc: _Scenario, params: Mapping[str, Any]) -> None:
    """A bad value of each declared parameter is refused, the message naming the key: by the
    configuration's checks (:func:`~motorlearn.experiments.architectures.check_params`) or
    by the constructor."""
    from motorlearn.experiments import architectures as registry

    arch = registry.declared(cls)
    bad_values: tuple[Any, ...] = ("not a value", float("nan"), -1e300, [])
    for p in arch.keys:
        refused = False
        for bad in bad_values:
            values = {**params, p: bad}
            try:
                registry.check_params(arch, values)
                cls.from_protocol(sc.protocol, values, 0)
            except (ValueError, TypeError) as exc:
                if p not in str(exc):
                    raise ContractError(f"bad parameter: {p} = {bad!r} was refused by a "
                                        f"message that does not name {p!r}: {exc}") from None
                refused = True
                break
        if not refused:
            raise ContractError(f"bad parameter: {p} accepted every one of {bad_values!r}")
    try:
        registry.check_params(arch, {**params, "no_such_parameter": 1})
    except ValueError as exc:
        if "no_such_parameter" not in str(exc):
            raise ContractError(f"bad parameter: an unknown key refused without its name: {exc}"
                                ) from None
    else:
        raise ContractError("bad parameter: an unknown key no_such_parameter was accepted")


def _unchanged(sc: _Scenario, m: Any, twin: Any, what: str) -> None:
    """``m`` predicts as ``twin`` (an untouched copy) on the next movement, learning off."""
    for x in (m, twin):
        x.start_movement()
    _same(sc.run(m), sc.run(twin), what)


def check_nan_input(cls: type, sc: _Scenario, params: Mapping[str, Any]) -> None:
    """A NaN in the input is refused (ValueError) by ``feedforward`` and by ``learn``, and
    the model predicts afterwards as an untouched copy does."""
    from motorlearn.learning.interface import Step

    m = _trained(cls, sc, params)
    rec = sc.run(m)
    t = len(rec.x) // 2
    x = np.array(rec.x[t], dtype=float)
    x[0] = np.nan
    step = Step(x=x, q=np.array(rec.q[t]), qd=np.array(rec.qd[t]), tau_prev=np.zeros(2),
                dt=float(sc.protocol.simulation.dt))
    twin = copy.deepcopy(m)
    m.start_movement()
    for what, call in (("feedforward", lambda: m.feedforward(step)),
                       ("learn", lambda: m.learn(step, np.zeros(2)))):
        try:
            call()
        except ValueError:
            pass
        else:
            raise ContractError(f"NaN input: {what} accepted an input with a NaN")
    _unchanged(sc, m, twin, "NaN input: after the refused calls")


def check_learning_off(cls: type, sc: _Scenario, params: Mapping[str, Any]) -> None:
    """A movement with learning off changes nothing learned: the arrays of the model's
    ``learned_state()`` when it has one (a model whose inference state carries over between
    movements, as MOSAIC's responsibilities), else its next movement's record is an untouched
    copy's."""
    m = _trained(cls, sc, params)
    twin = copy.deepcopy(m)
    sc.run(m)
    if hasattr(m, "learned_state"):
        for i, (a, b) in enumerate(zip(m.learned_state(), twin.learned_state(), strict=True)):
            if not np.array_equal(a, b, equal_nan=True):
                raise ContractError(f"learning off: learned_state()[{i}] changed in a movement "
                                    "without learning")
        return
    _unchanged(sc, m, twin, "learning off: after a movement without learning")


def check_compiled_path(cls: type, sc: _Scenario, params: Mapping[str, Any]) -> None:
    """Where the model offers ``compiled_learner()``, the compiled loop and the Python path
    give the same records bit for bit, learning and not."""
    probe = cls.from_protocol(sc.protocol, params, 0)
    offer = getattr(probe, "compiled_learner", None)
    if offer is None or offer() is None:
        return
    recs = []
    for compiled in (True, False):
        m = cls.from_protocol(sc.protocol, params, 0)
        m.start_session(sc.session_inputs)
        recs.append((sc.run(m, learn=True, compiled_ok=compiled),
                     sc.run(m, compiled_ok=compiled)))
    for a, b in zip(recs[0], recs[1], strict=True):
        _same(a, b, "compiled path: run_movement(compiled_ok=True) vs compiled_ok=False")


CHECKS: dict[str, Callable[[type, _Scenario, Mapping[str, Any]], None]] = {
    "seed": check_seed,
    "copies": check_copies,
    "bad_parameter": check_bad_parameter,
    "nan_input": check_nan_input,
    "learning_off": check_learning_off,
    "compiled_path": check_compiled_path,
}
"""The checks of :func:`check_model`, by name."""


def check_model(cls: type, *, params: Mapping[str, Any] | None = None, duration: float = 0.3,
                checks: tuple[str, ...] | None = None) -> None:
    """Run the contract suite on model class ``cls`` (an arm-level model: its declaration is
    checked first, as the registry does): ``params`` its table's values (default: none, the
    constructor's defaults), ``duration`` the movements' length [s], ``checks`` a subset of
    :data:`CHECKS`. Raises :class:`ContractError` naming the first failed check."""
    from motorlearn.experiments import architectures as registry

    try:
        registry.declared(cls)
    except ValueError as exc:
        raise ContractError(f"declaration: {exc}") from None
    sc = _Scenario(duration)
    for name in checks or tuple(CHECKS):
        CHECKS[name](cls, sc, dict(params or {}))
