"""The command line: verbs map to library functions, with exit codes and one-line errors."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import pytest

from cosim.cli import main

DEMO = Path(__file__).resolve().parents[2] / "scenarios" / "demo_servo.yaml"


def test_validate_accepts_a_built_fmu(gain_fmu, capsys):
    assert main(["validate", str(gain_fmu)]) == 0
    assert "valid" in capsys.readouterr().out


def test_validate_rejects_a_broken_archive(tmp_path, capsys):
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(broken, "w") as archive:
        archive.writestr("modelDescription.xml", "<fmiModelDescription/>")
    assert main(["validate", str(broken)]) == 2
    assert capsys.readouterr().err.startswith(f"{broken}: ")


def test_info_prints_the_effective_loop_delay(capsys):
    assert main(["info", str(DEMO)]) == 0
    out = capsys.readouterr().out
    # plant 1 ms + controller 2 ms from the exchange, 5 ms feedback latency
    assert "plant → controller → plant: 8 ms (3 ms from the exchange, 5 ms from links)" in out


def test_run_with_override_writes_a_complete_folder(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["run", str(DEMO), "--out", str(out), "--set", "links.feedback.latency_s=0.01",
                 "--set", "duration_s=0.5", "--quiet"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "complete"
    assert info["links"]["feedback"]["latency_s"] == 0.01
    assert info["scenario"]["duration_s"] == 0.5
    assert info["loops"][0]["delay_s"] == pytest.approx(0.013, abs=1e-15)
    assert all(len(c["fingerprint"]) == 64 for c in info["components"].values())
    import pandas as pd

    frame = pd.read_parquet(out / "results.parquet")
    assert list(frame.columns) == ["time", "plant.force", "plant.position", "plant.velocity", "controller.force"]
    assert len(frame) == 251


def test_build_unknown_name_is_one_line(capsys):
    assert main(["build", "warp_drive", "--quiet"]) == 2
    assert "unknown FMU warp_drive" in capsys.readouterr().err


def test_python_api_mirrors_the_cli(tmp_path):
    import cosim

    result = cosim.run(DEMO, overrides={"duration_s": 0.2})
    assert result.ok and len(result.frame) == 101
    assert result.frame["plant.position"].iloc[-1] > 0


def test_a_builtin_fmu_is_found_again_without_rebuilding(tmp_path):
    from cosim.sources import builtin_fmu

    first = builtin_fmu("demo_plant", {"mass_kg": 2.0}, tmp_path)
    index = list((tmp_path / "builtin-index").glob("*.json"))
    assert len(index) == 1 and json.loads(index[0].read_text())["fmu"] == str(first.resolve())
    assert builtin_fmu("demo_plant", {"mass_kg": 2.0}, tmp_path) == first.resolve()
    other = builtin_fmu("demo_plant", {"mass_kg": 3.0}, tmp_path)
    assert other != first and len(list((tmp_path / "builtin-index").glob("*.json"))) == 2
    first.unlink()  # a stale index entry is rebuilt, not trusted
    assert builtin_fmu("demo_plant", {"mass_kg": 2.0}, tmp_path).is_file()
