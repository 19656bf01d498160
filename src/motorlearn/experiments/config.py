"""The reproduction's configuration: ``configs/lonini2009.toml`` → validated frozen dataclasses.

Every parameter of the reproduction of Lonini et al. (2009) lives here, with the same default in
this module and in ``configs/lonini2009.toml`` (a test checks that they are identical). Where the
paper is silent, the docstring of the field says what was chosen and why.

:func:`load_config` refuses, before anything runs, unknown keys, wrong types, non-positive
durations, indefinite PD gains and a workspace the arm cannot reach, with a :class:`ConfigError`
(a ``ValueError``) whose message names the offending key, e.g. ``objects.train_duration``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from motorlearn.control.pd import GAIN_CONSTRAINT
from motorlearn.errors import ConfigError, check_keys
from motorlearn.simulation.integrators import METHOD_CONSTRAINT

__all__ = [
    "DEFAULT_CONFIG_PATH",
    "ArmConfig",
    "Config",
    "ConfigError",
    "ControllerConfig",
    "FELConfig",
    "ForceFieldConfig",
    "LWPRConfig",
    "MetricsConfig",
    "NormalisationConfig",
    "ObjectsConfig",
    "SimulationConfig",
    "config_from_dict",
    "config_to_dict",
    "load_config",
    "read_toml",
]

DEFAULT_CONFIG_PATH = Path(str(resources.files("motorlearn") / "configs" / "lonini2009.toml"))
"""The shipped default configuration (package data, ``motorlearn/configs/``; the repository's
``configs/`` links to it)."""

Pair = tuple[float, float]
Matrix2 = tuple[tuple[float, float], tuple[float, float]]



@dataclass(frozen=True)
class ArmConfig:
    """The two-link arm (eq. 2.1)."""

    preset: str = "shadmehr1994"
    """Segment parameters: ``shadmehr1994`` (default; the arm of the force-field experiment the
    paper reproduces) or ``motornet``. The paper does not give its arm's parameters."""
    shoulder: Pair = (0.0, 0.0)
    """Shoulder position [m]; x to the right, y forward (away from the body)."""


@dataclass(frozen=True)
class SimulationConfig:
    """Time step and integrator (the paper is silent on both)."""

    dt: float = 0.001
    """Control and integration step [s]: 1 kHz, torque held constant over a step."""
    method: str = "rk4"
    """Fixed-step integrator of the plant: ``rk4`` (classical Runge-Kutta, 4th order)."""
    substeps: int = 1
    """Integrator sub-steps per control step."""
    force_filter_tau: float = 0.0
    """First-order low-pass filter of the measured force before the model sees it [s]
    (0: the raw force, as the paper describes)."""
    force_delay: float = 0.0
    """Sensory delay of the force input [s] (0: none, as the paper describes)."""


@dataclass(frozen=True)
class NormalisationConfig:
    """Table 2: physical ranges mapped to [-1, 1] by (v - mid) / half-range for LWPR."""

    x: Pair = (-0.25, 0.25)
    """Desired hand x [m]."""
    y: Pair = (0.0, 0.6)
    """Desired hand y [m]."""
    xd: Pair = (-2.0, 2.0)
    """Desired hand velocity x [m/s]."""
    yd: Pair = (-2.0, 2.0)
    """Desired hand velocity y [m/s]."""
    xdd: Pair = (-3.0, 3.0)
    """Desired hand acceleration x [m/s²] (Table 2 prints the unit as m/s)."""
    ydd: Pair = (-3.0, 3.0)
    """Desired hand acceleration y [m/s²]."""
    fx: Pair = (-18.0, 18.0)
    """Interaction force x [N]. Table 2 prints [-10, 10] N. The measured force contains the
    object's inertial force M p̈ (up to 24 N for object 3), collinear with the desired
    acceleration; LWPR's PLS splits the inertia between the two inputs by their normalised
    variances, and the share carried by F is the gain of the one-step loop τ̂ → p̈ → F → τ̂.
    With ±10 N that gain nears 1 for objects 2 and 3 and learning diverges; with ±30 N the
    local models explain inertia by the desired acceleration and object 1 is not retained
    after objects 2-3 (``experiments/report_notes.md``, findings 2-3). ±18 N is the
    compromise (choice)."""
    fy: Pair = (-18.0, 18.0)
    """Interaction force y [N] (see ``fx``)."""
    tau_shoulder: Pair = (-10.0, 10.0)
    """Shoulder torque [N·m]."""
    tau_elbow: Pair = (-10.0, 10.0)
    """Elbow torque [N·m]."""

    def input_ranges(self) -> np.ndarray:
        """(8, 2) [low, high] of the eight inputs in the paper's order."""
        return np.array([self.x, self.y, self.xd, self.yd, self.xdd, self.ydd, self.fx, self.fy])

    def output_ranges(self) -> np.ndarray:
        """(2, 2) [low, high] of the two torques."""
        return np.array([self.tau_shoulder, self.tau_elbow])


@dataclass(frozen=True)
class ControllerConfig:
    """The joint-space PD controller (eqs. 3.6-3.7)."""

    gains: str = "lonini2009_stable"
    """Named gain preset of ``motorlearn.control.GAIN_PRESETS``. The printed eq. 3.7 gains
    (``printed_eq_3_7``) are indefinite and refused. Default: the printed matrices with the
    off-diagonals divided by 10 (K_p = [[20, 4], [4, 50]] N·m/rad, K_d = [[2, 0.4], [0.4, 5]]
    N·m·s/rad), the closest positive-definite reading (a dropped decimal point). Ignored when
    ``Kp`` and ``Kd`` are both given."""
    Kp: Matrix2 | None = None
    """Explicit proportional gain [N·m/rad] (overrides ``gains``)."""
    Kd: Matrix2 | None = None
    """Explicit derivative gain [N·m·s/rad] (overrides ``gains``)."""
    object_gain_scale: tuple[float, float, float] = (1.0, 2.0, 4.0)
    """Gain factor while training with objects 1, 2, 3 (paper: ×1, ×2, ×4)."""
    field_gain_scale: float = 1.0
    """Gain factor while training in the force field (paper: the base gains)."""
    eval_gain_scale: float = 1.0
    """Gain factor of every evaluation, PD alone and PD + model (paper: base values after
    learning)."""


@dataclass(frozen=True)
class ObjectsConfig:
    """The three objects of Table 1 (eq. 3.1) and their Ornstein-Uhlenbeck trajectories (eq. 3.3)."""

    mass: tuple[float, float, float] = (1.0, 5.0, 8.0)
    """M of objects 1-3 [kg] (Table 1), equal on x and y."""
    damping: tuple[float, float, float] = (2.0, 7.0, 3.0)
    """B of objects 1-3 [N·s/m] (Table 1)."""
    stiffness: tuple[float, float, float] = (8.0, 4.0, 1.0)
    """K of objects 1-3 [N/m] (Table 1)."""
    rest: Pair = (0.0, 0.35)
    """Spring rest point p0 [m] (eq. 3.1 writes K p; p = 0 is not stated). Chosen: the centre of
    the OU workspace, so the spring force is centred on zero like the velocities."""
    centre: Pair = (0.0, 0.35)
    """Centre of the OU trajectories [m]: 35 cm in front of the shoulder, inside Table 2's
    workspace and well away from the elbow singularity."""
    half_width: Pair = (0.15, 0.15)
    """Half-extent of the box the OU hand position must stay in [m] (x, y)."""
    rho: float = 10.0
    """OU mean-reversion rate ρ of the desired acceleration [1/s] (eq. 3.3)."""
    sigma: float = 4.0
    """OU diffusion σ of the desired acceleration [m/s^2.5] (eq. 3.3); stationary std σ/√(2ρ)."""
    mu: float = 0.0
    """OU mean μ of the desired acceleration [m/s²] (eq. 3.3)."""
    tether_stiffness: float = 16.0
    """Keeps the desired position in the workspace: a_d = a_OU − k_p (p − centre) − k_v v [1/s²]."""
    tether_damping: float = 8.0
    """Velocity tether k_v [1/s] (see ``tether_stiffness``)."""
    train_duration: float = 20.0
    """Desired trajectory of one training epoch [s] (the same trajectory every epoch)."""
    eval_duration: float = 10.0
    """Held-out evaluation trajectory per object [s] (a different OU sample than training)."""
    n_epochs: int = 5
    """Training epochs per object (paper: at most 5)."""
    evaluate_on: str = "training"
    """Trajectory of the Table 3 object numbers: ``training`` (the session's training
    trajectory, learning off, base gains: the paper's Fig. 3 shows "the training results") or
    ``held_out`` (a different OU sample). The other one is reported too."""
    figure_window: Pair = (2.0, 2.6)
    """Time window [s] of the evaluation movement shown in Figs. 3 and 5 (the paper shows 0.6 s)."""


@dataclass(frozen=True)
class ForceFieldConfig:
    """The curl field (eq. 3.2) and the minimum-jerk reach (eq. 3.4)."""

    B_c: float = 40.0
    """Curl coefficient [N·s/m], clockwise (eq. 3.2)."""
    start: Pair = (0.0, 0.35)
    """Start of the reach [m] (not stated in the paper): the objects' centre."""
    direction_deg: float = 90.0
    """Reach direction [deg] from +x: 90 = straight forward, away from the body."""
    distance: float = 0.2
    """Reach length [m] (paper: 20 cm)."""
    duration: float = 1.2
    """Reach duration [s] (paper: 1.2 s)."""
    hold: float = 0.0
    """Time held at the target after the reach [s], included in nMSE and deviation."""
    n_epochs: int = 5
    """Training epochs in the field (paper: at most 5)."""
    reaches_per_epoch: int = 3
    """Reaches per force-field epoch (not stated in the paper); one reach = one trial, so the
    session has ``n_epochs * reaches_per_epoch`` trials. An OU epoch is 20 s of movement, a
    reach 1.2 s. 15 reaches (18 s of movement) is the default because the trained hook is then
    below 2 mm at the tuning seeds, which 5 reaches are not: ``benchmarks/reproduce_bench.py
    --seeds`` measures the claims per seed (``experiments/report_notes.md``, finding 4)."""
    session_inputs: str = "desired"
    """Inputs whose variances give eq. 3.5's σ² for the force-field session: ``desired`` (the
    desired reach plus the force the field would exert along it, F = B v_d: the data the
    session is meant to learn) or ``pd_reach`` (the inputs measured on the reach under PD
    alone, whose hook gives wide RFs). ``desired`` gives the narrower RFs and the more new RFs
    in the field (``experiments/report_notes.md``, finding 4)."""


@dataclass(frozen=True)
class LWPRConfig:
    """The LWPR inverse model: 8 inputs → 2 torques (section 2, eqs. 2.2-2.4, 3.5)."""

    w_gen: float = 0.1
    """A new RF when no activation exceeds w_gen (paper: 0.1)."""
    h: float = 0.5
    """init_D = h·diag(1/σ²) at the start of every session (eq. 3.5; paper: 0.5). It applies to
    the RFs created from then on (the reference library's init_D semantics); existing RFs keep
    their learned metric, which is what retention needs."""
    variance_floor: float = 1e-3
    """Floor of σ² (normalised units) in eq. 3.5, for inputs that barely vary in a session
    (e.g. x in a straight forward reach)."""
    force_metric: str = "session"
    """σ² of the force inputs (F_x, F_y) in eq. 3.5: ``session`` (that session's, as printed)
    or ``narrowest`` (the smallest over the sessions so far). Read per session, eq. 3.5 makes a
    heavy object's RFs as wide in F as its own force spread, several times a light object's
    whole force range, so that they answer on the light object's inputs; ``narrowest`` keeps
    every later session's RFs as narrow in F as the lightest object's. ``narrowest`` retains
    object 1 worse than the default, with several times the RFs, and fails the field's claims:
    the heavy objects' RFs near F ≈ 0 still answer on object 1, and narrowed in F their local
    models learn less of the force's effect (``experiments/report_notes.md``, finding 7). Default: as printed."""
    force_sigma_max: float = 0.0
    """Upper bound of σ of the force inputs in eq. 3.5 [N] (0: none): a fixed force scale
    beyond which no session's RFs are wider in F. A cap retains object 1 worse than none and
    multiplies the RFs; with an update cutoff of 0.1 it retains better but fails the field's
    claims (``experiments/report_notes.md``, finding 7). Default: no cap."""
    init_alpha: float = 50.0
    """Learning rate of the distance metric (reference default)."""
    update_D: bool = False
    """Adapt the distance metric by gradient descent (reference default: on). Off: the paper
    defines the metric by eq. 3.5 and mentions no adaptation, and with it on the metrics drift
    under feedback-error learning's non-stationary targets (retention and the held-out
    evaluations of object 3 become unstable)."""
    diag_only: bool = True
    """Diagonal distance metric (eq. 3.5 is diagonal)."""
    meta: bool = False
    """Meta learning of the metric's learning rate (reference default: off)."""
    penalty: float = 1e-6
    """Smoothness penalty γ of the metric's cost (reference default)."""
    init_lambda: float = 0.99
    """Initial forgetting factor (reference default 0.999). With one update every 10 ms an RF
    then remembers about 1 s of its own data, so it follows the feedback-error targets as the
    error shrinks; with 0.999 the first, large-error trials of the force field dominate for
    tens of trials and the hook plateaus near 1 cm. With ``forget_by_activation`` it is
    per unit of activation (0.97 gives an RF at w ≈ 1/3 about the same memory)."""
    final_lambda: float = 0.99999
    """Final forgetting factor (reference default)."""
    tau_lambda: float = 0.9999
    """Annealing rate of the forgetting factor (reference default)."""
    w_prune: float = 1.0
    """Pruning threshold (1.0: pruning never fires, as in the reference C code)."""
    add_threshold: float = 0.5
    """A PLS projection is added to an RF's local model when its error with the projections it
    has falls below this fraction of its error with one fewer (reference default 0.5). Within
    one session the force input is nearly collinear with the desired acceleration, so a local
    model with few projections splits the object's inertia between the two; more projections
    (0.95) bring the heavy objects' ∂τ̂/∂F close to the arm's Jᵀ but do not keep object 1
    (``experiments/report_notes.md``, finding 8)."""
    forget_by_activation: bool = False
    """Discount an RF's statistics by λ^w at activation w instead of λ (this library's option;
    the reference discounts by λ whatever the activation), so that an RF remembers about
    1/(1−λ) samples' worth of its own data however often a later session's data reach it at a
    low activation. Off by default: with λ = 0.97 it lowers object 1's ratio after the field /
    after its session only because that session ends worse, leaves what is left after the
    field as it is, and fails the field's trained-hook claim at most held-out seeds
    (``experiments/report_notes.md``, finding 6)."""
    update_cutoff: float = 0.001
    """An RF is updated by a sample only when its activation exceeds this (the reference
    library fixes it at 0.001). Every update multiplies an RF's statistics by λ whatever its
    activation, so an RF that a later session's data reach at w ≈ 0.01 forgets its own
    session within a few hundred updates while learning next to nothing of the new one."""
    kernel: str = "gaussian"
    """RF kernel (eq. 2.2: Gaussian)."""


@dataclass(frozen=True)
class FELConfig:
    """Feedback-error learning (eq. 2.5)."""

    update_period: int = 10
    """Train LWPR on one sample every ``update_period`` control steps (the paper does not give
    its update rate). With an update at every 1 ms step the network, which fits recent
    samples almost exactly, adds τ_FB(t) to τ̂ at the next step: an integral action of gain
    K_p/dt on top of the PD loop, far beyond the PD's stability limit (K_i < K_p K_d / I), and
    learning diverges. Updating every 10 ms (100 Hz) makes the learning slower than
    the feedback loop, as feedback-error learning requires, and is 10× cheaper."""
    field_update_period: int = 18
    """``update_period`` during the force-field session (the objects use ``update_period``).
    The field is learned from 1.2 s reaches whose force input F is produced by the hand's own
    deviation, and the trial-to-trial sequence is sensitive to the update rate. 18 is the
    value at which the claims hold at the tuning seeds; ``benchmarks/reproduce_bench.py
    --seeds`` measures them per seed, and ``experiments/report_notes.md`` (finding 4) how fragile that is."""


@dataclass(frozen=True)
class MetricsConfig:
    """What each nMSE is computed on (the paper: MSE / variance of the target values)."""

    object_axes: str = "xy"
    """Objects: tracking of the desired hand acceleration, pooled over ``xy`` (default: both axes
    act in the task) or ``x`` only (as plotted in Fig. 3)."""


@dataclass(frozen=True)
class Config:
    """The whole reproduction. Build with :func:`load_config`."""

    seed: int = 2009
    """Seed of every random draw (OU trajectories); ``--seed`` overrides it."""
    arm: ArmConfig = field(default_factory=ArmConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    normalisation: NormalisationConfig = field(default_factory=NormalisationConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    objects: ObjectsConfig = field(default_factory=ObjectsConfig)
    force_field: ForceFieldConfig = field(default_factory=ForceFieldConfig)
    lwpr: LWPRConfig = field(default_factory=LWPRConfig)
    fel: FELConfig = field(default_factory=FELConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)

    def with_seed(self, seed: int | None) -> Config:
        """A copy with ``seed`` replaced (unchanged when None)."""
        if seed is None:
            return self
        _check_int("seed", seed, minimum=0)
        return dataclasses.replace(self, seed=int(seed))


# --------------------------------------------------------------------------- parsing

_SECTIONS = {f.name: f for f in dataclasses.fields(Config) if f.name != "seed"}


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _coerce(key: str, value: Any, tp: Any) -> Any:
    """Convert a TOML value to the annotated type, or raise ConfigError naming ``key``."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(key, value, inner[0])
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{key}: expected a finite number, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple) or len(value) != len(args):
            raise ConfigError(f"{key}: expected a list of {len(args)} values, got {value!r}")
        return tuple(_coerce(f"{key}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args, strict=True)))
    raise ConfigError(f"{key}: unsupported type {_type_name(tp)}")  # pragma: no cover


def _parse_section(name: str, cls: type, table: Any) -> Any:
    if not isinstance(table, dict):
        raise ConfigError(f"{name}: expected a table [{name}], got {table!r}")
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    check_keys(name, table, known)
    kwargs = {k: _coerce(f"{name}.{k}", v, hints[k]) for k, v in table.items()}
    return cls(**kwargs)


def config_from_dict(data: dict[str, Any]) -> Config:
    """Build and validate a :class:`Config` from a TOML-like dict (missing keys take defaults)."""
    if not isinstance(data, dict):
        raise ConfigError(f"configuration: expected a table, got {data!r}")
    check_keys("", data, {"seed", *_SECTIONS})
    kwargs: dict[str, Any] = {}
    if "seed" in data:
        kwargs["seed"] = _coerce("seed", data["seed"], int)
    hints = typing.get_type_hints(Config)
    for name in _SECTIONS:
        if name in data:
            kwargs[name] = _parse_section(name, hints[name], data[name])
    cfg = Config(**kwargs)
    validate(cfg)
    return cfg


MAX_CONFIG_BYTES = 16 * 2**20
"""A configuration file larger than this is refused (``/dev/zero`` would never end)."""


def read_toml(path: str | Path, *, what: str = "config") -> dict[str, Any]:
    """The table of a TOML file; ConfigError (``{what}: ...``, default ``config``) for a file
    that cannot be read, is larger than 16 MiB, is not UTF-8, starts with a byte-order mark
    or is not valid TOML."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{what}: cannot read {str(p)!r}: {exc.strerror or exc}") from None
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{what}: {str(p)!r} is larger than {MAX_CONFIG_BYTES // 2**20} MiB; "
                          "not a configuration file")
    if raw.startswith(b"\xef\xbb\xbf"):
        raise ConfigError(f"{what}: {str(p)!r} starts with a byte-order mark (BOM), which TOML "
                          "does not allow; save it as UTF-8 without BOM")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what}: {str(p)!r} is not UTF-8 text (byte "
                          f"0x{exc.object[exc.start]:02x} at offset {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{what}: {str(p)!r} is not valid TOML: {exc}") from None


def load_config(path: str | Path | None = None, *, seed: int | None = None) -> Config:
    """Read and validate a TOML configuration (the default file when ``path`` is None).

    ``seed`` overrides the file's seed. Raises :class:`ConfigError` naming the key on any
    refusal, and ``ConfigError`` too for a missing or unparsable file.
    """
    p = DEFAULT_CONFIG_PATH if path is None else Path(path)
    data = read_toml(p)
    return config_from_dict(data).with_seed(seed)


def config_to_dict(cfg: Config) -> dict[str, Any]:
    """JSON/TOML-serialisable dict of the whole configuration (tuples become lists)."""

    def conv(v: Any) -> Any:
        if isinstance(v, tuple | list):
            return [conv(x) for x in v]
        return v

    out: dict[str, Any] = {"seed": cfg.seed}
    for name in _SECTIONS:
        sec = getattr(cfg, name)
        out[name] = {
            f.name: conv(getattr(sec, f.name))
            for f in dataclasses.fields(sec)
            if getattr(sec, f.name) is not None
        }
    return out


# --------------------------------------------------------------------------- validation


def _check_int(key: str, v: int, *, minimum: int) -> None:
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < minimum:
        raise ConfigError(f"{key}: expected an integer >= {minimum}, got {v!r}")


def _positive(key: str, v: float) -> None:
    if not v > 0.0:
        raise ConfigError(f"{key}: must be > 0, got {v!r}")


def _nonneg(key: str, v: float) -> None:
    if not v >= 0.0:
        raise ConfigError(f"{key}: must be >= 0, got {v!r}")


def _choice(key: str, v: str, choices: tuple[str, ...]) -> None:
    if v not in choices:
        raise ConfigError(f"{key}: expected one of {', '.join(choices)}, got {v!r}")


def _check_gain(key: str, m: np.ndarray) -> None:
    _declared(key, GAIN_CONSTRAINT, m, label="K_p" if key.endswith("Kp)") else
              ("K_d" if key.endswith("Kd)") else None))


def _declared(key: str, constraint: Any, value: Any, label: str | None = None,
              **dims: Any) -> Any:
    """``value`` checked by its declared constraint (the message calls it ``label``, by default
    the last part of ``key``); ConfigError naming ``key`` otherwise."""
    try:
        return constraint.check(label or key.rsplit(".", 1)[-1], value, **dims)
    except ValueError as exc:
        raise ConfigError(f"{key}: {exc}") from None


def _check_lwpr(lw: LWPRConfig) -> None:
    """Every field of [lwpr] by the constraint its model declares: LWPR's hyper-parameters
    (``motorlearn.lwpr.parameters.PARAMETERS``) and the inverse model's own (eq. 3.5's h and
    the variance floor, ``motorlearn.learning.lwpr_parameters.PARAMETERS``)."""
    from motorlearn.learning.lwpr_parameters import PARAMETERS as MODEL
    from motorlearn.lwpr.parameters import PARAMETERS as LWPR

    for f in dataclasses.fields(lw):
        v = getattr(lw, f.name)
        if f.name in LWPR:
            _declared(f"lwpr.{f.name}", LWPR[f.name].constraint, v,
                      **({"n": 8, "diag_only": lw.diag_only}
                         if f.name in ("init_D", "init_alpha") else {}))
        else:
            _declared(f"lwpr.{f.name}", MODEL[f.name].constraint, v)


def resolve_gains(ctrl: ControllerConfig) -> tuple[np.ndarray, np.ndarray]:
    """The base (K_p, K_d) of eq. 3.6 [N·m/rad, N·m·s/rad] named by the controller config."""
    if (ctrl.Kp is None) != (ctrl.Kd is None):
        missing = "controller.Kd" if ctrl.Kd is None else "controller.Kp"
        raise ConfigError(f"{missing}: give both controller.Kp and controller.Kd, or neither")
    if ctrl.Kp is not None and ctrl.Kd is not None:
        kp, kd = np.array(ctrl.Kp, dtype=float), np.array(ctrl.Kd, dtype=float)
        _check_gain("controller.Kp", kp)
        _check_gain("controller.Kd", kd)
        return kp, kd
    from motorlearn.control import GAIN_PRESETS

    if ctrl.gains not in GAIN_PRESETS:
        raise ConfigError(
            f"controller.gains: unknown preset {ctrl.gains!r} "
            f"(known: {', '.join(sorted(GAIN_PRESETS))})"
        )
    preset = GAIN_PRESETS[ctrl.gains]
    kp, kd = _preset_matrices(preset)
    _check_gain(f"controller.gains ({ctrl.gains!r}, Kp)", kp)
    _check_gain(f"controller.gains ({ctrl.gains!r}, Kd)", kd)
    return kp, kd


def _preset_matrices(preset: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(preset, dict):
        kp, kd = preset.get("Kp"), preset.get("Kd")
    elif isinstance(preset, tuple | list):
        kp, kd = preset[0], preset[1]
    else:
        kp, kd = preset.Kp, preset.Kd
    return np.array(kp, dtype=float), np.array(kd, dtype=float)


def validate(cfg: Config) -> None:
    """Check every value's range and the geometry; raise ConfigError naming the key."""
    _check_int("seed", cfg.seed, minimum=0)
    from motorlearn.arm import PRESETS

    if cfg.arm.preset not in PRESETS:
        raise ConfigError(
            f"arm.preset: unknown preset {cfg.arm.preset!r} (known: {', '.join(sorted(PRESETS))})"
        )
    s = cfg.simulation
    _positive("simulation.dt", s.dt)
    if s.dt > 0.01:
        raise ConfigError(f"simulation.dt: at most 0.01 s for a stable simulation, got {s.dt!r}")
    _declared("simulation.method", METHOD_CONSTRAINT, s.method)
    _check_int("simulation.substeps", s.substeps, minimum=1)
    _nonneg("simulation.force_filter_tau", s.force_filter_tau)
    _nonneg("simulation.force_delay", s.force_delay)
    _check_int("fel.update_period", cfg.fel.update_period, minimum=1)
    _check_int("fel.field_update_period", cfg.fel.field_update_period, minimum=1)

    n = cfg.normalisation
    for f in dataclasses.fields(n):
        lo, hi = getattr(n, f.name)
        if not hi > lo:
            raise ConfigError(f"normalisation.{f.name}: need low < high, got {[lo, hi]}")

    c = cfg.controller
    resolve_gains(c)
    for i, k in enumerate(c.object_gain_scale):
        _positive(f"controller.object_gain_scale[{i}]", k)
    _positive("controller.field_gain_scale", c.field_gain_scale)
    _positive("controller.eval_gain_scale", c.eval_gain_scale)

    o = cfg.objects
    for name in ("mass", "damping", "stiffness"):
        for i, v in enumerate(getattr(o, name)):
            _nonneg(f"objects.{name}[{i}]", v)
    for i, v in enumerate(o.half_width):
        _positive(f"objects.half_width[{i}]", v)
    _positive("objects.rho", o.rho)
    if not o.sigma > 0.0:
        raise ConfigError(
            f"objects.sigma: must be > 0, got {o.sigma!r} (with 0 the desired trajectories do "
            "not move and nMSE, MSE / variance of the target, is undefined)")
    _nonneg("objects.tether_stiffness", o.tether_stiffness)
    _nonneg("objects.tether_damping", o.tether_damping)
    _positive("objects.train_duration", o.train_duration)
    _positive("objects.eval_duration", o.eval_duration)
    _check_int("objects.n_epochs", o.n_epochs, minimum=1)
    _choice("objects.evaluate_on", o.evaluate_on, ("training", "held_out"))
    w0, w1 = o.figure_window
    shortest = min(o.eval_duration, o.train_duration)
    if not (0.0 <= w0 < w1 <= shortest):
        raise ConfigError(
            f"objects.figure_window: need 0 <= start < end <= the shorter of "
            f"objects.train_duration and objects.eval_duration ({shortest}), got {[w0, w1]}"
        )
    for v, key in ((o.train_duration, "objects.train_duration"), (o.eval_duration, "objects.eval_duration")):
        if v / s.dt < 10:
            raise ConfigError(f"{key}: shorter than 10 steps of simulation.dt, got {v!r}")

    ff = cfg.force_field
    _nonneg("force_field.B_c", ff.B_c)
    _positive("force_field.distance", ff.distance)
    _positive("force_field.duration", ff.duration)
    _nonneg("force_field.hold", ff.hold)
    _check_int("force_field.n_epochs", ff.n_epochs, minimum=1)
    _check_int("force_field.reaches_per_epoch", ff.reaches_per_epoch, minimum=1)
    _choice("force_field.session_inputs", ff.session_inputs, ("desired", "pd_reach"))
    if ff.duration / s.dt < 10:
        raise ConfigError(f"force_field.duration: shorter than 10 steps, got {ff.duration!r}")

    _check_lwpr(cfg.lwpr)

    _choice("metrics.object_axes", cfg.metrics.object_axes, ("xy", "x"))

    _check_workspace(cfg)


def reach_start_end(ff: ForceFieldConfig) -> tuple[np.ndarray, np.ndarray]:
    """Start and end [m] of the force-field reach."""
    start = np.array(ff.start, dtype=float)
    ang = math.radians(ff.direction_deg)
    end = start + ff.distance * np.array([math.cos(ang), math.sin(ang)])
    return start, np.round(end, 12)


def _check_workspace(cfg: Config) -> None:
    """Every desired position must be reachable by the arm, away from full extension."""
    from motorlearn.arm import TwoLinkArm

    arm = TwoLinkArm(cfg.arm.preset, shoulder=cfg.arm.shoulder)
    o = cfg.objects
    cx, cy = o.centre
    hx, hy = o.half_width
    box = np.array(
        [[cx + sx * hx, cy + sy * hy] for sx in (-1, 0, 1) for sy in (-1, 0, 1)], dtype=float
    )
    if not np.all(_reachable(arm, box)):
        bad = box[~_reachable(arm, box)][0]
        raise ConfigError(
            f"objects.centre/objects.half_width: the OU workspace box around {list(o.centre)} "
            f"with half-width {list(o.half_width)} reaches {bad.tolist()}, which the arm "
            f"({cfg.arm.preset}, shoulder {list(cfg.arm.shoulder)}) cannot reach"
        )
    start, end = reach_start_end(cfg.force_field)
    seg = start + np.linspace(0.0, 1.0, 21)[:, None] * (end - start)
    ok = _reachable(arm, seg)
    if not np.all(ok):
        raise ConfigError(
            f"force_field.start/force_field.direction_deg/force_field.distance: the reach from "
            f"{start.round(4).tolist()} to {end.round(4).tolist()} passes "
            f"{seg[~ok][0].round(4).tolist()}, which the arm cannot reach"
        )


def _reachable(arm: Any, pts: np.ndarray) -> np.ndarray:
    """Reachable with a margin: distance from the shoulder within [|l1-l2|, l1+l2] minus 2 %."""
    ok = np.asarray(arm.reachable(pts), dtype=bool)
    sh = np.asarray(arm.shoulder if hasattr(arm, "shoulder") else (0.0, 0.0), dtype=float)
    r = np.linalg.norm(pts - sh, axis=1)
    p = arm.params
    r_max = 0.98 * (p.l1 + p.l2)
    r_min = abs(p.l1 - p.l2) + 0.02 * (p.l1 + p.l2)
    return ok & (r <= r_max) & (r >= r_min)
