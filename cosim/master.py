"""The co-simulation master: fixed-step, multi-rate exchange between components over links.

Time is a grid of base steps ``t_n = start + n·h`` (counted in integer nanoseconds when start
and step are whole nanoseconds, see :mod:`cosim.timegrid`). A component of period ``P = k·h``
steps at every ``n`` divisible by ``k``, over ``[t_n, t_n + P)``.

- **Jacobi** (default): every component due at ``t_n`` reads inputs computed from outputs
  *published* at ``t_n``; the outputs of a step become visible when the step ends, at
  ``t_n + P``. Between steps a component's published outputs hold (zero-order hold).
- **Gauss–Seidel**: components step in order, and a component's outputs are published as
  soon as its step returns, so later components in the same base step read them.

Links are updated once per base step, just before their receiver would read (whether or not
it is due), so latency is counted in base steps whatever the periods.
"""

from __future__ import annotations

import ctypes
import inspect
import math
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import kernel as compiled
from .component import ComponentError
from .components import _STATUS, FmuComponent
from .errors import RunError, ScenarioError
from .links import Link
from .recorder import Recorder
from .system import System, derived_order
from .timegrid import TimeGrid

#: Whether :meth:`Master.run` uses the compiled kernel for eligible systems (see
#: :mod:`cosim.kernel`); ``Master(..., kernel=...)`` overrides it per master.
USE_KERNEL = True


@dataclass
class _Slot:
    """A component's place in the master's buffers.

    Its inputs and outputs are contiguous slices of the master's global input and output
    arrays, so that ideal links are one gather per step and the finiteness check one sum.
    """

    name: str
    period_steps: int
    period_s: float
    in_names: list[str]
    out_names: list[str]
    inputs: slice
    outputs: slice
    write: Callable[[], None]
    read: Callable[[], None]
    step: Callable[[float, float], None]
    component: object = None
    in_vr: np.ndarray | None = None
    out_vr: np.ndarray | None = None
    pending_step: int = -1
    gather_src: np.ndarray | None = None
    gather_dst: np.ndarray | None = None
    impaired: list = field(default_factory=list)


def _nothing() -> None:
    return None


def _setup(component, start_time: float, parameters, inputs: dict[str, float]) -> None:
    """Set a component up with its initial inputs applied before initialisation ends.

    Components whose ``setup`` takes ``inputs`` get them there; for the others they are set
    right after, before their initial outputs are read.
    """
    try:
        accepts = "inputs" in inspect.signature(component.setup).parameters
    except (TypeError, ValueError):
        accepts = False
    if accepts:
        component.setup(start_time, parameters, inputs=inputs)
        return
    component.setup(start_time, parameters)
    if inputs:
        names = list(inputs)
        component.set_real(np.array([component.reference(n) for n in names], dtype=np.int64),
                           np.array([inputs[n] for n in names], dtype=float))


@dataclass
class RunStats:
    """Wall-clock accounting of a run (seconds)."""

    setup_s: float = 0.0
    stepping_s: float = 0.0
    component_s: dict[str, float] = field(default_factory=dict)
    steps: int = 0


class Master:
    """Runs an assembled :class:`System` from its start to its end time.

    Parameters
    ----------
    system : System
    profile : bool
        Time each component's communication steps (``stats.component_s``: inputs in, step,
        outputs out), in whichever loop runs.
    kernel : bool or None
        Whether an eligible system runs in the compiled kernel (:mod:`cosim.kernel`);
        None follows the module switch :data:`USE_KERNEL`. Both loops give bit-identical
        results; ``kernel=False`` forces the Python loop.
    """

    def __init__(self, system: System, profile: bool = False, kernel: bool | None = None, watch=None):
        self.system = system
        self.scenario = system.scenario
        self.profile = profile
        self.kernel = kernel
        #: A :class:`cosim.supervise.Watch` when a supervising process watches this run: the
        #: master tells it where it is and records into its table on disk.
        self.watch = watch
        self.stats = RunStats()
        #: True when the last :meth:`run` stepped in the compiled kernel.
        self.used_kernel = False
        self._recorder: Recorder | None = None
        self._active_kernel: compiled.KernelRun | None = None

    def partial_frame(self):
        """The rows recorded before a run failed (None before recording started)."""
        if self._recorder is None:
            return None
        if self._active_kernel is not None:
            self._recorder._count = self._active_kernel.rows_done
        return self._recorder.frame()

    def _period_steps(self, name: str) -> int:
        return int(round(self.scenario.period_of(name) / self.scenario.step_s))

    def initialise(self) -> list[tuple]:
        """Set every component up, senders first, with its linked inputs at their initial values.

        Components are initialised in the order senders → receivers (cycles broken in
        declaration order), each with its linked inputs at the senders' initial outputs, so
        that e.g. a filter starts in steady state for the load it really sees at t0.
        Returns, per component in declaration order, ``(name, component, input names,
        output names, initial input values)``; ``self.initial_inputs`` maps each component
        to the input values it was initialised with, ``self.initial_outputs`` to its outputs
        after initialisation.
        """
        scenario, system = self.scenario, self.system
        t0 = scenario.start_s
        initial_outputs: dict[str, dict[str, float]] = {}
        layout_by_name = {}
        for name in derived_order(list(system.components), system.links, through_latency=True):
            comp = system.components[name]
            spec = scenario.components[name]
            variables = comp.variables
            in_names = [v.name for v in variables if v.causality == "input" and v.type == "Real"]
            out_names = [v.name for v in variables if v.causality == "output" and v.type == "Real"]
            start_inputs = {n: float(spec.inputs.get(n, variables[comp.reference(n)].start or 0.0)) for n in in_names}
            for link in system.links:
                if link.target == name and link.source in initial_outputs:
                    for s_var, d_var in zip(link.source_vars, link.target_vars):
                        start_inputs[d_var] = initial_outputs[link.source][s_var]
            if self.watch is not None:
                self.watch.setting_up(list(system.components).index(name))
            try:
                _setup(comp, t0, spec.parameters, start_inputs)
                values = np.zeros(len(out_names))
                if out_names:
                    comp.get_real(np.array([comp.reference(v) for v in out_names], dtype=np.int64), values)
            except (ComponentError, ValueError, TypeError) as exc:
                # a component that refuses its set-up refuses what the scenario gave it
                raise ScenarioError(system.source, f"components.{name}", f"set-up failed: {exc}") from None
            initial_outputs[name] = dict(zip(out_names, values.tolist()))
            layout_by_name[name] = (name, comp, in_names, out_names, [start_inputs[n] for n in in_names])
        self.initial_inputs = {name: dict(zip(item[2], item[4])) for name, item in layout_by_name.items()}
        self.initial_outputs = initial_outputs
        return [layout_by_name[name] for name in system.components]

    def run(self, progress: Callable[[int, int], None] | None = None) -> tuple:
        """Set up, step and record. Returns ``(frame, stats)``; raises :class:`RunError`."""
        scenario, system = self.scenario, self.system
        h, t0 = scenario.step_s, scenario.start_s
        self.grid = grid = TimeGrid(t0, h)
        total_steps = int(round(scenario.duration_s / h))
        start_clock = wallclock.perf_counter()

        layout = self.initialise()
        n_in = sum(len(item[2]) for item in layout)
        n_out = sum(len(item[3]) for item in layout)
        self.inputs = inputs = np.zeros(n_in)
        self.published = published = np.zeros(n_out)
        self._scratch = scratch = np.zeros(n_out)
        pending = np.zeros(n_out)

        slots: dict[str, _Slot] = {}
        i0 = o0 = 0
        for name, comp, in_names, out_names, starts in layout:
            ins, outs = slice(i0, i0 + len(in_names)), slice(o0, o0 + len(out_names))
            i0, o0 = ins.stop, outs.stop
            inputs[ins] = starts
            in_refs = np.array([comp.reference(v) for v in in_names], dtype=np.int64)
            out_refs = np.array([comp.reference(v) for v in out_names], dtype=np.int64)
            k = int(round(scenario.period_of(name) / h))
            slot = _Slot(
                name=name, period_steps=k, period_s=grid.period(k), in_names=in_names, out_names=out_names,
                inputs=ins, outputs=outs,
                write=comp.real_writer(in_refs, inputs[ins]) if in_names else _nothing,
                read=comp.real_reader(out_refs, scratch[outs]) if out_names else _nothing,
                step=comp.do_step,
                component=comp,
            )
            if isinstance(comp, FmuComponent):
                slot.in_vr, slot.out_vr = comp._vr[in_refs], comp._vr[out_refs]
            try:
                slot.read()
            except ComponentError as exc:
                raise RunError(str(exc)) from None
            self._check_finite(slot, scratch, t0)
            slots[name] = slot
        published[:] = scratch

        # -- links: ideal ones become one gather, the others keep their own buffers ------
        order = [slots[n] for n in system.order()]
        jacobi = scenario.algorithm == "jacobi"
        ideal_src: dict[str, list[int]] = {n: [] for n in slots}
        ideal_dst: dict[str, list[int]] = {n: [] for n in slots}
        for resolved in system.links:
            src, dst = slots[resolved.source], slots[resolved.target]
            src_index = np.array([src.outputs.start + src.out_names.index(v) for v in resolved.source_vars], dtype=np.int64)
            dst_index = np.array([dst.inputs.start + dst.in_names.index(v) for v in resolved.target_vars], dtype=np.int64)
            spec = resolved.spec
            link = Link(
                resolved.name, len(src_index), resolved.timing,
                noise_std=spec.noise_std, quantization=spec.quantization,
                saturation=spec.saturation, loss_probability=spec.loss_probability, seed=scenario.seed,
            )
            if link.is_ideal:
                ideal_src[dst.name] += src_index.tolist()
                ideal_dst[dst.name] += dst_index.tolist()
            else:
                link.reset(published[src_index])
                dst.impaired.append((link, src_index, dst_index))
        for slot in slots.values():
            slot.gather_src = np.array(ideal_src[slot.name], dtype=np.int64)
            slot.gather_dst = np.array(ideal_dst[slot.name], dtype=np.int64)
        all_src = np.concatenate([slot.gather_src for slot in order]) if order else np.zeros(0, np.int64)
        all_dst = np.concatenate([slot.gather_dst for slot in order]) if order else np.zeros(0, np.int64)
        impaired = [item for slot in order for item in slot.impaired]
        single_rate = all(slot.period_steps == 1 for slot in order)

        # -- recording -----------------------------------------------------------------
        record_every = int(round((scenario.record.period_s or h) / h))
        names, out_cols, out_idx, in_cols, in_idx = [], [], [], [], []
        for comp_name, var in system.recorded:
            slot = slots[comp_name]
            if var in slot.out_names:
                out_cols.append(len(names))
                out_idx.append(slot.outputs.start + slot.out_names.index(var))
            else:
                in_cols.append(len(names))
                in_idx.append(slot.inputs.start + slot.in_names.index(var))
            names.append(f"{comp_name}.{var}")
        out_cols, out_idx = np.array(out_cols, dtype=np.int64), np.array(out_idx, dtype=np.int64)
        in_cols, in_idx = np.array(in_cols, dtype=np.int64), np.array(in_idx, dtype=np.int64)
        watch = self.watch
        recorder = Recorder(names, total_steps // record_every + 1, None if watch is None else watch.table_path)
        self._recorder = recorder
        row = np.zeros(len(names))
        if watch is not None:
            watch.stepping([slot.name for slot in order], names, record_every)

        kernel = self._kernel_for(
            order, impaired, total_steps, jacobi, single_rate, record_every,
            (out_cols, out_idx, in_cols, in_idx), recorder, pending, scratch)
        self.used_kernel = kernel is not None
        self._active_kernel = kernel
        self.stats.setup_s = wallclock.perf_counter() - start_clock
        component_time = {n: 0.0 for n in slots}
        report_every = max(1, total_steps // 200)
        profile = self.profile
        clock = wallclock.perf_counter

        time_of = grid.time

        def advance(slot: _Slot, n: int, t: float) -> None:
            """One communication step of one component: inputs in, step, outputs out.

            The step size is ``t_{n+k} - t_n``, so that ``t + step`` is the next grid point.
            """
            started = clock() if profile else 0.0
            slot.write()
            slot.step(t, time_of(n + slot.period_steps) - t)
            slot.read()
            if profile:
                component_time[slot.name] += clock() - started

        if watch is not None:
            where, position, unwatched = watch.where, {slot.name: i for i, slot in enumerate(order)}, advance

            def advance(slot: _Slot, n: int, t: float) -> None:  # noqa: F811 - the watched variant
                where[1], where[2] = position[slot.name], n
                unwatched(slot, n, t)

        stepping_start = clock()
        n = 0
        if kernel is not None:
            self._run_kernel(kernel, order, progress, total_steps, report_every, jacobi, recorder)
            stepping_s = clock() - stepping_start
            if profile:
                component_time = {slot.name: float(kernel.component_s[i]) for i, slot in enumerate(order)}
            return self._finish(stepping_s, component_time, total_steps, recorder)
        try:
            for n in range(total_steps + 1):
                t = time_of(n)
                if jacobi and n:
                    if single_rate:
                        published[:] = scratch
                    else:
                        for slot in order:
                            if 0 <= slot.pending_step <= n:
                                published[slot.outputs] = pending[slot.outputs]
                                slot.pending_step = -1
                recording = n % record_every == 0
                if recording:
                    row[out_cols] = published[out_idx]
                last = n == total_steps
                if jacobi:
                    if len(all_src):
                        inputs[all_dst] = published[all_src]
                    for link, src_index, dst_index in impaired:
                        inputs[dst_index] = link.transfer(n, published[src_index])
                    if not last:
                        for slot in order:
                            if n % slot.period_steps:
                                continue
                            advance(slot, n, t)
                            if not single_rate:
                                pending[slot.outputs] = scratch[slot.outputs]
                                slot.pending_step = n + slot.period_steps
                        if not math.isfinite(scratch.sum()):
                            self._find_non_finite(order, scratch, t)
                else:
                    for slot in order:
                        if len(slot.gather_src):
                            inputs[slot.gather_dst] = published[slot.gather_src]
                        for link, src_index, dst_index in slot.impaired:
                            inputs[dst_index] = link.transfer(n, published[src_index])
                        if last or n % slot.period_steps:
                            continue
                        advance(slot, n, t)
                        self._check_finite(slot, scratch, t + slot.period_s)
                        published[slot.outputs] = scratch[slot.outputs]
                if recording:
                    row[in_cols] = inputs[in_idx]
                    recorder.record(t, row)
                if progress is not None and (n % report_every == 0 or last):
                    progress(n, total_steps)
        except ComponentError as exc:
            raise RunError(str(exc)) from None

        return self._finish(clock() - stepping_start, component_time, total_steps, recorder)

    def _finish(self, stepping_s: float, component_time: dict, total_steps: int, recorder: Recorder) -> tuple:
        self.stats.stepping_s = stepping_s
        self.stats.component_s = component_time
        self.stats.steps = total_steps
        return recorder.frame(), self.stats

    # -- the compiled kernel ---------------------------------------------------------------

    def _kernel_for(self, order, impaired, total_steps, jacobi, single_rate, record_every, recorded,
                    recorder, pending, scratch):
        """A :class:`cosim.kernel.KernelRun` for this run, or None when the system is not eligible.

        Eligible: the kernel is enabled and every link that is not ideal has a latency and no
        other impairment (no jitter, loss, noise, saturation or quantisation); those are the
        links the kernel reproduces exactly without random draws. FMUs are called from C;
        any other component is stepped by a callback doing what the Python loop does.
        """
        enabled = USE_KERNEL if self.kernel is None else self.kernel
        if not enabled or not order:
            return None
        for link, _, _ in impaired:
            if (link.noise_std or link.quantization or link.saturation is not None or link.loss_probability
                    or link.timing.jitter_steps or link.timing.delay_steps < 1):
                return None
        library = compiled.load()
        if library is None:
            return None
        n_in, n_out = len(self.inputs), len(self.published)
        in_vr, out_vr = np.zeros(n_in, np.uint32), np.zeros(n_out, np.uint32)
        for slot in order:
            if self._is_fmu(slot):
                in_vr[slot.inputs], out_vr[slot.outputs] = slot.in_vr, slot.out_vr
        try:
            return self._kernel_run(library, order, in_vr, out_vr, total_steps, jacobi, single_rate,
                                    record_every, recorded, recorder, pending, scratch)
        except (TypeError, ctypes.ArgumentError):  # e.g. FMI functions not reachable as C pointers
            return None

    def _kernel_run(self, library, order, in_vr, out_vr, total_steps, jacobi, single_rate, record_every,
                    recorded, recorder, pending, scratch):
        """The kernel's view of this run's slots, links, buffers and recorder table."""
        out_cols, out_idx, in_cols, in_idx = recorded
        natives = [None if self._is_fmu(slot) else self._native_step(slot) for slot in order]
        return compiled.KernelRun(
            library, [slot.component for slot in order], in_vr, out_vr,
            [slot.inputs for slot in order], [slot.outputs for slot in order],
            [slot.period_steps for slot in order], [slot.period_s for slot in order],
            [(slot.gather_src, slot.gather_dst) for slot in order],
            [[(link.timing.delay_steps, src, dst, link._held.copy()) for link, src, dst in slot.impaired]
             for slot in order],
            {"inputs": self.inputs, "published": self.published, "scratch": scratch, "pending": pending},
            self.grid, total_steps, jacobi, single_rate, record_every,
            out_cols, out_idx, in_cols, in_idx, recorder._data, natives=natives, profile=self.profile,
            where=None if self.watch is None else self.watch.where,
        )

    @staticmethod
    def _is_fmu(slot: _Slot) -> bool:
        """Whether the kernel calls this component's FMI functions itself."""
        return type(slot.component) is FmuComponent

    @staticmethod
    def _native_step(slot: _Slot) -> Callable[[float, float], None]:
        """One communication step of a native component, as the Python loop does it."""
        write, step, read = slot.write, slot.step, slot.read

        def communicate(t: float, period: float) -> None:
            write()
            step(t, period)
            read()
        return communicate

    def _run_kernel(self, kernel, order, progress, total_steps, report_every, jacobi, recorder) -> None:
        """Step the whole run in the kernel, in chunks between progress reports.

        The kernel stops early on a failed FMI call (the message is formatted here as the
        Python loop formats it) and on outputs that need the exact finiteness check (run
        here; the kernel resumes where it stopped when they pass).
        """
        begin = 0
        while begin <= total_steps:
            end = total_steps if progress is None else min(total_steps, (begin // report_every + 1) * report_every)
            if progress is not None and begin % report_every == 0:
                end = begin
            first, resume = begin, -1
            while first <= end:
                code = kernel.run(first, end, resume)
                if code == compiled.DONE:
                    break
                step, index, call, status = kernel.stop
                t = self.grid.time(step)
                slot = order[index] if index >= 0 else None
                if code == compiled.FAILED:
                    error, kernel.native_error = kernel.native_error, None
                    if isinstance(error, ComponentError):
                        raise RunError(str(error)) from None
                    if error is not None:
                        raise error
                    raise RunError(self._kernel_error(slot, call, status, t)) from None
                if jacobi:
                    if not math.isfinite(self._scratch.sum()):
                        self._find_non_finite(order, self._scratch, t)
                    first, resume = step + 1, -1
                else:
                    self._check_finite(slot, self._scratch, t + slot.period_s)
                    first, resume = step, index
            recorder._count = kernel.rows_done
            if progress is not None:
                progress(end, total_steps)
            begin = end + 1

    @staticmethod
    def _kernel_error(slot: _Slot, call: str, status: int, time: float) -> str:
        """The message the Python loop gives for ``call`` of ``slot`` returning ``status``."""
        component = slot.component
        if call == "fmi2DoStep":
            return (f"component '{component.instance_name}': fmi2DoStep returned {_STATUS.get(status, status)}"
                    f" at t={time:.9g} s{component._last_log()}")
        try:
            component._raise_status(call, status)
        except ComponentError as exc:
            return str(exc)
        return f"component '{component.instance_name}': {call} returned {status}"

    @staticmethod
    def _check_finite(slot: _Slot, scratch: np.ndarray, time: float) -> None:
        """Refuse a non-finite output of ``slot`` (computed for ``time``)."""
        values = scratch[slot.outputs]
        if not math.isfinite(values.sum()):
            bad = [slot.out_names[i] for i in np.flatnonzero(~np.isfinite(values))[:5]]
            raise RunError(f"component '{slot.name}': non-finite output {', '.join(bad)} at t={time:.9g} s")

    def _find_non_finite(self, order: list[_Slot], scratch: np.ndarray, time: float) -> None:
        for slot in order:
            self._check_finite(slot, scratch, time + slot.period_s)

