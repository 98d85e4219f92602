"""Small arithmetic/boolean expressions for metrics and the success criterion.

An expression such as ``stable and abs(final_error_m) < 0.005`` is evaluated against the
run's post-processing summary, its axis values and the recorded frame. Only names, numbers,
arithmetic, comparisons, boolean operators, subscripts of names and calls of the functions
in :data:`FUNCTIONS` are allowed: a sweep file is data, not code.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

_ALLOWED = (
    ast.Expression, ast.BoolOp, ast.BinOp, ast.UnaryOp, ast.Compare, ast.IfExp, ast.Call, ast.Name,
    ast.Load, ast.Constant, ast.And, ast.Or, ast.Not, ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow,
    ast.Mod, ast.FloorDiv, ast.USub, ast.UAdd, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE,
    ast.Subscript, ast.Tuple, ast.List,
)


def _signal(frame, name: str) -> np.ndarray:
    if frame is None or name not in frame:
        raise KeyError(f"no recorded signal '{name}'")
    return frame[name].to_numpy()


def _functions(frame, names: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Functions an expression may call; signal functions read the recorded ``frame``.

    ``get("name", default)`` is a summary key or axis that only some runs have (a diagnostic
    that one controller of a facet reports and the other does not), ``default`` otherwise.
    """
    known = {} if names is None else names
    return {
        "get": lambda name, default=None: known.get(name, default),
        "abs": abs, "min": min, "max": max, "round": round, "float": float, "bool": bool,
        "sqrt": math.sqrt, "log10": math.log10, "isfinite": lambda v: bool(np.all(np.isfinite(v))),
        "final": lambda name: float(_signal(frame, name)[-1]),
        "peak": lambda name: float(np.max(np.abs(_signal(frame, name)))),
        "peak_time": lambda name: float(_signal(frame, "time")[np.argmax(np.abs(_signal(frame, name)))]),
        "mean": lambda name: float(np.mean(_signal(frame, name))),
        "rms": lambda name: float(np.sqrt(np.mean(_signal(frame, name) ** 2))),
    }


FUNCTIONS = tuple(_functions(None))


def check_expression(text: str) -> str | None:
    """Why ``text`` is not an allowed expression, or None when it is."""
    if not isinstance(text, str) or not text.strip():
        return "expected a non-empty expression"
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        return f"not a valid expression: {exc.msg} in {text!r}"
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED):
            return f"{type(node).__name__} is not allowed in {text!r}"
        if isinstance(node, ast.Call) and not (isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS):
            return f"only these functions may be called: {', '.join(FUNCTIONS)} (in {text!r})"
    return None


def evaluate(text: str, names: Mapping[str, Any], frame=None) -> Any:
    """Value of ``text`` with ``names`` (summary, axes) and signal functions over ``frame``.

    Raises
    ------
    KeyError
        If the expression names something the run did not produce.
    """
    code = compile(ast.parse(text, mode="eval"), "<metric>", "eval")
    scope = {**_functions(frame, names), **names}
    missing = [n.id for n in ast.walk(ast.parse(text, mode="eval")) if isinstance(n, ast.Name) and n.id not in scope]
    if missing:
        raise KeyError(f"'{missing[0]}' is neither a summary key, an axis nor a function")
    return eval(code, {"__builtins__": {}}, scope)  # noqa: S307 - checked by check_expression
