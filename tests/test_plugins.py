"""Plugins from outside the package: a learner and a field type declared under the entry-point
groups ``motorlearn.models`` and ``motorlearn.environments`` of a package of their own.

The end-to-end tests write that package to a temporary directory, pip-install it (no
dependencies, no index, no build isolation) into a fresh venv whose site-packages reaches this
environment's packages and this checkout through a .pth file (as tests/test_wheel.py), and run
that venv's ``motorlearn`` command line. The in-process tests give the registry fake entry
points.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

import motorlearn
from motorlearn import plugins
from motorlearn.errors import ConfigError
from motorlearn.experiments import architectures as registry
from venvs import bare_venv

RLS = '''\
"""A recursive-least-squares linear inverse model: tau_ff = W phi, phi = [x, q, qd, 1]."""

import numpy as np

from motorlearn.constraints import Interval, Param
from motorlearn.learning import InverseModelBase


class RLSInverseModel(InverseModelBase):
    name = "rls"
    label = "recursive least squares (linear)"
    short = "RLS"
    step_cost_s = 20e-6
    contract_version = 1
    sees_force = True
    parameters = (
        Param("forgetting", 1.0, Interval(0.0, 1.0, "right"), "", "forgetting factor per update"),
        Param("prior_var", 1.0, Interval(0.0), "(N m)^2", "initial covariance scale"),
    )

    def __init__(self, forgetting: float = 1.0, prior_var: float = 1.0) -> None:
        self.forgetting = self.parameters[0].check(forgetting)
        self.prior_var = self.parameters[1].check(prior_var)
        self.W = np.zeros((2, 13))
        self.P = np.eye(13) * self.prior_var

    @staticmethod
    def _phi(step):
        phi = np.concatenate([step.x, step.q, step.qd, [1.0]])
        if not np.isfinite(phi).all():
            raise ValueError("step: the input must be finite")
        return phi

    def feedforward(self, step):
        return self.W @ self._phi(step)

    def learn(self, step, target):
        phi, t = self._phi(step), np.asarray(target, dtype=float)
        if not np.isfinite(t).all():
            raise ValueError("target must be finite")
        p_phi = self.P @ phi
        k = p_phi / (self.forgetting + phi @ p_phi)
        self.W += np.outer(t - self.W @ phi, k)
        self.P = (self.P - np.outer(k, p_phi)) / self.forgetting

    def size(self):
        return 1
'''

SPRING = '''\
"""An isotropic spring at the hand: F = k (p - rest)."""

import numpy as np

from motorlearn.constraints import Interval, Param
from motorlearn.environment import PositionField


class SpringField:
    field_type = "spring"
    parameters = (Param("k", None, Interval(0.0, 500.0, "both"), "N/m", "stiffness"),
                  Param("rest", (0.0, 0.55), None, "m", "rest position"))

    @classmethod
    def from_spec(cls, name, params):
        return PositionField(np.eye(2) * params["k"], params["rest"], name=name)
'''

PYPROJECT = """\
[build-system]
requires = ["setuptools"]
build-backend = "setuptools.build_meta"

[project]
name = "motorlearn-rls-plugin"
version = "0.1"

[project.entry-points."motorlearn.models"]
rls = "rls_plugin.rls:RLSInverseModel"

[project.entry-points."motorlearn.environments"]
spring = "rls_plugin.spring:SpringField"

[tool.setuptools]
packages = ["rls_plugin"]
"""

SPRING_PARADIGM = """\
name = "spring"
title = "a spring field, washed out"
seed = 1

[reach]
directions_deg = [90.0]
distance = 0.10
movement_time = 0.4
hold = 0.05

[fields.S]
type = "spring"
k = 40.0

[[block]]
name = "spring"
trials = 4
environment = "S"

[[block]]
name = "washout"
trials = 2
environment = "null"
"""


def _write_plugin(root: Path) -> Path:
    pkg = root / "plugin"
    (pkg / "rls_plugin").mkdir(parents=True)
    (pkg / "rls_plugin" / "__init__.py").write_text("")
    (pkg / "rls_plugin" / "rls.py").write_text(RLS)
    (pkg / "rls_plugin" / "spring.py").write_text(SPRING)
    (pkg / "pyproject.toml").write_text(PYPROJECT)
    return pkg


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """A fresh venv with the plugin installed, reaching motorlearn and its dependencies."""
    root = tmp_path_factory.mktemp("plugin")
    pkg = _write_plugin(root)
    env_dir = root / "venv"
    src = Path(motorlearn.__file__).resolve().parents[1]
    py, _ = bare_venv(env_dir, "motorlearn-under-test.pth",
                      [str(src), sysconfig.get_paths()["purelib"]])
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                    "--no-deps", "--no-index", "--no-build-isolation", str(pkg)], check=True,
                   capture_output=True, timeout=300, env=env, cwd=root)
    # motorlearn's console script, as its installation writes it (the .pth reaches the
    # package, not its entry-point scripts)
    script = env_dir / "bin" / "motorlearn"
    script.write_text(f"#!{py}\nimport sys\nfrom motorlearn.cli import main\n"
                      "if __name__ == '__main__':\n    sys.exit(main())\n")
    script.chmod(0o755)
    env.update(MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    work = root / "work"
    work.mkdir()
    return {"py": py, "bin": env_dir / "bin", "env": env, "work": work}


def _run(venv, *args, timeout=600):
    return subprocess.run([str(venv["bin"] / "motorlearn"), *args], cwd=venv["work"],
                          env=venv["env"], capture_output=True, text=True, timeout=timeout)


def _configs(venv, tag: str, rls: dict) -> Path:
    """A comparison configuration with ``[rls]`` = ``rls`` and a scorecard configuration
    reading it; returns the scorecard's path."""
    d = venv["work"] / tag
    d.mkdir(exist_ok=True)
    body = "\n".join(f"{k} = {json.dumps(v)}" for k, v in rls.items())
    (d / "compare.toml").write_text(f"[rls]\n{body}\n")
    (d / "scorecard.toml").write_text('compare_config = "compare.toml"\nworkers = 1\n'
                                      "[update_period]\nrls = 10\n")
    return d / "scorecard.toml"


def test_a_plugin_learner_runs_from_the_command_line(venv):
    # it is a model of the registry, with its parameters from its own TOML table
    scorecard = _configs(venv, "good", {"forgetting": 1.0, "prior_var": 0.5})
    code = ("from motorlearn.experiments.compare import load_compare_config, make_model; "
            f"m = make_model('rls', load_compare_config({str(scorecard.parent / 'compare.toml')!r}),"
            " 0); print(type(m).__module__, m.prior_var)")
    out = subprocess.run([str(venv["py"]), "-c", code], cwd=venv["work"], env=venv["env"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["rls_plugin.rls", "0.5"]  # not the default 1.0
    # a bad value is refused in one line naming rls.forgetting, before anything runs
    bad = _configs(venv, "bad", {"forgetting": 2.0})
    res = _run(venv, "phenomena", "--models", "rls", "--paradigms", "savings", "--config",
               str(bad), "--out", "bad_out", "--quiet")
    assert res.returncode == 2, res.stderr[-2000:]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "rls.forgetting must be in (0.0, 1.0], got 2.0" in lines[0]
    assert not (venv["work"] / "bad_out").exists()
    # the contract suite passes on it
    check = subprocess.run([str(venv["py"]), "-c", "from motorlearn.testing import check_model;"
                            " from rls_plugin.rls import RLSInverseModel as M; check_model(M); "
                            "print('ok')"], cwd=venv["work"], env=venv["env"],
                           capture_output=True, text=True, timeout=300)
    assert check.stdout.strip() == "ok", check.stderr[-2000:]
    # the phenomena scorecard runs it
    res = _run(venv, "phenomena", "--models", "rls", "--paradigms", "savings", "--config",
               str(scorecard), "--out", "phen", "--quiet")
    assert res.returncode == 0, res.stderr[-3000:]
    card = json.loads((venv["work"] / "phen" / "scorecard.json").read_text())
    assert "rls" in json.dumps(card["models"] if "models" in card else card)
    assert "recursive least squares (linear)" in (venv["work"] / "phen" / "scorecard.md"
                                                  ).read_text()


def test_a_plugin_learner_runs_in_run_compare_and_sweep(venv):
    scorecard = _configs(venv, "good", {"forgetting": 1.0, "prior_var": 0.5})
    par = venv["work"] / "short.toml"
    par.write_text(SPRING_PARADIGM.replace('type = "spring"\nk = 40.0', 'type = "curl"\nb = 10.0'))
    res = _run(venv, "run", str(par), "--model", "rls", "--config", str(scorecard), "--out",
               "run_out", "--quiet")
    assert res.returncode == 0, res.stderr[-3000:]
    assert json.loads((venv["work"] / "run_out" / "run.json").read_text())["run"]
    tiny = venv["work"] / "tiny_compare.toml"
    tiny.write_text(TINY_COMPARE)
    res = _run(venv, "compare", "--config", str(tiny), "--architectures", "lwpr,rls",
               "--seeds", "1", "--out", "cmp", "--quiet")
    assert res.returncode == 0, res.stderr[-3000:]
    comparison = json.loads((venv["work"] / "cmp" / "comparison.json").read_text())
    assert "rls" in json.dumps(comparison)
    res = _run(venv, "sweep", "--job", "compare", "--config", str(tiny), "--seeds", "0:1",
               "--set", "rls.prior_var=0.001,0.0005", "--out", "sw", "--workers", "1")
    assert res.returncode == 0, res.stderr[-3000:]
    res = _run(venv, "sweep", "--job", "compare", "--config", str(tiny), "--seeds", "0:1",
               "--set", "rls.forgetting=2.0", "--out", "sw_bad", "--workers", "1")
    assert res.returncode == 2 and "rls.forgetting" in res.stderr, res.stderr[-2000:]
    assert len(res.stderr.strip().splitlines()) == 1


TINY_COMPARE = """\
seeds = 1
processes = 1
architectures = ["lwpr", "rls"]

[protocol.objects]
train_duration = 0.3
eval_duration = 0.3
n_epochs = 1
figure_window = [0.05, 0.25]

[protocol.force_field]
n_epochs = 1
reaches_per_epoch = 1
duration = 0.3
hold = 0.0

[interleaved]
n_movements = 1
duration = 1.0
eval_duration = 0.5

[switching]
duration = 2.0
window = 0.2

[rls]
forgetting = 1.0
prior_var = 0.001
"""


def test_a_plugin_field_type_runs_from_a_paradigm_file(venv):
    par = venv["work"] / "spring.toml"
    par.write_text(SPRING_PARADIGM)
    res = _run(venv, "run", str(par), "--model", "lwpr", "--out", "spring_out", "--quiet")
    assert res.returncode == 0, res.stderr[-3000:]
    run = json.loads((venv["work"] / "spring_out" / "run.json").read_text())
    assert run["paradigm"]["fields"]["S"]["type"] == "spring"
    bad = venv["work"] / "spring_bad.toml"
    bad.write_text(SPRING_PARADIGM.replace("k = 40.0", "k = 4000.0"))
    res = _run(venv, "run", str(bad), "--model", "lwpr", "--out", "spring_bad", "--quiet")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "fields.S.k must be in [0.0, 500.0], got 4000.0" in lines[0]
    assert not (venv["work"] / "spring_bad").exists()


# ----------------------------------------------------------------------------- in process
@pytest.fixture
def fresh_registry(monkeypatch):
    """An empty registry, filled again (built-ins, then the fake entry points) on first use."""
    monkeypatch.setattr(registry, "_REGISTRY", {})
    monkeypatch.setattr(registry, "_ALIASES", {})
    monkeypatch.setattr(registry, "_loaded", False)
    monkeypatch.setattr(plugins, "_ERRORS", {})
    monkeypatch.setattr(plugins, "_ENVIRONMENTS", None)
    for name in [m for m in sys.modules if m.split(".")[0] == "rls_plugin"]:
        monkeypatch.delitem(sys.modules, name)  # each test writes its own copy


def _entry_points(monkeypatch, group: str, eps: dict[str, str]) -> None:
    real = plugins.entry_points

    def fake(*, group: str = group, _want=group):
        if group == _want:
            return [importlib.metadata.EntryPoint(n, v, group) for n, v in eps.items()]
        return real(group=group)

    monkeypatch.setattr(plugins, "entry_points", fake)


def test_a_plugin_that_fails_to_load_is_reported_and_the_builtins_still_work(
        tmp_path, monkeypatch, capsys, fresh_registry):
    pkg = _write_plugin(tmp_path)
    (pkg / "rls_plugin" / "broken.py").write_text("import no_such_module_anywhere\n")
    (pkg / "rls_plugin" / "old.py").write_text(
        "from rls_plugin.rls import RLSInverseModel\n\n"
        "class Old(RLSInverseModel):\n    name = 'old'\n    contract_version = 99\n")
    monkeypatch.syspath_prepend(str(pkg))
    _entry_points(monkeypatch, "motorlearn.models", {
        "broken": "rls_plugin.broken:Model", "old": "rls_plugin.old:Old",
        "rls": "rls_plugin.rls:RLSInverseModel"})
    names = registry.names()
    assert "lwpr" in names and "mosaic3" in names and "rls" in names
    assert "broken" not in names and "old" not in names
    err = capsys.readouterr().err
    assert ("plugin 'broken' (motorlearn.models) not loaded: ModuleNotFoundError: No module "
            "named 'no_such_module_anywhere'") in err
    assert "plugin 'old' (motorlearn.models) not loaded: ValueError: Old.contract_version: " \
           "written for learner contract version 99" in err
    assert set(plugins.errors()) == {"motorlearn.models:broken", "motorlearn.models:old"}
    # the plugin is everywhere the registry is read: the comparison's tables and the scorecard
    from motorlearn.experiments.compare import compare_config_from_dict, make_model
    from motorlearn.paradigms.models import describe, model_names

    cfg = compare_config_from_dict({"architectures": ["lwpr", "rls"],
                                    "rls": {"forgetting": 0.99}})
    assert make_model("rls", cfg, 0).forgetting == 0.99
    with pytest.raises(ConfigError, match=r"^rls\.forgetting must be in \(0\.0, 1\.0\], got 2$"):
        compare_config_from_dict({"architectures": ["rls"], "rls": {"forgetting": 2}})
    assert "rls" in model_names() and describe("rls").sees_force
    assert registry.builtin_names() == tuple(n for n in names if n != "rls")


def test_a_plugin_field_type_is_read_by_the_paradigm_language(tmp_path, monkeypatch,
                                                               fresh_registry):
    from motorlearn.paradigms.language import load_paradigm

    pkg = _write_plugin(tmp_path)
    monkeypatch.syspath_prepend(str(pkg))
    (pkg / "rls_plugin" / "bad_field.py").write_text("class F:\n    field_type = 'other'\n")
    _entry_points(monkeypatch, "motorlearn.environments", {
        "spring": "rls_plugin.spring:SpringField", "wobbly": "rls_plugin.bad_field:F"})
    path = tmp_path / "spring.toml"
    path.write_text(SPRING_PARADIGM)
    par = load_paradigm(path)
    env = par.fields["S"].build()
    assert env.K.tolist() == [[-40.0, -0.0], [-0.0, -40.0]]  # the force of the hand on it
    assert "motorlearn.environments:wobbly" in plugins.errors()
    path.write_text(SPRING_PARADIGM.replace("k = 40.0", "k = -1.0"))
    with pytest.raises(ConfigError, match=r"^fields\.S\.k must be in \[0\.0, 500\.0\], got -1"):
        load_paradigm(path)
    path.write_text(SPRING_PARADIGM.replace("k = 40.0", "kk = 1.0"))
    with pytest.raises(ConfigError, match=r"^fields\.S\.kk: unknown key \(known: k, rest, type\)"):
        load_paradigm(path)
    path.write_text(SPRING_PARADIGM.replace('type = "spring"\nk = 40.0', 'type = "sprung"'))
    with pytest.raises(ConfigError, match=r"fields\.S\.type: expected one of viscous, curl, "
                       r"position, object, spring"):
        load_paradigm(path)


def test_the_contract_version_is_exported_and_documented():
    assert isinstance(motorlearn.__contract_version__, int)
    assert "contract" in (motorlearn.__getattr__.__doc__ or "")
    assert textwrap.dedent(plugins.__doc__ or "").count("motorlearn.models") >= 1
