"""The framework's layering, checked on its source: privates stay private, the master stays small."""

from __future__ import annotations

import ast
from pathlib import Path

COSIM = Path(__file__).resolve().parents[2] / "cosim"
#: The stepping machinery: the master, its plan, loops, observers and the compiled loop.
MASTER = ["master.py", "plan.py", "stepping.py", "observers.py", "kernel/__init__.py"]
#: Names with a leading underscore that are public API of their library.
PUBLIC_UNDERSCORED = {"_exit", "_fields_", "_asdict", "_replace"}


def modules():
    return sorted(COSIM.rglob("*.py"))


def test_no_module_reads_another_ones_private_names():
    found = []
    for path in modules():
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                owner = node.value
                if not (isinstance(owner, ast.Name) and owner.id in ("self", "cls")) and node.attr not in PUBLIC_UNDERSCORED:
                    found.append(f"{path.relative_to(COSIM)}:{node.lineno} .{node.attr}")
            if isinstance(node, ast.ImportFrom):
                found += [f"{path.relative_to(COSIM)}:{node.lineno} import {alias.name}" for alias in node.names
                          if alias.name.startswith("_") and not alias.name.startswith("__")]
    assert not found, "private names used across modules:\n" + "\n".join(found)


def test_every_function_of_the_master_is_under_60_lines():
    long = []
    for name in MASTER:
        tree = ast.parse((COSIM / name).read_text())
        long += [f"{name}:{node.name} ({node.end_lineno - node.lineno + 1} lines)" for node in ast.walk(tree)
                 if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.end_lineno - node.lineno + 1 >= 60]
    assert not long, long


def test_the_framework_imports_nothing_of_the_human_system():
    """``cosim`` runs any FMI components: the ``components`` packages plug in through entry points."""
    found = []
    for path in modules():
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            found += [f"{path.relative_to(COSIM)}:{node.lineno} {name}" for name in names
                      if name == "components" or name.startswith("components.")]
    assert not found, found
