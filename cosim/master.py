"""The co-simulation master: fixed-step, multi-rate exchange between components over links.

Time is a grid of base steps ``t_n = start + n·h``. A component of period ``P = k·h`` steps at
every ``n`` divisible by ``k``, over ``[t_n, t_n + P)``.

- **Jacobi** (default): every component due at ``t_n`` reads inputs computed from outputs
  *published* at ``t_n``; the outputs of a step become visible when the step ends, at
  ``t_n + P``. Between steps a component's published outputs hold (zero-order hold).
- **Gauss–Seidel**: components step in order, and a component's outputs are published as
  soon as its step returns, so later components in the same base step read them.

Links are updated once per base step, just before their receiver would read (whether or not
it is due), so latency is counted in base steps whatever the periods.
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .component import ComponentError
from .errors import RunError
from .links import Link
from .recorder import Recorder
from .system import System


@dataclass
class _Slot:
    """A component's buffers: inputs it reads, outputs it publishes."""

    name: str
    period_steps: int
    in_refs: np.ndarray
    in_values: np.ndarray
    out_refs: np.ndarray
    out_names: list[str]
    published: np.ndarray
    scratch: np.ndarray
    pending: np.ndarray
    pending_step: int = -1
    links_in: list = field(default_factory=list)
    write: object = None
    read: object = None


@dataclass
class RunStats:
    """Wall-clock accounting of a run (seconds)."""

    setup_s: float = 0.0
    stepping_s: float = 0.0
    component_s: dict[str, float] = field(default_factory=dict)
    steps: int = 0


class Master:
    """Runs an assembled :class:`System` from its start to its end time."""

    def __init__(self, system: System, profile: bool = False):
        self.system = system
        self.scenario = system.scenario
        self.profile = profile
        self.stats = RunStats()

    def _period_steps(self, name: str) -> int:
        return int(round(self.scenario.period_of(name) / self.scenario.step_s))

    def run(self, progress: Callable[[int, int], None] | None = None) -> tuple:
        """Set up, step and record. Returns ``(frame, stats)``; raises :class:`RunError`."""
        scenario, system = self.scenario, self.system
        h, t0 = scenario.step_s, scenario.start_s
        total_steps = int(round(scenario.duration_s / h))
        start_clock = wallclock.perf_counter()

        slots: dict[str, _Slot] = {}
        for name, comp in system.components.items():
            spec = scenario.components[name]
            try:
                comp.setup(t0, spec.parameters)
            except ComponentError as exc:
                raise RunError(str(exc)) from None
            except (ValueError, TypeError) as exc:
                raise RunError(f"component '{name}': setup failed: {exc}") from None
            variables = comp.variables
            inputs = [v.name for v in variables if v.causality == "input" and v.type == "Real"]
            outputs = [v.name for v in variables if v.causality == "output" and v.type == "Real"]
            in_values = np.array(
                [spec.inputs.get(n, variables[comp.reference(n)].start or 0.0) for n in inputs], dtype=float
            )
            slot = _Slot(
                name=name,
                period_steps=self._period_steps(name),
                in_refs=np.array([comp.reference(n) for n in inputs], dtype=np.int64),
                in_values=in_values,
                out_refs=np.array([comp.reference(n) for n in outputs], dtype=np.int64),
                out_names=outputs,
                published=np.zeros(len(outputs)),
                scratch=np.zeros(len(outputs)),
                pending=np.zeros(len(outputs)),
            )
            slot.write = comp.real_writer(slot.in_refs, slot.in_values) if len(inputs) else None
            slot.read = comp.real_reader(slot.out_refs, slot.scratch) if len(outputs) else None
            self._read(slot, t0)
            slot.published[:] = slot.scratch
            slots[name] = slot

        links = []
        for resolved in system.links:
            src, dst = slots[resolved.source], slots[resolved.target]
            src_index = np.array([src.out_names.index(v) for v in resolved.source_vars], dtype=np.int64)
            in_names = [v.name for v in system.components[resolved.target].variables if v.causality == "input" and v.type == "Real"]
            dst_pos = np.array([in_names.index(v) for v in resolved.target_vars], dtype=np.int64)
            spec = resolved.spec
            link = Link(
                resolved.name, len(src_index), resolved.timing,
                noise_std=spec.noise_std, quantization=spec.quantization,
                saturation=spec.saturation, loss_probability=spec.loss_probability, seed=scenario.seed,
            )
            link.reset(src.published[src_index])
            dst.links_in.append((link, src, src_index, dst_pos))
            links.append(link)

        columns, column_source = self._record_plan(slots)
        record_every = int(round((scenario.record.period_s or h) / h))
        rows = total_steps // record_every + 1
        recorder = Recorder([f"{c}.{v}" for c, v in columns], rows)
        record_buffer = np.zeros(len(columns))

        order = [slots[n] for n in system.order()]
        jacobi = scenario.algorithm == "jacobi"
        self.stats.setup_s = wallclock.perf_counter() - start_clock
        component_time = {n: 0.0 for n in slots}
        stepping_start = wallclock.perf_counter()
        report_every = max(1, total_steps // 200)
        profile = self.profile

        for n in range(total_steps + 1):
            t = t0 + n * h
            if jacobi:
                for slot in order:
                    if 0 <= slot.pending_step <= n:
                        slot.published[:] = slot.pending
                        slot.pending_step = -1
            is_record_step = n % record_every == 0
            if is_record_step:
                for i, (slot, index, is_input) in enumerate(column_source):
                    if not is_input:
                        record_buffer[i] = slot.published[index]
            for slot in order:
                for link, src, src_index, dst_pos in slot.links_in:
                    slot.in_values[dst_pos] = link.transfer(n, src.published[src_index])
                if n == total_steps or n % slot.period_steps:
                    continue
                comp = system.components[slot.name]
                period = slot.period_steps * h
                clock = wallclock.perf_counter() if profile else 0.0
                try:
                    if slot.write is not None:
                        slot.write()
                    comp.do_step(t, period)
                except ComponentError as exc:
                    raise RunError(str(exc)) from None
                self._read(slot, t + period)
                if profile:
                    component_time[slot.name] += wallclock.perf_counter() - clock
                if jacobi:
                    # outputs of [t, t+P) become visible at t+P
                    slot.pending[:] = slot.scratch
                    slot.pending_step = n + slot.period_steps
                else:
                    slot.published[:] = slot.scratch
            if is_record_step:
                for i, (slot, index, is_input) in enumerate(column_source):
                    if is_input:
                        record_buffer[i] = slot.in_values[index]
                recorder.record(t, record_buffer)
            if progress is not None and (n % report_every == 0 or n == total_steps):
                progress(n, total_steps)

        self.stats.stepping_s = wallclock.perf_counter() - stepping_start
        self.stats.component_s = component_time
        self.stats.steps = total_steps
        return recorder.frame(), self.stats

    def _read(self, slot: _Slot, time: float) -> None:
        """Read a component's outputs into its scratch buffer and refuse non-finite values."""
        if slot.read is None:
            return
        try:
            slot.read()
        except ComponentError as exc:
            raise RunError(str(exc)) from None
        out = slot.scratch
        if not math.isfinite(out.sum()):
            bad = [slot.out_names[i] for i in np.flatnonzero(~np.isfinite(out))[:5]]
            raise RunError(f"component '{slot.name}': non-finite output {', '.join(bad)} at t={time:.9g} s")

    def _record_plan(self, slots: dict[str, _Slot]):
        """Columns to record and, for each, the slot, index and whether it is an input."""
        columns, sources = [], []
        for comp_name, var in self.system.recorded:
            slot = slots[comp_name]
            comp = self.system.components[comp_name]
            causality = comp.variables[comp.reference(var)].causality
            if causality == "output":
                sources.append((slot, slot.out_names.index(var), False))
            else:
                in_names = [v.name for v in comp.variables if v.causality == "input" and v.type == "Real"]
                sources.append((slot, in_names.index(var), True))
            columns.append((comp_name, var))
        return columns, sources

