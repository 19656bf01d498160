"""A bare virtual environment for the installation tests: no pip of its own (this
environment's pip installs into it with ``--python``), its site-packages reaching the given
folders through one .pth file, so that nothing is downloaded."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def bare_venv(env_dir: Path, pth_name: str, reach: list[str]) -> tuple[Path, Path]:
    """A venv at ``env_dir`` whose ``pth_name`` lists ``reach``; its (python, site-packages)."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True,
                   timeout=120)
    py = env_dir / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                                "['purelib'])"], check=True, capture_output=True, text=True)
                .stdout.strip())
    (site / pth_name).write_text("".join(f"{p}\n" for p in reach))
    return py, site
