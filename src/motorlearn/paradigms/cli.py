"""`motorlearn phenomena` and `motorlearn run PARADIGM.toml`: the paradigms' command-line jobs.

Each is an entry of the command line's subcommand table (:data:`motorlearn.cli.SUBCOMMANDS`):
``add_*_arguments`` declares its options, ``run_*`` runs it and raises named errors to the
command line's one error path.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from motorlearn.errors import ConfigError

__all__ = ["add_phenomena_arguments", "add_run_arguments", "run_output_files",
           "run_paradigm_file", "run_phenomena", "run_run", "summarise_run"]


def _names(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ConfigError(f"expected a comma-separated list of names, got {text!r}")
    return names


def add_phenomena_arguments(ph: argparse.ArgumentParser) -> None:
    """The options of ``motorlearn phenomena``."""
    from motorlearn.paradigms.models import model_names

    ph.add_argument("--models", type=str, default=None,
                    help="comma-separated models (default: the configuration's arm-level ones; "
                    f"known: {', '.join(model_names())})")
    ph.add_argument("--paradigms", type=str, default=None,
                    help="comma-separated built-in paradigms (configs/paradigms/NAME.toml)")
    ph.add_argument("--out", type=str, default="runs/phenomena", help="output directory")
    ph.add_argument("--config", type=str, default=None,
                    help="scorecard configuration (default configs/paradigms/scorecard.toml)")
    ph.add_argument("--workers", type=int, default=None,
                    help="worker processes of the sweep engine (default: the configuration's)")
    ph.add_argument("--scheduler", type=str, default=None,
                    help="address of a running Dask scheduler to run the jobs on")
    ph.add_argument("--quiet", action="store_true", help="no progress bar")


def add_run_arguments(run: argparse.ArgumentParser) -> None:
    """The options of ``motorlearn run``."""
    from motorlearn.paradigms.models import model_names

    run.add_argument("paradigm", type=str, help="paradigm TOML file")
    run.add_argument("--model", type=str, default="lwpr",
                     help=f"model (default lwpr; known: {', '.join(model_names())})")
    run.add_argument("--out", type=str, default=None,
                     help="output directory (default runs/NAME-of-the-paradigm)")
    run.add_argument("--config", type=str, default=None,
                     help="scorecard configuration for the model settings")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--force", action="store_true",
                     help="run a paradigm above the trial-count or run-time limits anyway")


def _command(args: Any) -> str:
    return "motorlearn " + " ".join(sys.argv[1:]) if sys.argv[1:] else "motorlearn"


def run_phenomena(args: Any) -> int:
    from motorlearn.paradigms.scorecard import load_scorecard_config, run_scorecard

    cfg = load_scorecard_config(args.config)
    card = run_scorecard(_names(args.models), _names(args.paradigms), args.out,
                         quiet=args.quiet, config=cfg, command=_command(args),
                         workers=args.workers, scheduler=args.scheduler)
    if not args.quiet:
        print(f"wrote {Path(args.out) / 'scorecard.json'} and scorecard.md "
              f"({card['run']['seconds']:.0f} s)")
    return 0


def summarise_run(run: Any) -> dict[str, Any]:
    """Per block: the perpendicular errors (first, last, mean) of normal and catch trials and the
    adaptation index of channel trials; the generalisation function when channel trials probe
    several directions."""
    import numpy as np

    from motorlearn.paradigms import measures as M

    out: dict[str, Any] = {"blocks": {}}
    for b in run.paradigm.blocks:
        d: dict[str, Any] = {}
        for kind in ("normal", "catch", "channel"):
            e = run.series("pe_pv", block=b.name, kind=kind)
            if not e.size:
                continue
            row = {"n": int(e.size), "first_pe_pv_mm": 1e3 * float(e[0]),
                   "last_pe_pv_mm": 1e3 * float(e[-1]),
                   "mean_abs_pe_pv_mm": 1e3 * float(np.mean(np.abs(e))),
                   "mean_abs_max_pe_mm": 1e3 * float(np.mean(np.abs(
                       run.series("max_pe", block=b.name, kind=kind))))}
            if kind == "channel":
                ai = run.series("adaptation_index", block=b.name, kind=kind)
                row.update({"adaptation_index_first": float(ai[0]),
                            "adaptation_index_last": float(ai[-1]),
                            "adaptation_index_mean": float(np.nanmean(ai)),
                            "max_channel_deviation_mm": 1e3 * float(np.nanmax(run.series(
                                "channel_max_dev", block=b.name, kind=kind)))})
            d[kind] = row
        out["blocks"][b.name] = d
    ch = run.select(kind="channel")
    dirs = sorted({round(t.spec.direction_deg, 6) for t in ch})
    trained = next((b.reach.targets()[0][1] for b in run.paradigm.blocks
                    if b.contexts[0].environment != "null"), None)
    if len(dirs) > 2 and trained is not None:
        try:
            out["generalisation"] = M.generalisation_function(
                [t.spec.direction_deg for t in ch], [t.adaptation_index for t in ch], trained)
        except ValueError as exc:
            out["generalisation"] = {"error": str(exc)}
    out["breaks"] = run.breaks
    out["notes"] = run.notes
    out["diverged_at"] = run.diverged_at
    out["seconds"] = run.seconds
    return out


def _markdown(paradigm: Any, model: str, summary: dict[str, Any]) -> str:
    lines = [f"# {paradigm.title or paradigm.name} — {model}", "",
             "| block | trials | first / last error at peak velocity [mm] | mean abs [mm] | "
             "adaptation index (channel: first / last / mean) |", "|---|---|---|---|---|"]
    for name, d in summary["blocks"].items():
        for kind, row in d.items():
            ai = ""
            if kind == "channel":
                ai = (f"{row['adaptation_index_first']:.2f} / {row['adaptation_index_last']:.2f}"
                      f" / {row['adaptation_index_mean']:.2f}")
            lines.append(f"| {name} ({kind}) | {row['n']} | {row['first_pe_pv_mm']:.2f} / "
                         f"{row['last_pe_pv_mm']:.2f} | {row['mean_abs_pe_pv_mm']:.2f} | {ai} |")
    if "generalisation" in summary and "offset_deg" in summary["generalisation"]:
        g = summary["generalisation"]
        lines += ["", "Generalisation (adaptation index / trained direction's): " + ", ".join(
            f"{o:+.0f} deg: {v:.2f}" for o, v in zip(g["offset_deg"], g["normalised"],
                                                      strict=True))]
    applied = [b for b in summary.get("breaks", []) if b["applied"]]
    if applied:
        lines += ["", "Breaks: " + "; ".join(
            f"{b['seconds']:g} s before {b['block']} ({b['trials_without_movement']} trials "
            "without movement)" for b in applied) + "."]
    if summary.get("notes"):
        lines += ["", *(f"- {n}" for n in summary["notes"])]
    if summary["diverged_at"] is not None:
        lines += ["", f"The plant diverged at trial {summary['diverged_at']}."]
    return "\n".join(lines) + "\n"


def run_output_files(paradigm_name: str) -> tuple[str, ...]:
    """The files ``motorlearn run`` writes for the paradigm ``paradigm_name``."""
    return ("run.json", "summary.md", f"fig_{paradigm_name}.png")


def run_paradigm_file(path: str, model_name: str = "lwpr", out: str | None = None, *,
                      config: str | None = None, quiet: bool = True,
                      force: bool = False) -> dict[str, Any]:
    """Load, validate and run one paradigm file on one model; write run.json, summary.md and
    the paradigm's figure into the run folder ``out`` (default ``runs/NAME``), staged and
    swapped in complete with its manifest
    (:class:`~motorlearn.experiments.rundir.RunFolder`). The model name, the paradigm, its
    reaches against the arm's workspace, its size
    (:func:`~motorlearn.experiments.feasibility.check_paradigm`; ``force`` runs it above the
    count and time limits), the configuration and ``out`` are checked before anything runs; a
    run that fails, or whose plant diverges (:class:`~motorlearn.errors.RunFailed`), leaves
    ``out`` as it was."""
    import dataclasses

    from motorlearn.arm import TwoLinkArm
    from motorlearn.experiments.feasibility import check_paradigm
    from motorlearn.experiments.files import atomic_write_text
    from motorlearn.experiments.rundir import RunFolder
    from motorlearn.outputs import dumps_json
    from motorlearn.paradigms.figures import paradigm_figure
    from motorlearn.paradigms.language import load_paradigm
    from motorlearn.paradigms.models import ModelSettings, UnknownModel, build_model, describe
    from motorlearn.paradigms.runner import check_reachable, raise_if_diverged, run_paradigm
    from motorlearn.paradigms.scorecard import _json, load_scorecard_config

    try:
        describe(model_name)
    except UnknownModel as exc:
        raise ConfigError(f"--model: {str(exc).removeprefix('model: ')}") from None
    paradigm = load_paradigm(path)
    if describe(model_name).level == "trial" and paradigm.reference_field is None and not any(
            c.environment != "null" for b in paradigm.blocks for c in b.contexts):
        raise ConfigError(f"--model: {model_name} is a trial-level model, which needs a field "
                          "to compensate; the paradigm uses none (measures.reference_field)")
    cfg = load_scorecard_config(config)
    settings = cfg.run_settings(model_name)
    check_reachable(paradigm, TwoLinkArm(settings.arm_preset))
    estimate = check_paradigm(paradigm, model=model_name, dt=settings.dt,
                              session=settings.session, force=force)
    folder = RunFolder(out or f"runs/{paradigm.name}", command="run",
                       outputs=run_output_files(paradigm.name), min_free_bytes=2 * 2**20)
    model = build_model(model_name, ModelSettings.load(cfg.compare_config), cfg.seed)
    from tqdm.auto import tqdm

    with folder as staging:
        bar = tqdm(total=paradigm.n_trials, desc=paradigm.name, disable=quiet, unit="trial",
                   leave=False)
        run = run_paradigm(paradigm, model, settings=settings, name=model_name,
                           progress=bar.update)
        bar.close()
        raise_if_diverged([run])
        summary = summarise_run(run)
        atomic_write_text(staging / "run.json", dumps_json(
            {"paradigm": paradigm.to_dict(), "summary": summary, "run": run.to_dict()},
            default=_json))
        atomic_write_text(staging / "summary.md", _markdown(paradigm, model_name, summary))
        paradigm_figure(paradigm, {model_name: run}, staging / f"fig_{paradigm.name}.png")
        folder.commit(seed=cfg.seed, config={"paradigm": paradigm.to_dict(), "model": model_name,
                                             "scorecard": dataclasses.asdict(cfg)},
                      extra={"estimate": estimate.to_dict()})
    return summary


def run_run(args: Any) -> int:
    run_paradigm_file(args.paradigm, args.model, args.out, config=args.config, quiet=args.quiet,
                      force=args.force)
    if not args.quiet:
        out = args.out or "runs/<paradigm name>"
        print(f"wrote run.json, summary.md and the figure into {out}")
    return 0

