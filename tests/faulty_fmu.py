"""A tiny FMI 2.0 Co-Simulation FMU in C that misbehaves on request (compiled with gcc).

``y = u + 1``; from ``t >= at_s`` on, ``fmi2DoStep`` does what the parameter ``mode`` says:
0 behaves, 1 returns ``fmi2Error`` (with a logged message), 2 outputs NaN, 3 segfaults,
4 calls ``abort()``, 5 calls ``exit(3)``, 6 hangs. It is the kind of third-party FMU the
master must survive: nothing in it comes from the project's builder.
"""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

MODES = {"none": 0, "error": 1, "nan": 2, "segfault": 3, "abort": 4, "exit": 5, "hang": 6}

SOURCE = r"""
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "fmi2Functions.h"

typedef struct { double r[4]; const fmi2CallbackFunctions *cb; fmi2String name; } M;  /* y u mode at_s */

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    M *m = calloc(1, sizeof(M));
    m->r[0] = 1.0; m->r[2] = MODE_START; m->r[3] = AT_START; m->cb = cb; m->name = name;
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) { return fmi2OK; }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real t, fmi2Real t0, fmi2Boolean stop, fmi2Real t1) { return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { M *m = c; m->r[0] = m->r[1] + 1.0; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    M *m = c; for (size_t i = 0; i < n; ++i) { if (vr[i] > 3) return fmi2Error; v[i] = m->r[vr[i]]; } return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    M *m = c; for (size_t i = 0; i < n; ++i) { if (vr[i] > 3 || vr[i] == 0) return fmi2Error; m->r[vr[i]] = v[i]; } return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    M *m = c;
    m->r[0] = m->r[1] + 1.0;
    if (t + h > m->r[3] - 1e-12) {
        switch ((int)m->r[2]) {
        case 1: m->cb->logger(m->cb->componentEnvironment, m->name, fmi2Error, "error", "failed on request");
                return fmi2Error;
        case 2: m->r[0] = NAN; break;
        case 3: { volatile int *p = NULL; *p = 1; break; }
        case 4: abort();
        case 5: exit(3);
        case 6: for (;;) sleep(1);
        }
    }
    return fmi2OK;
}
#define UNSUPPORTED(...) { return fmi2Error; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) UNSUPPORTED()
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) UNSUPPORTED()
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) UNSUPPORTED()
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) UNSUPPORTED()
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) UNSUPPORTED()
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) UNSUPPORTED()
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) UNSUPPORTED()
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) UNSUPPORTED()
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) UNSUPPORTED()
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) UNSUPPORTED()
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) UNSUPPORTED()
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) UNSUPPORTED()
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
    const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) UNSUPPORTED()
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], const fmi2Real v[]) UNSUPPORTED()
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], fmi2Real v[]) UNSUPPORTED()
fmi2Status fmi2CancelStep(fmi2Component c) UNSUPPORTED()
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) UNSUPPORTED()
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) UNSUPPORTED()
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) UNSUPPORTED()
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) UNSUPPORTED()
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) UNSUPPORTED()
"""

MODEL_DESCRIPTION = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="faulty" guid="{6a1e2c5e-0000-4000-8000-000000000013}"
    generationTool="tests/faulty_fmu.py" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="faulty" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="2" causality="parameter" variability="fixed"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="at_s" valueReference="3" causality="parameter" variability="fixed"><Real start="0.005"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/></Outputs>
    <InitialUnknowns><Unknown index="1"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build_faulty_fmu(folder: Path, mode: int = 0, at_s: float = 0.005) -> Path:
    """Compile and zip the faulty FMU into ``folder``; returns ``faulty.fmu``.

    ``mode`` and ``at_s`` are the start values of the parameters (what ``cosim validate``'s
    smoke run uses).
    """
    import fmpy

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "faulty.c").write_text(SOURCE)
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", f"-I{include}", f"-DMODE_START={mode}", f"-DAT_START={at_s!r}",
                    "faulty.c", "-o", "faulty.so", "-lm"],
                   cwd=folder, check=True, capture_output=True)
    path = folder / "faulty.fmu"
    description = MODEL_DESCRIPTION.replace('causality="parameter" variability="fixed"><Real start="0"/>',
                                            f'causality="parameter" variability="fixed"><Real start="{mode}"/>')
    description = description.replace('<Real start="0.005"/>', f'<Real start="{at_s!r}"/>')
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("modelDescription.xml", description)
        archive.write(folder / "faulty.so", "binaries/linux64/faulty.so")
    return path
