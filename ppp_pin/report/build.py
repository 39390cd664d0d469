"""``ppp-pin report``: the whole report reproduced and verified, as one page.

:func:`build_report` runs every experiment, writes their result files (INTERFACE.md) and
scopes, bakes each experiment's meshcat animation into a standalone page, checks every number
the report prints (:mod:`ppp_pin.checks`), and writes ``index.html`` — following the
report's order: sections 1-5 (the model), 6-15 (the experiments), the verification table and
the errata — plus ``verification.json``. The page needs no network, no display and no server.
"""

from __future__ import annotations

import html
import json
import os
import re
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ppp_pin._files import locked, output_directory, remove_stale, write_text
from ppp_pin._signals import init_worker
from ppp_pin.errors import ResultFileError
from ppp_pin.plotting import LAST_REPORT_SECTION

__all__ = ["ReportOutcome", "build_report"]

ANIMATIONS_DIR = "animations"
ANIMATION_FPS = 25.0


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


# --- running ---------------------------------------------------------------------------------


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


# --- HTML pieces ---------------------------------------------------------------------------


def _e(value: Any) -> str:
    return html.escape(str(value))


_LONG_NUMBER = re.compile(
    r"(?<![\w.])-?\d+\.\d+(?:[eE][-+]?\d+)?(?![\w.])|(?<![\w.])-?\d+[eE][-+]?\d+"
)

_NEGATIVE_ZERO = re.compile(r"(?<![\w.])-0(?![\w.])")


def _numbers(value: Any) -> str:
    """Any value for a table cell, every number in it to 6 significant digits.

    Numbers, numpy arrays and (nested) lists or tuples as ``(a, b)`` / ``((a, b), (c, d))``;
    in a string, every decimal number it contains is rewritten to 6 significant digits.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (bool, np.bool_)) or value is None:
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{float(value) + 0.0:.6g}"  # + 0.0: -0.0 reads 0
    if isinstance(value, (list, tuple)):
        if len(value) == 1 and not isinstance(value[0], (list, tuple)):
            return _numbers(value[0])  # a one-joint robot's (x,) reads as x
        return "(" + ", ".join(_numbers(v) for v in value) + ")"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {_numbers(v)}" for k, v in value.items())
    return _NEGATIVE_ZERO.sub(
        "0", _LONG_NUMBER.sub(lambda m: f"{float(m.group(0)) + 0.0:.6g}", str(value))
    )


def _format(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, str) and ("*" in value or "_dot" in value):
        from ppp_pin import symbolic

        return symbolic.to_text(value)  # 3.88*d1_dot**2 -> 3.88 ḋ1²
    return str(value)


def _format_list(values: Sequence[Any]) -> str:
    return "(" + ", ".join(_format(float(v)) for v in values) + ")"


def _math_matrix(name: str, rows: Any) -> str:
    """A matrix (nested lists of numbers or expression strings) as MathML.

    The brackets are drawn by CSS (``mtable.bracket``): an ``<mo>[</mo>`` only stretches to
    the matrix's height with an OpenType MATH font, which many machines lack.
    """
    array = rows if isinstance(rows, list) else np.asarray(rows).tolist()
    if not isinstance(array, list) or not array:
        return f"<math><mi>{_e(name)}</mi><mo>=</mo><mtext>{_e(_format(rows))}</mtext></math>"
    if not isinstance(array[0], list):
        array = [[entry] for entry in array]
    body = "".join(
        "<mtr>"
        + "".join(f"<mtd><mtext>{_e(_format(entry))}</mtext></mtd>" for entry in row)
        + "</mtr>"
        for row in array
    )
    return (
        f'<math display="block"><mrow><mi>{_e(name)}</mi><mo>=</mo>'
        f'<mtable class="bracket">{body}</mtable></mrow></math>'
    )


def _math_line(name: str, expression: str) -> str:
    return (
        f'<math display="block"><mrow><mi>{_e(name)}</mi><mo>=</mo>'
        f"<mtext>{_e(_format(expression))}</mtext></mrow></math>"
    )


def _table(header: Sequence[str], rows: Iterable[Sequence[Any]], cls: str = "") -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{cell}</td>" for cell in row) + "</tr>" for row in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _model_html(sections: dict[str, Any]) -> str:
    from ppp_pin import modelinfo

    if not isinstance(sections["direct_kinematics"]["symbolic"], dict):
        # symbolic parts skipped (more than 4 joints): the text of `ppp-pin model`
        return (
            '<section id="model"><h2>Sections 1-5: the model</h2><pre>'
            f"{_e(modelinfo.render_text(sections))}</pre></section>"
        )
    dh = sections["dh_table"]
    parts = ['<section id="model"><h2>Sections 1-5: the model</h2>']
    parts.append('<h3 id="s1-2">1.2 DH table</h3>')
    if dh["rows"] and "frames" not in dh["rows"][0]:  # a URDF without a card: its joint table
        parts.append(
            _table(list(dh["rows"][0]), ([_e(_format(v)) for v in r.values()] for r in dh["rows"]))
        )
    else:
        parts.append(
            _table(
                ["frames", "θ", "α", "a [m]", "d [m]"],
                (
                    [
                        _e(r["frames"]),
                        _e(r["theta_text"]),
                        _e(r["alpha_text"]),
                        _e(_format(r["a"])),
                        _e(r["d_text"]),
                    ]
                    for r in dh["rows"]
                ),
            )
        )
    limits = modelinfo.joint_limits_text(sections)
    parts.append(f"<p>{_e(limits[0].upper() + limits[1:])}</p>")
    parts.append('<h3 id="s1-3">1.3 Direct kinematics</h3>')
    for key, matrix in sections["direct_kinematics"]["symbolic"].items():
        parts.append(_math_matrix(key, matrix))
    ik = sections["inverse_kinematics"]
    parts.append('<h3 id="s1-4">1.4 Inverse kinematics</h3>')
    for key, expression in ik["closed_form"].items():
        parts.append(_math_line(key, expression))
    parts.append(_math_matrix("R_E", ik["ee_rotation"]))
    for label, branch in ik["ee_zyz"].items():
        angles = ", ".join(f"{a:.6g}π" for a in branch["angles_over_pi"])
        parts.append(
            f"<p>ZYZ angles ({_e(label)}): ({_e(angles)}), rebuild error "
            f"{branch['rebuild_error']:.1e}</p>"
        )
    parts.append(  # every solution, as `ppp-pin model` lists them
        f"<p>Position target p_E(q) = {_e(_format_list(ik['target']))}: "
        f"{len(ik['solutions'])} solution(s) in the joint box ({_e(ik['method'])})</p>"
    )
    rows = ([_e(_format(v)) for v in s] for s in ik["solutions"])
    parts.append(_table(sections["robot"]["joints"], rows))
    parts.append(f"<p>{_e(ik['note'])}</p>")
    dk = sections["differential_kinematics"]
    q = sections["q"]
    at = "q = 0" if not any(q) else "q = " + _format_list(q)
    parts.append('<h3 id="s1-5">1.5 Differential kinematics</h3>')
    if any(q):
        parts.append(f"<p>Numbers at {_e(at)} ({_e(sections['q_choice'])}).</p>")
    parts.append(_math_matrix(f"J ({at})", dk["geometric_jacobian_at_q0"]))
    parts.append(_math_matrix(f"J_A ({at})", dk["analytical_jacobian_at_q0"]))
    ke = sections["kinetic_energy"]
    parts.append('<h3 id="s2-1">2.1 Kinetic energy</h3>')
    parts.append(f"<p>Link masses [kg]: {_e(', '.join(_format(m) for m in ke['masses']))}</p>")
    if isinstance(ke["com_positions"], str):  # not derived: the reason
        parts.append(_math_matrix("p_l", ke["com_positions"]))
    else:
        for i, (p, J) in enumerate(zip(ke["com_positions"], ke["partial_jacobians"]), start=1):
            parts.append(_math_matrix(f"p_l{i}", p) + _math_matrix(f"J_P{i}", J))
    parts.append(_math_matrix("B", ke["B"]))
    parts.append(_math_line("T", ke["T"]))
    parts.append('<h3 id="s2-2">2.2 Potential energy</h3>')
    parts.append(_math_line("U", sections["potential_energy"]["U"]))
    lag = sections["lagrangian"]
    parts.append('<h3 id="s3-2">3.2 Lagrangian formulation</h3>')
    for key in ("B", "C", "g", "tau"):
        parts.append(_math_matrix("τ" if key == "tau" else key, lag[key]))
    rne = sections["rne"]
    parts.append('<h3 id="s4-2">4.2 RNE formulation</h3>')
    parts.append(f"<p>{_e(rne['source'])}</p>")
    parts.append(
        _math_matrix("B", rne["B"])
        + _math_matrix("C q̇", rne["C_dq"])
        + _math_matrix("g", rne["g"])
        + _math_matrix("τ", rne["tau"])
    )
    op = sections["operational_space"]
    parts.append('<h3 id="s5-2">5.2 Operational-space model</h3>')
    parts.append(f"<p>{_e(op['task'])}</p>")
    for key in ("J_A", "B_A", "C_A_xdot", "g_A", "u"):
        parts.append(_math_matrix({"C_A_xdot": "C_A ẋ"}.get(key, key), op[key]))
    numbers = op.get("pinocchio_at_q0")
    if isinstance(numbers, dict):
        parts.append(f"<p>At {_e(at)}:</p>" + "".join(
            _math_matrix(f"{label}", numbers[key])
            for key, label in (("B_A", "B_A(q)"), ("g_A", "g_A(q)"), ("C_A_xdot", "C_A ẋ"))
        ))  # fmt: skip
    elif numbers is not None:
        parts.append(f"<p>At {_e(at)}: {_e(numbers)}</p>")
    parts.append(f"<p>{_e(op['note'])}</p></section>")
    return "\n".join(parts)


def _limits(values: Sequence[Any]) -> str:
    """One number when every joint has the same limit, else the list."""
    if len(set(map(str, values))) == 1:
        return _format(values[0])
    return "(" + ", ".join(_format(v) for v in values) + ")"


def _beyond_the_report(spec: Any) -> bool:
    """An experiment of ppp-pin's own: past the report's sections, or a report law run on a
    set-up the report does not have (``adaptive_ppp``: §8's law on the PPP); or of yours
    (section 0)."""
    return (spec.section == 0 or spec.section > LAST_REPORT_SECTION
            or "beyond the report" in spec.title.lower())


def _figures_text(section: int, figures: Sequence[int], extra: bool = False) -> str:
    """What the report shows of an experiment: its figure numbers, or why there are none."""
    if extra:
        return ("Your own experiment (ppp_pin.Experiment): not in the report" if section == 0
                else "Beyond the report: no figure of the report shows this experiment")
    if figures:
        return "Report figure" + ("s " if len(figures) > 1 else " ") + ", ".join(
            str(f) for f in figures
        )
    return f"Report figure: none numbered (the scopes of §{section} are described in its text)"


def _readable(text: str) -> str:
    """The report's inline LaTeX as plain text: ``$x_r = 0.4$`` -> ``x_r = 0.4``,
    ``$\\hat{\\theta}$`` -> θ̂."""
    return text.replace("\\hat{\\theta}", "θ\u0302").replace("$", "")


def _caption_html(section: int, figures: Sequence[int], extra: bool = False) -> str:
    from ppp_pin import captions

    if extra:
        return ""
    return "".join(
        f'<blockquote class="report-caption"><b>Report, {_e(source)}:</b> '
        f"“{_e(_readable(text))}”</blockquote>"
        for source, text in captions.captions_for(section, tuple(figures))
    )


def _experiment_html(result: Any, animate: bool, theory: str) -> str:
    summary = result.summary()
    name = result.name
    section = result.spec.section
    extra = _beyond_the_report(result.spec)
    heading = f"§{section} " if 0 < section <= LAST_REPORT_SECTION else ""
    parts = [
        f'<section class="experiment" id="{_e(name)}">',
        f"<h4>{heading}{_e(result.title)} <code>{_e(name)}</code></h4>",
        f"<p>{_e(_figures_text(section, result.spec.figures, extra))}. Integrator "
        f"{_e(summary['integrator'])}, dt = {_e(_numbers(summary['dt']))} s, duration "
        f"{_e(_numbers(summary['duration']))} s, torque limit "
        f"±{_e(_limits(summary['torque_limit']))}, joint limits policy "
        f"<code>{_e(summary['joint_limits'])}</code>.</p>",
    ]
    controller = summary["controller"]
    parts.append(f"<p>Law: <code>{_e(controller.get('law', ''))}</code></p>")
    gains = [
        _math_matrix(key, value)
        for key, value in controller.items()
        if key != "law" and isinstance(value, list)
    ]
    scalars = [
        (key, value)
        for key, value in controller.items()
        if key != "law" and not isinstance(value, list)
    ]
    parts.append('<div class="gains">' + "".join(gains) + "</div>")
    if scalars:
        parts.append(_table(["controller", "value"], ([_e(k), _e(_format(v))] for k, v in scalars)))
    config_rows = [[_e(k), _e(_numbers(v))] for k, v in summary["config"].items()]
    parts.append(
        "<details><summary>configuration</summary>"
        + _table(["field", "value"], config_rows)
        + "</details>"
    )
    if summary["environment"]:
        env = summary["environment"]
        parts.append(
            f"<p>Environment: stiffness {_e(_numbers(env['stiffness']))} N/m, normal "
            f"{_e(_numbers(env['normal']))}, rest position "
            f"{_e(_numbers(env['rest_position']))} m.</p>"
        )
    if summary["model_mismatch"]:
        parts.append(
            f"<p>Model mismatch: <code>{_e(_numbers(summary['model_mismatch']))}</code></p>"
        )
    parts.append(
        f'<figure><a href="{_e(name)}.png"><img src="{_e(name)}.png" alt="scope of {_e(name)}">'
        "</a>"
        f"<figcaption>Scope of <code>{_e(name)}</code> (files: "
        f'<a href="{_e(name)}.npz">npz</a>, <a href="{_e(name)}.json">json</a>)'
        f"{_caption_html(section, result.spec.figures, extra)}</figcaption></figure>"
    )
    metric_rows = [[_e(k), _e(_numbers(v))] for k, v in summary["metrics"].items()]
    parts.append(_table(["metric", "value"], metric_rows, "metrics"))
    for note in summary["notes"]:
        parts.append(f'<p class="note">{_e(note)}</p>')
    if summary["limit_events"]:
        parts.append(
            _table(
                ["joint", "first time [s]", "worst value", "limit", "side"],
                (
                    [
                        _e(ev["joint"]),
                        _e(_format(ev["first_time"])),
                        _e(_format(ev["worst_value"])),
                        _e(_format(ev["limit"])),
                        _e(ev["side"]),
                    ]
                    for ev in summary["limit_events"]
                ),
                "limits",
            )
        )
    parts.append(theory)
    if animate:
        parts.append(
            f'<iframe class="animation" data-src="{ANIMATIONS_DIR}/{_e(name)}.html" '
            f'title="meshcat animation of {_e(name)}"></iframe>'
        )
    parts.append(f"{_BACK_TO_TOP}</section>")
    return "\n".join(parts)


def _section_key(section: str) -> tuple[int, ...]:
    """``"6.1"`` -> (6, 1), for sorting checks in the report's order (6.1 before 8.2)."""
    return tuple(int(part) if part.isdigit() else 0 for part in str(section).split("."))


def _breakable(text: str) -> str:
    """``text`` escaped, with a line-break opportunity after each comma and slash and inside
    dotted names: a long matrix such as ``[[0,1,0,d1+0.2],...]`` wraps between its entries,
    never inside a number."""
    escaped = _e(text).replace(",", ",<wbr>").replace("/", "/<wbr>")
    return re.sub(r"([._])(?=[A-Za-z])", r"\1<wbr>", escaped)  # dynamics.<wbr>rnea, not 0.5


def _verification_html(checks: Sequence[Any], robot: str | None = None) -> str:
    """The table of every check; ``robot``: the page of another robot (no printed numbers,
    no errata: its model by two derivations, its runs against their theory)."""
    rows = (
        [
            _e(c.section),
            f"<code>{_e(c.id)}</code>",
            _e(c.quantity),
            _breakable(_numbers(c.printed)),
            _breakable(_numbers(c.computed)),
            f"{c.deviation:.2e}",
            f"{c.tolerance:.0e}",
            f'<span class="{c.status}">{_e(c.status)}</span>'
            + (f' <a href="#{_e(c.erratum.lower())}">{_e(c.erratum)}</a>' if c.erratum else ""),
            _breakable(_numbers(c.evidence)),
        ]
        for c in sorted(checks, key=lambda c: _section_key(c.section))
    )
    intro = (
        "<p>In the report's section order. <b>pass</b>: the report is right; <b>erratum</b>: "
        "the report is wrong, as documented in the errata below (the link names the entry), "
        "and our value is confirmed by the independent reference named; <b>fail</b>: not as "
        "expected.</p>"
        if robot is None
        else f"<p>In section order, for {_e(robot)}: every model quantity by two independent "
        "derivations, every run's steady state against the theory of its recorded gains and "
        "its logged equations of motion. <b>pass</b>: within the tolerance; <b>fail</b>: "
        "not; <b>skipped</b>: not compared (the symbolic derivation ran out of its time "
        "budget), counted neither as a pass nor as a failure.</p>"
    )
    return (
        f'<section id="verification"><h2>{_verification_heading(robot)}</h2>'
        + intro
        + _table(
            [
                "§",
                "check",
                "quantity",
                "printed",
                "computed",
                "deviation",
                "tolerance",
                "status",
                "evidence",
            ],
            rows,
            "verification",
        )
        + f"{_BACK_TO_TOP}</section>"
    )


def _errata_html() -> str:
    import markdown

    from ppp_pin.robot import data_dir

    candidates = [
        data_dir().parent / "docs" / "errata.md",  # the wheel: ppp_pin/docs/errata.md
        Path(__file__).resolve().parent.parent / "docs" / "errata.md",  # the repository
    ]
    for path in candidates:
        if path.is_file():
            body = markdown.markdown(
                path.read_text(encoding="utf-8"), extensions=["tables", "fenced_code"]
            )
            # an anchor per entry ("### E12. ..." -> id="e12"), for the verification's links
            body = re.sub(r"<h3>(E\d+)\.", lambda m: f'<h3 id="{m.group(1).lower()}">'
                          f"{m.group(1)}.", body)
            return f'<section id="errata"><h2>Errata</h2>{body}{_BACK_TO_TOP}</section>'
    raise ResultFileError("docs/errata.md is missing from the installation")


_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em;
       color: #1d1d1f; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.88em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; vertical-align: top; }
table.verification td:nth-child(2) { overflow-wrap: anywhere; min-width: 6em; }
table.verification td:nth-child(1), table.verification td:nth-child(6),
table.verification td:nth-child(7), table.verification td:nth-child(8) { white-space: nowrap; }
mtable.bracket { padding: 0.1em 0.45em; margin: 0 0.2em;
  border-left: 1.5px solid; border-right: 1.5px solid;
  background: linear-gradient(currentColor, currentColor) left top / 0.35em 1.5px no-repeat,
    linear-gradient(currentColor, currentColor) left bottom / 0.35em 1.5px no-repeat,
    linear-gradient(currentColor, currentColor) right top / 0.35em 1.5px no-repeat,
    linear-gradient(currentColor, currentColor) right bottom / 0.35em 1.5px no-repeat; }
mtable.bracket mtd { padding: 0.05em 0.45em; }
th { background: #f2f2f2; }
code { background: #f5f5f5; padding: 0 0.2em; }
math[display=block] { margin: 0.4em 0 0.4em 1em; text-align: left; }
.gains math { display: inline-block; margin-right: 2em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
iframe.animation { width: 100%; height: 480px; border: 1px solid #ccc; }
.pass { color: #137333; font-weight: bold; } .erratum { color: #b06000; font-weight: bold; }
.fail { color: #c5221f; font-weight: bold; } .note { background: #fff8e1; padding: 0.3em; }
.skipped { color: #5f6368; font-weight: bold; }
.none-failed { color: #137333; }
nav#toc { background: #f7f7f9; border: 1px solid #ddd; padding: 0.4em 1em; margin: 1em 0; }
nav#toc ol { margin: 0.2em 0; padding-left: 1.4em; } nav#toc li { margin: 0.1em 0; }
blockquote.report-caption { margin: 0.4em 0 0 0; padding: 0.3em 0.8em; border-left: 3px solid #999;
  background: #fafafa; font-style: italic; }
p.top { text-align: right; margin: 0.3em 0; font-size: 0.9em; }
a#to-top { position: fixed; right: 1em; bottom: 1em; background: #fff; border: 1px solid #ccc;
  border-radius: 4px; padding: 0.2em 0.6em; text-decoration: none; font-size: 0.9em; }
"""

_BACK_TO_TOP = '<p class="top"><a href="#top">↑ back to top</a></p>'



# A browser keeps about 16 WebGL contexts per page: an animation is loaded only while its frame is
# near the view, and unloaded when it leaves, so scrolling through every experiment keeps working.
_LOAD_NEAR_VIEW = """
const frames = document.querySelectorAll("iframe.animation[data-src]");
const observer = new IntersectionObserver((entries) => {
  for (const entry of entries) {
    const frame = entry.target;
    if (entry.isIntersecting) {
      if (!frame.getAttribute("src")) frame.setAttribute("src", frame.dataset.src);
    } else if (frame.getAttribute("src")) {
      frame.removeAttribute("src");
    }
  }
}, { rootMargin: "300px 0px" });
frames.forEach((frame) => observer.observe(frame));
"""


#: The heading of a robot page's last section (where the PPP's page has its errata).
_NOT_RUN = "Families not run on this robot"


def _verification_heading(robot: str | None) -> str:
    return "Verification: every printed number" if robot is None else "Verification: every check"


def _page(
    model: str,
    experiments: str,
    verification: str,
    errata: str,
    summary: str,
    toc: str,
    robot: str | None = None,
) -> str:
    """The whole page; ``robot``: the name of another robot the page is for (None: the PPP's
    report)."""
    if robot is None:
        title = "ppp-pin: the PPP report reproduced and verified"
        heading = "The PPP manipulator: report reproduced and verified by ppp-pin"
        runs = (
            "Sections 6-15: control experiments (and, beyond the report, the same code on a "
            "UR5 and a Panda)"
        )
    else:
        title = f"ppp-pin: the report's sections 1-15 on {_e(robot)}"
        heading = (
            f"{_e(robot)}: the report's sections 1-15 on set-ups derived from it, verified "
            "by ppp-pin"
        )
        runs = "Sections 6-15: control experiments"
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{title}</title>"
        f"<style>{_STYLE}</style></head><body>"
        f'<h1 id="top">{heading}</h1>'
        f'{summary}<nav id="toc"><b>Contents</b>{toc}</nav>{model}'
        f'<section id="experiments"><h2>{runs}</h2>{experiments}'
        f"</section>{verification}{errata}"
        '<a id="to-top" href="#top" title="back to the top">↑ top</a>'
        f"<script>{_LOAD_NEAR_VIEW}</script></body></html>\n"
    )


def _section_group(section: int) -> tuple[str, str]:
    """(anchor, heading) of the group of experiments of a report section."""
    from ppp_pin import captions

    if section == 0:
        return "own", "Your own experiments (ppp_pin.Experiment)"
    if section > LAST_REPORT_SECTION:
        return "extra", "Beyond the report: the same laws on other robots"
    return f"s{section}", f"§{section} {captions.SECTION_TITLES.get(section, '')}".strip()


def _experiments_html(
    results: dict[str, Any], animate: bool, theories: dict[str, str]
) -> tuple[str, str]:
    """The experiments grouped by report section, and their table of contents (HTML)."""
    groups: dict[tuple[str, str], list[Any]] = {}
    for result in results.values():
        groups.setdefault(_section_group(result.spec.section), []).append(result)
    body, toc = [], []
    for (anchor, heading), members in groups.items():
        body.append(f'<h3 class="report-section" id="{anchor}">{_e(heading)}</h3>')
        body.extend(_experiment_html(r, animate, theories[r.name]) for r in members)
        links = ", ".join(f'<a href="#{_e(r.name)}">{_e(r.name)}</a>' for r in members)
        toc.append(f'<li><a href="#{anchor}">{_e(heading)}</a>: {links}</li>')
    return "\n".join(body), "<ol>" + "".join(toc) + "</ol>"


def _toc_html(model: str, experiments_toc: str, errata: str, robot: str | None = None) -> str:
    """Links to every model subsection, experiment section and experiment, the verification
    and every erratum (for another ``robot``: the families not run on it)."""
    headings = re.findall(r'<h3 id="(s\d+-\d+)">([^<]+)</h3>', model)
    model_links = ", ".join(f'<a href="#{anchor}">{_e(text)}</a>' for anchor, text in headings)
    entries = re.findall(r'<h3 id="(e\d+)">(E\d+)\.', errata)
    errata_links = " ".join(f'<a href="#{anchor}">{label}</a>' for anchor, label in entries)
    return (
        "<ol>"
        f'<li><a href="#model">Sections 1-5: the model</a>: {model_links}</li>'
        f'<li><a href="#experiments">Sections 6-15: control experiments</a>{experiments_toc}</li>'
        f'<li><a href="#verification">{_verification_heading(robot)}</a></li>'
        + (
            f'<li><a href="#errata">Errata</a>: {errata_links}</li>'
            if robot is None
            else f'<li><a href="#errata">{_NOT_RUN}</a></li>'
        )
        + "</ol>"
    )


def _summary_html(
    checks: Sequence[Any],
    counts: dict[str, int],
    errata: str,
    experiments: int,
    seconds: float,
    robot: str | None = None,
    not_run: int = 0,
) -> str:
    """The header line: the checks' verdicts and how they relate to the list of errata (for
    another ``robot``: the verdicts, and how many families do not fit it)."""
    if robot is not None:
        failed = counts.get("fail", 0)
        return (
            f'<p id="summary">{len(checks)} checks of {_e(robot)}\'s model (two derivations of '
            "each quantity) and of every run (its theory, its equations of motion): "
            f'<span class="pass">{counts.get("pass", 0)} pass</span>, '
            f'<span class="{"fail" if failed else "none-failed"}">{failed} fail</span>'
            + (f", {counts['skipped']} skipped (not compared: the symbolic time budget ran "
               "out; neither pass nor fail)" if counts.get("skipped") else "")
            + f". {not_run} of the report's families do not fit this robot (listed at the end). "
            f"{experiments} experiments, built in {seconds:.1f} s.</p>"
        )
    listed = re.findall(r'<h3 id="e\d+">(E\d+)\.', errata)
    confirmed = sorted(
        {c.erratum for c in checks if c.status == "erratum" and c.erratum},
        key=lambda label: int(label[1:]) if label[1:].isdigit() else 0,
    )
    failed = counts.get("fail", 0)
    span = f" ({listed[0]}-{listed[-1]})" if listed else ""
    return (
        f'<p id="summary">{len(checks)} checks of the numbers the report prints: '
        f'<span class="pass">{counts.get("pass", 0)} pass</span>, '
        f'<span class="erratum">{counts.get("erratum", 0)} confirm an erratum</span>, '
        f'<span class="{"fail" if failed else "none-failed"}">{failed} fail</span>. '
        f"The errata section lists {len(listed)} errata{span}: the "
        f"{counts.get('erratum', 0)} erratum checks confirm {len(confirmed)} of them "
        f"({', '.join(confirmed) or 'none'}); the others are errors in equations, labels or "
        "set-ups that no printed number shows, each with the test that shows it. "
        f"{experiments} experiments, built in {seconds:.1f} s.</p>"
    )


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
    if choice is None:
        loaded = load_robot()
        sections = modelinfo.model_sections(q=q, chain_sink=chain)
        errata = _errata_html()
    else:
        from ppp_pin.robot.catalog import robot_card

        sections = modelinfo.model_sections(
            loaded, card=robot_card(robot), q=q, chain_sink=chain
        )
        errata = (
            f'<section id="errata"><h2>{_NOT_RUN}</h2>'
            + ("".join(f"<p>{_e(line)}</p>" for line in skipped) or "<p>None.</p>")
            + "<p>The report's errata concern its PPP; this page is for another robot.</p>"
            + f"{_BACK_TO_TOP}</section>"
        )
    checks = verify(loaded, catalogue, chain[0] if chain else None,
                    sections["robot"].get("symbolic_budget"), derived=bool(chain))
    counts = dict(summarize(checks))
    seconds = time.perf_counter() - start
    model = _model_html(sections)
    experiments_body, experiments_toc = _experiments_html(results, animate, theories)
    name = None if choice is None else loaded.name
    page = _page(
        model,
        experiments_body,
        _verification_html(checks, name),
        errata,
        _summary_html(checks, counts, errata, len(results), seconds, name, len(skipped)),
        _toc_html(model, experiments_toc, errata, name),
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
