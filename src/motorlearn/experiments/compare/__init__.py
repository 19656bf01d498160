"""`motorlearn compare`: LWPR against MOSAIC, HMM-MOSAIC and a global network on the same arm.

For every architecture and seed:

* **sequential**: the paper's protocol (object 1 → 2 → 3 → force field, then retention),
  :func:`motorlearn.experiments.protocol.run_sequential_protocol` with a model factory;
* **interleaved**: training movements in which the object switches during the movement
  (dwell times uniform in ``interleaved.dwell``, never the same object twice in a row), the
  regime HMM-MOSAIC was designed for; then each object's held-out evaluation movement with the
  base gains (PD + model nMSE per object, the same metric as the sequential protocol);
* **switching test**: a held-out movement with unannounced object changes, no learning:
  tracking error (acceleration nMSE) in the ``switching.window`` after each change, and how
  the selection follows: for the modular architectures, whether the module assigned to the
  new object (the module most responsible in that object's evaluation movement) has the largest
  responsibility ``window`` after the change, the fraction of the window it has it, and the
  latency until it first has it. For LWPR the "selection" is the force-driven change of its
  active receptive fields: each RF is owned by the object in whose evaluation movement it was
  most often the most active RF (eq. 2.2, first output), and the selection at a step is the
  owner of the most active RF. For another model with a ``diagnostics()`` vector, the latency
  of the first change of that vector.
  The test runs after interleaved training and, for HMM-MOSAIC, also after sequential training.

Outputs (written atomically into ``--out``): comparison.json, comparison.md,
fig_retention.png, fig_responsibilities.png, fig_learning_curves.png.

The package: :mod:`.config` (the schema of compare.toml), :mod:`.protocols` (the interleaved
protocol, the switching test, one job), :mod:`.summary` (statistics over seeds and the
comparison's claims), :mod:`.report` (comparison.md), :mod:`.figures`, :mod:`.run` (the jobs
in processes, the outputs, the command line). The architectures come from
:mod:`motorlearn.experiments.architectures`.
"""

from __future__ import annotations

from motorlearn.experiments.architectures import ARCHITECTURES
from motorlearn.experiments.compare.config import (
    DEFAULT_COMPARE_CONFIG,
    CompareConfig,
    CompareConfigError,
    InterleavedConfig,
    SwitchingConfig,
    compare_config_from_dict,
    load_compare_config,
    make_model,
)
from motorlearn.experiments.compare.protocols import (
    OBJECTS,
    _schedule,
    interleaved_protocol,
    run_job,
    run_switching_movement,
    switching_test,
)
from motorlearn.experiments.compare.report import failures_markdown, write_markdown
from motorlearn.experiments.compare.run import (
    COMPARE_OUTPUTS,
    collect_failures,
    failures_message,
    run_compare,
    run_from_cli,
)
from motorlearn.experiments.compare.summary import summarise

__all__ = [
    "ARCHITECTURES",
    "COMPARE_OUTPUTS",
    "DEFAULT_COMPARE_CONFIG",
    "OBJECTS",
    "CompareConfig",
    "CompareConfigError",
    "InterleavedConfig",
    "SwitchingConfig",
    "_schedule",
    "collect_failures",
    "compare_config_from_dict",
    "failures_markdown",
    "failures_message",
    "interleaved_protocol",
    "load_compare_config",
    "make_model",
    "run_compare",
    "run_from_cli",
    "run_job",
    "run_switching_movement",
    "summarise",
    "switching_test",
    "write_markdown",
]
