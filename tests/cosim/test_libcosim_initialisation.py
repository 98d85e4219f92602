"""What libcosim does to connected inputs before the first step (the premise of the export).

Two probe FMUs in a loop, ``y = u + 1`` each, with initial values ``A.u = 10`` and
``B.u = 20``: every call each receives is recorded and checked in order.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("libcosimpy")
pytest.importorskip("pythonfmu")
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402

PROBE = Path(__file__).with_name("libcosim_probe.py")
STRUCTURE = """<?xml version='1.0' encoding='utf-8'?>
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime>
  <BaseStepSize>0.001</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="A" source="CallProbe.fmu" stepSize="0.001">
      <InitialValues><InitialValue variable="u"><Real value="10.0"/></InitialValue></InitialValues>
    </Simulator>
    <Simulator name="B" source="CallProbe.fmu" stepSize="0.001">
      <InitialValues><InitialValue variable="u"><Real value="20.0"/></InitialValue></InitialValues>
    </Simulator>
  </Simulators>
  <Connections>
    <VariableConnection><Variable simulator="A" name="y"/><Variable simulator="B" name="u"/></VariableConnection>
    <VariableConnection><Variable simulator="B" name="y"/><Variable simulator="A" name="u"/></VariableConnection>
  </Connections>
</OspSystemStructure>
"""


def test_libcosim_overwrites_initial_values_of_connected_inputs_in_initialisation_mode(tmp_path, monkeypatch):
    from pythonfmu.builder import FmuBuilder

    osp = tmp_path / "osp"
    osp.mkdir()
    FmuBuilder.build_FMU(PROBE, dest=osp)
    (osp / "OspSystemStructure.xml").write_text(STRUCTURE)
    log = tmp_path / "calls.txt"
    monkeypatch.setenv("COSIM_PROBE_LOG", str(log))
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_osp_config_file(str(osp))
    assert execution.simulate_until(2_000_000)
    calls = {"A": [], "B": []}
    for line in log.read_text().splitlines():
        instance, *call = line.split()
        calls[instance].append(" ".join(call))
    # A: its initial value 10 is set in initialisation mode, then (still there) replaced by
    # B's output as read there, twice: 21 = 20 + 1, then 12 = (10 + 1) + 1; it leaves
    # initialisation with u = 12, and its first step reads B's output after B's
    # initialisation, 23 = 22 + 1. The outputs libcosim reads are the connected ones only.
    assert calls["A"] == [
        "setup_experiment 0.0", "enter_initialization_mode", "get_real 1.0",
        "set_real 10.0", "get_real 11.0",
        "set_real 21.0", "get_real 22.0",
        "set_real 12.0", "exit_initialization_mode 12.0", "get_real 13.0",
        "set_real 23.0", "do_step 0.0 23.0", "get_real 24.0",
        "set_real 14.0", "do_step 0.001 14.0", "get_real 15.0",
    ]
    assert calls["B"][3:10] == [
        "set_real 20.0", "get_real 21.0",
        "set_real 11.0", "get_real 12.0",
        "set_real 22.0", "exit_initialization_mode 22.0", "get_real 23.0",
    ]
