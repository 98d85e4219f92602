"""Turn an :class:`~cosim.fmus.spec.FmuSpec` into a standalone FMI 2.0 Co-Simulation FMU.

Pipeline: CasADi C code generation of the step (and initial-state) function, a generated
per-model header, the generic wrapper ``fmi2_wrapper.c`` and ``modelDescription.xml``; then
one ``gcc`` call and a zip. The result needs neither CasADi nor Python at run time.

Builds are cached: the file name carries a hash of every input of the build (generated C,
wrapper, extra C sources, model description, compiler and flags, linked libraries), and the GUID is derived
from the same hash. A second build of an unchanged spec returns the existing file without
compiling.
"""

from __future__ import annotations

import hashlib
import os
import platform
import re
import shutil
import subprocess
import sys
import uuid
import zipfile
from pathlib import Path

import casadi

from ..buildcache import build_once, cache_dir, compiler, compiler_version, digest
from .codegen import CASADI_SOURCE_NAME, generate_casadi_sources, model_header
from .layout import make_layout
from .model_description import model_description_xml
from .spec import FmuSpec

WRAPPER_TEMPLATE = Path(__file__).with_name("fmi2_wrapper.c")
COMPILER = compiler()
# -ffp-contract=off: no fused multiply-add, so the FMU computes bit-for-bit what CasADi's
# own evaluation (and NumPy) compute, on every x86-64/arm64 host.
COMPILE_FLAGS = ("-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-std=gnu11",
                 "-ffp-contract=off")
#: The FMI 2.0 Co-Simulation API, the only symbols a built shared object exports.
FMI2_CS_FUNCTIONS = (
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal",
    "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger",
    "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
)
# Everything else, including the symbols of linked static libraries, stays local, so several
# FMUs (and CasADi itself, with its own daqp) can live in one process without clashing.
EXPORTS_MAP = ("{\n  global:\n" + "".join(f"    {name};\n" for name in FMI2_CS_FUNCTIONS)
               + "  local: *;\n};\n")
# -z defs: an unresolved symbol (e.g. a solver library missing from static_libraries) fails
# the build here instead of the dlopen in somebody's simulation.
LINK_FLAGS = ("-Wl,--version-script=exports.map", "-Wl,--exclude-libs,ALL", "-Wl,-z,defs")
SYSTEM_LIBRARIES = ("-lm", "-lpthread")
_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

_compilations = 0


def default_fmu_dir() -> Path:
    """Directory for built FMUs: the build cache's ``fmus`` folder (:func:`cosim.buildcache.cache_dir`)."""
    return cache_dir("fmus")


def compilation_count() -> int:
    """How many times this process has invoked the C compiler (for cache tests)."""
    return _compilations


def casadi_dir() -> Path:
    """Directory of the installed casadi package (static libraries and ``include/``)."""
    return Path(casadi.__file__).parent


def _static_library_paths(spec: FmuSpec) -> list[Path]:
    paths = []
    for name in spec.static_libraries:
        path = casadi_dir() / f"lib{name}.a"
        if not path.is_file():
            available = sorted(p.name[3:-2] for p in casadi_dir().glob("lib*.a"))
            raise ValueError(
                f"{spec.model_name}: static library {name!r} not found at {path}; the casadi "
                f"wheel ships {', '.join(available) or 'none'}"
            )
        paths.append(path)
    return paths


def _fmpy_include_dir() -> Path:
    import fmpy

    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():
        raise RuntimeError(f"FMI 2.0 headers not found in {path}")
    return path


def _point_latest(out_dir: Path, model_name: str, target: Path) -> None:
    """Make ``out_dir/<model_name>.fmu`` refer to ``target``, atomically."""
    stable = out_dir / f"{model_name}.fmu"
    # a random name: processes in other PID namespaces may share the cache
    tmp = out_dir / f".{model_name}.fmu.{uuid.uuid4().hex}.tmp"
    if tmp.is_symlink() or tmp.exists():
        tmp.unlink()
    try:
        os.symlink(target.name, tmp)
    except OSError:
        shutil.copy2(target, tmp)
    os.replace(tmp, stable)


def _pool_size_flag(eval_slots: int) -> str:
    """Size of the generated code's solver-memory pools (one per concurrent evaluation)."""
    return f"-DCASADI_MAX_NUM_THREADS={max(eval_slots, 1)}"


def _c_source_names(spec: FmuSpec, generated: dict[str, str]) -> list[str]:
    names = []
    reserved = set(generated) | {"fmi2_wrapper.c", "fmu_model.h", "exports.map"}
    for name, text in spec.c_sources:
        if not (isinstance(name, str) and re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*\.c", name)):
            raise ValueError(f"{spec.model_name}: extra C source name {name!r} must be a plain *.c file name")
        if name in reserved or name in names:
            raise ValueError(f"{spec.model_name}: extra C source {name!r} clashes with another source")
        if not isinstance(text, str):
            raise ValueError(f"{spec.model_name}: extra C source {name!r} must be given as text")
        names.append(name)
    return names


def _compile(build_dir: Path, library_paths: list[Path], output: Path, eval_slots: int,
             extra_sources: tuple[str, ...] = ()) -> None:
    global _compilations
    command = [
        COMPILER,
        *COMPILE_FLAGS,
        _pool_size_flag(eval_slots),
        f"-I{_fmpy_include_dir()}",
        f"-I{casadi_dir() / 'include'}",
        "-I.",
        "fmi2_wrapper.c",
        f"{CASADI_SOURCE_NAME}.c",
        *extra_sources,
        *LINK_FLAGS,
        *[str(p) for p in library_paths],
        *SYSTEM_LIBRARIES,
        "-o",
        str(output),
    ]
    _compilations += 1
    result = subprocess.run(command, cwd=build_dir, capture_output=True, text=True)
    if result.returncode != 0:
        hint = ""
        missing = sorted(set(re.findall(r"undefined reference to `([^']+)'", result.stderr)))
        if missing:
            shipped = sorted(p.name[3:-2] for p in casadi_dir().glob("lib*.a"))
            hint = (f"\nunresolved symbols {', '.join(missing[:8])}: the generated code calls a "
                    f"solver library; add it to static_libraries (the casadi wheel ships "
                    f"{', '.join(shipped)})")
        raise RuntimeError(
            f"compiling the FMU failed (exit {result.returncode}):\n  {' '.join(command)}\n"
            f"{result.stderr.strip()}{hint}"
        )


def _add_to_zip(archive: zipfile.ZipFile, name: str, content: bytes, executable: bool = False) -> None:
    """Add with a fixed time stamp, so equal inputs give byte-identical FMUs."""
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    archive.writestr(info, content)


def build_fmu(spec: FmuSpec, out_dir: Path | str) -> Path:
    """Build (or fetch from the cache) the FMU for ``spec``.

    Parameters
    ----------
    spec : FmuSpec
        The sampled model.
    out_dir : Path or str
        Cache directory; created if needed. The FMU is written as
        ``<model_name>-<hash>.fmu`` and ``<model_name>.fmu`` is pointed at it.

    Returns
    -------
    Path
        The hashed FMU file.

    Raises
    ------
    ValueError
        If the spec is inconsistent (sizes, names, units, libraries).
    RuntimeError
        If compilation fails; nothing is left in ``out_dir`` then.
    """
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise RuntimeError(f"FMU builds target linux64 only; this host is {sys.platform} "
                           f"{platform.machine()}")
    if not _IDENTIFIER.match(spec.model_name):
        raise ValueError(f"model_name {spec.model_name!r} must be a C identifier")
    if not spec.sample_period_s > 0:
        raise ValueError(f"{spec.model_name}: sample_period_s must be > 0, got {spec.sample_period_s}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    layout = make_layout(spec)
    sources = generate_casadi_sources(spec)
    library_paths = _static_library_paths(spec)
    extra_names = _c_source_names(spec, sources.files)
    wrapper = WRAPPER_TEMPLATE.read_bytes()

    parts = [(name, text.encode()) for name, text in sorted(sources.files.items())]
    # Only present when used, so that the hash (and GUID) of other FMUs stays as it was.
    parts += [(f"extra source {name}", text.encode()) for name, text in spec.c_sources]
    parts += [
        ("fmi2_wrapper.c", wrapper),
        ("modelDescription.xml", model_description_xml(spec, layout, _GUID_PLACEHOLDER)),
        ("fmu_model.h", model_header(spec, layout, sources, _GUID_PLACEHOLDER).encode()),
        ("compiler", compiler_version().encode()),
        ("flags", " ".join(COMPILE_FLAGS + (_pool_size_flag(sources.eval_slots),) + LINK_FLAGS
                           + SYSTEM_LIBRARIES).encode()),
        ("exports", EXPORTS_MAP.encode()),
    ]
    for header in sorted(_fmpy_include_dir().glob("fmi2*.h")):
        parts.append((header.name, header.read_bytes()))
    for path in library_paths:
        parts.append((path.name, hashlib.sha256(path.read_bytes()).digest()))
    key = digest(parts)
    guid = "{" + str(uuid.UUID(hex=key[:32])) + "}"
    target = out_dir / f"{spec.model_name}-{key[:16]}.fmu"
    # other processes building the same FMU wait, then reuse it
    build_once(target, lambda output, work: _build(spec, layout, sources, library_paths, extra_names, wrapper, guid,
                                                    work, output))
    _point_latest(out_dir, spec.model_name, target)
    return target


def _build(spec, layout, sources, library_paths, extra_names, wrapper, guid, build_dir: Path, output: Path) -> None:
    """Compile ``spec`` in ``build_dir`` and zip it into ``output``."""
    for name, text in sources.files.items():
        (build_dir / name).write_text(text)
    (build_dir / "fmu_model.h").write_text(model_header(spec, layout, sources, guid))
    (build_dir / "fmi2_wrapper.c").write_bytes(wrapper)
    (build_dir / "exports.map").write_text(EXPORTS_MAP)
    for name, text in spec.c_sources:
        (build_dir / name).write_text(text)
    binary = build_dir / f"{spec.model_name}.so"
    _compile(build_dir, library_paths, binary, sources.eval_slots, tuple(extra_names))
    with zipfile.ZipFile(output, "w", zipfile.ZIP_DEFLATED) as fmu:
        _add_to_zip(fmu, "modelDescription.xml", model_description_xml(spec, layout, guid))
        _add_to_zip(fmu, f"binaries/linux64/{spec.model_name}.so", binary.read_bytes(),
                    executable=True)
