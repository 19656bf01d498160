"""The README's Python examples run as written and show what they claim."""

from __future__ import annotations

import re
import sys
import types
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_examples_run(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    # a module of its own, so that the classes it defines pickle (check_model pickles models)
    module = types.ModuleType("readme_examples")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    namespace = module.__dict__
    exec(compile("\n".join(blocks), str(README), "exec"), namespace)
    # the cross is learned: at (0, 0.5) the noiseless target is exp(-10·0²) = 1
    y_true = max(np.exp(0.0), np.exp(-50 * 0.25), 1.25 * np.exp(-5 * 0.25))
    assert abs(float(namespace["y_hat"][0]) - y_true) < 0.15
    assert namespace["J"].shape == (1, 2)
    assert (tmp_path / "cross.lwpr").is_file()
    # PD alone in the clockwise curl field hooks to the right by more than 1 cm
    record = namespace["record"]
    assert record.p[:, 0].max() > 0.01
