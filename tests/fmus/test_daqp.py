"""A QP solved by daqp inside the FMU: statically linked, exact, safe with several instances."""

from __future__ import annotations

import dataclasses
import subprocess
import threading
import zipfile

import casadi
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from cosim.fmus import FmuSpec, Port, build_fmu
from cosim.fmus import codegen
from cosim.fmus.codegen import MAX_PARALLEL_EVALUATIONS, generate_casadi_sources

HESSIAN = casadi.DM([[4.0, 1.0], [1.0, 2.0]])
DT = 1e-3  # s


def qp_spec() -> FmuSpec:
    """``z = argmin 0.5 z'Hz + g'z`` s.t. ``-1 <= z <= 1``, ``z0 + z1 <= limit``.

    The state accumulates ``z`` so that a wrong sample or a mixed-up instance shows later.
    """
    solver = casadi.conic("qp", "daqp", {"h": HESSIAN.sparsity(), "a": casadi.Sparsity.dense(1, 2)})
    x = casadi.MX.sym("x", 2)
    g = casadi.MX.sym("g", 2)
    limit = casadi.MX.sym("limit")
    t = casadi.MX.sym("t")
    z = solver(h=HESSIAN, g=g, a=casadi.DM([[1.0, 1.0]]), lba=-casadi.inf, uba=limit,
               lbx=-1.0, ubx=1.0)["x"]
    step = casadi.Function("qp_step", [x, g, limit, t], [x + z, casadi.vertcat(z, x)])
    return FmuSpec(
        model_name="qp_block",
        step=step,
        inputs=(Port("g0"), Port("g1")),
        outputs=(Port("z0"), Port("z1"), Port("sum0"), Port("sum1")),
        parameters=(Port("limit", "", 0.5),),
        states=(Port("s0"), Port("s1")),
        sample_period_s=DT,
        static_libraries=("daqpstat",),
    )


@pytest.fixture(scope="module")
def qp_fmu(fmu_dir):
    return build_fmu(qp_spec(), fmu_dir)


def gradients(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(scale=3.0, size=(n, 2))


def run(slave, g: np.ndarray, first_step: int = 0) -> np.ndarray:
    rows = []
    for n, (g0, g1) in enumerate(g, start=first_step):
        slave.set(g0=g0, g1=g1)
        slave.fmu.doStep(n * DT, DT)
        rows.append(slave.get("z0", "z1", "sum0", "sum1"))
    return np.array(rows)


def test_daqp_fmu_is_valid_and_exports_only_fmi(qp_fmu, tmp_path):
    assert validate_fmu(str(qp_fmu)) == []
    with zipfile.ZipFile(qp_fmu) as archive:
        archive.extract("binaries/linux64/qp_block.so", tmp_path)
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / "binaries/linux64/qp_block.so")],
                             capture_output=True, text=True, check=True).stdout.split()
    assert not [s for s in symbols if "daqp" in s or "casadi" in s]


def test_forgetting_the_solver_library_fails_the_build_with_a_hint(tmp_path):
    spec = dataclasses.replace(qp_spec(), static_libraries=())
    with pytest.raises(RuntimeError, match="add it to static_libraries"):
        build_fmu(spec, tmp_path)
    # nothing half-built is left; the cache's lock folder (cosim/filelock.py) may stay
    assert [p for p in tmp_path.iterdir() if p.name != ".locks"] == []


def test_fmu_matches_casadi_in_python(qp_fmu, slave_factory):
    spec = qp_spec()
    g = gradients(0, 300)
    slave = slave_factory(qp_fmu)
    slave.initialize()
    fmu = run(slave, g)
    x = casadi.DM.zeros(2)
    for n, gn in enumerate(g):
        x, y = spec.step(x, gn, 0.5, n * DT)
        np.testing.assert_allclose(fmu[n], np.asarray(y).ravel(), rtol=0, atol=1e-12)
    # the constraints are active often enough for the test to mean something
    assert np.mean(np.isclose(fmu[:, 0] + fmu[:, 1], 0.5)) > 0.2
    assert np.mean(np.isclose(np.abs(fmu[:, :2]), 1.0).any(axis=1)) > 0.2


def test_interleaved_instances_equal_each_alone(qp_fmu, slave_factory):
    g_a, g_b = gradients(1, 200), gradients(2, 200)
    alone = []
    for g in (g_a, g_b):
        slave = slave_factory(qp_fmu)
        slave.initialize()
        alone.append(run(slave, g))
    a, b = slave_factory(qp_fmu, "a"), slave_factory(qp_fmu, "b")
    a.initialize()
    b.initialize(limit=0.5)
    rows_a, rows_b = [], []
    for n in range(200):
        rows_a.append(run(a, g_a[n:n + 1], n)[0])
        rows_b.append(run(b, g_b[n:n + 1], n)[0])
    np.testing.assert_array_equal(np.array(rows_a), alone[0])
    np.testing.assert_array_equal(np.array(rows_b), alone[1])


def run_long_steps(slave, g: np.ndarray, samples_per_step: int) -> np.ndarray:
    """One communication step of ``samples_per_step`` samples per row of ``g``."""
    h = samples_per_step * DT
    rows = []
    for n, (g0, g1) in enumerate(g):
        slave.set(g0=g0, g1=g1)
        slave.fmu.doStep(n * h, h)
        rows.append(slave.get("z0", "z1", "sum0", "sum1"))
    return np.array(rows)


@pytest.fixture(scope="module")
def qp_fmu_with_two_solver_memories(fmu_dir):
    """The QP FMU with pools of 2 memories, so that 8 threads on 2 cores surely want more."""
    patch = pytest.MonkeyPatch()
    patch.setattr(codegen, "MAX_PARALLEL_EVALUATIONS", 2)
    try:
        return build_fmu(qp_spec(), fmu_dir)
    finally:
        patch.undo()


@pytest.mark.parametrize("n_threads, pool", [(3, "default"), (MAX_PARALLEL_EVALUATIONS + 4, "default"),
                                             (8, "two")],
                         ids=["3 threads", "more threads than solver memories",
                              "8 threads, 2 solver memories"])
def test_instances_in_parallel_threads_equal_each_alone(qp_fmu, qp_fmu_with_two_solver_memories,
                                                        slave_factory, n_threads, pool):
    # ctypes releases the GIL during fmi2DoStep and each call solves 200 QPs, so the threads
    # are inside the generated code at the same time most of the run.
    if pool == "two":
        qp_fmu = qp_fmu_with_two_solver_memories
    samples_per_step = 200
    g = [gradients(10 + i, 10) for i in range(n_threads)]
    alone = []
    for gi in g:
        slave = slave_factory(qp_fmu)
        slave.initialize()
        alone.append(run_long_steps(slave, gi, samples_per_step))
    slaves = [slave_factory(qp_fmu, f"thread{i}") for i in range(n_threads)]
    for slave in slaves:
        slave.initialize()
    results: list = [None] * n_threads
    errors: list = []

    def work(i):
        try:
            results[i] = run_long_steps(slaves[i], g[i], samples_per_step)
        except Exception as error:  # reported below, with the thread's log
            errors.append((i, error, slaves[i].messages))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(n_threads)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    for i in range(n_threads):
        np.testing.assert_array_equal(results[i], alone[i])


def test_the_solver_code_is_generated_thread_safe():
    assert generate_casadi_sources(qp_spec()).eval_slots == MAX_PARALLEL_EVALUATIONS


def test_an_infeasible_qp_is_an_fmi_error(qp_fmu, slave_factory):
    slave = slave_factory(qp_fmu)
    slave.initialize()
    slave.fmu.doStep(0.0, DT)
    slave.fmu.reset()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(limit=-3.0)  # z0 + z1 <= -3 contradicts z >= -1
    with pytest.raises(FMICallException):
        slave.fmu.exitInitializationMode()
    assert "step function failed (return code" in slave.messages[-1]


EXTERNAL_SOURCE = r"""
#define casadi_real double
#define casadi_int long long int
static const casadi_int sp[3] = {1, 1, 1};
int scaled(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem) {
    (void)iw; (void)w; (void)mem;
    res[0][0] = FACTOR * arg[0][0];
    return 0;
}
casadi_int scaled_n_in(void) { return 1; }
casadi_int scaled_n_out(void) { return 1; }
const casadi_int *scaled_sparsity_in(casadi_int i) { (void)i; return sp; }
const casadi_int *scaled_sparsity_out(casadi_int i) { (void)i; return sp; }
"""


def external_spec(tmp_path, factor: float) -> FmuSpec:
    """A step calling a ``casadi.external`` whose C source the FMU compiles in (``c_sources``)."""
    text = f"#define FACTOR {factor!r}\n" + EXTERNAL_SOURCE
    (tmp_path / "scaled.c").write_text(text)
    library = tmp_path / f"libscaled{len(list(tmp_path.glob('*.so')))}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "scaled.c", "-o", library.name], cwd=tmp_path, check=True)
    scaled = casadi.external("scaled", str(library))
    x, u, t = casadi.MX.sym("x"), casadi.MX.sym("u"), casadi.MX.sym("t")
    step = casadi.Function("ext_step", [x, u, casadi.MX.sym("p", 0), t], [x + scaled(u), x])
    return FmuSpec(model_name="ext_block", step=step, inputs=(Port("u"),), outputs=(Port("y"),),
                   states=(Port("s"),), sample_period_s=DT, c_sources=(("scaled.c", text),))


def test_extra_c_sources_are_compiled_in_and_hashed(tmp_path, slave_factory):
    spec = external_spec(tmp_path, 3.0)
    path = build_fmu(spec, tmp_path / "fmus")
    slave = slave_factory(path)
    slave.initialize()
    outputs = []
    for n in range(3):
        slave.set(u=1.0 + n)
        slave.fmu.doStep(n * DT, DT)
        outputs.append(slave.get("y")[0])
    # y_k = x_k, x_{k+1} = x_k + 3 u_k
    assert outputs == [0.0, 3.0, 9.0]
    other = build_fmu(external_spec(tmp_path, 4.0), tmp_path / "fmus")
    assert other != path
    with pytest.raises(RuntimeError, match="scaled"):
        build_fmu(dataclasses.replace(spec, c_sources=()), tmp_path / "bare")


@pytest.mark.parametrize("sources, match", [((("../x.c", "int a;"),), "plain"),
                                            ((("fmi2_wrapper.c", "int a;"),), "clashes"),
                                            ((("a.c", "int a;"), ("a.c", "int b;")), "clashes")])
def test_bad_extra_c_sources_are_refused(tmp_path, sources, match):
    spec = dataclasses.replace(qp_spec(), c_sources=sources)
    with pytest.raises(ValueError, match=match):
        build_fmu(spec, tmp_path)
