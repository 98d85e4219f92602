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
spring-damper seat (the controller tests' loop, ``components/controller/closed_loop.py``)
through seat-off, every sample regenerated with ``QpLaw.problem`` from the recorded joint
state, time and law memory and solved in sequence. Each QP is solved ``REPEATS`` times in a
row (same input working set, so the same work), ``ROUNDS`` times over, by each method in turn;
its time is the fastest of those means (the QP's own cost, not that of the other programs on a
shared machine). The table gives the median over the trajectory with the 10-90 % range and the
maximum. The two fixed
states (seated, rising) are solved over and over, hot-started from their own solution.

``fmi2DoStep`` (one 1 ms sample: model terms, QP, checks) is timed through the raw ctypes
function pointer of the loaded FMU, with the ctypes call overhead reported separately, for the
default controller FMU and for the one built with the conic daqp; and through the master, as
the time the nominal scenario spends inside the controller per sample (profiled kernel run).
"""

from __future__ import annotations

import argparse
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

from components.body.anthropometrics import seated_posture  # noqa: E402
from components.controller.closed_loop import simulate  # noqa: E402
from components.controller.parameters import default_vector  # noqa: E402
from components.controller.qp_controller import (  # noqa: E402
    MEMORY_OFFSET, _solver, build_qp_controller, controller_body, hot_daqp, hot_daqp_source, make_step)
from components.controller.qp_law import MEMORY, QpLaw  # noqa: E402
from cosim.fmus.benchmark import call_overhead_microseconds  # noqa: E402
from cosim.fmus.builder import COMPILE_FLAGS, casadi_dir  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))
from common import print_table  # noqa: E402

#: Solves of each QP per timing, and timings per QP (the fastest is kept).
REPEATS = 10
ROUNDS = 3
#: fmi2DoStep timing: rounds per FMU, calls per round.
DO_STEP_ROUNDS = 9
DO_STEP_CALLS = 3000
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
    return f"{p50:.2f} ({p10:.2f}-{p90:.2f}, max {us.max():.2f})"


def report(label: str, times: dict) -> tuple[list, dict]:
    """One table row: per method the median µs (10-90 %, max), and the ratio hot / conic."""
    old = np.median(times["conic daqp"]["us"])
    reference = times["conic daqp"]["x"]
    diff = max(np.max(np.abs(times[name]["x"] - reference) / np.maximum(1.0, np.abs(reference))) for name in METHODS)
    hot = times["hot daqp"]
    row = [f"{label} ({len(hot['us'])} QPs)", *(_stats(times[name]["us"]) for name in METHODS),
           f"{np.median(hot['us']) / old:.2f}", f"{np.median(times['hot daqp, cold']['iterations']):g} / "
           f"{np.median(hot['iterations']):g}", f"{np.mean(hot['mode'][1:] == 1):.0%}", f"{diff:.1e}"]
    return row, {"median_us": {name: float(np.median(times[name]["us"])) for name in METHODS}}


def through_the_master() -> float:
    """µs per 1 ms sample inside the controller FMU in the nominal scenario (kernel, profiled)."""
    from cosim.run import run_scenario
    from cosim.scenario import load_scenario

    scenario, base = load_scenario(ROOT / "scenarios" / "sts_nominal.yaml", {"postprocess": None})
    run_scenario(scenario, base, "bench")  # warm
    info = run_scenario(scenario, base, "bench", profile=True).info
    return 1e6 * info["component_s"]["controller"] / round(scenario.duration_s / scenario.period_of("controller"))


class SteppedFmu:
    """A loaded controller FMU, initialised with constant inputs, stepped 1 ms at a time."""

    def __init__(self, path: Path, u: np.ndarray):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(path))
        self.fmu = fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                                   modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        names = ["q_ankle", "q_knee", "q_hip", "dq_ankle", "dq_knee", "dq_hip"]
        fmu.setReal([self.vr[k] for k in names], list(u))
        fmu.exitInitializationMode()
        self.raw = fmu.dll.fmi2DoStep
        self.raw.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        self.raw.restype = ctypes.c_int
        self.k = 0

    def microseconds(self, n: int) -> float:
        """Mean µs of the next ``n`` fmi2DoStep calls."""
        raw, component, k0 = self.raw, self.fmu.component, self.k
        start = time.perf_counter()
        for k in range(k0, k0 + n):
            if raw(component, k * 1e-3, 1e-3, 1) != 0:
                raise RuntimeError(f"fmi2DoStep failed at step {k}")
        elapsed = time.perf_counter() - start
        self.k += n
        return elapsed / n * 1e6

    def close(self) -> float:
        """Failed solves so far; frees the instance."""
        failures = self.fmu.getReal([self.vr["qp_failures"]])[0]
        self.fmu.terminate()
        self.fmu.freeInstance()
        return failures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "controller.json")
    args, _ = parser.parse_known_args()
    body = controller_body(75.0, 1.75)
    law = QpLaw(body)
    p = default_vector({"head_target_height_m": float(body.position("head", np.zeros(3))[1])})
    problems, seat_off = _problems_along_the_loop(body, law, p)
    rows, extra = [], {}
    row, extra["closed_loop"] = report(f"closed loop, {LOOP_DURATION_S:g} s through seat-off", solve_times(law, problems))
    rows.append(row)

    q_seated = seated_posture(body.params, seat_height_m=0.40)
    memory_seated = np.zeros(len(MEMORY))
    memory_seated[0], memory_seated[1] = 1.0, body.position("seat", q_seated)[1]
    q_up, dq_up = np.array([0.05, 0.4, -0.6]), np.array([0.2, -1.0, 1.0])
    memory_up = np.zeros(len(MEMORY))
    memory_up[1] = 0.3
    memory_up[3] = body.position("head", q_up)[1]
    memory_up[4:7] = q_up
    for key, label, problem in (
            ("seated", "fixed state, seated", law.problem(q_seated, np.zeros(3), 0.5, memory_seated, p)),
            ("rising", "fixed state, rising", law.problem(q_up, dq_up, 0.3, memory_up, p))):
        row, extra[key] = report(label, solve_times(law, [problem] * 200))
        rows.append(row)
    print_table(
        f"QP solve in C, µs: median (10-90 %, max) over the QPs; {law.problem.sparsity_out(0).size1()} variables, "
        f"{law.problem.sparsity_out(2).size1()} rows; per QP the fastest of {ROUNDS} means of {REPEATS} solves",
        ["QPs", *METHODS, "hot / conic", "iterations cold / hot", "hot start kept", "max rel. |z - z_conic|"],
        rows, args.json, extra=extra)

    overhead = call_overhead_microseconds()
    u = np.concatenate([q_seated, np.zeros(3)])
    fmus = {solver: SteppedFmu(build_qp_controller(Path(tempfile.mkdtemp(prefix="bench-ctrl-")), solver=solver), u)
            for solver in ("daqp_conic", "daqp")}
    samples = {solver: [] for solver in fmus}
    for _ in range(DO_STEP_ROUNDS):  # the two FMUs alternate, so that load hits both alike
        for solver, fmu in fmus.items():
            samples[solver].append(fmu.microseconds(DO_STEP_CALLS))
    costs = {solver: float(np.median(v)) for solver, v in samples.items()}
    spread = {solver: float(np.subtract(*np.percentile(v, [75, 25])) / 2) for solver, v in samples.items()}
    failures = {solver: fmu.close() for solver, fmu in fmus.items()}
    if any(failures.values()):
        raise RuntimeError(f"failed solves while timing fmi2DoStep: {failures}")
    master = through_the_master()
    print_table(
        f"QP controller FMU, µs per 1 ms sample (median ± half IQR of {DO_STEP_ROUNDS} alternating rounds of "
        f"{DO_STEP_CALLS} calls; ctypes call overhead {overhead:.2f} µs not subtracted)",
        ["what", "µs", "ratio to conic daqp"],
        [["fmi2DoStep, solver daqp_conic (seated inputs)", f"{costs['daqp_conic']:.2f} ± {spread['daqp_conic']:.2f}", "1.00"],
         ["fmi2DoStep, solver daqp (seated inputs)", f"{costs['daqp']:.2f} ± {spread['daqp']:.2f}",
          f"{costs['daqp'] / costs['daqp_conic']:.2f}"],
         ["through the master: sts_nominal, inside the controller per sample", f"{master:.2f}", ""]],
        args.json.with_name("controller_step.json"),
        extra={"do_step_us": costs, "through_master_us": master})


if __name__ == "__main__":
    main()
