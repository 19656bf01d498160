"""Typed results of the protocol: the set-up it simulates and what it measures.

Frozen dataclasses, read by attribute (a renamed field fails when the module is imported or
type-checked, not after minutes of simulation); ``to_dict()`` gives the JSON document
(``results.json``'s keys). :class:`ProtocolResult` is extensible: an analysis that adds a
measurement (e.g. a retention matrix) returns ``result.with_extras(name=value)``, and
``to_dict()`` writes each extra under its name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["FieldRow", "ObjectRow", "ProtocolResult", "ReachResult", "Setup", "Timing"]


def _plain(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if dataclasses.is_dataclass(v) and hasattr(v, "to_dict"):
        return v.to_dict()
    return v


@dataclass(frozen=True)
class Setup:
    """Arm, environments, controller and desired trajectories of the protocol (no simulation).

    ``objects`` the three objects (Table 1), ``field`` the curl field (eq. 3.2), ``base`` the
    base PD controller (eq. 3.6), ``train`` / ``eval`` three OU trajectories each (eq. 3.3),
    ``reach`` the minimum-jerk reach (eq. 3.4) from ``reach_start`` to ``reach_end`` [m];
    the trajectories depend only on ``seed``.
    """

    arm: Any
    objects: tuple[Any, ...]
    field: Any
    base: Any
    train: tuple[Any, ...]
    eval: tuple[Any, ...]
    reach: Any
    reach_start: np.ndarray
    reach_end: np.ndarray
    seed: int

    def trajectories(self, which: str) -> tuple[Any, ...]:
        """``train`` or ``eval`` by name (the protocol's ``objects.evaluate_on``)."""
        if which not in ("train", "eval"):
            raise ValueError(f"which: expected 'train' or 'eval', got {which!r}")
        return self.train if which == "train" else self.eval

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable description (trajectories by duration and length)."""

        def traj(tr: Any) -> dict[str, Any]:
            return {"n_steps": len(tr), "duration_s": float(tr.t[-1] - tr.t[0])}

        return {
            "arm": self.arm.to_dict(), "objects": [e.to_dict() for e in self.objects],
            "field": self.field.to_dict(), "base": self.base.to_dict(),
            "train": [traj(t) for t in self.train], "eval": [traj(t) for t in self.eval],
            "reach": traj(self.reach), "reach_start": self.reach_start.tolist(),
            "reach_end": self.reach_end.tolist(), "seed": self.seed,
        }


@dataclass(frozen=True)
class ObjectRow:
    """Table 3's row of one object: acceleration nMSE with PD alone (``pd``), PD + model after
    its session (``pd_im``) and after the force field (``after_ff``), ``delta`` = after_ff −
    pd_im, PD alone with the session's training gains; ``other`` the same numbers on the other
    trajectory (``held_out`` or ``training``, named by ``other_key``)."""

    pd: float
    pd_im: float
    after_ff: float
    delta: float
    pd_training_gains: float
    other_key: str
    other: Mapping[str, float]

    def to_dict(self) -> dict[str, Any]:
        return {"pd": self.pd, self.other_key: dict(self.other),
                "pd_training_gains": self.pd_training_gains, "pd_im": self.pd_im,
                "after_ff": self.after_ff, "delta": self.delta}


@dataclass(frozen=True)
class FieldRow:
    """Table 3's force-field row: hand-position nMSE with PD alone and PD + model."""

    pd: float
    pd_im: float

    def to_dict(self) -> dict[str, Any]:
        return {"pd": self.pd, "pd_im": self.pd_im}


@dataclass(frozen=True)
class ReachResult:
    """The force-field reach: the hook before and after learning [m], per trial, and in the
    null field."""

    start_m: list[float]
    end_m: list[float]
    pd_max_perpendicular_m: float
    pd_signed_max_perpendicular_m: float
    pd_hook_clockwise: bool
    trained_max_perpendicular_m: float
    max_perpendicular_by_trial_m: list[float]
    position_nmse_by_trial: list[float]
    null_field_pd_position_nmse: float
    null_field_pd_im_position_nmse: float
    pd_endpoint_error_m: float

    def to_dict(self) -> dict[str, Any]:
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class Timing:
    """Wall time [s] of the whole protocol, simulated and wall time per kind of movement
    (``learning``, ``evaluation``) and their ratio (the real-time factor)."""

    wall_s: float
    simulated_s: Mapping[str, float]
    wall_by_kind_s: Mapping[str, float]

    @property
    def real_time_factor(self) -> dict[str, float | None]:
        return {k: (self.simulated_s[k] / self.wall_by_kind_s[k]
                    if self.wall_by_kind_s[k] > 0 else None) for k in self.simulated_s}

    def to_dict(self) -> dict[str, Any]:
        return {"wall_s": self.wall_s, "simulated_s": dict(self.simulated_s),
                "wall_by_kind_s": dict(self.wall_by_kind_s),
                "real_time_factor": self.real_time_factor}


@dataclass(frozen=True)
class ProtocolResult:
    """What the sequential protocol measured (section 3.3, Table 3).

    ``objects`` the three :class:`ObjectRow` (object1-3), ``force_field`` its
    :class:`FieldRow`; ``n_rfs`` the final RFs per output (None for a model without RFs),
    ``size`` and ``size_by_session`` the model size; ``reach`` the :class:`ReachResult`;
    ``curves`` per task the nMSE per epoch / trial; ``records`` the movement records the
    figures draw (not in ``to_dict``); ``session_variances`` eq. 3.5's σ² (LWPR); ``timing``;
    ``retention_matrix`` every task evaluated with learning off after every session, with
    backward transfer (:mod:`motorlearn.experiments.retention`); ``model`` and ``model_arm``
    the trained model and the arm, for diagnoses (not in ``to_dict``); ``extras`` further
    measurements by name (see the module docstring).
    """

    seed: int
    objects: Mapping[str, ObjectRow]
    force_field: FieldRow
    n_rfs: list[int] | None
    size: int
    size_by_session: Mapping[str, Any]
    reach: ReachResult
    curves: Mapping[str, Any]
    records: Mapping[str, Any] = field(repr=False)
    session_variances: list[list[float]] | None
    timing: Timing
    retention_matrix: Mapping[str, Any] | None = None
    model: Any = field(default=None, repr=False, compare=False)
    model_arm: Any = field(default=None, repr=False, compare=False)
    extras: Mapping[str, Any] = field(default_factory=dict)

    @property
    def table3(self) -> dict[str, Any]:
        """Table 3 as a dict (object1-3 and force_field rows), as in ``results.json``."""
        return {**{k: r.to_dict() for k, r in self.objects.items()},
                "force_field": self.force_field.to_dict()}

    def with_extras(self, **extras: Any) -> ProtocolResult:
        """A copy with further measurements (names must not shadow a field)."""
        clash = sorted(set(extras) & {f.name for f in dataclasses.fields(self)})
        if clash:
            raise ValueError(f"extras: {clash[0]!r} is a field of ProtocolResult")
        return dataclasses.replace(self, extras={**self.extras, **extras})

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of the result (no records; extras under their names)."""
        out = {
            "seed": self.seed, "table3": self.table3,
            "n_rfs": None if self.n_rfs is None else list(self.n_rfs), "size": self.size,
            "size_by_session": _plain(self.size_by_session), "reach": self.reach.to_dict(),
            "curves": _plain(self.curves), "session_variances": _plain(self.session_variances),
            "timing": self.timing.to_dict(),
        }
        if self.retention_matrix is not None:
            out["retention_matrix"] = _plain(self.retention_matrix)
        out.update({k: _plain(v) for k, v in self.extras.items()})
        return out
