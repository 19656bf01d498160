"""The reproduction's numbers are pinned bit for bit.

``tests/data/pinned_table3.json`` holds Table 3 (PD alone, PD + model, after the force field,
for the three objects and the field), the reach's hook before and after learning and the
final RF counts, measured once at the default configuration (seed 2009) and on
``tests/data/short.toml`` (seed 3). Refactorings of the loop, the learners, the configuration
or the results must leave every one of them unchanged: a difference in the last bit is a
change of behaviour, to be made on purpose and re-pinned, never by accident.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from motorlearn.experiments.config import load_config
from motorlearn.experiments.protocol import run_sequential_protocol
from motorlearn.learning.lwpr_model import LWPRInverseModel

DATA = Path(__file__).parent / "data"
PINNED = json.loads((DATA / "pinned_table3.json").read_text())


def _measured(res) -> dict:
    t = res.table3
    out = {}
    for k in ("object1", "object2", "object3"):
        for m in ("pd", "pd_im", "after_ff"):
            out[f"{k}.{m}"] = t[k][m]
    out["force_field.pd"] = t["force_field"]["pd"]
    out["force_field.pd_im"] = t["force_field"]["pd_im"]
    out["reach.pd_max_perpendicular_m"] = res.reach.pd_max_perpendicular_m
    out["reach.trained_max_perpendicular_m"] = res.reach.trained_max_perpendicular_m
    out["n_rfs"] = list(res.n_rfs)
    return out


def _check(name: str, threads: int = 0) -> None:
    entry = PINNED[name]
    path = entry["config"]
    cfg = load_config(None if path is None else Path(__file__).parent.parent / path)
    res = run_sequential_protocol(cfg, LWPRInverseModel.from_config, progress=False,
                                  threads=threads)
    assert res.seed == entry["seed"]
    got = _measured(res)
    diff = {k: (v, got[k]) for k, v in entry["pins"].items() if got[k] != v}
    assert not diff, f"pinned numbers changed (pinned, now): {diff}"


@pytest.mark.parametrize("threads", [0, 2])
def test_short_configuration_numbers_are_pinned(threads):
    """In order in one thread, and with the evaluations on two threads (on snapshots)."""
    _check("short", threads)


def test_evaluations_on_threads_give_the_whole_result_bit_for_bit():
    """Everything results.json holds but the timing (curves, retention matrix, reach, sizes)
    is the same whether the evaluations run in order or on threads."""
    cfg = load_config(Path(__file__).parent.parent / PINNED["short"]["config"])
    docs = []
    for threads in (0, 3):
        d = run_sequential_protocol(cfg, LWPRInverseModel.from_config, progress=False,
                                    threads=threads).to_dict()
        timing = d.pop("timing")
        docs.append(d)
        assert timing["simulated_s"]["evaluation"] > 0
    assert docs[0] == docs[1]


def test_default_configuration_table3_is_pinned():
    """The README's Table 3 (``motorlearn reproduce`` at the default configuration), with the
    evaluations on two threads: the same bits as in order."""
    _check("default", threads=2)
