"""C sources of a built FMU: CasADi-generated functions plus the per-model header.

The user's ``step`` (and ``initial_state``) are wrapped into functions with a fixed
signature and names derived from the model identifier, so the generic wrapper
``fmi2_wrapper.c`` can call them without knowing anything about the model:

* ``<id>_step(x[nx], u[nu], p[np], t, w[nw]) -> (x_next[nx], y[ny])``, dense columns;
* ``<id>_init(p[np], u[nu]) -> x0[nx]``.
"""

from __future__ import annotations

import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi

from .layout import SAMPLE_PERIOD_NAME, Layout, real_start_values
from .spec import FmuSpec

CASADI_SOURCE_NAME = "model_casadi"


#: Solver memories per pool, hence evaluations of one FMU that may run in parallel threads.
MAX_PARALLEL_EVALUATIONS = 16

_MEMORY_POOL = re.compile(r"^static [^;(]*\b(\w+)_mem\[CASADI_MAX_NUM_THREADS\];", re.M)
_POOL_MUTEX = re.compile(r"^static CASADI_MUTEX_TYPE (\w+)_mem_mutex\b", re.M)


@dataclass(frozen=True)
class GeneratedSources:
    """Text of the generated files: ``{file name: content}``.

    ``eval_slots`` is how many evaluations may run at once: 0 if the code keeps no memory
    pool (no locking needed), ``MAX_PARALLEL_EVALUATIONS`` if every pool is thread safe,
    1 otherwise.
    """

    files: dict[str, str]
    step_name: str
    init_name: str | None
    eval_slots: int
    check_name: str | None = None


def _numel(function: casadi.Function, index: int) -> int:
    return int(function.size1_in(index) * function.size2_in(index))


def _check_sizes(spec: FmuSpec) -> None:
    step = spec.step
    name = spec.model_name
    expected_in = 5 if spec.noise_size > 0 else (4, 5)
    if isinstance(expected_in, int) and step.n_in() != expected_in:
        raise ValueError(
            f"{name}: step has {step.n_in()} inputs; with noise_size={spec.noise_size} it "
            "must be step(x, u, p, t, w)"
        )
    if step.n_in() not in (4, 5):
        raise ValueError(f"{name}: step must have inputs (x, u, p, t[, w]), got {step.n_in()}")
    if step.n_out() != 2:
        raise ValueError(f"{name}: step must return (x_next, y), got {step.n_out()} outputs")
    wanted = [
        ("x", len(spec.states)),
        ("u", len(spec.inputs)),
        ("p", len(spec.parameters)),
        ("t", 1),
    ]
    if step.n_in() == 5:
        wanted.append(("w", spec.noise_size))
    for i, (label, n) in enumerate(wanted):
        if _numel(step, i) != n:
            raise ValueError(
                f"{name}: step input {i} ({label}, '{step.name_in(i)}') has "
                f"{_numel(step, i)} elements, the spec declares {n}"
            )
    for i, (label, n) in enumerate([("x_next", len(spec.states)), ("y", len(spec.outputs))]):
        numel = int(step.size1_out(i) * step.size2_out(i))
        if numel != n:
            raise ValueError(
                f"{name}: step output {i} ({label}, '{step.name_out(i)}') has {numel} "
                f"elements, the spec declares {n}"
            )
    init = spec.initial_state
    if init is not None:
        if init.n_in() != 2 or init.n_out() != 1:
            raise ValueError(f"{name}: initial_state must be (p, u) -> x0")
        for i, (label, n) in enumerate([("p", len(spec.parameters)), ("u", len(spec.inputs))]):
            if _numel(init, i) != n:
                raise ValueError(
                    f"{name}: initial_state input {i} ({label}) has {_numel(init, i)} "
                    f"elements, the spec declares {n}"
                )
        if int(init.size1_out(0) * init.size2_out(0)) != len(spec.states):
            raise ValueError(f"{name}: initial_state must return {len(spec.states)} states")
    if spec.noise_size < 0:
        raise ValueError(f"{name}: noise_size must be >= 0")


def _reshaped_call(function: casadi.Function, symbols: list) -> list:
    """Call ``function`` with column vectors reshaped to its own input shapes."""
    args = [
        casadi.reshape(s, function.size1_in(i), function.size2_in(i))
        for i, s in enumerate(symbols[: function.n_in()])
    ]
    return [casadi.densify(casadi.vec(r)) for r in function.call(args)]


def wrapped_check(spec: FmuSpec) -> casadi.Function | None:
    """All parameter checks stacked into one ``(p) -> (k,)`` function (None without checks)."""
    if not spec.parameter_checks:
        return None
    p = casadi.MX.sym("p", len(spec.parameters))
    values = []
    for message, check in spec.parameter_checks:
        if check.n_in() != 1 or _numel(check, 0) != len(spec.parameters) or check.n_out() != 1 \
                or int(check.size1_out(0) * check.size2_out(0)) != 1:
            raise ValueError(f"{spec.model_name}: parameter check {message!r} must be (p) -> scalar")
        (value,) = _reshaped_call(check, [p])
        values.append(value)
    return casadi.Function(f"{spec.model_name}_check", [p], [casadi.vertcat(*values)], ["p"], ["c"])


def wrapped_functions(spec: FmuSpec) -> tuple[casadi.Function, casadi.Function | None]:
    """The step (and initial-state) functions with the wrapper's fixed signature."""
    _check_sizes(spec)
    mid = spec.model_name
    x = casadi.MX.sym("x", len(spec.states))
    u = casadi.MX.sym("u", len(spec.inputs))
    p = casadi.MX.sym("p", len(spec.parameters))
    t = casadi.MX.sym("t")
    w = casadi.MX.sym("w", spec.noise_size)
    x_next, y = _reshaped_call(spec.step, [x, u, p, t, w])
    step = casadi.Function(f"{mid}_step", [x, u, p, t, w], [x_next, y],
                           ["x", "u", "p", "t", "w"], ["x_next", "y"])
    init = None
    if spec.initial_state is not None:
        (x0,) = _reshaped_call(spec.initial_state, [p, u])
        init = casadi.Function(f"{mid}_init", [p, u], [x0], ["p", "u"], ["x0"])
    return step, init


def _c_string(text: str) -> str:
    """C string literal for ``text`` (UTF-8 bytes, non-ASCII and quotes escaped)."""
    out = []
    for byte in text.encode("utf-8"):
        ch = chr(byte)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= byte < 127 and ch != "?":  # '?' escaped to avoid trigraphs
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def _c_array(values: list[float]) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}" if values else "{0.0}"


def generate_casadi_sources(spec: FmuSpec) -> GeneratedSources:
    """Generate the CasADi C file and header for the wrapped functions."""
    step, init = wrapped_functions(spec)
    try:
        generator = casadi.CodeGenerator(CASADI_SOURCE_NAME,
                                         {"with_header": True, "thread_safe": True})
    except RuntimeError:  # CasADi before 3.7 has no thread-safe code generation
        generator = casadi.CodeGenerator(CASADI_SOURCE_NAME, {"with_header": True})
    generator.add(step)
    if init is not None:
        generator.add(init)
    check = wrapped_check(spec)
    if check is not None:
        generator.add(check)
    with tempfile.TemporaryDirectory(prefix="sts-cosim-codegen-") as tmp:
        generator.generate(str(Path(tmp)) + "/")
        files = {
            path.name: path.read_text()
            for path in sorted(Path(tmp).iterdir())
            if path.suffix in (".c", ".h")
        }
    code = files[f"{CASADI_SOURCE_NAME}.c"]
    pools = set(_MEMORY_POOL.findall(code))
    if not pools:
        eval_slots = 0
    elif pools <= set(_POOL_MUTEX.findall(code)):
        eval_slots = MAX_PARALLEL_EVALUATIONS
    else:
        eval_slots = 1
    return GeneratedSources(files, step.name(), init.name() if init is not None else None,
                            eval_slots, check.name() if check is not None else None)


def model_header(spec: FmuSpec, layout: Layout, sources: GeneratedSources, guid: str) -> str:
    """``fmu_model.h``: sizes, value references, start values and function names."""
    starts = real_start_values(spec, layout)
    names = [v.name for v in layout.real]
    nx, nu, ny, np_, nw = (len(spec.states), len(spec.inputs), len(spec.outputs),
                           len(spec.parameters), spec.noise_size)
    lines = [
        "/* Generated by the sts-cosim FMU builder: model-specific part of fmi2_wrapper.c. */",
        "#ifndef FMU_MODEL_H",
        "#define FMU_MODEL_H",
        f'#include "{CASADI_SOURCE_NAME}.h"',
        f"#define MODEL_NAME {_c_string(spec.model_name)}",
        f"#define MODEL_GUID {_c_string(guid)}",
        f"#define N_X {nx}",
        f"#define N_U {nu}",
        f"#define N_Y {ny}",
        f"#define N_P {np_}",
        f"#define N_W {nw}",
        f"#define N_X_ALLOC {max(nx, 1)}",
        f"#define N_Y_ALLOC {max(ny, 1)}",
        f"#define N_W_ALLOC {max(nw, 1)}",
        f"#define N_REAL {layout.n_real}",
        f"#define EVAL_SLOTS {sources.eval_slots}",
        "#define VR_SAMPLE_PERIOD 0",
        "#define VR_SEED 0",
        f"#define OFF_P {layout.offset_parameters}",
        f"#define OFF_U {layout.offset_inputs}",
        f"#define OFF_Y {layout.offset_outputs}",
        f"#define OFF_X {layout.offset_states}",
        f"#define SEED_DEFAULT {int(spec.extra.get('seed', 0))}",
        f"#define SAMPLE_PERIOD_FIXED {1 if spec.sample_period_fixed else 0}",
        f"#define SAMPLE_PERIOD_BUILD {float(spec.sample_period_s)!r}",
        f"#define HAS_INITIAL_STATE {1 if sources.init_name else 0}",
        f"#define STEP_FN {sources.step_name}",
        f"#define STEP_FN_work {sources.step_name}_work",
        f"#define STEP_FN_checkout {sources.step_name}_checkout",
        f"#define STEP_FN_release {sources.step_name}_release",
        f"#define STEP_FN_incref {sources.step_name}_incref",
        f"#define STEP_FN_decref {sources.step_name}_decref",
    ]
    if sources.init_name:
        lines += [
            f"#define INIT_FN {sources.init_name}",
            f"#define INIT_FN_work {sources.init_name}_work",
            f"#define INIT_FN_checkout {sources.init_name}_checkout",
            f"#define INIT_FN_release {sources.init_name}_release",
            f"#define INIT_FN_incref {sources.init_name}_incref",
            f"#define INIT_FN_decref {sources.init_name}_decref",
        ]
    lines.append(f"#define N_CHECKS {len(spec.parameter_checks)}")
    if sources.check_name:
        lines += [f"#define CHECK_FN{suffix} {sources.check_name}{suffix}"
                  for suffix in ("", "_work", "_checkout", "_release")]
        lines.append("static const char *const CHECK_MESSAGES[N_CHECKS] = {"
                     + ", ".join(_c_string(message) for message, _ in spec.parameter_checks) + "};")
    assert names[0] == SAMPLE_PERIOD_NAME
    lines += [
        f"static const double REAL_START[N_REAL] = {_c_array(starts)};",
        "static const char *const REAL_NAMES[N_REAL] = {"
        + ", ".join(_c_string(n) for n in names) + "};",
        "#endif",
        "",
    ]
    return "\n".join(lines)
