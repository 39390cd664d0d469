"""HTML pieces of the report page: escaping, numbers as the report prints them, tables and
matrices (MathML), limits in the joints' units."""

from __future__ import annotations

import html
import re
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np


def esc(value: Any) -> str:
    return html.escape(str(value))


_LONG_NUMBER = re.compile(
    r"(?<![\w.])-?\d+\.\d+(?:[eE][-+]?\d+)?(?![\w.])|(?<![\w.])-?\d+[eE][-+]?\d+"
)


_NEGATIVE_ZERO = re.compile(r"(?<![\w.])-0(?![\w.])")


def numbers(value: Any) -> str:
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
            return numbers(value[0])  # a one-joint robot's (x,) reads as x
        return "(" + ", ".join(numbers(v) for v in value) + ")"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {numbers(v)}" for k, v in value.items())
    return _NEGATIVE_ZERO.sub(
        "0", _LONG_NUMBER.sub(lambda m: f"{float(m.group(0)) + 0.0:.6g}", str(value))
    )


def fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, str) and ("*" in value or "_dot" in value):
        from ppp_pin import symbolic

        return symbolic.to_text(value)  # 3.88*d1_dot**2 -> 3.88 ḋ1²
    return str(value)


def format_list(values: Sequence[Any]) -> str:
    return "(" + ", ".join(fmt(float(v)) for v in values) + ")"


def math_matrix(name: str, rows: Any) -> str:
    """A matrix (nested lists of numbers or expression strings) as MathML.

    The brackets are drawn by CSS (``mtable.bracket``): an ``<mo>[</mo>`` only stretches to
    the matrix's height with an OpenType MATH font, which many machines lack.
    """
    array = rows if isinstance(rows, list) else np.asarray(rows).tolist()
    if not isinstance(array, list) or not array:
        return f"<math><mi>{esc(name)}</mi><mo>=</mo><mtext>{esc(fmt(rows))}</mtext></math>"
    if not isinstance(array[0], list):
        array = [[entry] for entry in array]
    body = "".join(
        "<mtr>"
        + "".join(f"<mtd><mtext>{esc(fmt(entry))}</mtext></mtd>" for entry in row)
        + "</mtr>"
        for row in array
    )
    return (
        f'<math display="block"><mrow><mi>{esc(name)}</mi><mo>=</mo>'
        f'<mtable class="bracket">{body}</mtable></mrow></math>'
    )


def math_line(name: str, expression: str) -> str:
    return (
        f'<math display="block"><mrow><mi>{esc(name)}</mi><mo>=</mo>'
        f"<mtext>{esc(fmt(expression))}</mtext></mrow></math>"
    )


def table(header: Sequence[str], rows: Iterable[Sequence[Any]], cls: str = "") -> str:
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{cell}</td>" for cell in row) + "</tr>" for row in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def limits(values: Sequence[Any]) -> str:
    """One number when every joint has the same limit, else the list."""
    if len(set(map(str, values))) == 1:
        return fmt(values[0])
    return "(" + ", ".join(fmt(v) for v in values) + ")"


def readable(text: str) -> str:
    """The report's inline LaTeX as plain text: ``$x_r = 0.4$`` -> ``x_r = 0.4``,
    ``$\\hat{\\theta}$`` -> θ̂."""
    return text.replace("\\hat{\\theta}", "θ\u0302").replace("$", "")


def breakable(text: str) -> str:
    """``text`` escaped, with a line-break opportunity after each comma and slash and inside
    dotted names: a long matrix such as ``[[0,1,0,d1+0.2],...]`` wraps between its entries,
    never inside a number."""
    escaped = esc(text).replace(",", ",<wbr>").replace("/", "/<wbr>")
    return re.sub(r"([._])(?=[A-Za-z])", r"\1<wbr>", escaped)  # dynamics.<wbr>rnea, not 0.5
