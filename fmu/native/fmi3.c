/* The FMI 3.0 co-simulation functions of an armrobot plant FMU over its unit (unit.h), with
 * the FMI 3.0 state machine for co-simulation without event mode (instance.h). Model
 * Exchange, Scheduled Execution, event mode, clocks, Binary variables, configuration modes
 * and derivatives are not provided: their functions return fmi3Error and log why. */
#include "fmi3Functions.h"
#include "instance.h"
#include "resources.h"

#include <stdlib.h>
#include <string.h>

static void log_message(void *environment, int status, const char *category, const char *message)
{
    Instance *c = environment;
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)c->logger;
    if (logger)
        logger(c->environment, (fmi3Status)status, category, message);
}

#define BEGIN(function, modes)                                                                      \
    Instance *inst = (Instance *)instance;                                                          \
    if (!inst || !instance_allowed(inst, (modes), function))                                        \
        return fmi3Error

#define NOT_PROVIDED(function, why)                                                                 \
    do {                                                                                            \
        if (instance)                                                                               \
            instance_log((Instance *)instance, STATUS_ERROR, "%s is not provided%s", function, why); \
        return fmi3Error;                                                                           \
    } while (0)

/* FMI 3.0 arrays are not used: one value per value reference */
#define SCALARS(function)                                                                           \
    if (nValues != nValueReferences) {                                                              \
        instance_log(inst, STATUS_ERROR, "%s refused: %zu values for %zu value references (the FMU has no " \
                     "array variables)", function, nValues, nValueReferences);                      \
        return fmi3Error;                                                                           \
    }

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    (void)nCategories; (void)categories;
    BEGIN("fmi3SetDebugLogging", ANY_MODE);
    unit_set_logging(inst->unit, loggingOn ? 1 : 0);
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    Instance bare = {.name = (char *)(instanceName ? instanceName : ""), .fmi_version = 3, .log = log_message,
                     .logger = (AnyFunction)logMessage, .environment = instanceEnvironment};
    if (eventModeUsed) {
        instance_log(&bare, STATUS_ERROR, "fmi3InstantiateCoSimulation refused: event mode is not provided "
                     "(hasEventMode=false)");
        return NULL;
    }
    char *resources = NULL;
    if (resourcePath && *resourcePath) {
        resources = malloc(strlen(resourcePath) + 1);
        if (resources)
            strcpy(resources, resourcePath);
    } else {
        resources = resources_beside_binary();
    }
    if (!resources) {
        instance_log(&bare, STATUS_FATAL, "fmi3InstantiateCoSimulation refused: no resource path was given and the "
                     "binary's own folder is unknown");
        return NULL;
    }
    UnitStart start = {resources, bare.name, instantiationToken, 3, loggingOn ? 1 : 0, log_message,
                       instanceEnvironment};
    Instance *c = instance_new(start, bare.logger);
    free(resources);
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    Instance bare = {.name = (char *)(instanceName ? instanceName : ""), .fmi_version = 3, .log = log_message,
                     .logger = (AnyFunction)logMessage, .environment = instanceEnvironment};
    instance_log(&bare, STATUS_ERROR, "fmi3InstantiateModelExchange refused: only co-simulation is provided");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn; (void)clockUpdate;
    (void)lockPreemption; (void)unlockPreemption;
    Instance bare = {.name = (char *)(instanceName ? instanceName : ""), .fmi_version = 3, .log = log_message,
                     .logger = (AnyFunction)logMessage, .environment = instanceEnvironment};
    instance_log(&bare, STATUS_ERROR, "fmi3InstantiateScheduledExecution refused: only co-simulation is provided");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { instance_free((Instance *)instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    BEGIN("fmi3EnterInitializationMode", MODE_INSTANTIATED);
    int status = unit_initialize(inst->unit, startTime);
    inst->mode = MODE_INITIALIZATION; /* a provisional plant's errors are reported when the mode ends */
    return (fmi3Status)status;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    BEGIN("fmi3ExitInitializationMode", MODE_INITIALIZATION);
    int status = unit_start(inst->unit);
    if (status <= STATUS_WARNING)
        inst->mode = MODE_STEP; /* no event mode: straight into Step Mode */
    return (fmi3Status)status;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    BEGIN("fmi3Terminate", MODE_STEP);
    int status = unit_terminate(inst->unit);
    inst->mode = MODE_TERMINATED;
    return (fmi3Status)status;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    BEGIN("fmi3Reset", ANY_MODE);
    int status = unit_reset(inst->unit);
    if (status <= STATUS_WARNING)
        inst->mode = MODE_INSTANTIATED;
    return (fmi3Status)status;
}

#define GETTABLE ANY_MODE
#define SETTABLE (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP)

#define ACCESSORS(Type, kind)                                                                        \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],      \
                             size_t nValueReferences, fmi3##Type values[], size_t nValues)           \
    {                                                                                                \
        BEGIN("fmi3Get" #Type, GETTABLE);                                                            \
        SCALARS("fmi3Get" #Type);                                                                    \
        return (fmi3Status)unit_get(inst->unit, kind, valueReferences, nValueReferences, values);   \
    }                                                                                                \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],      \
                             size_t nValueReferences, const fmi3##Type values[], size_t nValues)     \
    {                                                                                                \
        BEGIN("fmi3Set" #Type, SETTABLE);                                                            \
        SCALARS("fmi3Set" #Type);                                                                    \
        return (fmi3Status)unit_set(inst->unit, kind, valueReferences, nValueReferences, values);   \
    }

ACCESSORS(Float32, KIND_FLOAT32)
ACCESSORS(Float64, KIND_FLOAT64)
ACCESSORS(Int8, KIND_INT8)
ACCESSORS(UInt8, KIND_UINT8)
ACCESSORS(Int16, KIND_INT16)
ACCESSORS(UInt16, KIND_UINT16)
ACCESSORS(Int32, KIND_INT32)
ACCESSORS(UInt32, KIND_UINT32)
ACCESSORS(Int64, KIND_INT64)
ACCESSORS(UInt64, KIND_UINT64)
ACCESSORS(Boolean, KIND_BOOL8)

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         fmi3String values[], size_t nValues)
{
    BEGIN("fmi3GetString", GETTABLE);
    SCALARS("fmi3GetString");
    return (fmi3Status)unit_get_strings(inst->unit, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const fmi3String values[], size_t nValues)
{
    BEGIN("fmi3SetString", SETTABLE);
    SCALARS("fmi3SetString");
    return (fmi3Status)unit_set_strings(inst->unit, valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
    NOT_PROVIDED("fmi3GetBinary", " (the FMU has no Binary variables)");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
    NOT_PROVIDED("fmi3SetBinary", " (the FMU has no Binary variables)");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[])
{
    (void)valueReferences; (void)nValueReferences; (void)values;
    NOT_PROVIDED("fmi3GetClock", " (the FMU has no clocks)");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[])
{
    (void)valueReferences; (void)nValueReferences; (void)values;
    NOT_PROVIDED("fmi3SetClock", " (the FMU has no clocks)");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    NOT_PROVIDED("fmi3GetNumberOfVariableDependencies", " (the dependencies are in modelDescription.xml)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    NOT_PROVIDED("fmi3GetVariableDependencies", " (the dependencies are in modelDescription.xml)");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    BEGIN("fmi3GetFMUState", ANY_MODE);
    return (fmi3Status)instance_get_state(inst, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    BEGIN("fmi3SetFMUState", ANY_MODE);
    return (fmi3Status)instance_set_state(inst, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    (void)instance;
    instance_free_state(FMUState);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    BEGIN("fmi3SerializedFMUStateSize", ANY_MODE);
    return (fmi3Status)instance_state_size(inst, FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    BEGIN("fmi3SerializeFMUState", ANY_MODE);
    return (fmi3Status)instance_serialize_state(inst, FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    BEGIN("fmi3DeserializeFMUState", ANY_MODE);
    return (fmi3Status)instance_deserialize_state(inst, serializedState, size, FMUState);
}

#define DERIVATIVE(name)                                                                            \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,    \
                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
                    fmi3Float64 sensitivity[], size_t nSensitivity)                                 \
    {                                                                                               \
        (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;      \
        (void)sensitivity; (void)nSensitivity;                                                      \
        NOT_PROVIDED(#name, " (no derivatives are declared)");                                      \
    }
DERIVATIVE(fmi3GetDirectionalDerivative)
DERIVATIVE(fmi3GetAdjointDerivative)

#define WITHOUT_ARGUMENTS(name, why)                                                                \
    fmi3Status name(fmi3Instance instance) { NOT_PROVIDED(#name, why); }
WITHOUT_ARGUMENTS(fmi3EnterConfigurationMode, " (the FMU has no structural parameters)")
WITHOUT_ARGUMENTS(fmi3ExitConfigurationMode, " (the FMU has no structural parameters)")
WITHOUT_ARGUMENTS(fmi3EnterEventMode, " (hasEventMode=false)")
WITHOUT_ARGUMENTS(fmi3EvaluateDiscreteStates, " (the FMU has no clocks)")
WITHOUT_ARGUMENTS(fmi3EnterContinuousTimeMode, " (Model Exchange)")
WITHOUT_ARGUMENTS(fmi3EnterStepMode, " (hasEventMode=false: the FMU is in Step Mode after initialisation)")

#define CLOCK_VALUES(name, ...)                                                          \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference valueReferences[],              \
                    size_t nValueReferences, __VA_ARGS__)                                           \
    {                                                                                               \
        (void)valueReferences; (void)nValueReferences;                                              \
        NOT_PROVIDED(#name, " (the FMU has no clocks)");                                            \
    }
CLOCK_VALUES(fmi3GetIntervalDecimal, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
CLOCK_VALUES(fmi3GetIntervalFraction, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
             fmi3IntervalQualifier qualifiers[])
CLOCK_VALUES(fmi3GetShiftDecimal, fmi3Float64 shifts[])
CLOCK_VALUES(fmi3GetShiftFraction, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
CLOCK_VALUES(fmi3SetIntervalDecimal, const fmi3Float64 intervals[])
CLOCK_VALUES(fmi3SetIntervalFraction, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
CLOCK_VALUES(fmi3SetShiftDecimal, const fmi3Float64 shifts[])
CLOCK_VALUES(fmi3SetShiftFraction, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    NOT_PROVIDED("fmi3UpdateDiscreteStates", " (hasEventMode=false)");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    NOT_PROVIDED("fmi3CompletedIntegratorStep", " (Model Exchange)");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    NOT_PROVIDED("fmi3SetTime", " (Model Exchange)");
}

#define STATE_VECTOR(name, qualifier)                                                               \
    fmi3Status name(fmi3Instance instance, qualifier fmi3Float64 values[], size_t n)                \
    {                                                                                               \
        (void)values; (void)n;                                                                      \
        NOT_PROVIDED(#name, " (Model Exchange)");                                                   \
    }
STATE_VECTOR(fmi3SetContinuousStates, const)
STATE_VECTOR(fmi3GetContinuousStateDerivatives, )
STATE_VECTOR(fmi3GetEventIndicators, )
STATE_VECTOR(fmi3GetContinuousStates, )
STATE_VECTOR(fmi3GetNominalsOfContinuousStates, )

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n)
{
    (void)n;
    NOT_PROVIDED("fmi3GetNumberOfEventIndicators", " (Model Exchange)");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n)
{
    (void)n;
    NOT_PROVIDED("fmi3GetNumberOfContinuousStates", " (Model Exchange)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    NOT_PROVIDED("fmi3GetOutputDerivatives", " (maxOutputDerivativeOrder is 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi3DoStep", MODE_STEP);
    int status = unit_do_step(inst->unit, currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded)
        *eventHandlingNeeded = fmi3False;
    if (terminateSimulation)
        *terminateSimulation = fmi3False;
    if (earlyReturn)
        *earlyReturn = fmi3False;
    if (lastSuccessfulTime && unit_time(inst->unit, lastSuccessfulTime) > STATUS_WARNING)
        *lastSuccessfulTime = currentCommunicationPoint;
    return (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    NOT_PROVIDED("fmi3ActivateModelPartition", " (Scheduled Execution)");
}
