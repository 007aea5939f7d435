"""The FMI 2.0 C interface shared by auvrac's FMUs, as text.

Every FMU keeps its variables in two arrays, ``r`` (Real) and ``i`` (Integer), indexed by
value reference (:mod:`~auvrac.app.fmu.variables`). This module writes what is the same for
all of them: the instance, its start values, the getters and setters (which refuse to set
an output or a local), the life cycle, and the entry points of the interface the FMU does
not provide, which answer ``fmi2Error`` with a message. The FMU's own part defines four
hooks:

- ``model_init(c)``: after ``fmi2ExitInitializationMode`` (the law starts its estimates);
- ``model_update(c)``: before values are read (the plant evaluates its right-hand side);
- ``model_step(c, t, h)``: ``fmi2DoStep`` (Co-Simulation);
- ``model_directional(c, ...)``: ``fmi2GetDirectionalDerivative``.
"""

from __future__ import annotations

import numpy as np

from .variables import VariableTable

__all__ = ["fmi2_source"]

_SETTABLE = ("input", "parameter")


def _array(values, c_type: str, name: str, fmt) -> str:
    items = ", ".join(fmt(v) for v in values) or "0"
    return f"static const {c_type} {name}[] = {{{items}}};"


def _real(x: float) -> str:
    return ("INFINITY" if x > 0 else "-INFINITY") if np.isinf(x) else repr(float(x))


def _tables(table: VariableTable) -> str:
    settable = {"Real": np.zeros(max(table.n_real, 1), int), "Integer": np.zeros(max(table.n_int, 1), int)}
    for g in table.groups:
        if g.causality in _SETTABLE:
            o = table.offsets[g.key]
            settable[g.kind][o:o + len(g.names)] = 1
    return "\n".join([
        _array(table.starts("Real") if table.n_real else [0.0], "fmi2Real", "START_R", _real),
        _array(table.starts("Integer").astype(int) if table.n_int else [0], "fmi2Integer", "START_I", str),
        _array(settable["Real"], "char", "SETTABLE_R", str),
        _array(settable["Integer"], "char", "SETTABLE_I", str)])


_LIFE = r"""
static void fmu_error(Instance* c, const char* message) {
    if (c != NULL && c->cb.logger != NULL)
        c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Error, "error", "%s", message);
}

static void fmu_load_starts(Instance* c) {
    memcpy(c->r, START_R, sizeof(c->r));
    memcpy(c->i, START_I, sizeof(c->i));
    c->time = 0.0;
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)loggingOn; (void)nCategories; (void)categories;
    return c == NULL ? fmi2Error : fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance* c;
    (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (fmuType != FMU_TYPE || fmuGUID == NULL || strcmp(fmuGUID, FMU_GUID) != 0) {
        if (functions != NULL && functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "error",
                              "wrong FMU type or GUID: this is %s, GUID %s", FMU_KIND, FMU_GUID);
        return NULL;
    }
    c = (functions != NULL && functions->allocateMemory != NULL)
        ? (Instance*)functions->allocateMemory(1, sizeof(Instance)) : (Instance*)calloc(1, sizeof(Instance));
    if (c == NULL) return NULL;
    memset(c, 0, sizeof(Instance));
    if (functions != NULL) c->cb = *functions;
    strncpy(c->name, instanceName ? instanceName : "auvrac", sizeof(c->name) - 1);
    fmu_load_starts(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance* inst = (Instance*)c;
    if (inst == NULL) return;
    if (inst->cb.freeMemory != NULL) inst->cb.freeMemory(inst); else free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (c == NULL) return fmi2Error;
    ((Instance*)c)->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return c == NULL ? fmi2Error : model_init((Instance*)c); }
fmi2Status fmi2Terminate(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    if (c == NULL) return fmi2Error;
    fmu_load_starts((Instance*)c);
    return fmi2OK;
}
"""

_ACCESS = r"""
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance* inst = (Instance*)c;
    size_t k;
    if (inst == NULL) return fmi2Error;
    if (nvr > 0 && model_update(inst) != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= N_REAL_USED) { fmu_error(inst, "fmi2GetReal: no such value reference"); return fmi2Error; }
        value[k] = inst->r[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance* inst = (Instance*)c;
    size_t k;
    if (inst == NULL) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= N_INT_USED) { fmu_error(inst, "fmi2GetInteger: no such value reference"); return fmi2Error; }
        value[k] = inst->i[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance* inst = (Instance*)c;
    size_t k;
    if (inst == NULL) return fmi2Error;
    for (k = 0; k < nvr; k++)
        if (vr[k] >= N_REAL_USED || !SETTABLE_R[vr[k]]) {
            fmu_error(inst, "fmi2SetReal: only inputs and parameters can be set"); return fmi2Error;
        }
    for (k = 0; k < nvr; k++) inst->r[vr[k]] = value[k];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance* inst = (Instance*)c;
    size_t k;
    if (inst == NULL) return fmi2Error;
    for (k = 0; k < nvr; k++)
        if (vr[k] >= N_INT_USED || !SETTABLE_I[vr[k]]) {
            fmu_error(inst, "fmi2SetInteger: only inputs and parameters can be set"); return fmi2Error;
        }
    for (k = 0; k < nvr; k++) inst->i[vr[k]] = value[k];
    return fmi2OK;
}

static fmi2Status fmu_none(fmi2Component c, size_t nvr, const char* what) {
    if (c == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    fmu_error((Instance*)c, what);
    return fmi2Error;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)vr; (void)value; return fmu_none(c, nvr, "this FMU has no Boolean variables");
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value; return fmu_none(c, nvr, "this FMU has no String variables");
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr; (void)value; return fmu_none(c, nvr, "this FMU has no Boolean variables");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr; (void)value; return fmu_none(c, nvr, "this FMU has no String variables");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s) { (void)s; return fmu_none(c, 1, "no FMU state"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return fmu_none(c, 1, "no FMU state"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s) { (void)s; return fmu_none(c, 1, "no FMU state"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* n) {
    (void)s; (void)n; return fmu_none(c, 1, "no FMU state");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n; return fmu_none(c, 1, "no FMU state");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s) {
    (void)s; (void)b; (void)n; return fmu_none(c, 1, "no FMU state");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    if (c == NULL) return fmi2Error;
    return model_directional((Instance*)c, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown);
}
"""

_ME = r"""
fmi2Status fmi2EnterEventMode(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo* info) {
    if (c == NULL || info == NULL) return fmi2Error;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean* enterEventMode, fmi2Boolean* terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL) return fmi2Error;
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    if (c == NULL) return fmi2Error;
    ((Instance*)c)->time = time;
    return fmi2OK;
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (c == NULL || nx != N_STATES) { fmu_error((Instance*)c, "fmi2SetContinuousStates: wrong number of states");
                                       return fmi2Error; }
    memcpy(((Instance*)c)->r + OFF_STATES, x, nx * sizeof(fmi2Real));
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (c == NULL || nx != N_STATES) return fmi2Error;
    memcpy(x, ((Instance*)c)->r + OFF_STATES, nx * sizeof(fmi2Real));
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Instance* inst = (Instance*)c;
    if (inst == NULL || nx != N_STATES) return fmi2Error;
    if (model_update(inst) != fmi2OK) return fmi2Error;
    memcpy(dx, inst->r + OFF_DERIVATIVES, nx * sizeof(fmi2Real));
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t ni) {
    (void)z; return (c == NULL || ni != 0) ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    size_t k;
    if (c == NULL || nx != N_STATES) return fmi2Error;
    for (k = 0; k < nx; k++) x_nominal[k] = 1.0;
    return fmi2OK;
}
"""

_CS = r"""
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value; return fmu_none(c, nvr, "the law holds its inputs over a step");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value; return fmu_none(c, nvr, "the law's outputs are held over a step");
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (c == NULL) return fmi2Error;
    return model_step((Instance*)c, currentCommunicationPoint, communicationStepSize);
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fmu_none(c, 1, "a step is never pending"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
    (void)s; (void)value; return fmu_none(c, 1, "a step is never pending");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
    if (c == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) { *value = ((Instance*)c)->time; return fmi2OK; }
    return fmu_none(c, 1, "no such status");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) {
    (void)s; (void)value; return fmu_none(c, 1, "no such status");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
    (void)s; (void)value; return fmu_none(c, 1, "no such status");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) {
    (void)s; (void)value; return fmu_none(c, 1, "no such status");
}
"""


def fmi2_source(table: VariableTable, kind: str, guid: str, includes: str, fields: str, hooks: str,
                defines: str = "") -> str:
    """One C file: the FMU's variables, its own part (``hooks``) and the FMI 2.0 entry points.

    Parameters
    ----------
    table : VariableTable
    kind : str
        ``ModelExchange`` or ``CoSimulation``.
    guid : str
    includes : str
        ``#include`` lines of the FMU's own code.
    fields : str
        Members of the instance beyond the arrays (C declarations).
    hooks : str
        The four hooks (see the module's docstring).
    defines : str
        More ``#define`` lines (e.g. ``OFF_STATES``).
    """
    fmu_type = {"ModelExchange": "fmi2ModelExchange", "CoSimulation": "fmi2CoSimulation"}[kind]
    head = "\n".join([
        "/* Generated by auvrac: an FMI 2.0 " + kind + " FMU. Do not edit; export again. */",
        "#include <math.h>", "#include <stdlib.h>", "#include <string.h>", '#include "fmi2Functions.h"', includes,
        table.c_defines(), f"#define N_REAL_USED {table.n_real}", f"#define N_INT_USED {table.n_int}",
        f"#define FMU_TYPE {fmu_type}", f'#define FMU_GUID "{guid}"', f'#define FMU_KIND "{kind}"', defines,
        "typedef struct {", "    fmi2Real r[N_REAL];", "    fmi2Integer i[N_INT];", "    fmi2CallbackFunctions cb;",
        "    char name[128];", "    fmi2Real time;", fields, "} Instance;", _tables(table),
        "static void fmu_error(Instance* c, const char* message);",
        "static fmi2Status model_init(Instance* c);", "static fmi2Status model_update(Instance* c);",
        "static fmi2Status model_step(Instance* c, fmi2Real t, fmi2Real h);",
        "static fmi2Status model_directional(Instance* c, const fmi2ValueReference u[], size_t nu,\n"
        "                                    const fmi2ValueReference k[], size_t nk, const fmi2Real dk[],\n"
        "                                    fmi2Real du[]);"])
    return "\n".join([head, hooks, _LIFE, _ACCESS, _ME if kind == "ModelExchange" else _CS])
