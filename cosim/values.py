"""Scenario-level named values: a quantity stated once, referenced wherever it is needed.

A scenario may carry a ``values`` mapping of names to numbers or to expressions over other
values; anywhere in ``components`` (parameters, options, inputs, at any depth) a string
``${expression}`` stands for that expression's value and ``$name`` for one value (the short
form also works inside YAML flow mappings ``{...}``, where ``${...}`` must be quoted)::

    values:
      height_m: 1.75
      bmi: 24.0
      mass_kg: ${bmi * height_m ** 2}
    components:
      body: {native: body, parameters: {mass_kg: $mass_kg, height_m: $height_m}}
      controller: {fmu: "builtin:qp_controller", options: {mass_kg: $mass_kg, height_m: $height_m}}

Expressions use the arithmetic of :mod:`cosim.sweep.expressions` (no calls but its pure
functions). :func:`resolve` replaces every reference by its number before the schema sees the
scenario, and ``values`` by the resolved numbers, so a run's ``run.json`` and a sweep's run key
hold plain numbers. A sweep axis may set ``values.NAME`` like any other key.
"""

from __future__ import annotations

import ast
import copy
import math
import re
from typing import Any

from .errors import ScenarioError

_REFERENCE = re.compile(r"^\$\{(.*)\}$", re.DOTALL)
_NAME = re.compile(r"^\$([A-Za-z_][A-Za-z0-9_]*)$")
#: Functions an expression may call: pure arithmetic only.
_FUNCTIONS = {"abs": abs, "min": min, "max": max, "round": round, "sqrt": math.sqrt, "log10": math.log10,
              "float": float}


def _reference(value: Any) -> str | None:
    """The expression of a ``${...}`` string, else None."""
    if isinstance(value, str):
        match = _REFERENCE.match(value.strip()) or _NAME.match(value.strip())
        if match:
            return match.group(1).strip()
    return None


def _names_in(expression: str) -> list[str]:
    tree = ast.parse(expression, mode="eval")
    return [n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and n.id not in _FUNCTIONS]


def _evaluate(expression: str, known: dict[str, float], source: str, key: str) -> float:
    from .sweep.expressions import check_expression

    problem = check_expression(expression)
    if problem is None:
        calls = [n.func.id for n in ast.walk(ast.parse(expression, mode="eval"))
                 if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
        bad = [c for c in calls if c not in _FUNCTIONS]
        if bad:
            problem = f"only these functions may be called: {', '.join(_FUNCTIONS)} (in {expression!r})"
    if problem is not None:
        raise ScenarioError(source, key, problem)
    missing = [n for n in _names_in(expression) if n not in known]
    if missing:
        names = ", ".join(sorted(known)) or "none"
        raise ScenarioError(source, key, f"'{missing[0]}' is not a name in values (values: {names})")
    try:
        value = eval(compile(ast.parse(expression, mode="eval"), "<value>", "eval"),  # noqa: S307 - checked
                     {"__builtins__": {}}, {**_FUNCTIONS, **known})
    except (ArithmeticError, ValueError, TypeError) as exc:
        raise ScenarioError(source, key, f"cannot evaluate {expression!r}: {exc}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(source, key, f"{expression!r} is not a finite number (got {value!r})")
    return value


def resolve_values(values: Any, source: str) -> dict[str, float | int | bool]:
    """Numbers of a ``values`` mapping: expressions evaluated in dependency order, cycles refused."""
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise ScenarioError(source, "values", f"expected a mapping of names to numbers or ${{expressions}}, "
                                              f"got a {type(values).__name__}")
    pending: dict[str, str] = {}
    known: dict[str, float | int | bool] = {}
    for name, value in values.items():
        key = f"values.{name}"
        if not str(name).isidentifier():
            raise ScenarioError(source, key, f"name '{name}' is not an identifier (letters, digits, _)")
        expression = _reference(value)
        if expression is not None:
            pending[name] = expression
        elif isinstance(value, (bool, int, float)) and (isinstance(value, bool) or math.isfinite(value)):
            known[name] = value
        else:
            raise ScenarioError(source, key, f"expected a number or a ${{expression}} (got {value!r})")
    while pending:
        ready = [n for n, e in pending.items() if all(m in known or m not in values for m in _names_in(e))]
        if not ready:
            cycle = ", ".join(sorted(pending))
            raise ScenarioError(source, f"values.{sorted(pending)[0]}", f"values refer to each other in a cycle ({cycle})")
        for name in ready:
            known[name] = _evaluate(pending.pop(name), known, source, f"values.{name}")
    return {name: known[name] for name in values}


def _substitute(node: Any, known: dict[str, float], source: str, key: str) -> Any:
    if isinstance(node, dict):
        return {k: _substitute(v, known, source, f"{key}.{k}") for k, v in node.items()}
    if isinstance(node, list):
        return [_substitute(v, known, source, f"{key}[{i}]") for i, v in enumerate(node)]
    expression = _reference(node)
    return node if expression is None else _evaluate(expression, known, source, key)


def resolve(raw: dict, source: str) -> dict:
    """``raw`` with ``values`` resolved to numbers and every ``${...}`` in ``components`` replaced.

    A scenario without ``values`` and references is returned unchanged (the same object).
    """
    if "values" not in raw and not _has_reference(raw.get("components")):
        return raw
    data = copy.deepcopy(raw)
    known = resolve_values(data.get("values"), source)
    if "values" in data:
        data["values"] = known
    if isinstance(data.get("components"), dict):
        data["components"] = _substitute(data["components"], known, source, "components")
    return data


def _has_reference(node: Any) -> bool:
    if isinstance(node, dict):
        return any(_has_reference(v) for v in node.values())
    if isinstance(node, list):
        return any(_has_reference(v) for v in node)
    return _reference(node) is not None
