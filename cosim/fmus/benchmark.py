"""Measure build time (cold and cached) and the cost of ``fmi2DoStep`` of built FMUs.

Run ``python -m cosim.fmus.benchmark``. ``fmi2DoStep`` is timed through the raw ctypes
function pointer of the loaded library, so the numbers exclude fmpy's Python wrapper (which
adds a few microseconds per call).
"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
import time
from pathlib import Path

import casadi

from .builder import build_fmu
from .spec import FmuSpec, Port


def build_times(spec: FmuSpec) -> tuple[float, float]:
    """Seconds for a cold build into an empty directory and for the cached second build."""
    directory = Path(tempfile.mkdtemp(prefix="sts-cosim-bench-"))
    try:
        start = time.perf_counter()
        build_fmu(spec, directory)
        cold = time.perf_counter() - start
        start = time.perf_counter()
        build_fmu(spec, directory)
        warm = time.perf_counter() - start
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    return cold, warm


def do_step_microseconds(path: Path, communication_step_s: float, n_steps: int = 20_000) -> float:
    """Mean wall time (µs) of one ``fmi2DoStep`` of ``communication_step_s`` seconds."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    model_description = read_model_description(str(path))
    unzip_dir = extract(str(path))
    fmu = FMU2Slave(guid=model_description.guid, unzipDirectory=unzip_dir,
                    modelIdentifier=model_description.coSimulation.modelIdentifier,
                    instanceName="benchmark")
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        raw = fmu.dll.fmi2DoStep
        raw.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        raw.restype = ctypes.c_int
        component = fmu.component
        start = time.perf_counter()
        for n in range(n_steps):
            if raw(component, n * communication_step_s, communication_step_s, 1) != 0:
                raise RuntimeError(f"fmi2DoStep failed at step {n}")
        elapsed = time.perf_counter() - start
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzip_dir, ignore_errors=True)
    return elapsed / n_steps * 1e6


def call_overhead_microseconds(n_calls: int = 20_000) -> float:
    """Cost (µs) of a ctypes call into C that does nothing, to subtract from the above."""
    libc = ctypes.CDLL(None)
    function = libc.abs
    function.argtypes = [ctypes.c_int]
    start = time.perf_counter()
    for n in range(n_calls):
        function(n)
    return (time.perf_counter() - start) / n_calls * 1e6


def _qp_spec() -> FmuSpec:
    hessian = casadi.DM([[4.0, 1.0], [1.0, 2.0]])
    solver = casadi.conic("qp", "daqp", {"h": hessian.sparsity(), "a": casadi.Sparsity.dense(1, 2)})
    x, g, t = casadi.MX.sym("x", 0), casadi.MX.sym("g", 2), casadi.MX.sym("t")
    z = solver(h=hessian, g=g, a=casadi.DM([[1.0, 1.0]]), uba=0.5, lbx=-1.0, ubx=1.0)["x"]
    step = casadi.Function("qp", [x, g, casadi.MX.sym("p", 0), t], [x, z])
    return FmuSpec("bench_qp", step, inputs=(Port("g0", start=1.0), Port("g1", start=-3.0)),
                   outputs=(Port("z0"), Port("z1")), static_libraries=("daqpstat",))


def main() -> None:
    from .library import demo_controller_spec, demo_plant_spec

    cases = [
        ("demo_controller, 1 sample/step", demo_controller_spec(), 1e-3),
        ("demo_plant, 10 samples/step", demo_plant_spec(), 1e-3),
        ("daqp QP (2 vars, 1 constraint), 1 sample/step", _qp_spec(), 1e-3),
    ]
    print(f"ctypes call overhead: {call_overhead_microseconds():.2f} us")
    directory = Path(tempfile.mkdtemp(prefix="sts-cosim-bench-"))
    try:
        for label, spec, step in cases:
            cold, warm = build_times(spec)
            path = build_fmu(spec, directory)
            cost = do_step_microseconds(path, step)
            print(f"{label}: build {cold:.2f} s cold, {warm * 1e3:.0f} ms cached; "
                  f"fmi2DoStep {cost:.2f} us")
    finally:
        shutil.rmtree(directory, ignore_errors=True)


if __name__ == "__main__":
    main()
