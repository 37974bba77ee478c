/* The FMI 2.0 co-simulation functions of an armrobot plant FMU over its unit (unit.h), with
 * the FMI 2.0 state machine (instance.h). Model Exchange, input derivatives and
 * asynchronous steps are not provided: their functions return fmi2Error and log why. */
#include "fmi2Functions.h"
#include "instance.h"
#include "resources.h"

#include <stdlib.h>
#include <string.h>

/* the importer's logger takes a printf format: a message's own '%' are doubled */
static void log_message(void *environment, int status, const char *category, const char *message)
{
    Instance *c = environment;
    fmi2CallbackLogger logger = (fmi2CallbackLogger)c->logger;
    if (!logger)
        return;
    size_t n = strlen(message), k = 0;
    char *escaped = malloc(2 * n + 1);
    if (!escaped)
        return;
    for (size_t i = 0; i < n; ++i) {
        escaped[k++] = message[i];
        if (message[i] == '%')
            escaped[k++] = '%';
    }
    escaped[k] = 0;
    logger(c->environment, c->name, (fmi2Status)status, category, escaped);
    free(escaped);
}

/* the Instance of `c` for `function` allowed in `modes`, else return fmi2Error (logged) */
#define BEGIN(function, modes)                                                                      \
    Instance *inst = (Instance *)c;                                                                 \
    if (!inst || !instance_allowed(inst, (modes), function))                                        \
        return fmi2Error

#define NOT_PROVIDED(function, why)                                                                 \
    do {                                                                                            \
        if (c)                                                                                      \
            instance_log((Instance *)c, STATUS_ERROR, "%s is not provided%s", function, why);       \
        return fmi2Error;                                                                           \
    } while (0)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    (void)nCategories; (void)categories;
    BEGIN("fmi2SetDebugLogging", ANY_MODE);
    unit_set_logging(inst->unit, loggingOn ? 1 : 0);
    return fmi2OK;
}


fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)visible;
    Instance bare = {.name = (char *)(instanceName ? instanceName : ""), .fmi_version = 2, .log = log_message,
                     .logger = functions ? (AnyFunction)functions->logger : NULL,
                     .environment = functions ? functions->componentEnvironment : NULL};
    if (fmuType != fmi2CoSimulation) {
        instance_log(&bare, STATUS_ERROR, "fmi2Instantiate refused: only co-simulation is provided, not Model "
                     "Exchange");
        return NULL;
    }
    char *resources = resources_from_uri(fmuResourceLocation); /* not a local file URI: beside this binary */
    resources = resources ? resources : resources_beside_binary();
    if (!resources) {
        instance_log(&bare, STATUS_FATAL, "fmi2Instantiate refused: the resource location %s is not a local folder",
                     fmuResourceLocation ? fmuResourceLocation : "(none)");
        return NULL;
    }
    UnitStart start = {resources, bare.name, fmuGUID, 2, loggingOn ? 1 : 0, log_message, bare.environment};
    Instance *c = instance_new(start, bare.logger);
    free(resources);
    return c;
}

void fmi2FreeInstance(fmi2Component c) { instance_free((Instance *)c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    BEGIN("fmi2SetupExperiment", MODE_INSTANTIATED);
    inst->start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    BEGIN("fmi2EnterInitializationMode", MODE_INSTANTIATED);
    int status = unit_initialize(inst->unit, inst->start_time);
    inst->mode = MODE_INITIALIZATION; /* a provisional plant's errors are reported when the mode ends */
    return (fmi2Status)status;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    BEGIN("fmi2ExitInitializationMode", MODE_INITIALIZATION);
    int status = unit_start(inst->unit);
    if (status <= STATUS_WARNING)
        inst->mode = MODE_STEP;
    return (fmi2Status)status;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    BEGIN("fmi2Terminate", MODE_STEP);
    int status = unit_terminate(inst->unit);
    inst->mode = MODE_TERMINATED;
    return (fmi2Status)status;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    BEGIN("fmi2Reset", ANY_MODE);
    int status = unit_reset(inst->unit);
    if (status <= STATUS_WARNING)
        inst->mode = MODE_INSTANTIATED;
    return (fmi2Status)status;
}

#define GETTABLE (MODE_INITIALIZATION | MODE_STEP | MODE_TERMINATED)
#define SETTABLE (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP)

#define ACCESSORS(Type, kind)                                                                        \
    fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2##Type value[]) \
    {                                                                                                \
        BEGIN("fmi2Get" #Type, GETTABLE);                                                            \
        return (fmi2Status)unit_get(inst->unit, kind, vr, nvr, value);                               \
    }                                                                                                \
    fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,             \
                             const fmi2##Type value[])                                               \
    {                                                                                                \
        BEGIN("fmi2Set" #Type, SETTABLE);                                                            \
        return (fmi2Status)unit_set(inst->unit, kind, vr, nvr, value);                               \
    }

ACCESSORS(Real, KIND_FLOAT64)
ACCESSORS(Integer, KIND_INT32)
ACCESSORS(Boolean, KIND_BOOL32)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    BEGIN("fmi2GetString", GETTABLE);
    return (fmi2Status)unit_get_strings(inst->unit, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    BEGIN("fmi2SetString", SETTABLE);
    return (fmi2Status)unit_set_strings(inst->unit, vr, nvr, value);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2GetFMUstate", ANY_MODE);
    return (fmi2Status)instance_get_state(inst, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    BEGIN("fmi2SetFMUstate", ANY_MODE);
    return (fmi2Status)instance_set_state(inst, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)c;
    instance_free_state(FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    BEGIN("fmi2SerializedFMUstateSize", ANY_MODE);
    return (fmi2Status)instance_state_size(inst, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    BEGIN("fmi2SerializeFMUstate", ANY_MODE);
    return (fmi2Status)instance_serialize_state(inst, FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2DeSerializeFMUstate", ANY_MODE);
    return (fmi2Status)instance_deserialize_state(inst, serializedState, size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    NOT_PROVIDED("fmi2GetDirectionalDerivative", " (providesDirectionalDerivative is not declared)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    NOT_PROVIDED("fmi2SetRealInputDerivatives", " (inputs are held constant over a step)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    NOT_PROVIDED("fmi2GetRealOutputDerivatives", " (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi2DoStep", MODE_STEP);
    return (fmi2Status)unit_do_step(inst->unit, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    NOT_PROVIDED("fmi2CancelStep", " (fmi2DoStep never returns fmi2Pending)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN("fmi2GetStatus", MODE_STEP | MODE_TERMINATED);
    if (s != fmi2DoStepStatus || !value)
        NOT_PROVIDED("fmi2GetStatus other than fmi2DoStepStatus", "");
    *value = fmi2OK; /* fmi2DoStep never returns fmi2Pending: every step has ended */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN("fmi2GetRealStatus", MODE_STEP | MODE_TERMINATED);
    if (s != fmi2LastSuccessfulTime || !value)
        NOT_PROVIDED("fmi2GetRealStatus other than fmi2LastSuccessfulTime", "");
    return (fmi2Status)unit_time(inst->unit, value);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    NOT_PROVIDED("fmi2GetIntegerStatus", " (no integer status is defined for co-simulation)");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN("fmi2GetBooleanStatus", MODE_STEP | MODE_TERMINATED);
    if (s != fmi2Terminated || !value)
        NOT_PROVIDED("fmi2GetBooleanStatus other than fmi2Terminated", "");
    *value = fmi2False; /* the FMU never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    NOT_PROVIDED("fmi2GetStringStatus", " (fmi2DoStep never returns fmi2Pending)");
}
