"""Resolving planned runs into tasks, each keyed by what defines its result.

A run's key is a SHA-256 over its resolved scenario (every default filled in, seed included)
and the SHA-256 of each component's FMU (or of the sources of a native component's whole
package, so that editing any module it uses makes its runs new). Two runs
with the same key produce the same result, so the store never computes a key twice and a
changed FMU makes every run that uses it new.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..fmu import file_sha256
from ..sources import builtin_fmu, native_class, native_fingerprint
from ..errors import ScenarioError
from ..scenario import apply_overrides, validate
from ..system import load_component
from .design import RunPlan


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run (plain data: it travels to other machines).

    Attributes
    ----------
    key : str
        Hex SHA-256 identifying the result.
    index : int
        First plan index with this key.
    scenario : dict
        The resolved scenario, as validated JSON-compatible data.
    base_dir, source : str
        Folder that relative FMU paths resolve against, and the file named in messages.
    point : dict
        Axis name → table value (available to metric expressions).
    metrics : dict
        Metric name → expression; ``success`` the success expression or None.
    fingerprints : dict
        Component name → SHA-256 the driver computed (FMU components only are compared).
    timeout_s : float
        Wall-clock limit of the run.
    """

    key: str
    index: int
    scenario: dict
    base_dir: str
    source: str
    point: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, str] = field(default_factory=dict)
    success: str | None = None
    fingerprints: dict[str, str] = field(default_factory=dict)
    timeout_s: float = 300.0


class Fingerprints:
    """Component fingerprints, computed once per distinct source (building builtin FMUs).

    Building in the driver, before any worker starts, also fills the FMU cache so that
    workers on this machine never compile concurrently.
    """

    def __init__(self, base_dir: Path, source: str):
        self.base_dir = Path(base_dir)
        self.source = source
        self._cache: dict[str, str] = {}

    def of(self, name: str, spec: dict) -> str:
        """SHA-256 of component ``name`` given its resolved scenario entry ``spec``."""
        ident = json.dumps({k: spec.get(k) for k in ("fmu", "native", "options")}, sort_keys=True)
        if ident not in self._cache:
            self._cache[ident] = self._compute(name, spec)
        return self._cache[ident]

    def _compute(self, name: str, spec: dict) -> str:
        if spec.get("native"):
            try:
                cls = native_class(spec["native"])
            except Exception as exc:  # noqa: BLE001 - one line naming the component
                raise ScenarioError(self.source, f"components.{name}.native", f"cannot load '{spec['native']}': {exc}") from None
            return native_fingerprint(cls)
        fmu = spec["fmu"]
        if fmu.startswith("builtin:"):
            try:
                return file_sha256(builtin_fmu(fmu.removeprefix("builtin:"), spec.get("options") or {}))
            except (KeyError, TypeError, ValueError):
                pass  # let the loader phrase the error
        from ..scenario import ComponentSpec

        _, path = load_component(name, ComponentSpec.model_validate(spec), self.base_dir, self.source)
        return file_sha256(path)


def run_key(scenario: dict, fingerprints: dict[str, str]) -> str:
    """Hex SHA-256 of a resolved scenario and its component fingerprints."""
    text = json.dumps({"scenario": scenario, "components": fingerprints}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def resolve_scenario(base: dict, plan: RunPlan, source: str) -> dict:
    """The validated scenario of ``plan`` as JSON-compatible data (defaults filled in)."""
    raw = apply_overrides(base, plan.overrides, source)
    return validate(raw, source).model_dump(mode="json", by_alias=True)


def make_tasks(spec, base: dict, base_file: Path, plans: list[RunPlan]) -> tuple[list[str], list[RunTask]]:
    """Key every plan; return the key of each plan and one task per distinct key."""
    source = str(base_file)
    prints = Fingerprints(base_file.parent, source)
    keys: list[str] = []
    tasks: dict[str, RunTask] = {}
    for plan in plans:
        scenario = resolve_scenario(base, plan, source)
        fingerprints = {name: prints.of(name, comp) for name, comp in scenario["components"].items()}
        key = run_key(scenario, fingerprints)
        keys.append(key)
        if key not in tasks:
            tasks[key] = RunTask(key=key, index=plan.index, scenario=scenario, base_dir=str(base_file.parent),
                                 source=source, point=plan.point, metrics=dict(spec.metrics), success=spec.success,
                                 fingerprints=fingerprints, timeout_s=spec.timeout_s)
    return keys, list(tasks.values())
