/* What FMI 2.0 and 3.0 share for one FMU instance of an armrobot plant: its unit, the FMI
 * state machine (co-simulation without event mode) and FMU states. fmi2.c and fmi3.c map
 * their functions and types onto it. */
#ifndef ARMROBOT_INSTANCE_H
#define ARMROBOT_INSTANCE_H

#include "unit.h"

#include <stddef.h>

/* The instance's state in the FMI state machine (bit flags, so that a set of them is a mask). */
enum { MODE_INSTANTIATED = 1, MODE_INITIALIZATION = 2, MODE_STEP = 4, MODE_TERMINATED = 8 };
#define ANY_MODE (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP | MODE_TERMINATED)

typedef void (*AnyFunction)(void); /* the importer's logger, cast back by the FMI version that took it */

typedef struct {
    Unit *unit;
    int mode;
    int fmi_version;
    double start_time; /* FMI 2: from fmi2SetupExperiment */
    char *name;
    AnyFunction logger;
    void *environment;
    UnitLog log;
} Instance;

/* A new instance (MODE_INSTANTIATED) of the unit `start` describes, whose `log` and
 * `environment` are those of the importer's `logger` (`log` the FMI version's adapter, called
 * with the Instance as its environment); NULL if the unit cannot start (logged). */
Instance *instance_new(UnitStart start, AnyFunction logger);
void instance_free(Instance *instance);

/* Log from the FMI layer through the importer's logger (prefixed "armrobot FMU: "). */
void instance_log(Instance *instance, int status, const char *format, ...);

/* 1 when `function` may be called in the instance's mode (one of `modes`), else 0 after
 * logging why (naming the function and the mode). */
int instance_allowed(Instance *instance, int modes, const char *function);
const char *mode_name(int mode, int fmi_version);

/* FMU states: a copy of the instance's mode and its unit's state, owned by the importer. */
int instance_get_state(Instance *instance, void **state);
int instance_set_state(Instance *instance, const void *state);
void instance_free_state(void **state);
int instance_state_size(Instance *instance, const void *state, size_t *size);
int instance_serialize_state(Instance *instance, const void *state, void *bytes, size_t size);
int instance_deserialize_state(Instance *instance, const void *bytes, size_t size, void **state);

#endif
