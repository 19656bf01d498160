"""The packages form layers: no import cycle, the learners below the loop, the plant below both.

Every ``import motorlearn...`` of every module (also those inside functions, which import
order would otherwise hide) is an edge between two sub-packages; the graph must be acyclic and
respect the layering the data flow needs (config → built objects → one loop → records →
metrics → reports).
"""

from __future__ import annotations

import ast
from pathlib import Path

import motorlearn

ROOT = Path(motorlearn.__file__).parent


def _edges() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for f in ROOT.rglob("*.py"):
        rel = f.relative_to(ROOT)
        pkg = rel.parts[0].removesuffix(".py")
        mods: list[str] = []
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                mods.append(node.module)
            elif isinstance(node, ast.Import):
                mods += [a.name for a in node.names]
        for m in mods:
            parts = m.split(".")
            if parts[0] == "motorlearn" and len(parts) > 1 and parts[1] != pkg:
                edges.setdefault(pkg, set()).add(parts[1])
    return edges


def test_no_import_cycle_between_packages():
    edges = _edges()
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in edges.get(node, ()):
            assert state.get(nxt) != 1, f"import cycle: {' -> '.join([*path, nxt])}"
            if nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for pkg in list(edges):
        if pkg not in state:
            visit(pkg, [pkg])


def test_layering():
    edges = _edges()
    # the plant only steps: it knows the arm and the environment, nothing that learns or loops
    assert edges.get("simulation", set()) <= {"arm", "environment", "errors", "constraints"}
    # learners know the learner contract and their regressors, not the plant or the loop
    for pkg in ("learning", "lwpr", "mosaic"):
        assert not edges.get(pkg, set()) & {"simulation", "loop", "experiments", "cli"}, pkg
    # the loop sits above the plant, the controller and the learners (and the desired
    # trajectories it follows); every movement is a boundary where a Ctrl-C stops the run
    assert edges["loop"] <= {"simulation", "control", "learning", "environment", "errors",
                             "trajectory", "interrupts"}  # fmt: skip
