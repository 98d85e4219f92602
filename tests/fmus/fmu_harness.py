"""Test harness for built FMUs: an fmpy-driven instance and small specs with known answers."""

from __future__ import annotations

import atexit
import itertools
import shutil
from functools import lru_cache
from pathlib import Path

import casadi
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.fmi_logging import InstanceCallbacks
from cosim.fmus import FmuSpec, Port

TS = 0.1  # s, sample period of the small test blocks


@lru_cache(maxsize=None)
def extracted(path: Path) -> str:
    """Unzip each FMU once, so that its instances share one loaded library, as in a real
    importer (and as the concurrency tests need)."""
    directory = extract(str(path))
    atexit.register(shutil.rmtree, directory, ignore_errors=True)
    return directory


# fmpy's native logger proxy keeps one Python logger per process: every instance gets its
# callbacks from the project's single dispatcher (cosim.fmi_logging).
_instance_counter = itertools.count()


class Slave:
    """One FMU instance driven by hand through fmpy, with its log messages collected."""

    def __init__(self, path: Path, instance_name: str = "instance"):
        self.model_description = read_model_description(str(path))
        self.unzip_dir = extracted(Path(path))
        self.vr = {v.name: v.valueReference for v in self.model_description.modelVariables}
        self.type = {v.name: v.type for v in self.model_description.modelVariables}
        self.instance_name = f"{instance_name}-{next(_instance_counter)}"
        self.messages: list[str] = []
        self.callbacks = InstanceCallbacks(lambda status, category, message: self.messages.append(message))
        self.fmu = FMU2Slave(
            guid=self.model_description.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.model_description.coSimulation.modelIdentifier,
            instanceName=self.instance_name,
        )
        self.fmu.instantiate(callbacks=self.callbacks.struct)

    def initialize(self, start_time: float = 0.0, **values) -> None:
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()

    def set(self, **values) -> None:
        for name, value in values.items():
            if self.type[name] == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self) -> None:
        self.fmu.freeInstance()


def probe_spec(model_name: str = "probe", sample_period_s: float = TS) -> FmuSpec:
    """Records what each sample saw: ``y = (k, t_k, u_k)`` with the counter ``x_{k+1} = x_k + 1``."""
    x = casadi.SX.sym("x")
    u = casadi.SX.sym("u")
    t = casadi.SX.sym("t")
    p = casadi.SX.sym("p", 0)
    step = casadi.Function("probe", [x, u, p, t], [x + 1, casadi.vertcat(x, t, u)])
    return FmuSpec(
        model_name=model_name,
        step=step,
        inputs=(Port("u", "", 0.0),),
        outputs=(Port("sample_index"), Port("sample_time", "s"), Port("sampled_input")),
        states=(Port("count", "", 0.0),),
        sample_period_s=sample_period_s,
    )


def noise_spec(model_name: str = "noise") -> FmuSpec:
    """Outputs the two noise samples and their running sum: ``y = (w_k, x_k)``."""
    x = casadi.SX.sym("x", 2)
    u = casadi.SX.sym("u", 0)
    p = casadi.SX.sym("p", 0)
    t = casadi.SX.sym("t")
    w = casadi.SX.sym("w", 2)
    step = casadi.Function("noise", [x, u, p, t, w], [x + w, casadi.vertcat(w, x)])
    return FmuSpec(
        model_name=model_name,
        step=step,
        inputs=(),
        outputs=(Port("w0"), Port("w1"), Port("sum0"), Port("sum1")),
        states=(Port("s0"), Port("s1")),
        sample_period_s=1e-3,
        noise_size=2,
        extra={"seed": 7},
    )


