"""Broken and hostile inputs, table-driven: one line, exit code 2, fast and small, nothing left behind.

Each case is a command line on a small valid scenario changed in one place. Every case must
answer with exactly one line on stderr (no traceback), exit code 2, within a few seconds and
with under 100 MB allocated (the defects these guard against took 55 s and 4.6 GB, or
preallocated 186 GiB), and leave the folder and the temporary folder as they were.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import struct
import subprocess
import sys
import tempfile
import tracemalloc
import zipfile
from pathlib import Path

import pytest

from chain_scenario import CHAIN
from cosim.cli import main

SCENARIO = CHAIN

SWEEP = """
base: s.yaml
timeout_s: 30
axes:
  k: {key: components.g.parameters.k, values: [1.0, 2.0]}
"""

BOMB = "".join(f"      l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * 9)}]\n" for k in range(1, 10))
YAML_BOMB = SCENARIO.replace('{fmu: "GAIN"}', '\n    fmu: "GAIN"\n    options:\n      l0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n' + BOMB)

MB = 1024 * 1024


def _archive(path: Path, entries: list[tuple[str, bytes, int]]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data, mode in entries:
            info = zipfile.ZipInfo(name)
            info.external_attr = mode << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, data)
    return path


def hostile_fmu(path: Path, kind: str, good: Path) -> Path:
    """The valid FMU ``good`` with one hostile entry added."""
    with zipfile.ZipFile(good) as archive:
        entries = [(i.filename, archive.read(i), i.external_attr >> 16) for i in archive.infolist()]
    if kind in ("nobinary", "badbinary"):
        binaries = [e for e in entries if e[0].startswith("binaries/")]
        others = [e for e in entries if not e[0].startswith("binaries/")]
        changed = [] if kind == "nobinary" else [(name, b"not a shared library", mode) for name, _, mode in binaries]
        return _archive(path, [*others, *changed])
    extra = {"absolute": ("/tmp/cosim-evil", b"x", 0o644), "dotdot": ("resources/../../cosim-evil", b"x", 0o644),
             "symlink": ("resources/passwd", b"/etc/passwd", stat.S_IFLNK | 0o777),
             "bomb": ("resources/zeros", b"\0" * 1024, 0o644)}[kind]
    _archive(path, [*entries, extra])
    if kind == "bomb":  # declare 1.1 GiB for the last entry (what a zip bomb's directory says)
        data = bytearray(path.read_bytes())
        struct.pack_into("<I", data, data.rfind(b"PK\x01\x02") + 24, 1100 * MB)
        path.write_bytes(bytes(data))
    return path


class Case:
    """One hostile command line: ``argv(ctx)`` -> arguments; ``phrase`` must be in the error."""

    def __init__(self, name: str, phrase: str, scenario: str | None = None, args: tuple = (), verb: str = "run",
                 sweep: str | None = None, env: dict | None = None, skip: str = ""):
        self.name, self.phrase, self.scenario, self.args, self.verb = name, phrase, scenario, args, verb
        self.sweep, self.env, self.skip = sweep, env or {}, skip


def sub(old: str, new: str, text: str = SCENARIO) -> str:
    assert old in text
    return text.replace(old, new)


LINK = "{from: i.y, to: g.u}"
CASES = [
    # numbers: finite and bounded before anything is allocated
    Case("infinite duration", "duration_s: Input should be a finite number", sub("duration_s: 0.01", "duration_s: .inf")),
    Case("duration 1e308", "duration_s: 1e+308 s is inf steps", sub("duration_s: 0.01", "duration_s: 1.0e+308")),
    Case("duration 1e7 (186 GiB table)", "duration_s: 1e+07 s is 1e+10 steps", sub("duration_s: 0.01", "duration_s: 1.0e+7")),
    Case("recorded table beyond the memory limit", "duration_s: recording 4 signals over 100000000 steps needs 3.7 GiB",
         sub("duration_s: 0.01", "duration_s: 1.0e+5")),
    Case("latency 1e9 s", "links.chain.latency_s: 1e+09 s is more than 1e+09 steps",
         sub(LINK, "{from: i.y, to: g.u, latency_s: 1.0e+9}")),
    Case("jitter 1e9 s", "links.chain.jitter_s: 1e+09 s is more than 1e+09 steps",
         sub(LINK, "{from: i.y, to: g.u, jitter_s: 1.0e+9}")),
    Case("link buffer beyond the memory limit", "links.chain.latency_s: the link's buffer needs 3.4 GiB",
         sub("duration_s: 0.01", "duration_s: 2.0e+5\nrecord: {period_s: 100.0}").replace(LINK, "{from: i.y, to: g.u, latency_s: 1.5e+5}")),
    Case("start 1e20 (the clock freezes)", "start_s: the clock cannot advance by step_s=0.001 s at t=1e+20 s",
         sub("duration_s: 0.01", "duration_s: 0.01\nstart_s: 1.0e+20")),
    Case("start where steps are inexact", "start_s: the clock cannot advance", sub("duration_s: 0.01", "duration_s: 0.01\nstart_s: 1.0e+12")),
    Case("duration shorter than a step", "duration_s: 1e-05 s is shorter than one step", sub("duration_s: 0.01", "duration_s: 1.0e-5")),
    Case("NaN step", "step_s: Input should be a finite number", sub("step_s: 0.001", "step_s: .nan")),
    Case("infinite noise", "links.chain.noise_std: Input should be a finite number", sub(LINK, "{from: i.y, to: g.u, noise_std: .inf}")),
    Case("NaN saturation bound", "links.chain.saturation: needs min < max", sub(LINK, "{from: i.y, to: g.u, saturation: [.nan, 1]}")),
    Case("infinite record period", "record.period_s: Input should be a finite number", SCENARIO + "record: {period_s: .inf}\n"),
    Case("infinite parameter", "components.g.parameters.k: Input should be a finite number",
         sub('{fmu: "GAIN"}', '{fmu: "GAIN", parameters: {k: .inf}}')),
    Case("override to infinity", "duration_s: Input should be a finite number", SCENARIO, ("--set", "duration_s=.inf")),
    Case("component period 1e300", "components.g.period_s: 1e+300 s is more than 1e+09 steps",
         sub('{fmu: "GAIN"}', '{fmu: "GAIN", period_s: 1.0e+300}')),
    # files and names
    Case("YAML alias bomb in options", "aliases expand to more than 1000000 values", YAML_BOMB),
    Case("YAML nested 2,000 deep", "not accepted: nested more than 100 levels deep", "[" * 2000 + "]" * 2000),
    Case("YAML with a Python tag", "could not determine a constructor", SCENARIO + "x: !!python/object/apply:os.system [touch PWNED]\n"),
    Case("not UTF-8", "cannot read the file (UnicodeDecodeError)", "step_s: \udcff\n"),
    Case("name that is a path", "name: '../../evil' is not a plain name", "name: ../../evil\n" + SCENARIO),
    Case("sweep name that is a path", "name: '/tmp/evil' is not a plain name", sweep="name: /tmp/evil\n" + SWEEP),
    Case("sweep with 0 workers", "--workers: 0: expected 1 to 64", sweep=SWEEP, args=("--workers", "0")),
    Case("sweep with 10,000 workers", "--workers: 10000: expected 1 to 64", sweep=SWEEP, args=("--workers", "10000")),
    Case("a missing argument", "cosim run: the following arguments are required: scenario", verb="bare-run"),
    Case("timeout not a number", "argument --timeout: invalid float value", SCENARIO, ("--timeout", "soon")),
    Case("negative timeout", "--timeout: -1.0: expected a positive number", SCENARIO, ("--timeout", "-1")),
    Case("native that fails to start", "'collections:OrderedDict' is a class that is not a component",
         sub('{fmu: "GAIN"}', '{native: "collections:OrderedDict"}')),
    Case("misspelt link in --set", "links.chan: no link 'chan' (links: chain)", SCENARIO, ("--set", "links.chan.latency_s=0.01")),
    Case("misspelt component in --set", "components.gg: no component 'gg' (components: i, g)", SCENARIO,
         ("--set", "components.gg.period_s=0.002")),
    # code named by the scenario
    Case("native os:system", "components.g.native: 'os:system' is a builtin_function_or_method, not a component",
         sub('{fmu: "GAIN"}', '{native: "os:system", options: {command: "touch PWNED"}}')),
    Case("native subprocess:Popen", "'subprocess:Popen' is a class that is not a component",
         sub('{fmu: "GAIN"}', '{native: "subprocess:Popen", options: {args: [touch, PWNED]}}')),
    Case("native module that does not import", "cannot load 'no_such_module_x:Thing'",
         sub('{fmu: "GAIN"}', '{native: "no_such_module_x:Thing"}')),
    Case("native under --only-registered", "'faulty:Faulty' is not registered and --only-registered",
         sub('{fmu: "GAIN"}', '{native: "faulty:Faulty"}'), ("--only-registered",)),
    Case("postprocess a built-in", "postprocess: 'os:system' is a built-in", SCENARIO + "postprocess: os:system\n"),
    Case("postprocess a constant", "postprocess: 'math:pi' is a float, not a function", SCENARIO + "postprocess: math:pi\n"),
    Case("postprocess a class", "postprocess: 'json:JSONDecoder' is a type", SCENARIO + "postprocess: json:JSONDecoder\n"),
    Case("postprocess with the wrong arguments", "postprocess: 'os.path:basename' does not take the arguments",
         SCENARIO + "postprocess: os.path:basename\n"),
    Case("postprocess not module:function", "postprocess: 'nothing' is not module:function", SCENARIO + "postprocess: nothing\n"),
    Case("postprocess under --only-registered", "is not registered", SCENARIO + "postprocess: cosim.run:Result\n",
         ("--only-registered",)),
    Case("demo plant with a negative mass", "components.g.options: demo_plant: option mass_kg must be > 0",
         sub('{fmu: "GAIN"}', "{fmu: builtin:demo_plant, options: {mass_kg: -1.0}}")),
    Case("demo plant with a text option", "option damping_n_s_per_m must be a finite number",
         sub('{fmu: "GAIN"}', "{fmu: builtin:demo_plant, options: {damping_n_s_per_m: lots}}")),
    # FMU archives
    *[Case(f"FMU with {kind} entry", phrase, sub('{fmu: "GAIN"}', f'{{fmu: "HOSTILE_{kind}"}}'))
      for kind, phrase in [("absolute", "entry '/tmp/cosim-evil' has an absolute path"),
                           ("dotdot", "entry 'resources/../../cosim-evil' points outside the archive"),
                           ("symlink", "entry 'resources/passwd' is a symbolic link"),
                           ("bomb", "unpacks to more than 1.0 GiB (at entry 'resources/zeros')")]],
    *[Case(f"validate an FMU with {kind} entry", phrase, verb="validate", args=(f"HOSTILE_{kind}",))
      for kind, phrase in [("absolute", "unsafe FMU archive: entry '/tmp/cosim-evil' has an absolute path"),
                           ("dotdot", "unsafe FMU archive: entry 'resources/../../cosim-evil' points outside"),
                           ("symlink", "unsafe FMU archive: entry 'resources/passwd' is a symbolic link")]],
    Case("FMU without a binary for this platform", "no binary for this platform (binaries/linux64/gain_1ms.so; the FMU has no binaries)",
         sub('{fmu: "GAIN"}', '{fmu: "HOSTILE_nobinary"}')),
    Case("FMU whose binary does not load", "components.g: set-up failed: component 'g': its binary does not load",
         sub('{fmu: "GAIN"}', '{fmu: "HOSTILE_badbinary"}')),
    Case("validate an FMU whose binary does not load", "smoke run failed: component 'validate': its binary does not load",
         verb="validate", args=("HOSTILE_badbinary",)),
    # output folders, found before the run
    Case("--out below a file", "lies below", SCENARIO, ("--out", "{tmp}/s.yaml/out")),
    Case("--out is a file", "is a file, not a folder", SCENARIO, ("--out", "{tmp}/s.yaml")),
    Case("--out a user folder", "is a folder that is not a cosim result", SCENARIO, ("--out", "{tmp}")),
    Case("--out with a name that is not UTF-8", "the folder name is not valid UTF-8", SCENARIO, ("--out", "{tmp}/r\udcff")),
    Case("--out on a read-only place", "cannot write in /sys", SCENARIO, ("--out", "/sys/cosim-out"),
         skip="" if not os.access("/sys", os.W_OK) or os.path.isdir("/sys/kernel") else "no read-only /sys"),
    Case("--out in a folder without write permission", "cannot write in", SCENARIO, ("--out", "{tmp}/locked/out"),
         skip="root writes anywhere" if os.geteuid() == 0 else ""),
    Case("export --out a user folder", "is a folder that is not a cosim result", SCENARIO, ("--out", "{tmp}"), verb="export"),
    Case("analyze --out a user folder", "is a folder that is not a cosim result", None,
         ("{tmp}/missing.trc", "--mass", "70", "--out", "{tmp}"), verb="analyze"),
    # sweeps
    Case("sweep range of 1e9 points", "axes.k.num: Input should be less than or equal to 100000",
         sweep=sub("values: [1.0, 2.0]", "range: [1.0, 2.0], num: 1.0e+9", SWEEP)),
    Case("sweep of 1e9 replicates", "replicates: Input should be less than or equal to 100000",
         sweep=SWEEP + "replicates: 1000000000\n"),
    Case("sweep grid beyond the run limit", "axes: the sweep plans 1e+06 runs (at most 100000)",
         sweep=sub("values: [1.0, 2.0]", "range: [1.0, 2.0], num: 1000", SWEEP)
         + "  k2: {key: components.i.inputs.u, range: [0.0, 1.0], num: 1000}\n"),
    Case("sweep range to infinity", "axes.k.range[1]: Input should be a finite number",
         sweep=sub("values: [1.0, 2.0]", "range: [1.0, .inf]", SWEEP).replace("k: {", "k: {num: 3, ")),
    Case("sweep infinite timeout", "timeout_s: Input should be a finite number", sweep=sub("timeout_s: 30", "timeout_s: .inf", SWEEP)),
    Case("sweep prediction that is not a function", "prediction.function: 'math:pi' is a float",
         sweep=SWEEP + "prediction: {function: 'math:pi'}\n"),
    Case("sweep prediction a built-in", "prediction.function: 'os:system' is a built-in",
         sweep=SWEEP + "prediction: {function: 'os:system'}\n"),
    Case("sweep native os:system", "'os:system' is a builtin_function_or_method, not a component",
         sweep=sub("axes:", "set: {components.g: {native: 'os:system', options: {command: touch PWNED}}}\naxes:", SWEEP)
         .replace("components.g.parameters.k", "components.i.inputs.u")),
    Case("sweep --out a user folder", "is a folder that is not a sweep store", sweep=SWEEP, args=("--out", "{tmp}")),
]


@pytest.fixture()
def ctx(tmp_path, integrator_fmu, gain_fmu, fmu_dir):
    """Writes a case's files into ``tmp_path`` and turns its placeholders into paths."""
    hostile = {}

    def fill(text: str) -> str:
        text = text.replace('"INTEGRATOR"', f'"{integrator_fmu}"').replace('"GAIN"', f'"{gain_fmu}"').replace("{tmp}", str(tmp_path))
        for kind in ("absolute", "dotdot", "symlink", "bomb", "nobinary", "badbinary"):
            if f"HOSTILE_{kind}" in text:
                if kind not in hostile:
                    hostile[kind] = hostile_fmu(fmu_dir / f"hostile_{kind}.fmu", kind, gain_fmu)
                text = text.replace(f"HOSTILE_{kind}", str(hostile[kind]))
        return text

    return tmp_path, fill


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.stat().st_mode, p.stat().st_size if p.is_file() else 0)
            for p in [folder, *folder.rglob("*")]}


def temp_entries() -> set[str]:
    return set(os.listdir(tempfile.gettempdir()))


def argv_of(case: Case, tmp: Path, fill) -> list[str]:
    if case.scenario is not None:
        (tmp / "s.yaml").write_bytes(fill(case.scenario).encode("utf-8", "surrogateescape"))
    elif case.sweep is not None:
        (tmp / "s.yaml").write_text(fill(SCENARIO))
        (tmp / "w.yaml").write_text(fill(case.sweep))
    (tmp / "locked").mkdir()
    os.chmod(tmp / "locked", 0o500)
    args = [fill(a) for a in case.args]
    if case.verb == "bare-run":
        return ["run"]
    if case.verb == "validate":
        return ["validate", *args]
    if case.verb == "analyze":
        return ["analyze", *args, "--quiet"]
    if case.sweep is not None:
        return ["sweep", str(tmp / "w.yaml"), "--executor", "serial", "--quiet", *args]
    return [case.verb, str(tmp / "s.yaml"), "--quiet", *args] + (["--out", str(tmp / "out")] if "--out" not in args else [])


class _Alarm(Exception):
    pass


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_input_gives_one_line_and_exit_2(case, ctx, capsys, monkeypatch):
    if case.skip:
        pytest.skip(case.skip)
    tmp, fill = ctx
    argv = argv_of(case, tmp, fill)
    monkeypatch.chdir(tmp)
    monkeypatch.delenv("STS_COSIM_ONLY_REGISTERED", raising=False)
    private_tmp = tmp.parent / f"{tmp.name}-tmp"  # the machine's /tmp is shared with other processes
    private_tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(private_tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(private_tmp))
    before, temp_before = snapshot(tmp), temp_entries()

    def ring(*_):
        raise _Alarm
    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(20)  # a guard against the defects (55 s, or never), not a speed measurement
    tracemalloc.start()
    try:
        code = main(argv)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
        os.environ.pop("STS_COSIM_ONLY_REGISTERED", None)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert case.phrase in err, err
    assert peak < 100 * MB, f"{peak / MB:.0f} MB allocated"
    assert snapshot(tmp) == before, "the folder changed"
    assert not (tmp / "PWNED").exists()
    assert temp_entries() <= temp_before, "temporary folders left behind"
    os.chmod(tmp / "locked", 0o700)


def test_validate_names_the_file_once(tmp_path, capsys):
    """An FMI 1.0 FMU: the message names the path once, then what is wrong."""
    fmu = _archive(tmp_path / "old.fmu", [("modelDescription.xml", b'<?xml version="1.0"?><fmiModelDescription '
                                          b'fmiVersion="1.0" modelName="m" modelIdentifier="m" guid="{x}" '
                                          b'numberOfContinuousStates="0" numberOfEventIndicators="0">'
                                          b'<ModelVariables/></fmiModelDescription>', 0o644)])
    assert main(["validate", str(fmu)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count(str(fmu)) == 1, err


def test_a_scenario_with_infinite_saturation_keeps_its_results(ctx, capsys):
    """JSON has no infinity: run.json spells it "inf"/"-inf" and stays standard JSON."""
    tmp, fill = ctx
    (tmp / "s.yaml").write_text(fill(sub(LINK, "{from: i.y, to: g.u, saturation: [-.inf, .inf]}")))
    assert main(["run", str(tmp / "s.yaml"), "--out", str(tmp / "out"), "--quiet"]) == 0
    text = (tmp / "out" / "run.json").read_text()
    info = json.loads(text, parse_constant=lambda name: pytest.fail(f"non-standard JSON constant {name}"))
    assert info["status"] == "complete"
    assert info["scenario"]["links"]["chain"]["saturation"] == ["-inf", "inf"]
    assert (tmp / "out" / "results.parquet").is_file()


def test_hostile_inputs_as_real_processes_print_no_traceback(ctx):
    """A few of the cases through the installed command (a real interpreter, real stderr)."""
    tmp, fill = ctx
    chosen = [c for c in CASES if c.name in ("duration 1e7 (186 GiB table)", "YAML alias bomb in options",
                                             "native os:system", "--out a user folder")]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "sweep")}
    for case in chosen:
        work = tmp / case.name.split()[0].strip("-")
        work.mkdir()
        argv = argv_of(case, work, lambda text: fill(text).replace(str(tmp), str(work)))
        os.chmod(work / "locked", 0o700)
        result = subprocess.run([sys.executable, "-m", "cosim.cli", *argv], capture_output=True, text=True,
                                env=env, cwd=work, timeout=60)
        assert result.returncode == 2, (case.name, result.stderr)
        assert len(result.stderr.strip().splitlines()) == 1 and case.phrase in result.stderr, (case.name, result.stderr)
        assert not (work / "PWNED").exists()
