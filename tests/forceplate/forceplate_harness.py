"""Drive the force plate FMU with fmpy, sample by sample: the helpers of the plate tests."""

from __future__ import annotations

import shutil
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from components.forceplate.parameters import INPUTS, OUTPUTS

SAMPLE_PERIOD_S = 0.01

#: Parameters that switch every sensor effect off except the filter.
IDEAL = {
    **{f"noise_std_{c}": 0.0 for c in ("force_x", "force_y", "moment_z")},
    **{f"range_{c}": 0.0 for c in ("force_x", "force_y", "moment_z")},
    **{f"quantum_{c}": 0.0 for c in ("force_x", "force_y", "moment_z")},
}


def held(samples: np.ndarray, sample_period_s: float = SAMPLE_PERIOD_S) -> Callable:
    """Inputs ``samples[k]`` (n, 6) held on ``[t_k - Ts/2, t_k + Ts/2)``, as a function of t.

    Any communication grid with steps below ``Ts / 2`` then presents ``samples[k]`` to the
    plate at its sample ``t_k``.
    """
    def inputs_at(t: float) -> np.ndarray:
        k = min(int(np.floor(t / sample_period_s + 0.5)), len(samples) - 1)
        return samples[k]

    return inputs_at


class PlateFmu:
    """One built FMU file, extracted once, instantiated afresh for every run."""

    def __init__(self, path: Path):
        self.path = path
        self.description = read_model_description(str(path))
        self.unzipped = extract(str(path))
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.input_refs = [self.refs[p.name] for p in INPUTS]
        self.output_refs = [self.refs[p.name] for p in OUTPUTS]
        period = next(v for v in self.description.modelVariables if v.name == "sample_period_s")
        self.sample_period_s = float(period.start)

    def close(self) -> None:
        """Remove the extracted files."""
        shutil.rmtree(self.unzipped, ignore_errors=True)

    def run(
        self,
        inputs_at: Callable[[float], np.ndarray],
        n_samples: int,
        parameters: Mapping[str, float] | None = None,
        seed: int | None = None,
        step_s: float | None = None,
    ) -> dict[str, np.ndarray]:
        """Outputs at the plate's samples ``t_k = k Ts``, ``k < n_samples``, one (n,) array each.

        Inputs ``inputs_at(t)`` (6,) are set at every communication point ``t = i step_s``
        (``step_s`` defaults to the sample period Ts);
        ``y_k`` is read at the first communication point after ``t_k``.
        """
        fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzipped,
                        modelIdentifier=self.description.coSimulation.modelIdentifier,
                        instanceName="plate")
        fmu.instantiate()
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            for name, value in (parameters or {}).items():
                fmu.setReal([self.refs[name]], [float(value)])
            if seed is not None:
                fmu.setInteger([self.refs["seed"]], [seed])
            fmu.setReal(self.input_refs, list(inputs_at(0.0)))
            fmu.exitInitializationMode()

            period_s = self.sample_period_s
            step_s = period_s if step_s is None else step_s
            tolerance = 1e-9 * period_s
            t_last = (n_samples - 1) * period_s
            ends, outputs = [], []
            i = 0
            while not ends or ends[-1] <= t_last + tolerance:
                t = i * step_s
                fmu.setReal(self.input_refs, list(inputs_at(t)))
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step_s)
                ends.append((i + 1) * step_s)
                outputs.append(fmu.getReal(self.output_refs))
                i += 1
            fmu.terminate()
        finally:
            fmu.freeInstance()
        sample_times = np.arange(n_samples) * period_s
        rows = np.searchsorted(np.array(ends), sample_times + tolerance, side="right")
        values = np.array(outputs)[rows]
        return {port.name: values[:, j] for j, port in enumerate(OUTPUTS)}
