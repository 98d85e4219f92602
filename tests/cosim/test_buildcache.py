"""The one build cache: where it is, and that a build is all or nothing, once per key."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.buildcache import build_once, cache_dir
from cosim.fmus import default_fmu_dir


def test_one_root_variable_places_every_kind_and_the_older_ones_still_win(monkeypatch, tmp_path):
    monkeypatch.delenv("STS_COSIM_FMU_DIR")
    monkeypatch.delenv("STS_COSIM_LIB_DIR")
    monkeypatch.setenv("STS_COSIM_CACHE", str(tmp_path / "cache"))
    assert cache_dir("fmus") == default_fmu_dir() == tmp_path / "cache" / "fmus"
    assert cache_dir("lib") == tmp_path / "cache" / "lib"
    monkeypatch.setenv("STS_COSIM_LIB_DIR", str(tmp_path / "libs"))
    assert cache_dir("lib") == tmp_path / "libs" and cache_dir("fmus") == tmp_path / "cache" / "fmus"
    monkeypatch.delenv("STS_COSIM_CACHE")
    assert cache_dir("fmus").parts[-3:] == (".cache", "sts-cosim", "fmus")
    with pytest.raises(ValueError, match="unknown kind"):
        cache_dir("wheels")


def test_a_build_runs_once_and_a_failed_one_leaves_nothing(tmp_path):
    calls = []

    def build(output: Path, work: Path) -> None:
        assert work.is_dir() and not any(work.iterdir()) and output.parent == target.parent
        (work / "scratch.c").write_text("int x;")
        output.write_text("built")
        calls.append(output)

    target = tmp_path / "cache" / "thing-0123.so"
    assert build_once(target, build) == target and target.read_text() == "built"
    assert build_once(target, build) == target and len(calls) == 1

    def broken(output: Path, work: Path) -> None:
        output.write_text("half")
        raise RuntimeError("compiler says no")

    other = tmp_path / "cache" / "other-4567.so"
    with pytest.raises(RuntimeError, match="compiler says no"):
        build_once(other, broken)
    assert sorted(p.name for p in other.parent.iterdir()) == [".locks", target.name]
