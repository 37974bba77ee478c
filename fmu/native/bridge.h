/* One FMU instance's link to its Python slave (armrobot.fmu.slave.Slave).
 *
 * Every slave method returns (status, bytes): the status is the FMI one (0 OK, 1 Warning,
 * 2 Discard, 3 Error, 4 Fatal, equal in FMI 2.0 and 3.0), the bytes carry values. The
 * slave catches its own exceptions; an exception that still escapes is logged and becomes
 * an Error status, and the instance stays valid for freeInstance.
 */
#ifndef ARMROBOT_BRIDGE_H
#define ARMROBOT_BRIDGE_H

#include <stddef.h>

enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3, STATUS_FATAL = 4 };

typedef void (*BridgeLog)(void *environment, int status, const char *category, const char *message);

typedef struct Bridge Bridge;

/* A new slave for the FMU unpacked with its resources in `resources` (a folder path);
 * NULL, with the reason logged, when Python or the slave cannot start. */
Bridge *bridge_new(const char *resources, const char *instance_name, const char *token, int fmi_version,
                   int logging_on, BridgeLog log, void *environment);

/* Call slave.`method`(*args) where `format` names the arguments: 's' a string, 'i' an int,
 * 'd' a double, 'b' bytes (pointer, size_t length). If `out` is not NULL, *out receives a
 * malloc'ed copy of the returned bytes (free it) and *out_size its length. */
int bridge_call(Bridge *bridge, const char *method, void **out, size_t *out_size, const char *format, ...);

/* doStep from `t` over `h` (s): in the native kernel when it is active and can take the
 * step, else by the slave's do_step (which then reports why a step is refused). Every
 * other call into Python first hands the kernel's state to the slave (kernel_sync) and
 * afterwards reloads the kernel (kernel); gets and sets of float64 inputs and outputs the
 * kernel holds, and the time, are answered in C. */
int bridge_do_step(Bridge *bridge, double t, double h);

/* The slave's time (s): where the last successful step ended. */
int bridge_time(Bridge *bridge, double *time);

/* Values of `kind` (see armrobot.fmu.slave.FORMATS) for n value references (4-byte
 * unsigned), packed as a C array of `size` bytes. */
int bridge_get_values(Bridge *bridge, const char *kind, const unsigned *vr, size_t n, void *values, size_t size);
int bridge_set_values(Bridge *bridge, const char *kind, const unsigned *vr, size_t n, const void *values, size_t size);

/* String values; the returned pointers stay valid until the next bridge_get_strings. */
int bridge_get_strings(Bridge *bridge, const unsigned *vr, size_t n, const char **values);
int bridge_set_strings(Bridge *bridge, const unsigned *vr, size_t n, const char *const *values);

/* FMU states: the slave's state serialised, held in C memory (no Python object), so that
 * copying, serialising and freeing one needs no Python and outliving the instance is
 * harmless. `*state` NULL allocates a new one, else it is overwritten. */
int bridge_get_state(Bridge *bridge, void **state);
int bridge_set_state(Bridge *bridge, const void *state);
void bridge_free_state(void **state);
size_t bridge_state_size(const void *state);
void bridge_serialize_state(const void *state, void *out); /* bridge_state_size bytes */
int bridge_deserialize_state(const void *data, size_t size, void **state);

/* Log from C through the importer's logger. */
void bridge_log(Bridge *bridge, int status, const char *message);

/* Release the slave and the bridge. */
void bridge_free(Bridge *bridge);

/* The FMI 2.0 resource URI (file:///...) as a folder path, malloc'ed; NULL if not a file URI. */
char *bridge_path_from_uri(const char *uri);

/* The folder `relative` to this binary's own folder (e.g. "../../resources"), malloc'ed. */
char *bridge_path_beside_binary(const char *relative);

#endif
