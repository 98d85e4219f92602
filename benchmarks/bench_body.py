"""Cost of one 1 ms communication step of the Exudyn body, native and as an FMU.

Run ``python benchmarks/bench_body.py`` (``--steps``, ``--repeats`` to change the effort).
Each case starts seated at rest and follows the holding torques plus a smooth push, so the
contacts stay active. Besides the full step (torques in, integration, all outputs) the table
shows the integration alone (Exudyn's ``SolveSteps``) for the native cases.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import print_table, repeat  # noqa: E402
from components.body.component import BodyComponent  # noqa: E402
from components.body.fmu import build_body_fmu  # noqa: E402
from components.body.ports import INPUT_NAMES, OUTPUT_NAMES  # noqa: E402

STEP_S = 1e-3
CASES = (
    ("welded", "rk4", None),
    ("welded", "generalized_alpha", None),
    ("contact", "rk4", None),
    ("contact", "generalized_alpha", 1e-3),
)


def push(static: np.ndarray, t: float) -> np.ndarray:
    return static + np.array([5.0 * np.sin(2 * np.pi * t), 10.0 * np.sin(np.pi * t), -5.0 * np.sin(np.pi * t)])


def time_native(foot_model, integrator, internal_step_s, steps):
    body = BodyComponent(foot_model=foot_model, integrator=integrator, internal_step_s=internal_step_s)
    body.setup(0.0, {})
    inputs = np.array([body.reference(n) for n in INPUT_NAMES])
    outputs = np.array([body.reference(n) for n in OUTPUT_NAMES])
    values = np.zeros(len(outputs))
    static = body.static_torques
    integration = 0.0
    start = time.perf_counter()
    for k in range(steps):
        t = k * STEP_S
        body.set_real(inputs, push(static, t))
        body.do_step(t, STEP_S)
        body.get_real(outputs, values)
    total = time.perf_counter() - start
    # The integration alone, continuing from where the full steps left the body.
    plant = body.plant
    t0 = plant.time
    start = time.perf_counter()
    for k in range(1, steps + 1):
        plant.body.advance_to(t0 + k * STEP_S)
    integration = time.perf_counter() - start
    return total, integration


def time_fmu(path, steps):
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    description = fmpy.read_model_description(str(path))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=fmpy.extract(str(path)),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="body")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    inputs = [refs[n] for n in INPUT_NAMES]
    outputs = [refs[n] for n in OUTPUT_NAMES]
    static = np.array(fmu.getReal(inputs))
    start = time.perf_counter()
    for k in range(steps):
        t = k * STEP_S
        fmu.setReal(inputs, list(push(static, t)))
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP_S)
        fmu.getReal(outputs)
    total = time.perf_counter() - start
    fmu.terminate()
    fmu.freeInstance()
    return total


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/body_step.json"))
    args = parser.parse_args()
    us = lambda seconds: seconds / args.steps * 1e6  # noqa: E731
    rows = []
    for foot_model, integrator, internal in CASES:
        step = internal if internal is not None else (1e-3 if foot_model == "welded" else 2.5e-4)
        integration = []

        def native():
            total, solve = time_native(foot_model, integrator, internal, args.steps)
            integration.append(solve)
            return total

        median, spread = repeat(native, args.repeats)
        rows.append(["native", foot_model, integrator, f"{step * 1e3:g}", f"{us(median):.0f} ± {us(spread):.0f}",
                     f"{us(float(np.median(integration))):.0f}"])
    with tempfile.TemporaryDirectory(prefix="bench_body_") as temp:
        for foot_model, integrator, internal in CASES[:2]:
            options = {"foot_model": foot_model, "integrator": integrator}
            path = build_body_fmu(Path(temp) / integrator, **options)
            median, spread = repeat(lambda: time_fmu(path, args.steps), args.repeats)
            rows.append(["FMU (fmpy)", foot_model, integrator, "1", f"{us(median):.0f} ± {us(spread):.0f}", "-"])
    title = f"Body: microseconds per {STEP_S * 1e3:g} ms communication step ({args.steps} steps, seated, contacts active)"
    headers = ["path", "feet", "integrator", "internal step ms", "us/step", "of which SolveSteps us"]
    print_table(title, headers, rows, out=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
