/* Probe3: a small FMI 3.0 Co-Simulation FMU for the importer's tests, compiled against the
 * standard's headers (fmi3Functions.h and the two it includes, as fmpy ships them). Every
 * scalar type: each output is its input moved by the number of steps taken (`count`), so a
 * master that loses a bit of a value (an Int64 through a double, a Float32 as a Float64) or a
 * step shows it; String and Binary outputs append the count. The step that reaches `stop_at`
 * sets terminateSimulation (the FMU's end of the simulation). Every function of the header is
 * exported: those Probe3 does not support answer fmi3Error with a message (the Model Exchange
 * and Scheduled Execution instantiations return NULL). */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

/* stop_at's start value (modelDescription.xml has the same): another for a variant that ends
 * early under a master which sets no start value, as fmpy's simulate_fmu */
#ifndef PROBE3_STOP_AT
#define PROBE3_STOP_AT 1e9
#endif

enum { CREATED, INIT, STEP, TERMINATED };

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int state;
    double time, gain, stop_at;
    float f32_in;
    double f64_in;
    int8_t i8_in;
    uint8_t u8_in;
    int16_t i16_in;
    uint16_t u16_in;
    int32_t i32_in;
    uint32_t u32_in;
    int64_t i64_in;
    uint64_t u64_in;
    bool b_in;
    char *s_in;
    uint8_t *bin_in;
    size_t bin_len;
    int64_t e_in;
    int32_t count;
    /* the String and Binary outputs, the FMU's until its next call */
    char s_out[512];
    uint8_t bin_out[257];
} Probe;

static fmi3Status fail(Probe *p, const char *fmt, const char *what, unsigned vr) {
    char buf[256];
    snprintf(buf, sizeof buf, fmt, what, vr);
    if (p && p->log) p->log(p->env, fmi3Error, "logStatusError", buf);
    return fmi3Error;
}

static fmi3Status unsupported(fmi3Instance instance, const char *name) {
    return fail((Probe *)instance, "%s is not supported by Probe3%.0u", name, 0);
}

static void set_defaults(Probe *p) {
    p->state = CREATED;
    p->time = 0;
    p->gain = 2;
    p->stop_at = PROBE3_STOP_AT;
    p->f32_in = 0.25f;
    p->f64_in = 1.5;
    p->i8_in = -100;
    p->u8_in = 200;
    p->i16_in = -30000;
    p->u16_in = 60000;
    p->i32_in = -2000000000;
    p->u32_in = 4000000000u;
    p->i64_in = 9007199254740993LL; /* 2^53 + 1: no double is this value */
    p->u64_in = 18446744073709551000ULL;
    p->b_in = true;
    free(p->s_in);
    p->s_in = strdup("probe");
    free(p->bin_in);
    p->bin_len = 3;
    p->bin_in = malloc(3);
    if (p->bin_in) memcpy(p->bin_in, "\x00\xff\x10", 3);
    p->e_in = 2;
    p->count = 0;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]) {
    (void)loggingOn; (void)nCategories; (void)categories;
    return instance ? fmi3OK : fmi3Error;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (!instantiationToken || strcmp(instantiationToken, "{probe3-0001}") != 0 || eventModeUsed) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", eventModeUsed ? "Probe3 has no event mode" : "wrong instantiationToken");
        return NULL;
    }
    Probe *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->env = instanceEnvironment;
    p->log = logMessage;
    set_defaults(p);
    if (loggingOn && logMessage) logMessage(instanceEnvironment, fmi3OK, "logEvents", instanceName ? instanceName : "");
    return p;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Probe *p = instance;
    if (!p) return;
    free(p->s_in);
    free(p->bin_in);
    free(p);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Probe *p = instance;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!p || p->state != CREATED) return fail(p, "%s: illegal call sequence%.0u", "fmi3EnterInitializationMode", 0);
    p->time = startTime;
    p->state = INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Probe *p = instance;
    if (!p || p->state != INIT) return fail(p, "%s: illegal call sequence%.0u", "fmi3ExitInitializationMode", 0);
    p->state = STEP;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    Probe *p = instance;
    if (!p || p->state != STEP) return fail(p, "%s: illegal call sequence%.0u", "fmi3Terminate", 0);
    p->state = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Probe *p = instance;
    if (!p) return fmi3Error;
    set_defaults(p);
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Probe *p = instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!p || p->state != STEP) return fail(p, "%s: illegal call sequence%.0u", "fmi3DoStep", 0);
    /* (the master's communication point may differ from this sum of steps in the last bits) */
    double off = currentCommunicationPoint - p->time;
    if (communicationStepSize <= 0 || off > 1e-9 * communicationStepSize || off < -1e-9 * communicationStepSize) return fail(p, "%s: not at the FMU's time, or a step size <= 0%.0u", "fmi3DoStep", 0);
    p->time = currentCommunicationPoint + communicationStepSize;
    p->count++;
    *eventHandlingNeeded = false;
    *earlyReturn = false;
    *terminateSimulation = p->time >= p->stop_at;
    *lastSuccessfulTime = p->time;
    return fmi3OK;
}

/* The value references (modelDescription.xml). */
enum {
    TIME, F32_IN, F32_OUT, F64_IN, F64_OUT, GAIN, I8_IN, I8_OUT, U8_IN, U8_OUT, I16_IN, I16_OUT, U16_IN, U16_OUT, I32_IN, I32_OUT,
    U32_IN, U32_OUT, I64_IN, I64_OUT, U64_IN, U64_OUT, B_IN, B_OUT, S_IN, S_OUT, BIN_IN, BIN_OUT, E_IN, E_OUT, STOP_AT, COUNT
};

/* fmi3Get<NAME>: each value reference one value of the cases given (scalars only). */
#define GETTER(NAME, CT, ...)                                                                                                   \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, CT values[], size_t nValues) {  \
        Probe *p = instance;                                                                                                   \
        if (!p || nvr != nValues) return fail(p, "%s: nValues differs from nValueReferences%.0u", "fmi3Get" #NAME, 0);        \
        for (size_t i = 0; i < nvr; i++) {                                                                                     \
            switch (vr[i]) {                                                                                                   \
                __VA_ARGS__                                                                                                    \
                default: return fail(p, "%s: no such variable: value reference %u", "fmi3Get" #NAME, vr[i]);                  \
            }                                                                                                                  \
        }                                                                                                                      \
        return fmi3OK;                                                                                                         \
    }

/* fmi3Set<NAME>: inputs in any mode but after the end; parameters before the steps. */
#define SETTER(NAME, CT, ...)                                                                                                        \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const CT values[], size_t nValues) { \
        Probe *p = instance;                                                                                                        \
        if (!p || nvr != nValues || p->state == TERMINATED) return fail(p, "%s: bad arguments or call sequence%.0u", "fmi3Set" #NAME, 0); \
        for (size_t i = 0; i < nvr; i++) {                                                                                          \
            switch (vr[i]) {                                                                                                        \
                __VA_ARGS__                                                                                                         \
                default: return fail(p, "%s: no such input or parameter: value reference %u", "fmi3Set" #NAME, vr[i]);            \
            }                                                                                                                       \
        }                                                                                                                           \
        return fmi3OK;                                                                                                              \
    }
#define PARAMETER if (p->state == STEP) return fail(p, "%s: value reference %u is a fixed parameter", "fmi3Set", vr[i]);

GETTER(Float32, fmi3Float32, case F32_IN: values[i] = p->f32_in; break; case F32_OUT: values[i] = p->f32_in * 3.0f + (float)p->time; break;)
SETTER(Float32, fmi3Float32, case F32_IN: p->f32_in = values[i]; break;)
GETTER(Float64, fmi3Float64, case TIME: values[i] = p->time; break; case F64_IN: values[i] = p->f64_in; break;
       case F64_OUT: values[i] = p->gain * p->f64_in + p->time; break; case GAIN: values[i] = p->gain; break;
       case STOP_AT: values[i] = p->stop_at; break;)
SETTER(Float64, fmi3Float64, case F64_IN: p->f64_in = values[i]; break; case GAIN: PARAMETER p->gain = values[i]; break;
       case STOP_AT: PARAMETER p->stop_at = values[i]; break;)
GETTER(Int8, fmi3Int8, case I8_IN: values[i] = p->i8_in; break; case I8_OUT: values[i] = (int8_t)(p->i8_in + p->count); break;)
SETTER(Int8, fmi3Int8, case I8_IN: p->i8_in = values[i]; break;)
GETTER(UInt8, fmi3UInt8, case U8_IN: values[i] = p->u8_in; break; case U8_OUT: values[i] = (uint8_t)(p->u8_in + p->count); break;)
SETTER(UInt8, fmi3UInt8, case U8_IN: p->u8_in = values[i]; break;)
GETTER(Int16, fmi3Int16, case I16_IN: values[i] = p->i16_in; break; case I16_OUT: values[i] = (int16_t)(p->i16_in + p->count); break;)
SETTER(Int16, fmi3Int16, case I16_IN: p->i16_in = values[i]; break;)
GETTER(UInt16, fmi3UInt16, case U16_IN: values[i] = p->u16_in; break; case U16_OUT: values[i] = (uint16_t)(p->u16_in + p->count); break;)
SETTER(UInt16, fmi3UInt16, case U16_IN: p->u16_in = values[i]; break;)
GETTER(Int32, fmi3Int32, case I32_IN: values[i] = p->i32_in; break; case I32_OUT: values[i] = p->i32_in + p->count; break;
       case COUNT: values[i] = p->count; break;)
SETTER(Int32, fmi3Int32, case I32_IN: p->i32_in = values[i]; break;)
GETTER(UInt32, fmi3UInt32, case U32_IN: values[i] = p->u32_in; break; case U32_OUT: values[i] = p->u32_in + (uint32_t)p->count; break;)
SETTER(UInt32, fmi3UInt32, case U32_IN: p->u32_in = values[i]; break;)
GETTER(Int64, fmi3Int64, case I64_IN: values[i] = p->i64_in; break; case I64_OUT: values[i] = p->i64_in + p->count; break;
       case E_IN: values[i] = p->e_in; break; case E_OUT: values[i] = !strcmp(p->s_in, "bad-enum") ? 99 : (p->e_in - 1 + p->count) % 3 + 1; break;)
SETTER(Int64, fmi3Int64, case I64_IN: p->i64_in = values[i]; break;
       case E_IN: if (values[i] < 1 || values[i] > 3) return fail(p, "%s: %u is no item of Level", "fmi3SetInt64", (unsigned)values[i]); p->e_in = values[i]; break;)
GETTER(UInt64, fmi3UInt64, case U64_IN: values[i] = p->u64_in; break; case U64_OUT: values[i] = p->u64_in + (uint64_t)p->count; break;)
SETTER(UInt64, fmi3UInt64, case U64_IN: p->u64_in = values[i]; break;)
GETTER(Boolean, fmi3Boolean, case B_IN: values[i] = p->b_in; break; case B_OUT: values[i] = p->b_in != (p->count % 2 == 1); break;)
SETTER(Boolean, fmi3Boolean, case B_IN: p->b_in = values[i]; break;)
GETTER(String, fmi3String, case S_IN: values[i] = p->s_in; break;
       case S_OUT: snprintf(p->s_out, sizeof p->s_out, "%.400s:%d", p->s_in ? p->s_in : "", (int)p->count); values[i] = p->s_out; break;)
SETTER(String, fmi3String, case S_IN: { char *s = strdup(values[i] ? values[i] : ""); if (!s) return fmi3Error; free(p->s_in); p->s_in = s; } break;)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    Probe *p = instance;
    if (!p || nvr != nValues) return fail(p, "%s: nValues differs from nValueReferences%.0u", "fmi3GetBinary", 0);
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
            case BIN_IN: values[i] = p->bin_in; valueSizes[i] = p->bin_len; break;
            case BIN_OUT: {
                size_t n = p->bin_len < 256 ? p->bin_len : 256;
                if (n) memcpy(p->bin_out, p->bin_in, n);
                p->bin_out[n] = (uint8_t)p->count;
                values[i] = p->bin_out;
                valueSizes[i] = n + 1;
            } break;
            default: return fail(p, "%s: no such variable: value reference %u", "fmi3GetBinary", vr[i]);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    Probe *p = instance;
    if (!p || nvr != nValues || p->state == TERMINATED) return fail(p, "%s: bad arguments or call sequence%.0u", "fmi3SetBinary", 0);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != BIN_IN) return fail(p, "%s: no such input: value reference %u", "fmi3SetBinary", vr[i]);
        uint8_t *b = malloc(valueSizes[i] ? valueSizes[i] : 1);
        if (!b) return fmi3Error;
        if (valueSizes[i]) memcpy(b, values[i], valueSizes[i]);
        free(p->bin_in);
        p->bin_in = b;
        p->bin_len = valueSizes[i];
    }
    return fmi3OK;
}

/* The functions of the header Probe3 does not support (generated from fmi3FunctionTypes.h). */
#pragma GCC diagnostic ignored "-Wunused-parameter"
FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage) { (void)instanceEnvironment; if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3InstantiateModelExchange: Probe3 supports Co-Simulation only"); return NULL; }
FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) { (void)instanceEnvironment; if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3InstantiateScheduledExecution: Probe3 supports Co-Simulation only"); return NULL; }
FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return unsupported(instance, "fmi3EnterEventMode"); }
FMI3_Export fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[]) { return unsupported(instance, "fmi3GetClock"); }
FMI3_Export fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Clock values[]) { return unsupported(instance, "fmi3SetClock"); }
FMI3_Export fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference, size_t* nDependencies) { return unsupported(instance, "fmi3GetNumberOfVariableDependencies"); }
FMI3_Export fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies) { return unsupported(instance, "fmi3GetVariableDependencies"); }
FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState) { return unsupported(instance, "fmi3GetFMUState"); }
FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) { return unsupported(instance, "fmi3SetFMUState"); }
FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState) { return unsupported(instance, "fmi3FreeFMUState"); }
FMI3_Export fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t* size) { return unsupported(instance, "fmi3SerializedFMUStateSize"); }
FMI3_Export fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) { return unsupported(instance, "fmi3SerializeFMUState"); }
FMI3_Export fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState* FMUState) { return unsupported(instance, "fmi3DeserializeFMUState"); }
FMI3_Export fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) { return unsupported(instance, "fmi3GetDirectionalDerivative"); }
FMI3_Export fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) { return unsupported(instance, "fmi3GetAdjointDerivative"); }
FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { return unsupported(instance, "fmi3EnterConfigurationMode"); }
FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { return unsupported(instance, "fmi3ExitConfigurationMode"); }
FMI3_Export fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) { return unsupported(instance, "fmi3GetIntervalDecimal"); }
FMI3_Export fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) { return unsupported(instance, "fmi3GetIntervalFraction"); }
FMI3_Export fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 shifts[]) { return unsupported(instance, "fmi3GetShiftDecimal"); }
FMI3_Export fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) { return unsupported(instance, "fmi3GetShiftFraction"); }
FMI3_Export fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 intervals[]) { return unsupported(instance, "fmi3SetIntervalDecimal"); }
FMI3_Export fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) { return unsupported(instance, "fmi3SetIntervalFraction"); }
FMI3_Export fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 shifts[]) { return unsupported(instance, "fmi3SetShiftDecimal"); }
FMI3_Export fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) { return unsupported(instance, "fmi3SetShiftFraction"); }
FMI3_Export fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { return unsupported(instance, "fmi3EvaluateDiscreteStates"); }
FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate, fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged, fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime) { return unsupported(instance, "fmi3UpdateDiscreteStates"); }
FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { return unsupported(instance, "fmi3EnterContinuousTimeMode"); }
FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation) { return unsupported(instance, "fmi3CompletedIntegratorStep"); }
FMI3_Export fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) { return unsupported(instance, "fmi3SetTime"); }
FMI3_Export fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates) { return unsupported(instance, "fmi3SetContinuousStates"); }
FMI3_Export fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates) { return unsupported(instance, "fmi3GetContinuousStateDerivatives"); }
FMI3_Export fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) { return unsupported(instance, "fmi3GetEventIndicators"); }
FMI3_Export fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) { return unsupported(instance, "fmi3GetContinuousStates"); }
FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) { return unsupported(instance, "fmi3GetNominalsOfContinuousStates"); }
FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) { return unsupported(instance, "fmi3GetNumberOfEventIndicators"); }
FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates) { return unsupported(instance, "fmi3GetNumberOfContinuousStates"); }
FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return unsupported(instance, "fmi3EnterStepMode"); }
FMI3_Export fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) { return unsupported(instance, "fmi3GetOutputDerivatives"); }
FMI3_Export fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime) { return unsupported(instance, "fmi3ActivateModelPartition"); }
