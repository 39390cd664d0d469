"""Building the report: every experiment run (in worker processes), its files and animation
written, the checks run, and ``index.html`` and ``verification.json`` written."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ppp_pin._files import locked, output_directory, remove_stale, write_text
from ppp_pin._signals import init_worker
from ppp_pin.model.info import DEFAULT_SYMBOLIC_BUDGET
from ppp_pin.report.html import esc
from ppp_pin.report.model_page import model_html
from ppp_pin.report.sections import (
    ANIMATION_FPS,
    ANIMATIONS_DIR,
    errata_html,
    experiments_html,
    verification_html,
)
from ppp_pin.report.style import BACK_TO_TOP, NOT_RUN, page_html, summary_html, toc_html

__all__ = ["ANIMATIONS_DIR", "ANIMATION_FPS", "ReportOutcome", "build_report"]


@dataclass(frozen=True)
class ReportOutcome:
    """What :func:`build_report` wrote and how the verification went."""

    index: Path
    verification: Path
    counts: dict[str, int]
    seconds: float

    @property
    def failures(self) -> int:
        return self.counts.get("fail", 0)

    @property
    def ok(self) -> bool:
        return self.failures == 0


def _run_one(name: Any, out_dir: str, animate: bool, robot: Any = None) -> tuple[Any, str]:
    """Run one experiment (a name or an :class:`~ppp_pin.Experiment`; on ``robot``: a name or
    path, None for the report's set-up), write its files and its animation page, and build
    its closed-loop theory fragment (in a worker process: the analysis runs beside its
    experiment, in parallel with the others)."""
    from ppp_pin import experiments, theory

    result = experiments.run(name) if robot is None else experiments.run(name, **robot)
    result.save(out_dir)
    if animate:
        from ppp_pin import viewer

        page = viewer.experiment_html(result, fps=ANIMATION_FPS)
        write_text(Path(out_dir) / ANIMATIONS_DIR / f"{result.name}.html", page)
    return result, theory.html(result, choice=robot)


def _run_named(job: tuple[Any, str, bool, Any]) -> tuple[str, tuple[Any, str]]:
    result = _run_one(*job)
    return result[0].name, result


def _run_all(
    names: Sequence[str],
    out_dir: Path,
    animate: bool,
    progress: bool,
    workers: int,
    robot: Any = None,
) -> dict[str, tuple[Any, str]]:
    """Run ``names``, in ``workers`` processes when more than one: each name's result and its
    theory fragment (:func:`_run_one`).

    A failure, Ctrl-C or SIGTERM (:mod:`ppp_pin._signals`) stops at once: the queued
    experiments are dropped, the workers are terminated (SIGTERM kills them outright) and
    their staging folders are removed here, a publication one left half done rolled back.
    """
    import multiprocessing

    from tqdm import tqdm

    from ppp_pin import experiments

    labels = [experiments.get(name).name for name in names]
    results: dict[str, tuple[Any, str]] = {}
    bar = tqdm(total=len(names), desc="experiments", unit="exp", disable=not progress)
    try:
        if workers <= 1:
            for name, label in zip(names, labels):
                bar.set_postfix_str(label)
                results[label] = _run_one(name, str(out_dir), animate, robot)
                bar.update()
        else:
            jobs = [(name, str(out_dir), animate, robot) for name in names]
            pool = multiprocessing.Pool(workers, initializer=init_worker, initargs=(os.getpid(),))
            try:
                for name, result in pool.imap_unordered(_run_named, jobs):
                    results[name] = result
                    bar.set_postfix_str(name)
                    bar.update()
                pool.close()
            finally:
                pool.terminate()  # SIGTERM to the workers still running; drops queued jobs
                pool.join()
                _remove_stale(out_dir)
    finally:
        bar.close()
    return {label: results[label] for label in labels}


def _remove_stale(out_dir: Path) -> None:
    """Remove the staging folders of dead writers (:mod:`ppp_pin._files`) from the report's
    folders: those of a killed earlier report, or of workers that could not clean up."""
    for folder in (out_dir, out_dir / ANIMATIONS_DIR):
        if folder.is_dir():
            with locked(folder):
                remove_stale(folder)


def _robot_families(
    robot: str | None, ee: str | None, names: Sequence[str] | None
) -> tuple[Any, list[str], list[str]]:
    """The robot, the report families that fit it and a line for each that does not."""
    from ppp_pin import experiments
    from ppp_pin.errors import ExperimentError
    from ppp_pin.experiments import derived
    from ppp_pin.robot.catalog import resolve_robot

    loaded = resolve_robot(robot, ee=ee)
    selected, skipped = [], []
    for name in derived.families() if names is None else names:
        try:
            experiments.config(name, robot=robot, ee=ee, derive=True)
        except ExperimentError as exc:
            skipped.append(f"{name}: not run on this robot: {exc}")
            continue
        selected.append(name)
    return loaded, selected, skipped


def build_report(
    out_dir: Path | str,
    progress: bool = True,
    names: Sequence[str] | None = None,
    animate: bool = True,
    workers: int | None = None,
    robot: str | None = None,
    ee: str | None = None,
    q: Sequence[float] | None = None,
    symbolic_budget: float | None = DEFAULT_SYMBOLIC_BUDGET,
) -> ReportOutcome:
    """Reproduce and verify the whole report into ``out_dir``.

    With ``robot`` (a built-in name other than ``ppp``, a URDF or robot-card path; ``ee`` its
    end-effector frame) the same page for that robot: sections 1-5 of it, the report's
    experiment families that fit it on set-ups derived from it
    (:mod:`ppp_pin.experiments.derived`). The checks are :func:`ppp_pin.checks.verify`'s on
    either: two derivations of every model quantity, each run against its theory, and the
    report's printed numbers where the robot is the report's PPP.

    Args:
        out_dir: folder for ``index.html``, ``verification.json``, the result files and
            ``animations/``.
        progress: show a progress bar on stderr.
        names: experiments to run (default: all, in report order): catalogue names or
            :class:`~ppp_pin.Experiment` values of your own (each gets its section of the
            page, on ``robot`` when given; the verification checks the catalogue's).
        animate: bake a meshcat animation per experiment.
        workers: processes running experiments (default: the machine's cores, at most 2).
        q: joint values [m or rad] of the numeric parts of sections 1-5 (default: those of
            :func:`ppp_pin.modelinfo.default_configuration`).
        symbolic_budget: wall-clock limit [s] of the symbolic derivation of sections 1-5
            (None: no limit); the sympy checks of stages not derived in time are "skipped".

    Raises:
        ResultFileError: the folder cannot be written.
    """
    from ppp_pin import experiments, modelinfo
    from ppp_pin.checks import summarize, verify
    from ppp_pin.robot import load_robot

    if robot == "ppp" and ee is None:
        robot = None
    start = time.perf_counter()
    out = output_directory(out_dir)
    if robot is None and ee is None:
        selected = list(experiments.names() if names is None else names)
        for name in selected:
            experiments.get(name)
        choice, skipped = None, []
    else:
        loaded, selected, skipped = _robot_families(robot, ee, names)
        choice = {"robot": robot, "ee": ee}
    workers = workers if workers is not None else min(2, os.cpu_count() or 1)
    _remove_stale(out)
    runs = _run_all(selected, out, animate, progress, workers, choice)
    results = {name: result for name, (result, _) in runs.items()}
    catalogue = {name: r for name, r in results.items() if name in experiments.REGISTRY}
    theories = {name: fragment for name, (_, fragment) in runs.items()}
    chain: list[Any] = []
    from ppp_pin.robot.catalog import robot_card

    sections = modelinfo.model_sections(  # None: the PPP, with its card
        None if choice is None else loaded, card=None if choice is None else robot_card(robot),
        q=q, chain_sink=chain, symbolic_budget=symbolic_budget,
    )
    if choice is None:
        loaded = load_robot()
        errata = errata_html()
    else:
        errata = (
            f'<section id="errata"><h2>{NOT_RUN}</h2>'
            + ("".join(f"<p>{esc(line)}</p>" for line in skipped) or "<p>None.</p>")
            + "<p>The report's errata concern its PPP; this page is for another robot.</p>"
            + f"{BACK_TO_TOP}</section>"
        )
    checks = verify(loaded, catalogue, chain[0] if chain else None,
                    sections["robot"].get("symbolic_budget"), derived=bool(chain))
    counts = dict(summarize(checks))
    seconds = time.perf_counter() - start
    model = model_html(sections)
    experiments_body, experiments_toc = experiments_html(results, animate, theories)
    name = None if choice is None else loaded.name
    page = page_html(
        model,
        experiments_body,
        verification_html(checks, name),
        errata,
        summary_html(checks, counts, errata, len(results), seconds, name, len(skipped)),
        toc_html(model, experiments_toc, errata, name),
        name,
    )
    # both files are written only once the whole page is built, so that a failure (the
    # errata missing, say) leaves neither a new verification.json beside an old page nor half
    # of either file
    verification_path = out / "verification.json"
    write_text(
        verification_path,
        json.dumps({"counts": counts, "checks": [c.to_dict() for c in checks]}, indent=2) + "\n",
    )
    index = out / "index.html"
    write_text(index, page)
    return ReportOutcome(
        index=index, verification=verification_path, counts=counts, seconds=seconds
    )
