"""Cost of the QP controller in C: one QP solve, and one fmi2DoStep of the FMU.

Run ``python benchmarks/bench_controller.py`` (about half a minute).

QP solve: a small C harness times three solvers on the same QPs, each called through
CasADi-generated code as the FMU calls it:

* ``conic daqp``: CasADi's conic daqp plugin (the controller's ``solver="daqp_conic"``): every
  call sets daqp up (allocations, Cholesky of H, ...) and solves from an empty working set;
* ``hot daqp, cold``: the controller's daqp external (``components/controller/daqp_hot.c``,
  workspace allocated once) from an empty working set;
* ``hot daqp``: the same, hot-started from the working set the previous QP ended with, as the
  controller does from sample to sample.

The QPs are those of a real closed loop: the default law on the symbolic body with a
spring-damper seat (the controller tests' loop, ``tests/controller/controller_closed_loop.py``)
through seat-off, every sample regenerated with ``QpLaw.problem`` from the recorded joint
state, time and law memory and solved in sequence. Each QP is solved ``REPEATS`` times in a
row (same input working set, so the same work), ``ROUNDS`` times over, by each method in turn;
its time is the fastest of those means (the QP's own cost, not that of the other programs on a
shared machine). The table gives the median over the trajectory with the 10-90 % range and the
maximum. The two fixed
states (seated, rising) are solved over and over, hot-started from their own solution.

``fmi2DoStep`` (one 1 ms sample: model terms, QP, checks) is timed through the raw ctypes
function pointer of the loaded FMU, with the ctypes call overhead reported separately, for the
default controller FMU and for the one built with the conic daqp.
"""

from __future__ import annotations

import ctypes
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "controller"))

from components.body.anthropometrics import seated_posture  # noqa: E402
from components.controller.parameters import default_vector  # noqa: E402
from components.controller.qp_controller import (  # noqa: E402
    MEMORY_OFFSET, _solver, build_qp_controller, controller_body, hot_daqp, hot_daqp_source, make_step)
from components.controller.qp_law import MEMORY, QpLaw  # noqa: E402
from controller_closed_loop import simulate  # noqa: E402
from cosim.fmus.benchmark import call_overhead_microseconds  # noqa: E402
from cosim.fmus.builder import COMPILE_FLAGS, casadi_dir  # noqa: E402

#: Solves of each QP per timing, and timings per QP (the fastest is kept).
REPEATS = 10
ROUNDS = 3
#: Closed loop recorded (s): seat-off is at about 1.2 s with the feet behind the knees.
LOOP_DURATION_S = 2.5
FEET_BACK_KNEE_RAD = 1.95
METHODS = ("conic daqp", "hot daqp, cold", "hot daqp")

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "qpb.h"
#define N_DATA (NH + NX + NA + 2 * NR + 2 * NX)
static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e9 + t.tv_nsec;
}
typedef int (*Solve)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
int main(int argc, char **argv) {
    FILE *file = fopen(argv[1], "rb");
    long n, k;
    int method, round, r, i;
    double *data, ws_hot = 0.0;
    casadi_int iw[4096];
    static casadi_real w[65536];
    const Solve solve[3] = {old, hot, hot};
    int mem[3];
    fseek(file, 0, SEEK_END);
    n = ftell(file) / (long)(N_DATA * sizeof(double));
    rewind(file);
    data = malloc(n * N_DATA * sizeof(double));
    if (fread(data, sizeof(double), n * N_DATA, file) != (size_t)(n * N_DATA)) return 1;
    mem[0] = old_checkout();
    mem[1] = mem[2] = hot_checkout();
    /* QP by QP, the three methods in turn (a load on the machine hits all three alike); each
     * time is the fastest of ROUNDS means of REPEATS solves (the QP's cost, not the scheduler's). */
    for (k = 0; k < n; ++k) {
        const double *d = data + k * N_DATA;
        for (method = 0; method < 3; ++method) {
            double ws = method == 2 ? ws_hot : 0.0, ws_out = 0.0, x[NX], info[3] = {0, 0, 0}, best = 1e300;
            const casadi_real *arg[16] = {d, d + NH, d + NH + NX, d + NH + NX + NA, d + NH + NX + NA + NR,
                                          d + NH + NX + NA + 2 * NR, d + NH + NX + NA + 2 * NR + NX, &ws};
            casadi_real *res[8] = {x, &ws_out, info};
            for (r = 0; r < (k == 0 ? 1000 : 0); ++r) solve[method](arg, res, iw, w, mem[method]);
            for (round = 0; round < ROUNDS; ++round) {
                double start = now(), elapsed;
                for (r = 0; r < REPEATS; ++r) solve[method](arg, res, iw, w, mem[method]);
                elapsed = (now() - start) / REPEATS / 1e3;
                if (elapsed < best) best = elapsed;
            }
            printf("%d %ld %.5f %g %g", method, k, best, info[1], info[2]);
            for (i = 0; i < NX; ++i) printf(" %.17g", x[i]);
            printf("\n");
            if (method == 2) ws_hot = ws_out;
        }
    }
    return 0;
}
"""


def _problems_along_the_loop(body, law, p) -> list:
    q0 = seated_posture(body.params, seat_height_m=0.40, knee_angle_rad=FEET_BACK_KNEE_RAD)
    loop = simulate(body, make_step(body), p, q0, duration_s=LOOP_DURATION_S)
    problems = []
    for t, q, dq, x in zip(loop.time, loop.q, loop.dq, loop.x):
        memory = np.array(x[MEMORY_OFFSET:MEMORY_OFFSET + len(MEMORY)])
        first = x[4] < 0.5
        if first:
            memory[1] = body.position("seat", q)[1]
        problems.append(law.problem(q, dq, 0.0 if first else t - x[5], memory, p))
    seated = loop.y[:, 3 + 9] > 0.5  # seat_active
    return problems, int(np.argmin(seated)) if not seated.all() else len(problems)


def solve_times(law: QpLaw, problems: list) -> dict:
    """Per-QP µs of the three methods on ``problems`` (in sequence) and their solutions."""
    out = law.problem.sparsity_out
    args = [ca.MX.sym(name, out(i)) for i, name in enumerate(("h", "g", "a", "lba", "uba", "lbx", "ubx"))]
    ws = ca.MX.sym("ws")
    conic = _solver(law, "daqp", None)(h=args[0], g=args[1], a=args[2], lba=args[3], uba=args[4],
                                       lbx=args[5], ubx=args[6])
    old = ca.Function("old", args, [conic["x"]])
    sol = hot_daqp()(ca.densify(args[0]), args[1], ca.densify(args[2]), *args[3:], ws)
    hot = ca.Function("hot", args + [ws], [sol[0], sol[3], sol[4]])
    sizes = dict(NH=out(0).nnz(), NX=out(1).size1(), NA=out(2).nnz(), NR=out(3).size1(), REPEATS=REPEATS, ROUNDS=ROUNDS)
    with tempfile.TemporaryDirectory(prefix="bench-qp-") as tmp:
        tmp = Path(tmp)
        generator = ca.CodeGenerator("qpb.c", {"with_header": True, "thread_safe": True})
        generator.add(old)
        generator.add(hot)
        generator.generate(str(tmp) + "/")
        (tmp / "daqp_hot.c").write_text(hot_daqp_source())
        (tmp / "main.c").write_text(HARNESS)
        data = np.concatenate([np.concatenate([np.array(ca.DM(v).nonzeros()) for v in problem]) for problem in problems])
        data.astype("<f8").tofile(tmp / "qps.bin")
        flags = [f for f in COMPILE_FLAGS if f not in ("-shared", "-fPIC")]
        subprocess.run(["gcc", *flags, *(f"-D{k}={v}" for k, v in sizes.items()), f"-I{casadi_dir() / 'include'}",
                        "main.c", "qpb.c", "daqp_hot.c", str(casadi_dir() / "libdaqpstat.a"), "-lm", "-lpthread",
                        "-o", "bench"], cwd=tmp, check=True, capture_output=True)
        lines = subprocess.run(["./bench", "qps.bin"], cwd=tmp, check=True, capture_output=True,
                               text=True).stdout.splitlines()
    rows = np.array([[float(v) for v in line.split()] for line in lines])
    result = {}
    for m, name in enumerate(METHODS):
        r = rows[rows[:, 0] == m]
        result[name] = {"us": r[:, 2], "iterations": r[:, 3], "mode": r[:, 4], "x": r[:, 5:]}
    return result


def _stats(us: np.ndarray) -> str:
    p10, p50, p90 = np.percentile(us, [10, 50, 90])
    return f"{p50:5.2f} us  (10-90 %: {p10:.2f}-{p90:.2f}, max {us.max():.2f})"


def report(label: str, times: dict) -> None:
    print(f"\n  {label}: {len(times['conic daqp']['us'])} QPs")
    old = np.median(times["conic daqp"]["us"])
    reference = times["conic daqp"]["x"]
    for name in METHODS:
        t = times[name]
        diff = np.max(np.abs(t["x"] - reference) / np.maximum(1.0, np.abs(reference)))
        extra = "" if name == "conic daqp" else (
            f"  new/old {np.median(t['us']) / old:.2f}, max |z - z_conic| {diff:.1e}, median iterations "
            f"{np.median(t['iterations']):g}" + (f", hot start accepted {np.mean(t['mode'][1:] == 1):.1%}"
                                                  if name == "hot daqp" else ""))
        print(f"    {name:15s} {_stats(t['us'])}{extra}")


def do_step_microseconds(path: Path, u: np.ndarray, n: int = 20000) -> tuple[float, float]:
    """Mean µs of one 1 ms fmi2DoStep with constant inputs ``u`` (q, dq), and failed solves."""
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
    p = default_vector({"head_target_height_m": float(body.position("head", np.zeros(3))[1])})
    print(f"QP: {law.problem.sparsity_out(0).size1()} variables, {law.problem.sparsity_out(2).size1()} rows; "
          f"us per solve in C (fastest of {ROUNDS} means of {REPEATS} solves per QP)")
    problems, seat_off = _problems_along_the_loop(body, law, p)
    report(f"closed loop through seat-off ({LOOP_DURATION_S:g} s at 1 kHz, seat-off at sample {seat_off})",
           solve_times(law, problems))

    q_seated = seated_posture(body.params, seat_height_m=0.40)
    memory_seated = np.zeros(len(MEMORY))
    memory_seated[0], memory_seated[1] = 1.0, body.position("seat", q_seated)[1]
    q_up, dq_up = np.array([0.05, 0.4, -0.6]), np.array([0.2, -1.0, 1.0])
    memory_up = np.zeros(len(MEMORY))
    memory_up[1] = 0.3
    memory_up[3] = body.position("head", q_up)[1]
    memory_up[4:7] = q_up
    for label, problem in (("seated, t=0.5 s", law.problem(q_seated, np.zeros(3), 0.5, memory_seated, p)),
                           ("rising, after seat-off", law.problem(q_up, dq_up, 0.3, memory_up, p))):
        report(f"fixed state, {label}", solve_times(law, [problem] * 200))

    overhead = call_overhead_microseconds()
    u = np.concatenate([q_seated, np.zeros(3)])
    print(f"\n  fmi2DoStep of the QP controller FMU (1 sample, seated inputs; ctypes call overhead "
          f"{overhead:.2f} us):")
    costs = {}
    for solver in ("daqp_conic", "daqp"):
        path = build_qp_controller(Path(tempfile.mkdtemp(prefix="bench-ctrl-")), solver=solver)
        costs[solver], failures = do_step_microseconds(path, u)
        print(f"    solver={solver:10s} {costs[solver]:6.2f} us (failed solves {failures:g})")
    print(f"    new/old {costs['daqp'] / costs['daqp_conic']:.2f}")


if __name__ == "__main__":
    main()
