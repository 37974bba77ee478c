/* The FMI 2.0 co-simulation functions of an armrobot plant FMU, forwarding to its Python
 * slave (bridge.h). Types and signatures follow the FMI 2.0.4 standard, chapter 2.1 and 4. */
#define _GNU_SOURCE
#include "bridge.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FMI2_EXPORT __attribute__((visibility("default")))

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    Bridge *bridge;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    double start_time;        /* from fmi2SetupExperiment */
} Instance;

static void log_to_importer(void *environment, int status, const char *category, const char *message)
{
    Instance *c = environment;
    if (!c->logger)
        return;
    /* the logger treats message as a printf format */
    size_t n = strlen(message), k = 0;
    char *escaped = malloc(2 * n + 1);
    if (!escaped)
        return;
    for (size_t i = 0; i < n; ++i) {
        escaped[k++] = message[i];
        if (message[i] == '%') escaped[k++] = '%';
    }
    escaped[k] = 0;
    c->logger(c->environment, c->name, (fmi2Status)status, category, escaped);
    free(escaped);
}

static fmi2Status refuse(fmi2Component c, const char *what)
{
    if (!c)
        return fmi2Error;
    char message[256];
    snprintf(message, sizeof message, "armrobot FMU: %s is not supported by this co-simulation FMU", what);
    bridge_log(((Instance *)c)->bridge, fmi2Error, message);
    return fmi2Error;
}

#define BRIDGE(c) (((Instance *)(c))->bridge)
#define CHECK(c) do { if (!(c)) return fmi2Error; } while (0)

FMI2_EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
FMI2_EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

FMI2_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[])
{
    (void)nCategories; (void)categories;
    CHECK(c);
    return (fmi2Status)bridge_call(BRIDGE(c), "set_debug_logging", NULL, NULL, "i", loggingOn ? 1 : 0);
}

FMI2_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)visible;
    Instance *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->name = strdup(instanceName ? instanceName : "");
    c->logger = functions ? functions->logger : NULL;
    c->environment = functions ? functions->componentEnvironment : NULL;
    if (fmuType != fmi2CoSimulation) {
        log_to_importer(c, fmi2Error, "logStatusError", "armrobot FMU: only co-simulation is supported");
        free(c->name);
        free(c);
        return NULL;
    }
    char *resources = bridge_path_from_uri(fmuResourceLocation);
    if (!resources) /* not a local file URI: the resources beside this binary */
        resources = bridge_path_beside_binary("../../resources");
    c->bridge = resources ? bridge_new(resources, c->name, fmuGUID, 2, loggingOn ? 1 : 0, log_to_importer, c) : NULL;
    free(resources);
    if (!c->bridge) {
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

FMI2_EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (!c)
        return;
    Instance *i = c;
    bridge_free(i->bridge);
    free(i->name);
    free(i);
}

FMI2_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    CHECK(c);
    ((Instance *)c)->start_time = startTime;
    return (fmi2Status)bridge_call(BRIDGE(c), "setup_experiment", NULL, NULL, "d", startTime);
}

FMI2_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CHECK(c);
    return (fmi2Status)bridge_call(BRIDGE(c), "enter_initialization_mode", NULL, NULL, "d",
                                   ((Instance *)c)->start_time);
}

FMI2_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CHECK(c);
    return (fmi2Status)bridge_call(BRIDGE(c), "exit_initialization_mode", NULL, NULL, "");
}

FMI2_EXPORT fmi2Status fmi2Terminate(fmi2Component c)
{
    CHECK(c);
    return (fmi2Status)bridge_call(BRIDGE(c), "terminate", NULL, NULL, "");
}

FMI2_EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK(c);
    return (fmi2Status)bridge_call(BRIDGE(c), "reset", NULL, NULL, "");
}

#define GET(kind) CHECK(c); return (fmi2Status)bridge_get_values(BRIDGE(c), kind, vr, nvr, value, nvr * sizeof *value)
#define SET(kind) CHECK(c); return (fmi2Status)bridge_set_values(BRIDGE(c), kind, vr, nvr, value, nvr * sizeof *value)

FMI2_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    GET("float64");
}

FMI2_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[])
{
    GET("int32");
}

FMI2_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[])
{
    GET("bool32");
}

FMI2_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[])
{
    CHECK(c);
    return (fmi2Status)bridge_get_strings(BRIDGE(c), vr, nvr, value);
}

FMI2_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
{
    SET("float64");
}

FMI2_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[])
{
    SET("int32");
}

FMI2_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[])
{
    SET("bool32");
}

FMI2_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[])
{
    CHECK(c);
    return (fmi2Status)bridge_set_strings(BRIDGE(c), vr, nvr, value);
}

FMI2_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    CHECK(c);
    return (fmi2Status)bridge_get_state(BRIDGE(c), FMUstate);
}

FMI2_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    CHECK(c);
    return (fmi2Status)bridge_set_state(BRIDGE(c), FMUstate);
}

FMI2_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)c;
    bridge_free_state(FMUstate);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    CHECK(c);
    *size = bridge_state_size(FMUstate);
    return FMUstate ? fmi2OK : refuse(c, "serialising a NULL FMU state");
}

FMI2_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                             size_t size)
{
    CHECK(c);
    if (!FMUstate || size < bridge_state_size(FMUstate))
        return refuse(c, "serialising a NULL FMU state or into a buffer smaller than fmi2SerializedFMUstateSize");
    bridge_serialize_state(FMUstate, serializedState);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate)
{
    CHECK(c);
    return (fmi2Status)bridge_deserialize_state(serializedState, size, FMUstate);
}

FMI2_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return refuse(c, "fmi2GetDirectionalDerivative");
}

FMI2_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return refuse(c, "fmi2SetRealInputDerivatives (inputs are held constant over a step)");
}

FMI2_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return refuse(c, "fmi2GetRealOutputDerivatives");
}

FMI2_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c);
    return (fmi2Status)bridge_do_step(BRIDGE(c), currentCommunicationPoint, communicationStepSize);
}

FMI2_EXPORT fmi2Status fmi2CancelStep(fmi2Component c)
{
    return refuse(c, "fmi2CancelStep (doStep never returns fmi2Pending)");
}

FMI2_EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return refuse(c, "fmi2GetStatus (doStep never returns fmi2Pending)");
}

FMI2_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    CHECK(c);
    if (s != fmi2LastSuccessfulTime)
        return refuse(c, "fmi2GetRealStatus other than fmi2LastSuccessfulTime");
    return (fmi2Status)bridge_time(BRIDGE(c), value);
}

FMI2_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return refuse(c, "fmi2GetIntegerStatus");
}

FMI2_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    CHECK(c);
    if (s != fmi2Terminated)
        return refuse(c, "fmi2GetBooleanStatus other than fmi2Terminated");
    *value = 0; /* the slave never asks to end the simulation */
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return refuse(c, "fmi2GetStringStatus");
}
