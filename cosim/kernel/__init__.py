"""A compiled stepping loop for the master.

The master's loop costs a few Python calls per component and step (three bound ctypes calls
plus NumPy slicing), which dominates when the FMUs themselves are cheap. ``kernel.c`` runs
the same loop in C, calling the FMUs' ``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal``
directly on the master's own NumPy buffers; a native (Python) component is stepped through
one ctypes callback per communication step, which does what the Python loop does for it.
:class:`cosim.master.Master` uses it when a system is eligible (see
:func:`cosim.master.Master.run`); both paths give bit-identical frames and error messages.

The C file is compiled at first use with the system's C compiler (``$STS_COSIM_CC``, default
``gcc``) into the FMU cache directory, named by a hash of its source and flags, and loaded
with ctypes. If no compiler is available the master keeps its Python loop.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
import threading
import warnings
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("kernel.c")
# -ffp-contract=off: no fused multiply-add, so t0 + n * h rounds as in Python
FLAGS = ("-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-ffp-contract=off", "-std=c99")

DONE, FAILED, SUSPECT = 0, 1, 2
CALLS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")

_I64P = ctypes.POINTER(ctypes.c_int64)
_U32P = ctypes.POINTER(ctypes.c_uint32)
_F64P = ctypes.POINTER(ctypes.c_double)
_VOIDPP = ctypes.POINTER(ctypes.c_void_p)


class _System(ctypes.Structure):
    """Mirror of ``kernel_system`` in ``kernel.c`` (same field order and types)."""

    _fields_ = [
        ("n_comp", ctypes.c_int64),
        ("handle", _VOIDPP), ("set_real", _VOIDPP), ("get_real", _VOIDPP), ("do_step", _VOIDPP),
        ("in_vr", _U32P), ("out_vr", _U32P),
        ("in_start", _I64P), ("in_count", _I64P), ("out_start", _I64P), ("out_count", _I64P),
        ("period_steps", _I64P), ("period_s", _F64P), ("pending_step", _I64P),
        ("n_gather", ctypes.c_int64), ("gather_src", _I64P), ("gather_dst", _I64P), ("gather_begin", _I64P),
        ("n_link", ctypes.c_int64),
        ("link_size", _I64P), ("link_delay", _I64P), ("link_index_begin", _I64P), ("link_ring_begin", _I64P),
        ("link_begin", _I64P), ("link_src", _I64P), ("link_dst", _I64P),
        ("link_initial", _F64P), ("link_ring", _F64P),
        ("n_out", ctypes.c_int64),
        ("inputs", _F64P), ("published", _F64P), ("scratch", _F64P), ("pending", _F64P),
        ("t0", ctypes.c_double), ("h", ctypes.c_double),
        ("t0_ns", ctypes.c_int64), ("h_ns", ctypes.c_int64),
        ("total_steps", ctypes.c_int64), ("jacobi", ctypes.c_int64), ("single_rate", ctypes.c_int64),
        ("record_every", ctypes.c_int64), ("n_cols", ctypes.c_int64),
        ("n_out_cols", ctypes.c_int64), ("n_in_cols", ctypes.c_int64),
        ("out_cols", _I64P), ("out_idx", _I64P), ("in_cols", _I64P), ("in_idx", _I64P),
        ("table", _F64P), ("rows_done", ctypes.c_int64),
        ("stop_step", ctypes.c_int64), ("stop_comp", ctypes.c_int64),
        ("fail_call", ctypes.c_int64), ("fail_status", ctypes.c_int64),
        ("native", _I64P), ("profile", ctypes.c_int64), ("component_s", _F64P),
        ("where", _I64P),
    ]


#: ``int step(index, t, period)`` of a native component, called from the kernel.
NATIVE_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_int64, ctypes.c_double, ctypes.c_double)


_lock = threading.Lock()
_library: ctypes.CDLL | None = None
_holding_gil: ctypes.PyDLL | None = None
_unavailable = False


def library_path() -> Path:
    """Where the compiled kernel for the current source and flags is cached."""
    from cosim.fmus import default_fmu_dir

    compiler = os.environ.get("STS_COSIM_CC", "gcc")
    digest = hashlib.sha256(SOURCE.read_bytes() + repr((compiler, FLAGS)).encode()).hexdigest()[:16]
    return default_fmu_dir() / f"cosim-kernel-{digest}.so"


def _compile(target: Path) -> None:
    """Compile ``kernel.c`` to ``target``, atomically (concurrent processes may race)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    compiler = os.environ.get("STS_COSIM_CC", "gcc")
    handle, temporary = tempfile.mkstemp(prefix=".cosim-kernel-", suffix=".so", dir=target.parent)
    os.close(handle)
    try:
        result = subprocess.run([compiler, *FLAGS, "-o", temporary, str(SOURCE), "-lm"],
                                capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(result.stderr.strip() or f"{compiler} failed")
        os.replace(temporary, target)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def load() -> ctypes.CDLL | None:
    """The kernel library, compiled on first use; None (with one warning) if that fails."""
    global _library, _unavailable
    with _lock:
        if _library is not None or _unavailable:
            return _library
        try:
            path = library_path()
            if not path.exists():
                from cosim.filelock import locked

                with locked(path.parent, path.name):  # processes sharing the cache compile it once
                    if not path.exists():
                        _compile(path)
            library = ctypes.CDLL(str(path))
        except (OSError, RuntimeError) as exc:
            _unavailable = True
            warnings.warn(f"cosim kernel unavailable, using the Python loop: {exc}", stacklevel=2)
            return None
        _declare(library)
        _library = library
        return library


def _declare(library) -> None:
    library.cosim_kernel_run.argtypes = [ctypes.POINTER(_System), ctypes.c_int64, ctypes.c_int64, ctypes.c_int64]
    library.cosim_kernel_run.restype = ctypes.c_int


def holding_gil(library: ctypes.CDLL) -> ctypes.PyDLL:
    """The same library, called without releasing the GIL.

    Used when native components are stepped by callbacks: each callback needs the GIL, and
    re-acquiring it on every call costs more than the kernel saves.
    """
    global _holding_gil
    with _lock:
        if _holding_gil is None:
            pydll = ctypes.PyDLL(library._name)
            _declare(pydll)
            _holding_gil = pydll
        return _holding_gil


def _ints(values) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(values, dtype=np.int64).reshape(-1))


def _pointer(array: np.ndarray, kind):
    return array.ctypes.data_as(kind)


class KernelRun:
    """One run's system for the kernel: the arrays it reads, and the calls into C.

    Parameters
    ----------
    library : ctypes.CDLL
        From :func:`load`.
    components : list of FmuComponent or None
        In stepping order, set up; None for a native component.
    in_vr, out_vr : (n_in,), (n_out,) uint32
        Value reference of each global input and output.
    in_slices, out_slices : list of slice
        Each component's slices of the global arrays.
    period_steps : list of int
    period_s : list of float
    gathers : list of (src, dst) int arrays
        Ideal links per component.
    links : list of list of (delay_steps, src, dst, initial)
        Latency-only links per component, in transfer order.
    buffers : dict
        The master's ``inputs``, ``published``, ``scratch`` and ``pending`` arrays.
    grid : cosim.timegrid.TimeGrid
    total_steps : int
    jacobi, single_rate : bool
    record_every : int
    out_cols, out_idx, in_cols, in_idx : int arrays
        Recorded columns and the global indices they are sampled from.
    table : (rows, 1 + n_cols) float64
        The recorder's table, filled in place.
    natives : list of callable or None
        Per component, ``step(t, period)`` of a native component (inputs in, step, outputs
        out on the master's buffers), None for an FMU. An exception it raises stops the
        kernel (FAILED) and is kept in :attr:`native_error`.
    profile : bool
        Accumulate each component's seconds in :attr:`component_s`.
    where : int64 array or None
        Written before each communication step: ``where[1]`` the component's index in
        ``components``, ``where[2]`` the base step (read by a supervisor if the process dies).
    """

    def __init__(self, library, components, in_vr, out_vr, in_slices, out_slices, period_steps, period_s,
                 gathers, links, buffers, grid, total_steps, jacobi, single_rate, record_every,
                 out_cols, out_idx, in_cols, in_idx, table, natives=None, profile=False, where=None):
        natives = list(natives) if natives is not None else [None] * len(components)
        if any(natives):
            library = holding_gil(library)
        self._run = library.cosim_kernel_run
        #: The exception a native component's step raised, if the kernel stopped on one.
        self.native_error: BaseException | None = None
        keep = []  # every array the struct points into must outlive the run

        def ints(values):
            array = _ints(values)
            keep.append(array)
            return _pointer(array, _I64P)

        def pointers(values):
            array = (ctypes.c_void_p * max(1, len(values)))(*values)
            keep.append(array)
            return ctypes.cast(array, _VOIDPP)

        def floats(array):
            if array.dtype != np.float64 or not array.flags.c_contiguous:
                raise TypeError("kernel buffers must be contiguous float64 arrays")
            keep.append(array)
            return _pointer(array, _F64P)

        def raw(component, name):
            return ctypes.cast(component._raw[name], ctypes.c_void_p).value

        def native_step(index: int, t: float, period: float) -> int:
            try:
                natives[index](t, period)
            except BaseException as exc:  # noqa: BLE001 - handed back to Python after the kernel returns
                self.native_error = exc
                return 1
            return 0

        self._native_step = NATIVE_STEP(native_step)
        callback = ctypes.cast(self._native_step, ctypes.c_void_p).value
        fmus = [None if native else c for c, native in zip(components, natives)]
        s = _System()
        s.n_comp = len(components)
        s.handle = pointers([c._component if c else None for c in fmus])
        s.set_real = pointers([raw(c, "fmi2SetReal") if c else None for c in fmus])
        s.get_real = pointers([raw(c, "fmi2GetReal") if c else None for c in fmus])
        s.do_step = pointers([raw(c, "fmi2DoStep") if c else callback for c in fmus])
        s.native = ints([1 if native else 0 for native in natives])
        s.profile = int(bool(profile))
        #: Seconds inside each component's communication steps (when profiling).
        self.component_s = np.zeros(max(1, len(components)))
        s.component_s = floats(self.component_s)
        self._in_vr = np.ascontiguousarray(in_vr, dtype=np.uint32).reshape(-1)
        self._out_vr = np.ascontiguousarray(out_vr, dtype=np.uint32).reshape(-1)
        keep += [self._in_vr, self._out_vr]
        s.in_vr = _pointer(self._in_vr, _U32P) if self._in_vr.size else ctypes.cast(None, _U32P)
        s.out_vr = _pointer(self._out_vr, _U32P) if self._out_vr.size else ctypes.cast(None, _U32P)
        s.in_start = ints([sl.start for sl in in_slices])
        s.in_count = ints([sl.stop - sl.start for sl in in_slices])
        s.out_start = ints([sl.start for sl in out_slices])
        s.out_count = ints([sl.stop - sl.start for sl in out_slices])
        s.period_steps = ints(period_steps)
        period = np.ascontiguousarray(period_s, dtype=np.float64)
        s.period_s = floats(period)
        self.pending_step = np.full(len(components), -1, dtype=np.int64)
        keep.append(self.pending_step)
        s.pending_step = _pointer(self.pending_step, _I64P)

        gather_begin = np.cumsum([0] + [len(src) for src, _ in gathers])
        s.n_gather = int(gather_begin[-1])
        s.gather_src = ints(np.concatenate([src for src, _ in gathers] + [np.zeros(0, np.int64)]))
        s.gather_dst = ints(np.concatenate([dst for _, dst in gathers] + [np.zeros(0, np.int64)]))
        s.gather_begin = ints(gather_begin)

        flat = [link for per_component in links for link in per_component]
        sizes = [len(src) for _, src, _, _ in flat]
        delays = [delay for delay, _, _, _ in flat]
        s.n_link = len(flat)
        s.link_size = ints(sizes)
        s.link_delay = ints(delays)
        s.link_index_begin = ints(np.cumsum([0] + sizes)[:-1])
        s.link_ring_begin = ints(np.cumsum([0] + [(d + 1) * n for d, n in zip(delays, sizes)])[:-1])
        s.link_begin = ints(np.cumsum([0] + [len(per_component) for per_component in links]))
        s.link_src = ints(np.concatenate([src for _, src, _, _ in flat] + [np.zeros(0, np.int64)]))
        s.link_dst = ints(np.concatenate([dst for _, _, dst, _ in flat] + [np.zeros(0, np.int64)]))
        initial = np.ascontiguousarray(np.concatenate([np.asarray(v, float) for *_, v in flat] + [np.zeros(1)]))
        s.link_initial = floats(initial)
        self._ring = np.zeros(max(1, sum((d + 1) * n for d, n in zip(delays, sizes))))
        s.link_ring = floats(self._ring)

        s.n_out = len(buffers["scratch"])
        for name in ("inputs", "published", "scratch", "pending"):
            array = buffers[name]
            # a zero-length array may have no storage of its own: give C a valid pointer
            setattr(s, name, floats(array) if array.size else floats(np.zeros(1)))
        s.t0, s.h = grid.start_s, grid.step_s
        s.t0_ns, s.h_ns = grid.nanoseconds or (0, 0)
        s.total_steps, s.jacobi, s.single_rate = int(total_steps), int(jacobi), int(single_rate)
        s.record_every, s.n_cols = int(record_every), table.shape[1] - 1
        s.n_out_cols, s.n_in_cols = len(out_cols), len(in_cols)
        s.out_cols, s.out_idx = ints(out_cols), ints(out_idx)
        s.in_cols, s.in_idx = ints(in_cols), ints(in_idx)
        s.table = floats(table)
        s.rows_done = 0
        if where is not None:
            keep.append(where)
            s.where = _pointer(where, _I64P)
        self._keep = keep
        self._system = s

    @property
    def rows_done(self) -> int:
        """Rows written into the table so far."""
        return int(self._system.rows_done)

    @property
    def stop(self) -> tuple[int, int, str, int]:
        """Where the last call stopped: ``(step, component index, FMI call, status)``."""
        s = self._system
        return int(s.stop_step), int(s.stop_comp), CALLS[int(s.fail_call)], int(s.fail_status)

    def run(self, n_begin: int, n_end: int, resume_component: int = -1) -> int:
        """Run base steps ``n_begin`` to ``n_end`` inclusive; returns DONE, FAILED or SUSPECT."""
        return self._run(ctypes.byref(self._system), n_begin, n_end, resume_component)
