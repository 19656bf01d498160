"""The package as users get it: a wheel holding the compiled core, installed into a fresh
virtual environment, runs a short reproduction from another directory with the configurations
it ships, and its first run is the same work as its second: nothing is compiled or cached at
run time (the installed package's files are the same before and after the first run).

The wheel is built without build isolation (setuptools and Cython are test dependencies) and
installed with --no-deps into a venv without pip whose site-packages reaches this
environment's dependencies through a .pth line (not its .pth files: the editable install of
this checkout stays invisible), so nothing is downloaded.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

from venvs import bare_venv

ROOT = Path(__file__).resolve().parents[1]
TINY = """seed = 4
[objects]
train_duration = 0.3
eval_duration = 0.3
n_epochs = 1
figure_window = [0.05, 0.25]
[force_field]
n_epochs = 1
reaches_per_epoch = 1
duration = 0.3
hold = 0.0
"""


def test_a_wheel_installed_in_a_fresh_venv_reproduces_from_another_directory(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(wheels), str(ROOT)], check=True, cwd=tmp_path,
                   capture_output=True, timeout=300)
    (wheel,) = wheels.glob("motorlearn-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    # every Cython module of the source tree is in the wheel compiled, and no C source is
    pyx = sorted(p.relative_to(ROOT / "src").with_suffix("").as_posix()
                 for p in (ROOT / "src" / "motorlearn").rglob("*.pyx"))
    assert pyx, "the source tree has no compiled core"
    compiled = {n.split(".")[0] for n in names if n.endswith(".so") or n.endswith(".pyd")}
    assert set(pyx) <= compiled, sorted(set(pyx) - compiled)
    assert not [n for n in names if n.endswith(".c")]
    env_dir = tmp_path / "venv"
    py, site = bare_venv(env_dir, "dependencies.pth", [sysconfig.get_paths()["purelib"]])
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    # --ignore-installed: the dependencies' site-packages holds this checkout's editable
    # install, which pip would otherwise take for the package already installed
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                    "--no-deps", "--no-index", "--ignore-installed", str(wheel)], check=True,
                   capture_output=True, timeout=300, env=env)
    work = tmp_path / "elsewhere"
    work.mkdir()
    (work / "tiny.toml").write_text(TINY)
    env.update(MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    # the installed package, not this checkout, and its shipped configuration
    where = subprocess.run(
        [str(py), "-c", "import motorlearn, json; from motorlearn.experiments.config import "
         "DEFAULT_CONFIG_PATH as p; print(json.dumps([motorlearn.__file__, str(p)]))"],
        cwd=work, env=env, capture_output=True, text=True)
    assert where.returncode == 0, where.stderr[-2000:]
    pkg, cfg_path = json.loads(where.stdout)
    assert pkg.startswith(str(site)) and cfg_path.startswith(str(site))
    shipped = tomllib.loads(Path(cfg_path).read_text())
    assert shipped == tomllib.loads((ROOT / "configs" / "lonini2009.toml").read_text())
    installed = Path(pkg).parent

    def files() -> dict[str, tuple[int, int]]:
        return {str(p.relative_to(installed)): (p.stat().st_size, p.stat().st_mtime_ns)
                for p in installed.rglob("*") if p.is_file()}

    before = files()
    results = []
    for out in ("first", "second"):
        run = subprocess.run([str(env_dir / "bin" / "motorlearn"), "reproduce", "--config",
                              "tiny.toml", "--out", out, "--quiet"], cwd=work, env=env,
                             capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr[-2000:]
        if out == "first":
            assert files() == before  # nothing compiled or cached into the package
        results.append(json.loads((work / out / "results.json").read_text()))
    # report.md ends with the notes the wheel ships as package data
    assert "### Findings" in (work / "first" / "report.md").read_text(encoding="utf-8")
    res = results[0]
    assert res["seed"] == 4 and res["table3"]["object1"]["pd"] > 0
    assert res["config"]["lwpr"] == shipped["lwpr"] | res["config"]["lwpr"]
    assert res["table3"] == results[1]["table3"]
