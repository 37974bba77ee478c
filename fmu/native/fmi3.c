/* The FMI 3.0 co-simulation functions of an armrobot plant FMU, forwarding to its Python
 * slave (bridge.h). Types and signatures follow the FMI 3.0 standard, chapters 2 and 4;
 * Model Exchange and Scheduled Execution, clocks and event mode are not provided and
 * their functions return fmi3Error with a log message. */
#define _GNU_SOURCE
#include "bridge.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FMI3_EXPORT __attribute__((visibility("default")))

typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef void *fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef float fmi3Float32;
typedef double fmi3Float64;
typedef int8_t fmi3Int8;
typedef uint8_t fmi3UInt8;
typedef int16_t fmi3Int16;
typedef uint16_t fmi3UInt16;
typedef int32_t fmi3Int32;
typedef uint32_t fmi3UInt32;
typedef int64_t fmi3Int64;
typedef uint64_t fmi3UInt64;
typedef bool fmi3Boolean;
typedef char fmi3Char;
typedef const fmi3Char *fmi3String;
typedef uint8_t fmi3Byte;
typedef const fmi3Byte *fmi3Binary;
typedef bool fmi3Clock;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef enum { fmi3Independent, fmi3Constant, fmi3Fixed, fmi3Tunable, fmi3Discrete, fmi3Dependent } fmi3DependencyKind;
typedef enum { fmi3IntervalNotYetKnown, fmi3IntervalUnchanged, fmi3IntervalChanged } fmi3IntervalQualifier;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, fmi3Float64, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean *, fmi3Float64 *);
typedef void (*fmi3ClockUpdateCallback)(fmi3InstanceEnvironment);
typedef void (*fmi3LockPreemptionCallback)(void);
typedef void (*fmi3UnlockPreemptionCallback)(void);

typedef struct {
    Bridge *bridge;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment environment;
} Instance;

#define BRIDGE(c) (((Instance *)(c))->bridge)
#define CHECK(c) do { if (!(c)) return fmi3Error; } while (0)

static void log_to_importer(void *environment, int status, const char *category, const char *message)
{
    Instance *c = environment;
    if (c->logger)
        c->logger(c->environment, (fmi3Status)status, category, message);
}

static fmi3Status refuse(fmi3Instance c, const char *what)
{
    if (!c)
        return fmi3Error;
    char message[256];
    snprintf(message, sizeof message, "armrobot FMU: %s is not supported by this co-simulation FMU", what);
    bridge_log(BRIDGE(c), fmi3Error, message);
    return fmi3Error;
}

FMI3_EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

FMI3_EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                                           const fmi3String categories[])
{
    (void)nCategories; (void)categories;
    CHECK(c);
    return (fmi3Status)bridge_call(BRIDGE(c), "set_debug_logging", NULL, NULL, "i", loggingOn ? 1 : 0);
}

FMI3_EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    Instance *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->logger = logMessage;
    c->environment = instanceEnvironment;
    if (eventModeUsed) {
        log_to_importer(c, fmi3Error, "logStatusError", "armrobot FMU: event mode is not supported (hasEventMode=false)");
        free(c);
        return NULL;
    }
    char *resources = resourcePath && *resourcePath ? strdup(resourcePath) : bridge_path_beside_binary("../../resources");
    c->bridge = resources ? bridge_new(resources, instanceName, instantiationToken, 3, loggingOn ? 1 : 0,
                                       log_to_importer, c)
                          : NULL;
    free(resources);
    if (!c->bridge) {
        free(c);
        return NULL;
    }
    return c;
}

FMI3_EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn, fmi3InstanceEnvironment environment,
                                                      fmi3LogMessageCallback logMessage)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage)
        logMessage(environment, fmi3Error, "logStatusError", "armrobot FMU: only co-simulation is supported");
    return NULL;
}

FMI3_EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment environment, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(environment, fmi3Error, "logStatusError", "armrobot FMU: only co-simulation is supported");
    return NULL;
}

FMI3_EXPORT void fmi3FreeInstance(fmi3Instance c)
{
    if (!c)
        return;
    Instance *i = c;
    bridge_free(i->bridge);
    free(i);
}

FMI3_EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    CHECK(c);
    return (fmi3Status)bridge_call(BRIDGE(c), "enter_initialization_mode", NULL, NULL, "d", startTime);
}

FMI3_EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    CHECK(c);
    return (fmi3Status)bridge_call(BRIDGE(c), "exit_initialization_mode", NULL, NULL, "");
}

FMI3_EXPORT fmi3Status fmi3Terminate(fmi3Instance c)
{
    CHECK(c);
    return (fmi3Status)bridge_call(BRIDGE(c), "terminate", NULL, NULL, "");
}

FMI3_EXPORT fmi3Status fmi3Reset(fmi3Instance c)
{
    CHECK(c);
    return (fmi3Status)bridge_call(BRIDGE(c), "reset", NULL, NULL, "");
}

/* FMI 3.0 arrays are not used: one value per reference */
#define SCALARS(c) do { CHECK(c); if (nValues != nvr) return refuse(c, "an array variable (nValues != nValueReferences)"); } while (0)

/* Getters and setters of the numeric types: the slave names the variables that exist. */
#define ACCESSORS(Type, kind)                                                                            \
    FMI3_EXPORT fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,      \
                                         fmi3##Type values[], size_t nValues)                            \
    {                                                                                                    \
        SCALARS(c);                                                                                      \
        return (fmi3Status)bridge_get_values(BRIDGE(c), kind, vr, nvr, values, nvr * sizeof(fmi3##Type)); \
    }                                                                                                    \
    FMI3_EXPORT fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,      \
                                         const fmi3##Type values[], size_t nValues)                      \
    {                                                                                                    \
        SCALARS(c);                                                                                      \
        return (fmi3Status)bridge_set_values(BRIDGE(c), kind, vr, nvr, values, nvr * sizeof(fmi3##Type)); \
    }

ACCESSORS(Float32, "float32")
ACCESSORS(Float64, "float64")
ACCESSORS(Int8, "int8")
ACCESSORS(UInt8, "uint8")
ACCESSORS(Int16, "int16")
ACCESSORS(UInt16, "uint16")
ACCESSORS(Int32, "int32")
ACCESSORS(UInt32, "uint32")
ACCESSORS(Int64, "int64")
ACCESSORS(UInt64, "uint64")
ACCESSORS(Boolean, "bool8")

FMI3_EXPORT fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                                     size_t nValues)
{
    SCALARS(c);
    return (fmi3Status)bridge_get_strings(BRIDGE(c), vr, nvr, values);
}

FMI3_EXPORT fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     const fmi3String values[], size_t nValues)
{
    SCALARS(c);
    return (fmi3Status)bridge_set_strings(BRIDGE(c), vr, nvr, values);
}

FMI3_EXPORT fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                                     fmi3Binary values[], size_t nValues)
{
    (void)vr; (void)nvr; (void)valueSizes; (void)values; (void)nValues;
    return refuse(c, "fmi3GetBinary (the FMU has no Binary variables)");
}

FMI3_EXPORT fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)vr; (void)nvr; (void)valueSizes; (void)values; (void)nValues;
    return refuse(c, "fmi3SetBinary (the FMU has no Binary variables)");
}

FMI3_EXPORT fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    (void)vr; (void)nvr; (void)values;
    return refuse(c, "fmi3GetClock (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Clock values[])
{
    (void)vr; (void)nvr; (void)values;
    return refuse(c, "fmi3SetClock (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n)
{
    (void)vr; (void)n;
    return refuse(c, "fmi3GetNumberOfVariableDependencies (the dependencies are in modelDescription.xml)");
}

FMI3_EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                                   size_t elementIndicesOfDependent[],
                                                   fmi3ValueReference independents[],
                                                   size_t elementIndicesOfIndependents[],
                                                   fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return refuse(c, "fmi3GetVariableDependencies (the dependencies are in modelDescription.xml)");
}

FMI3_EXPORT fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState)
{
    CHECK(c);
    return (fmi3Status)bridge_get_state(BRIDGE(c), FMUState);
}

FMI3_EXPORT fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState)
{
    CHECK(c);
    return (fmi3Status)bridge_set_state(BRIDGE(c), FMUState);
}

FMI3_EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState)
{
    (void)c;
    bridge_free_state(FMUState);
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size)
{
    CHECK(c);
    *size = bridge_state_size(FMUState);
    return FMUState ? fmi3OK : refuse(c, "serialising a NULL FMU state");
}

FMI3_EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                             size_t size)
{
    CHECK(c);
    if (!FMUState || size < bridge_state_size(FMUState))
        return refuse(c, "serialising a NULL FMU state or into a buffer smaller than fmi3SerializedFMUStateSize");
    bridge_serialize_state(FMUState, serializedState);
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState *FMUState)
{
    CHECK(c);
    return (fmi3Status)bridge_deserialize_state(serializedState, size, FMUState);
}

#define DERIVATIVE(name)                                                                                \
    FMI3_EXPORT fmi3Status name(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,  \
                                const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], \
                                size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)           \
    {                                                                                                   \
        (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;          \
        (void)sensitivity; (void)nSensitivity;                                                          \
        return refuse(c, #name);                                                                        \
    }
DERIVATIVE(fmi3GetDirectionalDerivative)
DERIVATIVE(fmi3GetAdjointDerivative)

#define INSTANCE_ONLY(name, why)                                                                        \
    FMI3_EXPORT fmi3Status name(fmi3Instance c) { return refuse(c, #name why); }
INSTANCE_ONLY(fmi3EnterConfigurationMode, " (the FMU has no structural parameters)")
INSTANCE_ONLY(fmi3ExitConfigurationMode, " (the FMU has no structural parameters)")
INSTANCE_ONLY(fmi3EnterEventMode, " (hasEventMode=false)")
INSTANCE_ONLY(fmi3EvaluateDiscreteStates, " (the FMU has no clocks)")
INSTANCE_ONLY(fmi3EnterContinuousTimeMode, " (Model Exchange)")
INSTANCE_ONLY(fmi3EnterStepMode, " (hasEventMode=false: the FMU is in step mode after initialisation)")

FMI3_EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                              fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
    return refuse(c, "fmi3GetIntervalDecimal (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                               fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                               fmi3IntervalQualifier qualifiers[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
    return refuse(c, "fmi3GetIntervalFraction (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                           fmi3Float64 shifts[])
{
    (void)vr; (void)nvr; (void)shifts;
    return refuse(c, "fmi3GetShiftDecimal (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                            fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return refuse(c, "fmi3GetShiftFraction (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                              const fmi3Float64 intervals[])
{
    (void)vr; (void)nvr; (void)intervals;
    return refuse(c, "fmi3SetIntervalDecimal (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                               const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return refuse(c, "fmi3SetIntervalFraction (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                           const fmi3Float64 shifts[])
{
    (void)vr; (void)nvr; (void)shifts;
    return refuse(c, "fmi3SetShiftDecimal (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                            const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return refuse(c, "fmi3SetShiftFraction (the FMU has no clocks)");
}

FMI3_EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                                fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged,
                                                fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return refuse(c, "fmi3UpdateDiscreteStates (hasEventMode=false)");
}

FMI3_EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return refuse(c, "fmi3CompletedIntegratorStep (Model Exchange)");
}

FMI3_EXPORT fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    (void)time;
    return refuse(c, "fmi3SetTime (Model Exchange)");
}

#define STATE_VECTOR(name, qualifier)                                                                   \
    FMI3_EXPORT fmi3Status name(fmi3Instance c, qualifier fmi3Float64 values[], size_t n)               \
    {                                                                                                   \
        (void)values; (void)n;                                                                          \
        return refuse(c, #name " (Model Exchange)");                                                    \
    }
STATE_VECTOR(fmi3SetContinuousStates, const)
STATE_VECTOR(fmi3GetContinuousStateDerivatives, )
STATE_VECTOR(fmi3GetEventIndicators, )
STATE_VECTOR(fmi3GetContinuousStates, )
STATE_VECTOR(fmi3GetNominalsOfContinuousStates, )

FMI3_EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n)
{
    (void)n;
    return refuse(c, "fmi3GetNumberOfEventIndicators (Model Exchange)");
}

FMI3_EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n)
{
    (void)n;
    return refuse(c, "fmi3GetNumberOfContinuousStates (Model Exchange)");
}

FMI3_EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                                const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
{
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    return refuse(c, "fmi3GetOutputDerivatives (providesOutputDerivatives is not declared)");
}

FMI3_EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                                  fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c);
    fmi3Status s = (fmi3Status)bridge_do_step(BRIDGE(c), currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded) *eventHandlingNeeded = false;
    if (terminateSimulation) *terminateSimulation = false;
    if (earlyReturn) *earlyReturn = false;
    if (lastSuccessfulTime && bridge_time(BRIDGE(c), lastSuccessfulTime) > fmi3Warning)
        *lastSuccessfulTime = currentCommunicationPoint;
    return s;
}

FMI3_EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference,
                                                  fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    return refuse(c, "fmi3ActivateModelPartition (Scheduled Execution)");
}
