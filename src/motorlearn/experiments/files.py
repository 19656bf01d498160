"""Output files written whole or not at all (:mod:`motorlearn.outputs`), and matplotlib
figures written the same way."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from motorlearn.outputs import atomic_write, atomic_write_text

__all__ = ["atomic_savefig", "atomic_write", "atomic_write_text"]


def atomic_savefig(fig: Any, path: Path, **savefig_kwargs: Any) -> None:
    """Save a matplotlib figure as PNG (110 dpi unless ``savefig_kwargs`` say otherwise) atomically."""
    atomic_write(path, lambda tmp: fig.savefig(tmp, **{"dpi": 110, "format": "png", **savefig_kwargs}),
                 suffix=".png")
