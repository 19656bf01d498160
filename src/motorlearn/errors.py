"""The errors motorlearn raises by name, so that callers catch what they mean.

- :class:`ConfigError`: a configuration value was refused before anything ran; the
  message names the key (``section.key``) and the value.
- :class:`PlantDiverged`: the simulated arm left the finite numbers (a diverging closed
  loop, an unstable field or gains); raised by the plant and by the control loop, on the
  compiled and the Python path alike, at the first non-finite state.
- :class:`InfeasibleConfig` (a ``ConfigError``): valid values that cannot run here (unstable,
  too much memory, too long without ``--force``).
- :class:`OutputPathError`: an output path (a file option such as ``fit --out``) that must
  not be written: a device, FIFO, socket, folder, or a link to one.
- :class:`OutputFolderError` (an ``OutputPathError``), :class:`OutputFolderBusy`: ``--out``
  cannot take the run, or another run holds it.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = [
    "ConfigError",
    "InfeasibleConfig",
    "MotorlearnError",
    "OutputFolderBusy",
    "OutputFolderError",
    "OutputPathError",
    "PlantDiverged",
    "RunFailed",
    "check_keys",
    "unknown_key",
]


class MotorlearnError(Exception):
    """Base class of the errors motorlearn raises by name."""


class ConfigError(MotorlearnError, ValueError):
    """A configuration value was refused; the message names the key (``section.key``)."""


def unknown_key(where: str, key: str, known: Iterable[str], *, what: str = "key",
                error: type[Exception] = ConfigError) -> Exception:
    """The one-line error for ``key`` of table ``where`` ("" at the top level) that is not in
    ``known``: it names the full dotted key, lists the known ones and suggests the nearest
    (``lwpr.w_prun: unknown key (known: ...); did you mean 'w_prune'?``)."""
    names = sorted(known)
    full = f"{where}.{key}" if where else str(key)
    msg = f"{full}: unknown {what} (known: {', '.join(names)})"
    near = difflib.get_close_matches(str(key), names, n=1)
    if near:
        msg += f"; did you mean {near[0]!r}?"
    return error(msg)


def check_keys(where: str, given: Iterable[str], known: Iterable[str], *, what: str = "key",
               error: type[Exception] = ConfigError) -> None:
    """Raise :func:`unknown_key`'s error for the first (sorted) key of ``given`` not in
    ``known``."""
    known = set(known)
    unknown = sorted(set(given) - known)
    if unknown:
        raise unknown_key(where, unknown[0], known, what=what, error=error)


class PlantDiverged(MotorlearnError, RuntimeError):
    """The plant's state became non-finite.

    Attributes
    ----------
    step:
        Index of the control step at whose end the state was first non-finite (-1 if unknown).
    time:
        Simulated time of that step [s] (NaN if unknown).
    """

    def __init__(self, message: str, *, step: int = -1, time: float = float("nan")) -> None:
        super().__init__(message)
        self.step = int(step)
        self.time = float(time)


class InfeasibleConfig(ConfigError):
    """A valid configuration that cannot run here: an unstable PD loop, more memory than the
    machine has, or (refused unless ``--force``) a run estimated to take too long. The message
    names the key, the value and the estimate."""


class OutputPathError(MotorlearnError, ValueError):
    """An output path that must not be written (a device, FIFO, socket or folder where a file
    is to be written, or a link to one); the message names the option and the path. Raised
    before anything is computed, and again by the write itself."""


class OutputFolderError(OutputPathError):
    """``--out`` cannot receive a run (an existing file, an unwritable or foreign folder); the
    message names the path and why. Raised before anything is computed."""


class OutputFolderBusy(OutputFolderError):
    """Another run holds the output folder's lock; the message names the holder."""


class RunFailed(MotorlearnError, RuntimeError):
    """A run finished but some of its parts failed (e.g. `compare` runs that diverged); the
    message says which, why, and where the results were written."""
