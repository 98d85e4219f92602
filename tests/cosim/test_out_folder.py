"""``--out`` never costs a user a file: only a previous result of ours is ever replaced.

A folder that is not a result (the scenario's own folder, a home folder, a project) is
refused with one line and exit code 2 before anything is loaded or run, and keeps its files
and its mode. A previous result is replaced whole; an empty folder is filled in place.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

from chain_scenario import CHAIN
from cosim.cli import main
from cosim.outdir import MARKER

SCENARIO = CHAIN


@pytest.fixture()
def scenario(tmp_path, integrator_fmu, gain_fmu) -> Path:
    path = tmp_path / "project" / "s.yaml"
    path.parent.mkdir()
    path.write_text(SCENARIO.replace('"INTEGRATOR"', f'"{integrator_fmu}"').replace('"GAIN"', f'"{gain_fmu}"'))
    return path


def snapshot(folder: Path) -> dict:
    """Every entry under ``folder`` with its content (files) and mode."""
    found = {".": stat.S_IMODE(folder.stat().st_mode)}
    for path in sorted(folder.rglob("*")):
        found[str(path.relative_to(folder))] = (stat.S_IMODE(path.stat().st_mode),
                                                path.read_bytes() if path.is_file() else None)
    return found


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_the_scenario_folder_is_refused_and_left_alone(scenario, capsys, monkeypatch):
    folder = scenario.parent
    (folder / "notes.txt").write_text("mine")
    (folder / "data").mkdir()
    os.chmod(folder, 0o751)
    before = snapshot(folder)
    monkeypatch.chdir(folder)
    assert main(["run", "s.yaml", "--out", ".", "--quiet"]) == 2
    err = one_line_error(capsys)
    assert err.startswith("--out: .: is a folder that is not a cosim result") and "notes.txt" in err
    assert snapshot(folder) == before
    assert sorted(os.listdir(folder.parent)) == ["project"]  # no temporary sibling either


def test_refused_before_the_components_are_even_loaded(scenario, tmp_path, capsys):
    """A scenario naming a missing FMU fails at assembly: the --out error comes first."""
    scenario.write_text(scenario.read_text().replace("{fmu: ", "{fmu: missing/", 1))
    home = tmp_path / "home"
    (home / ".config").mkdir(parents=True)
    assert main(["run", str(scenario), "--out", str(home), "--quiet"]) == 2
    assert "is a folder that is not a cosim result" in one_line_error(capsys)
    assert os.listdir(home) == [".config"]


def test_a_previous_result_is_replaced_and_keeps_its_mode(scenario, tmp_path, capsys):
    out = tmp_path / "result"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~_umask()  # not mkdtemp's 0700
    marker = json.loads((out / MARKER).read_text())
    assert marker["kind"] == "run" and "results.parquet" in marker["files"]
    os.chmod(out, 0o750)
    first = (out / "run.json").read_text()
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--set", "duration_s=0.02"]) == 0
    assert (out / "run.json").read_text() != first
    assert stat.S_IMODE(out.stat().st_mode) == 0o750
    assert sorted(os.listdir(tmp_path)) == ["project", "result"]


def test_a_result_folder_with_a_file_added_by_hand_is_not_replaced(scenario, tmp_path, capsys):
    out = tmp_path / "result"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    (out / "my-notes.md").write_text("keep me")
    capsys.readouterr()
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 2
    assert "my-notes.md" in one_line_error(capsys)
    assert (out / "my-notes.md").read_text() == "keep me"


def test_a_result_of_an_older_version_without_marker_is_recognised(scenario, tmp_path, capsys):
    out = tmp_path / "result"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    (out / MARKER).unlink()
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    # but a run.json that is not ours does not make a folder a result
    (out / MARKER).unlink()
    (out / "run.json").write_text('{"status": "mine"}')
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 2


def test_an_empty_folder_is_filled_in_place(scenario, tmp_path, capsys):
    out = tmp_path / "empty"
    out.mkdir(mode=0o711)
    os.chmod(out, 0o711)
    inode = out.stat().st_ino
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    assert out.stat().st_ino == inode and stat.S_IMODE(out.stat().st_mode) == 0o711
    assert {"run.json", "results.parquet", MARKER} <= set(os.listdir(out))


def test_a_result_holding_the_working_folder_is_not_replaced(scenario, tmp_path, capsys, monkeypatch):
    out = tmp_path / "result"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    monkeypatch.chdir(out)
    assert main(["run", str(scenario), "--out", ".", "--quiet"]) == 2
    assert "current folder" in one_line_error(capsys)


def test_export_refuses_a_user_folder(scenario, tmp_path, capsys):
    user = tmp_path / "osp"
    user.mkdir()
    (user / "OspSystemStructure.xml").write_text("<mine/>")
    (user / "plan.txt").write_text("mine")
    assert main(["export", str(scenario), "--out", str(user), "--quiet"]) == 2
    assert "not a cosim result" in one_line_error(capsys)
    assert (user / "OspSystemStructure.xml").read_text() == "<mine/>"
    fresh = tmp_path / "fresh"
    assert main(["export", str(scenario), "--out", str(fresh), "--quiet"]) == 0
    assert json.loads((fresh / MARKER).read_text())["kind"] == "export"
    assert main(["export", str(scenario), "--out", str(fresh), "--quiet"]) == 0


def test_analyze_refuses_a_user_folder_before_reading_the_recording(tmp_path, capsys):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "summary.json").write_text("{}")
    assert main(["analyze", str(tmp_path / "missing.trc"), "--mass", "70", "--out", str(user), "--quiet"]) == 2
    assert "not a cosim result" in one_line_error(capsys)
    assert os.listdir(user) == ["summary.json"]


def test_sweep_refuses_a_folder_that_is_not_a_sweep_store(scenario, tmp_path, capsys):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"base: {scenario}\naxes:\n  k: {{key: components.g.parameters.k, values: [1.0, 2.0]}}\n")
    user = tmp_path / "work"
    user.mkdir()
    (user / "thesis.tex").write_text("mine")
    for extra in ([], ["--resume"]):
        assert main(["sweep", str(sweep), "--out", str(user), "--executor", "serial", "--quiet", *extra]) == 2
        assert "is a folder that is not a sweep store" in one_line_error(capsys)
    assert os.listdir(user) == ["thesis.tex"]
    # nor a run result (a sweep writes into its folder; it replaces nothing)
    out = tmp_path / "result"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    assert main(["sweep", str(sweep), "--out", str(out), "--executor", "serial", "--quiet"]) == 2


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
