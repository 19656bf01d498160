"""A misspelt key in any configuration front-end is refused in one line that names the full
dotted key and suggests the nearest valid one."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from motorlearn.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _config(tmp_path: Path) -> None:
    from motorlearn.experiments.config import load_config

    load_config(_write(tmp_path, "c.toml", "[lwpr]\nw_prun = 0.9\n"))


def _config_section(tmp_path: Path) -> None:
    from motorlearn.experiments.config import load_config

    load_config(_write(tmp_path, "c.toml", "[lwrp]\nw_prune = 0.9\n"))


def _compare(tmp_path: Path) -> None:
    from motorlearn.experiments.compare.config import load_compare_config

    load_compare_config(_write(tmp_path, "compare.toml", "[interleaved]\nn_movments = 9\n"))


def _compare_protocol(tmp_path: Path) -> None:
    from motorlearn.experiments.compare.config import load_compare_config

    load_compare_config(_write(tmp_path, "compare.toml", "[protocol.lwpr]\nw_prun = 0.9\n"))


def _sweep_file(tmp_path: Path) -> None:
    from motorlearn.sweep.spec import build_spec

    build_spec(_write(tmp_path, "s.toml", '[sweep]\njob = "reproduce"\nseeds = "0:2"\n'
                                          'metrix = ["n_rfs.0"]\n'))


def _sweep_set(tmp_path: Path) -> None:
    from motorlearn.sweep.spec import build_spec, expand

    expand(build_spec(None, seeds="0:2", sets=["lwpr.w_prun=0.8,0.9"]))


def _paradigm(tmp_path: Path) -> None:
    from motorlearn.paradigms.language import load_paradigm

    text = (ROOT / "configs/paradigms/savings.toml").read_text(encoding="utf-8")
    load_paradigm(_write(tmp_path, "p.toml", text.replace("movement_time", "movment_time")))


def _paradigm_field(tmp_path: Path) -> None:
    from motorlearn.paradigms.language import load_paradigm

    text = (ROOT / "configs/paradigms/savings.toml").read_text(encoding="utf-8")
    load_paradigm(_write(tmp_path, "p.toml", text.replace("b = 15.0", "b = 15.0\nbb = 1.0")))


def _scorecard(tmp_path: Path) -> None:
    from motorlearn.paradigms.scorecard import load_scorecard_config

    load_scorecard_config(_write(tmp_path, "scorecard.toml", "[simulation]\ngainz = 1\n"))


def _model_table(tmp_path: Path) -> None:
    from motorlearn.experiments import architectures as registry

    registry.check_params(registry.get("global_network"), {"learning_rat": 0.01})


def _trial_model(tmp_path: Path) -> None:
    from motorlearn.memory._params import Param, check_params

    check_params((Param("a_fast", 0.5, 0.0, 1.0, "fast retention"),), {"a_fats": 0.4}, "two_state.")


def _fit_fixed(tmp_path: Path) -> None:
    import numpy as np

    from motorlearn.memory.fitting import fit

    f = np.ones(20)
    fit("two_state", np.linspace(0.0, 0.5, 20), f, np.zeros(20, dtype=bool),
        fixed={"b_slwo": 0.01})


CASES = [
    (_config, "lwpr.w_prun", "w_prune"),
    (_config_section, "lwrp", "lwpr"),
    (_compare, "interleaved.n_movments", "n_movements"),
    (_compare_protocol, "protocol.lwpr.w_prun", "w_prune"),
    (_sweep_file, "sweep.metrix", "metrics"),
    (_sweep_set, "lwpr.w_prun", "w_prune"),
    (_paradigm, "reach.movment_time", "movement_time"),
    (_paradigm_field, "fields.A.bb", "b"),
    (_scorecard, "simulation.gainz", "gains"),
    (_model_table, "global_network.learning_rat", "learning_rate"),
    (_trial_model, "two_state.a_fats", "a_fast"),
    (_fit_fixed, "fix.b_slwo", "b_slow"),
]


@pytest.mark.parametrize(("front_end", "key", "near"), CASES,
                         ids=[c[0].__name__.strip("_") for c in CASES])
def test_typo_is_refused_with_the_nearest_key(tmp_path: Path, front_end, key: str,
                                              near: str | None) -> None:
    with pytest.raises(ValueError) as info:
        front_end(tmp_path)
    msg = str(info.value)
    assert "\n" not in msg
    assert re.match(rf"^(.*: )?{re.escape(key)}: unknown ", msg), msg
    if near is not None:
        assert f"did you mean {near!r}?" in msg, msg


def test_no_suggestion_when_nothing_is_near() -> None:
    from motorlearn.errors import unknown_key

    exc = unknown_key("lwpr", "zzzz", ["w_prune", "w_gen"])
    assert isinstance(exc, ConfigError)
    assert str(exc) == "lwpr.zzzz: unknown key (known: w_gen, w_prune)"
