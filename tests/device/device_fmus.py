"""The device FMUs built once per test session and driven by hand through fmpy."""

from __future__ import annotations

import shutil
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.fmi_logging import InstanceCallbacks


class Slave:
    """One FMU instance (fmpy), its log messages collected in :attr:`messages`."""

    def __init__(self, path: Path, name: str = "device"):
        self.description = read_model_description(str(path))
        self.unzip_dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.messages: list[str] = []
        self.callbacks = InstanceCallbacks(lambda status, category, message: self.messages.append(message))
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzip_dir,
                             modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self.callbacks.struct)

    def initialize(self, **values) -> None:
        """Set up at t = 0 with ``values`` set in initialisation mode; raises if the FMU refuses."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()

    def set(self, **values) -> None:
        for name, value in values.items():
            self.fmu.setReal([self.vr[name]], [float(value)])

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        self.fmu.freeInstance()
        shutil.rmtree(self.unzip_dir, ignore_errors=True)
