"""Cost of the QP controller in C: one QP solve, and one fmi2DoStep of the FMU.

Run ``python benchmarks/bench_controller.py``. The QP solve is timed by a small C harness
compiled against the CasADi-generated solver function (``daqp`` linked to the casadi wheel's
``libdaqpstat.a``, and ``qrqp``) on problems taken from a seated and a standing state.
``fmi2DoStep`` (one 1 ms sample: model terms, QP, checks) is timed through the raw ctypes
function pointer of the loaded FMU, with the ctypes call overhead reported separately.
"""

from __future__ import annotations

import ctypes
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from components.body.anthropometrics import seated_posture  # noqa: E402
from components.controller.parameters import default_vector  # noqa: E402
from components.controller.qp_controller import _solver, build_qp_controller, controller_body  # noqa: E402
from components.controller.qp_law import MEMORY, QpLaw  # noqa: E402
from cosim.fmus.benchmark import call_overhead_microseconds  # noqa: E402
from cosim.fmus.builder import casadi_dir  # noqa: E402

HARNESS = r"""
#include <stdio.h>
#include <time.h>
#include "qp.h"
static const casadi_real H[] = {%(H)s}, G[] = {%(g)s}, A[] = {%(A)s};
static const casadi_real LBA[] = {%(lba)s}, UBA[] = {%(uba)s}, LBX[] = {%(lbx)s}, UBX[] = {%(ubx)s};
int main(void) {
    const casadi_real *arg[16] = {H, G, A, LBA, UBA, LBX, UBX};
    casadi_real x[64];
    casadi_real *res[8] = {x};
    casadi_int iw[4096]; casadi_real w[65536];
    struct timespec a, b;
    int n = %(n)d, k, mem = qp_checkout();
    for (k = 0; k < 1000; ++k) qp(arg, res, iw, w, mem);
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (k = 0; k < n; ++k) qp(arg, res, iw, w, mem);
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%%.4f", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / n / 1e3);
    for (k = 0; k < %(nx)d; ++k) printf(" %%.17g", x[k]);
    printf("\n");
    return 0;
}
"""


def _csv(values) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(values, dtype=float).ravel(order="F"))


def qp_solve_microseconds(law: QpLaw, problem, solver: str, n: int = 20000) -> tuple[float, np.ndarray]:
    """Mean µs of one QP solve of ``problem`` in generated C, and the solution it found."""
    qp = _solver(law, solver, None)
    sp_h, sp_a = law.problem.sparsity_out(0), law.problem.sparsity_out(2)
    args = [ca.MX.sym(name, sp) for name, sp in (("h", sp_h), ("g", law.problem.sparsity_out(1)), ("a", sp_a))]
    args += [ca.MX.sym(name, law.problem.sparsity_out(i)) for i, name in enumerate(("lba", "uba", "lbx", "ubx"), 3)]
    out = qp(h=args[0], g=args[1], a=args[2], lba=args[3], uba=args[4], lbx=args[5], ubx=args[6])
    function = ca.Function("qp", args, [out["x"]])
    with tempfile.TemporaryDirectory(prefix="bench-qp-") as tmp:
        tmp = Path(tmp)
        generator = ca.CodeGenerator("qp.c", {"with_header": True})
        generator.add(function)
        generator.generate(str(tmp) + "/")
        # Nonzeros in CasADi's column-major sparse order.
        data = [np.array(ca.DM(v).nonzeros()) for v in problem]
        values = dict(H=_csv(data[0]), g=_csv(data[1]), A=_csv(data[2]), lba=_csv(data[3]), uba=_csv(data[4]),
                      lbx=_csv(data[5]), ubx=_csv(data[6]), n=n, nx=law.problem.sparsity_out(1).size1())
        (tmp / "main.c").write_text((HARNESS % values).replace("inf", "INFINITY").replace("#include <time.h>", "#include <time.h>\n#include <math.h>"))
        libs = [str(casadi_dir() / "libdaqpstat.a")] if solver == "daqp" else []
        subprocess.run(["gcc", "-O2", f"-I{casadi_dir() / 'include'}", "main.c", "qp.c", *libs, "-lm", "-o", "bench"],
                       cwd=tmp, check=True, capture_output=True)
        output = subprocess.run(["./bench"], cwd=tmp, check=True, capture_output=True, text=True).stdout
    values = [float(v) for v in output.split()]
    return values[0], np.array(values[1:])


def do_step_microseconds(path: Path, u: np.ndarray, n: int = 20000) -> float:
    """Mean µs of one 1 ms fmi2DoStep with constant inputs ``u`` (q, dq)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = ["q_ankle", "q_knee", "q_hip", "dq_ankle", "dq_knee", "dq_hip"]
    fmu.setReal([vr[k] for k in names], list(u))
    fmu.exitInitializationMode()
    raw = fmu.dll.fmi2DoStep
    raw.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    raw.restype = ctypes.c_int
    import time

    start = time.perf_counter()
    for k in range(n):
        if raw(fmu.component, k * 1e-3, 1e-3, 1) != 0:
            raise RuntimeError(f"fmi2DoStep failed at step {k}")
    elapsed = time.perf_counter() - start
    failures = fmu.getReal([vr["qp_failures"]])[0]
    fmu.terminate()
    fmu.freeInstance()
    return elapsed / n * 1e6, failures


def main() -> None:
    body = controller_body(75.0, 1.75)
    law = QpLaw(body)
    q_seated = seated_posture(body.params, seat_height_m=0.40)
    p = default_vector({"head_target_height_m": float(body.position("head", np.zeros(3))[1])})
    memory_seated = np.zeros(len(MEMORY))
    memory_seated[0], memory_seated[1] = 1.0, body.position("seat", q_seated)[1]
    q_up, dq_up = np.array([0.05, 0.4, -0.6]), np.array([0.2, -1.0, 1.0])
    memory_up = np.zeros(len(MEMORY))
    memory_up[1] = 0.3
    memory_up[3] = body.position("head", q_up)[1]
    memory_up[4:7] = q_up
    cases = [("seated, t=0.5 s", law.problem(q_seated, np.zeros(3), 0.5, memory_seated, p)),
             ("rising, after seat-off", law.problem(q_up, dq_up, 0.3, memory_up, p))]
    print(f"QP: {law.problem.sparsity_out(0).size1()} variables, {law.problem.sparsity_out(2).size1()} rows")
    for label, problem in cases:
        reference = None
        for solver in ("daqp", "qrqp"):
            cost, z = qp_solve_microseconds(law, problem, solver)
            note = "" if reference is None else f" (max |z - z_daqp| = {np.abs(z - reference).max():.2g})"
            reference = z if reference is None else reference
            print(f"  QP solve in C, {solver:4s}, {label}: {cost:7.2f} us{note}")
    path = build_qp_controller(Path(tempfile.mkdtemp(prefix="bench-ctrl-")))
    overhead = call_overhead_microseconds()
    cost, failures = do_step_microseconds(path, np.concatenate([q_seated, np.zeros(3)]))
    print(f"fmi2DoStep of the QP controller FMU (1 sample, seated inputs): {cost:.2f} us "
          f"(ctypes call overhead {overhead:.2f} us; failed solves {failures:g})")


if __name__ == "__main__":
    main()
