"""`motorlearn phenomena`: every architecture on every paradigm, scored against people.

One job per (model, paradigm): a fresh model (the seed's), every trial of the paradigm through
the control loop (:func:`~motorlearn.paradigms.runner.run_paradigm`). The jobs run on the sweep
engine (Dask distributed, :mod:`motorlearn.parallel`) with ``workers`` worker processes
(the machine's cores), or on a running Dask scheduler; ``workers = 1`` runs them in this
process. Each job is independent and reproducible from the seed. Then each phenomenon is measured from the runs of
its paradigms (:mod:`~motorlearn.paradigms.phenomena`) and compared with the human signature
(:mod:`~motorlearn.paradigms.signatures`).

Writes into the run folder ``out`` (staged and swapped in complete with its ``manifest.json``,
:class:`~motorlearn.experiments.rundir.RunFolder`): ``scorecard.json`` ({"models": {MODEL: {PHENOMENON: {"measured",
"human", "reproduced", "paradigm"}}}, plus the run's settings), ``scorecard.md`` (architecture
× phenomenon), ``runs.json`` (every trial's measures) and one figure per paradigm
(``fig_PARADIGM.png``).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from motorlearn.errors import ConfigError, check_keys
from motorlearn.paradigms.language import Paradigm, load_paradigm
from motorlearn.paradigms.models import ModelSettings, build_model, describe
from motorlearn.paradigms.phenomena import PARADIGMS_OF, measure
from motorlearn.paradigms.runner import (
    SESSIONS,
    ParadigmRun,
    RunSettings,
    raise_if_diverged,
    run_paradigm,
)
from motorlearn.paradigms.signatures import PHENOMENA, SIGNATURES

__all__ = ["PARADIGM_DIR", "ScorecardConfig", "load_scorecard_config", "output_files",
           "run_scorecard"]

PARADIGM_DIR = Path(str(resources.files("motorlearn") / "configs" / "paradigms"))
"""The built-in paradigms (NAME.toml) and the scorecard's configuration (scorecard.toml)."""


@dataclass(frozen=True)
class ScorecardConfig:
    """configs/paradigms/scorecard.toml, validated."""

    models: tuple[str, ...] = ("lwpr", "lwpr_no_force", "mosaic", "hmm_mosaic", "global_network")
    seed: int = 0
    workers: int = 2
    compare_config: str | None = None
    update_period: dict[str, int] = field(default_factory=dict)
    arm: str = "shadmehr1994"
    gains: str = "lonini2009_stable"
    dt: float = 1e-3
    session: str = "block"
    """When eq. 3.5's metric is set (:class:`~motorlearn.paradigms.runner.RunSettings`)."""

    def run_settings(self, model: str) -> RunSettings:
        return RunSettings(arm_preset=self.arm, gains=self.gains, dt=self.dt,
                           update_period=self.update_period.get(model, 1),
                           session=self.session)


def load_scorecard_config(path: str | Path | None = None) -> ScorecardConfig:
    from motorlearn.experiments.config import read_toml

    p = Path(path) if path is not None else PARADIGM_DIR / "scorecard.toml"
    d = read_toml(p, what="scorecard")
    known = {"models", "seed", "workers", "compare_config", "update_period", "simulation",
             "session"}
    check_keys("", d, known)
    models = tuple(d.get("models", ScorecardConfig.models))
    for m in models:
        _known(m, "models")
    up = d.get("update_period", {})
    for k, v in up.items():
        _known(k, f"update_period.{k}")
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"update_period.{k}: expected an integer >= 1, got {v!r}")
    sim = d.get("simulation", {})
    if not isinstance(sim, dict):
        raise ConfigError(f"simulation: expected a table, got {sim!r}")
    check_keys("simulation", sim, {"arm", "gains", "dt"})
    _check_simulation(sim)
    session = d.get("session", ScorecardConfig.session)
    if session not in SESSIONS:
        raise ConfigError(f"session: expected one of {', '.join(SESSIONS)}, got {session!r}")
    for k in ("seed", "workers"):
        v = d.get(k, 0 if k == "seed" else 2)
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if k == "seed" else 1):
            raise ConfigError(f"{k}: expected an integer >= {0 if k == 'seed' else 1}, got {v!r}")
    cc = d.get("compare_config")
    if cc is not None:
        cc = str((p.parent / cc).resolve())
    return ScorecardConfig(models=models, seed=int(d.get("seed", 0)),
                           workers=int(d.get("workers", 2)), compare_config=cc,
                           update_period=dict(up), arm=str(sim.get("arm", "shadmehr1994")),
                           gains=str(sim.get("gains", "lonini2009_stable")),
                           dt=float(sim.get("dt", 1e-3)), session=session)


def _check_simulation(sim: dict[str, Any]) -> None:
    """``[simulation]``: a known arm preset and gain preset, 1e-5 s <= dt <= 0.01 s."""
    import math

    from motorlearn.arm.presets import PRESETS
    from motorlearn.control.pd import GAIN_PRESETS

    for key, known in (("arm", PRESETS), ("gains", GAIN_PRESETS)):
        if key in sim and sim[key] not in known:
            raise ConfigError(f"simulation.{key}: expected one of {', '.join(sorted(known))}, "
                              f"got {sim[key]!r}")
    dt = sim.get("dt", 1e-3)
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not math.isfinite(dt) \
            or not 1e-5 <= dt <= 0.01:
        raise ConfigError(f"simulation.dt: expected a step in [1e-05, 0.01] s, got {dt!r}")


def _known(name: str, where: str) -> None:
    """Raise ConfigError ``where: unknown model ...`` (listing the known ones) for a bad name."""
    from motorlearn.paradigms.models import UnknownModel

    try:
        describe(name)
    except UnknownModel as exc:
        raise ConfigError(f"{where}: {str(exc).removeprefix('model: ')}") from None


def builtin_paradigm(name: str) -> Paradigm:
    path = PARADIGM_DIR / f"{name}.toml"
    if not path.is_file():
        known = sorted(p.stem for p in PARADIGM_DIR.glob("*.toml") if p.stem != "scorecard")
        raise ConfigError(f"paradigms: unknown paradigm {name!r} (known: {', '.join(known)})")
    return load_paradigm(path)


def _job(model_name: str, paradigm: Paradigm, cfg: ScorecardConfig) -> ParadigmRun:
    settings = ModelSettings.load(cfg.compare_config)
    model = build_model(model_name, settings, cfg.seed)
    return run_paradigm(paradigm, model, settings=cfg.run_settings(model_name), name=model_name,
                        seed=None)


def run_jobs(jobs: list[tuple[str, Paradigm, ScorecardConfig]], workers: int,
             quiet: bool = True, scheduler: str | None = None) -> list[ParadigmRun]:
    """Every (model, paradigm) job on the sweep engine with ``workers`` worker processes (or on
    ``scheduler``); with one worker and no scheduler, serially in this process."""
    from tqdm.auto import tqdm

    bar = tqdm(total=len(jobs), desc="phenomena", disable=quiet, unit="job", leave=False)
    out: list[Any] = [None] * len(jobs)
    if scheduler is None and (workers <= 1 or len(jobs) == 1):
        for i, j in enumerate(jobs):
            out[i] = _job(*j)
            bar.update(1)
    else:
        from motorlearn.parallel import TaskError, dask_client, local_workers, run_unordered

        if scheduler is None:  # at most one worker process per core and per job
            workers, note = local_workers(workers, len(jobs))
            if note is not None:
                print(f"motorlearn phenomena: {note}", file=sys.stderr)
        with dask_client(workers, scheduler) as client:
            for i, r in run_unordered(client, _job, jobs, name="phenomena"):
                if isinstance(r, TaskError):
                    raise RuntimeError(f"job {jobs[i][0]}/{jobs[i][1].name} failed: {r}")
                out[i] = r
                bar.update(1)
    bar.close()
    return out


def score(runs: dict[str, dict[str, ParadigmRun]], phenomena: list[str]) -> dict[str, Any]:
    """{"models": {model: {phenomenon: {...}}}} from runs[model][paradigm]."""
    models: dict[str, Any] = {}
    for model, by_paradigm in runs.items():
        entry: dict[str, Any] = {}
        for ph in phenomena:
            need = PARADIGMS_OF[ph]
            sig = SIGNATURES[ph]
            diverged = {p: by_paradigm[p].diverged_at for p in need
                        if by_paradigm[p].diverged_at is not None}
            if diverged:
                measured: dict[str, Any] = {"diverged_at_trial": diverged}
                ok = False
            else:
                measured = measure(ph, by_paradigm)
                ok = bool(sig.verdict(measured))
            entry[ph] = {"measured": measured, "human": sig.human(), "reproduced": ok,
                         "paradigm": need[0], "paradigms": list(need)}
        models[model] = entry
    return {"models": models}


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _trials(m: dict[str, Any]) -> str:
    """Trials to criterion in the first and second exposure ("never" when not reached)."""
    first, second = m["trials_to_criterion_first"], m["trials_to_criterion_second"]
    if first is None and second is None:
        return "neither reaches criterion"
    return f"{'never' if first is None else first} -> {'never' if second is None else second} " \
        "trials"


KEY_MEASURE = {
    "learning_curve": ("remaining", "remaining error"),
    "after_effects": ("catch_ratio", "catch / first-trial error"),
    "savings": ("rate_ratio", "trials to criterion A1 -> A2, rate ratio A2/A1"),
    "anterograde_interference": ("early_ratio", "early B error ratio"),
    "spontaneous_recovery": ("rebound", "clamp rebound"),
    "dual_adaptation": ("learned_uncued", "learned without / with cue"),
    "generalisation": ("normalised_beyond_90", "index at >= 90 deg"),
}


def markdown(card: dict[str, Any], phenomena: list[str], meta: dict[str, Any]) -> str:
    lines = ["# Phenomena scorecard", "",
             "Each cell: reproduced (yes / no) and the key measured value. Every verdict is "
             "qualitative (the direction of the effect, with the tolerance stated under the "
             "table); human sources are cited per phenomenon.", "",
             "| architecture | " + " | ".join(phenomena) + " |",
             "|---|" + "---|" * len(phenomena)]
    for model, entry in card["models"].items():
        cells = []
        for ph in phenomena:
            e = entry[ph]
            key = KEY_MEASURE[ph][0]
            m = e["measured"]
            val = _fmt(m.get(key, "diverged"))
            if ph == "dual_adaptation" and "learned_cued" in m:
                val = f"{_fmt(m['learned_uncued'])} / {_fmt(m['learned_cued'])}"
            if ph == "savings" and "rate_ratio" in m:
                val = f"{_trials(m)}, rate x{_fmt(m['rate_ratio'])}"
            cells.append(f"{'yes' if e['reproduced'] else 'no'} ({val})")
        label = describe(model).label
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "## The architectures", "",
              "| name | architecture | level | sees the interaction force |", "|---|---|---|---|"]
    for model in card["models"]:
        info = describe(model)
        force = ("yes" if info.sees_force else "no") if info.level == "arm" else \
            "once per trial, as its error signal"
        level = "arm (learned step by step)" if info.level == "arm" else "trial-level on the arm"
        lines.append(f"| `{model}` | {info.label} | {level} | {force} |")
    lines += ["", "## What is compared", ""]
    for ph in phenomena:
        s = SIGNATURES[ph]
        lines += [f"- **{ph}** ({', '.join(PARADIGMS_OF[ph])}; key value: "
                  f"{KEY_MEASURE[ph][1]}): {s.statement} Compared: {s.compared}. "
                  f"Sources: {'; '.join(s.sources)}."]
    lines += ["", "## Run", "", f"- command: `{meta['command']}`",
              f"- wall time: {meta['seconds']:.0f} s on {meta['workers']} worker(s) of the sweep "
              "engine; "
              f"load before the run: {meta['load']}",
              f"- seed: {meta['seed']}; models: {', '.join(meta['models'])}",
              f"- paradigms: {', '.join(meta['paradigms'])}"]
    return "\n".join(lines) + "\n"


def output_files(paradigms: list[str] | None = None) -> tuple[str, ...]:
    """The files ``motorlearn phenomena`` writes (every built-in paradigm's figure when
    ``paradigms`` is None): a folder holding only these is an earlier run."""
    if paradigms is None:
        paradigms = sorted(p.stem for p in PARADIGM_DIR.glob("*.toml") if p.stem != "scorecard")
    return ("scorecard.json", "scorecard.md", "runs.json",
            *(f"fig_{p}.png" for p in paradigms))


def run_scorecard(models: list[str] | None = None, paradigms: list[str] | None = None,
                  out: str | Path = "runs/phenomena", *, quiet: bool = False,
                  config: ScorecardConfig | None = None, command: str = "",
                  workers: int | None = None, scheduler: str | None = None) -> dict[str, Any]:
    """Run the scorecard into the run folder ``out``; ``paradigms`` limits the phenomena to
    those fully covered.

    Names, workers and ``out`` are checked before anything runs (:class:`ConfigError`,
    :class:`~motorlearn.errors.OutputFolderError`); the files are written into a staging folder
    beside ``out`` and swapped in complete with their manifest
    (:class:`~motorlearn.experiments.rundir.RunFolder`): a run that fails leaves ``out`` as it
    was."""
    import dataclasses

    from motorlearn.experiments.rundir import RunFolder

    cfg = config or load_scorecard_config()
    models = list(models or cfg.models)
    for m in models:
        _known(m, "--models")
    all_paradigms = list(dict.fromkeys(p for ph in PHENOMENA for p in PARADIGMS_OF[ph]))
    wanted = list(paradigms or all_paradigms)
    loaded = {p: builtin_paradigm(p) for p in wanted}
    n_workers = cfg.workers if workers is None else int(workers)
    if n_workers < 1:
        raise ConfigError(f"--workers: expected a positive integer, got {n_workers}")
    _check_sizes(models, loaded, cfg)
    # the files take about 2 MiB (JSON of every trial, 7 figures); refuse less than 8 MiB free
    folder = RunFolder(out, command="phenomena", outputs=output_files(),
                       min_free_bytes=8 * 2**20)
    with folder as staging:
        card = _compute_and_write(models, wanted, loaded, cfg, n_workers, scheduler, quiet,
                                  command, staging)
        folder.commit(seed=cfg.seed, config={
            "scorecard": dataclasses.asdict(cfg), "models": models,
            "paradigms": card["paradigms"]})
    return card


def _check_sizes(models: list[str], loaded: dict[str, Paradigm], cfg: ScorecardConfig) -> None:
    """Every paradigm's reaches inside the configured arm's workspace, and each job's size
    (:func:`~motorlearn.experiments.feasibility.check_paradigm`), before anything runs."""
    from motorlearn.arm import TwoLinkArm
    from motorlearn.experiments.feasibility import check_paradigm
    from motorlearn.paradigms.runner import check_reachable

    arm = TwoLinkArm(cfg.arm)
    for p in loaded.values():
        check_reachable(p, arm)
        for m in models:
            check_paradigm(p, model=m, dt=cfg.dt, session=cfg.session)


def _compute_and_write(models: list[str], wanted: list[str], loaded: dict[str, Paradigm],
                       cfg: ScorecardConfig, n_workers: int, scheduler: str | None, quiet: bool,
                       command: str, outdir: Path) -> dict[str, Any]:
    from motorlearn.experiments.files import atomic_write_text
    from motorlearn.outputs import dumps_json
    from motorlearn.paradigms.figures import paradigm_figure

    phenomena = [ph for ph in PHENOMENA if all(p in loaded for p in PARADIGMS_OF[ph])]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    t0 = time.perf_counter()
    jobs = [(m, loaded[p], cfg) for m in models for p in wanted]
    results = run_jobs(jobs, n_workers, quiet=quiet, scheduler=scheduler)
    raise_if_diverged(results)
    seconds = time.perf_counter() - t0
    runs: dict[str, dict[str, ParadigmRun]] = {m: {} for m in models}
    for r in results:
        runs[r.model][r.paradigm.name] = r
    card = score(runs, phenomena)
    meta = {"command": command or "motorlearn phenomena", "seconds": seconds,
            "workers": scheduler or n_workers, "load": f"{load:.2f}", "seed": cfg.seed,
            "models": models, "paradigms": wanted,
            "job_seconds": {f"{r.model}/{r.paradigm.name}": round(r.seconds, 2)
                            for r in results}}
    card["run"] = meta
    card["paradigms"] = {p: loaded[p].to_dict() for p in wanted}
    atomic_write_text(outdir / "scorecard.json", dumps_json(card, indent=1, default=_json))
    atomic_write_text(outdir / "scorecard.md", markdown(card, phenomena, meta))
    atomic_write_text(outdir / "runs.json", dumps_json(
        {m: {p: r.to_dict() for p, r in by.items()} for m, by in runs.items()}, default=_json))
    for p in wanted:
        paradigm_figure(loaded[p], {m: runs[m][p] for m in models}, outdir / f"fig_{p}.png")
    return card


def _json(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")
