/* The co-simulation unit behind an armrobot plant FMU: what the FMI layer (fmi2.c, fmi3.c)
 * calls, independent of the FMI version.
 *
 * Two units implement it: the standalone plant in C (plant/unit.c: the exact reduced plant,
 * no Python) and the Python-hosted plant (python/bridge.c: armrobot.fmu.slave in a Python
 * interpreter, for the full closed-chain plant). The FMI layer keeps the FMI state machine
 * and checks the arguments it can; the unit checks values and says why it refuses one. A
 * refused call changes nothing.
 */
#ifndef ARMROBOT_UNIT_H
#define ARMROBOT_UNIT_H

#include <stddef.h>

enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3, STATUS_FATAL = 4 };

/* The C types of FMI values (the FMI 2.0 and 3.0 getters and setters). */
typedef enum {
    KIND_FLOAT64, KIND_FLOAT32, KIND_INT8, KIND_UINT8, KIND_INT16, KIND_UINT16, KIND_INT32, KIND_UINT32,
    KIND_INT64, KIND_UINT64, KIND_BOOL8, KIND_BOOL32, KIND_COUNT
} ValueKind;

extern const char *const KIND_NAMES[KIND_COUNT]; /* "float64", ..., "bool8" (FMI 3 Boolean), "bool32" (FMI 2) */
extern const size_t KIND_SIZES[KIND_COUNT];

/* Messages for the importer's logger: status (STATUS_*), category, text. */
typedef void (*UnitLog)(void *environment, int status, const char *category, const char *message);

typedef struct {
    const char *resources;     /* the FMU's resources folder (a path) */
    const char *instance_name;
    const char *token;         /* the instantiation token (FMI 2: GUID) the importer read */
    int fmi_version;           /* 2 or 3 */
    int logging_on;
    UnitLog log;
    void *environment;
} UnitStart;

typedef struct Unit Unit;

/* A new unit; NULL, with the reason logged (status Fatal or Error), if it cannot start. */
Unit *unit_new(const UnitStart *start);
void unit_free(Unit *unit);

void unit_set_logging(Unit *unit, int on);
/* Log through the importer (errors always, other messages with logging on). */
void unit_log(Unit *unit, int status, const char *message);

/* Enter Initialization Mode at `start_time` (s): a provisional plant, so that outputs read in
 * that mode are valid; its errors are reported by unit_start. */
int unit_initialize(Unit *unit, double start_time);
/* Exit Initialization Mode: the plant of the parameters set, at its initial state. */
int unit_start(Unit *unit);
int unit_terminate(Unit *unit);
/* Back to the state after instantiation. */
int unit_reset(Unit *unit);

/* One communication step from `t` over `h` (s), inputs held. */
int unit_do_step(Unit *unit, double t, double h);
/* Where the last successful step ended (s). */
int unit_time(Unit *unit, double *time);

int unit_get(Unit *unit, ValueKind kind, const unsigned *vr, size_t n, void *values);
int unit_set(Unit *unit, ValueKind kind, const unsigned *vr, size_t n, const void *values);
/* String values; the pointers stay valid until the next call on the unit. */
int unit_get_strings(Unit *unit, const unsigned *vr, size_t n, const char **values);
int unit_set_strings(Unit *unit, const unsigned *vr, size_t n, const char *const *values);

/* The unit's whole state as bytes (malloc'ed into *bytes, free it) and back. */
int unit_save(Unit *unit, void **bytes, size_t *size);
int unit_restore(Unit *unit, const void *bytes, size_t size);

#endif
