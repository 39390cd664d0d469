"""How the symbolic model is written: a hand derivation's notation for sympy expressions.

:func:`readable` combines products of sines and cosines (cos q1 cos q2 - sin q1 sin q2 ->
cos(q1 + q2)) and shortens numbers; :func:`to_text` prints an expression or a matrix as the
report does (decimals, no ``*``, ḋ1 and d̈1 for rates), :func:`unicode_text` turns the JSON's
plain text into that notation.

This module imports sympy; it is only loaded on demand.
"""

from __future__ import annotations

from typing import Any

import sympy as sp

__all__ = ["cancelled", "readable", "to_text", "unicode_text"]

#: Above this many operations an expression is printed as it is (no trigonometric
#: combination): a bound on the time the text of a big expression takes.
_COMBINE_OPS = 300

#: A number with at most this many significant digits is printed exactly (what a file or a
#: student writes, 0.3, 27.511164); any other to 6 significant digits.
_EXACT_DIGITS = 9


def cancelled(expr: sp.Expr) -> sp.Expr:
    """An entry of numerator / det J_A^k with the denominator cancelled where that is cheap
    (fewer than :data:`_COMBINE_OPS` operations): ``trigsimp(cancel(expr))`` when it is
    shorter and keeps the entry's own sines and cosines (no tan, no new angles), e.g.
    2.09788 (cos²q3 − cos⁴q3) / (sin²q3 cos²q3) → 2.09788; else the entry as it is."""
    if sp.count_ops(expr) >= _COMBINE_OPS:
        return expr

    def angles(e: sp.Expr) -> set[sp.Expr]:
        return {f.args[0] for f in e.atoms(sp.sin, sp.cos)}

    cancelled = sp.cancel(expr)
    for candidate in (sp.trigsimp(cancelled), cancelled):
        if (candidate.has(sp.tan, sp.cot, sp.sec, sp.csc) or not angles(candidate) <= angles(expr)
                or sp.count_ops(candidate) >= sp.count_ops(expr)):  # fmt: skip
            continue
        # a number factored out of a sum goes back in (1.2 (sin²q − 1), not 1e-12 (...))
        coeff, rest = candidate.as_coeff_Mul()
        sums = [arg for arg in sp.Mul.make_args(rest) if arg.is_Add]
        if coeff != 1 and sums:
            others = [arg for arg in sp.Mul.make_args(rest) if arg is not sums[0]]
            candidate = sp.Mul(sp.expand(coeff * sums[0]), *others)
        return candidate
    return expr


def _short(value: sp.Number) -> sp.Float:
    """``value`` as printed: its exact decimal when it has at most :data:`_EXACT_DIGITS`
    significant digits, else rounded to 6."""
    number = float(value)
    for digits in range(1, _EXACT_DIGITS + 1):
        text = f"{number:.{digits}g}"
        if (sp.Rational(text) == value) if value.is_Rational else float(text) == number:
            return sp.Float(text, 15)
    return sp.Float(f"{number:.6g}", 15)


def _shortened(expr: sp.Expr) -> sp.Expr:
    """Every non-integer number of ``expr`` by :func:`_short`; exponents, π and surds kept."""
    if expr.is_Number:
        return expr if expr.is_Integer else _short(expr)
    if expr.is_Pow:
        return sp.Pow(_shortened(expr.base), expr.exp)
    if not expr.args or isinstance(expr, sp.NumberSymbol):
        return expr
    if expr.is_Mul and any(isinstance(arg, sp.NumberSymbol) for arg in expr.args):
        return expr.func(*[arg if arg.is_Rational else _shortened(arg) for arg in expr.args])
    return expr.func(*[_shortened(arg) for arg in expr.args])


def readable(expr: Any) -> sp.Expr:
    """``expr`` as a hand derivation writes it: products of sines and cosines of joint angles
    combined into those of sums (cos q1 cos q2 − sin q1 sin q2 → cos(q1 + q2), sympy's fu
    rule TR10i) where the expression is small (< 300 operations), numbers by :func:`_short`.
    The value is unchanged up to that rounding (6 significant digits)."""
    from sympy.simplify.fu import TR10i

    expr = sp.sympify(expr)
    if expr.has(sp.sin, sp.cos) and sp.count_ops(expr) < _COMBINE_OPS:
        expr = TR10i(expr)
    return _shortened(expr)


def to_text(expr: Any, unicode: bool = True) -> str:
    """An expression as the report prints it (:func:`readable`): decimals, no ``*``, ḋ1 and
    d̈1 for rates.

    A matrix becomes one bracketed, column-aligned line per row. ``unicode=False`` keeps
    sympy's plain names (``3.88*d1_dot**2 + ...``), which is what the JSON output uses.
    """
    if isinstance(expr, (sp.MatrixBase, sp.NDimArray)):
        matrix = sp.Matrix(expr)
        cells = [
            [to_text(matrix[i, j], unicode) for j in range(matrix.cols)] for i in range(matrix.rows)
        ]
        widths = [max(len(row[j]) for row in cells) for j in range(matrix.cols)]
        return "\n".join(
            "[ " + "  ".join(text.rjust(width) for text, width in zip(row, widths)) + " ]"
            for row in cells
        )
    import re

    text = sp.sstr(readable(expr), full_prec=False)
    text = re.sub(r"(?<![\d.])(\d+)\.0(?![\d])", r"\1", text)  # 2.0*d3_ddot -> 2*d3_ddot
    return unicode_text(text) if unicode else text


def unicode_text(text: str) -> str:
    """The plain text of :func:`to_text` (``unicode=False``: what the JSON holds) as the
    report prints it: ḋ1, d̈1 for rates, superscript powers, no ``*``."""
    import re
    import unicodedata

    def rate(match: re.Match[str]) -> str:
        letter, index, kind = match.group(1), match.group(2), match.group(3)
        mark = "\u0308" if kind == "ddot" else "\u0307"
        return f"{letter}{mark}{index}"

    text = re.sub(r"\b([a-z])(\d)_(ddot|dot)\b", rate, text)
    superscripts = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
    text = re.sub(r"\*\*(\d+)", lambda m: m.group(1).translate(superscripts), text)
    text = text.replace("*", " ")
    return unicodedata.normalize("NFC", text)  # d + combining dot -> ḋ (U+1E0B)

