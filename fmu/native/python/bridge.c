/* The Python-hosted plant FMU's unit (unit.h): each call goes to the instance's Python slave,
 * armrobot.fmu.slave.Slave, in the importer's own Python or in the libpython named in the
 * FMU's resources. For the full closed-chain plant, which needs armrobot's Python
 * dependencies (exudyn, numpy, scipy) on the importing machine.
 *
 * Every slave method returns (status, bytes): the FMI status (equal in FMI 2.0 and 3.0) and
 * the values. The slave catches its own exceptions; one that still escapes is logged and
 * becomes an Error status, and the instance stays valid for freeInstance.
 */
#define _GNU_SOURCE
#include "unit.h"

#include "python_api.h"

#include <ctype.h>
#include <dlfcn.h>
#include <libgen.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CONFIG_FILE "armrobot_fmu.txt"

typedef struct Unit Bridge;

struct Unit {
    const PythonApi *py;
    PyObject *slave;
    UnitLog log;
    void *environment;
    int logging_on;
    char *strings; /* the last string values got, NUL-separated */
    const char **string_values;
};

void unit_log(Bridge *bridge, int status, const char *message)
{
    if (bridge->log && (status >= STATUS_WARNING || bridge->logging_on))
        bridge->log(bridge->environment, status,
                    status == STATUS_FATAL   ? "logStatusFatal"
                    : status == STATUS_ERROR ? "logStatusError"
                    : status != STATUS_OK    ? "logStatusWarning"
                                             : "logInfo",
                    message);
}

#define bridge_log unit_log

/* key=value from the FMU's config file, malloc'ed; NULL if absent */
static char *config_value(const char *resources, const char *key)
{
    char path[PATH_MAX], line[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s/%s", resources, CONFIG_FILE);
    FILE *f = fopen(path, "r");
    if (!f)
        return NULL;
    char *value = NULL;
    size_t n = strlen(key);
    while (!value && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = 0;
        if (strncmp(line, key, n) == 0 && line[n] == '=')
            value = strdup(line + n + 1);
    }
    fclose(f);
    return value;
}

/* The pending Python exception as text (clears it). */
static void exception_text(const PythonApi *py, char *text, size_t size)
{
    PyObject *type = NULL, *value = NULL, *trace = NULL;
    py->PyErr_Fetch(&type, &value, &trace);
    PyObject *s = value ? py->PyObject_Str(value) : (type ? py->PyObject_Str(type) : NULL);
    const char *u = s ? py->PyUnicode_AsUTF8(s) : NULL;
    snprintf(text, size, "%s", u ? u : "unknown Python error");
    if (!u)
        py->PyErr_Clear();
    if (s) py->Py_DecRef(s);
    if (type) py->Py_DecRef(type);
    if (value) py->Py_DecRef(value);
    if (trace) py->Py_DecRef(trace);
}

static int valid_status(long status) { return status >= STATUS_OK && status <= STATUS_FATAL ? (int)status : STATUS_ERROR; }

/* The slave's queued messages are collected under the GIL and passed to the importer's
 * logger after it is released: a logger that waits for another thread cannot deadlock. */
#define MAX_MESSAGES 256
typedef struct {
    size_t n;
    struct { int status; char *category, *message; } items[MAX_MESSAGES];
} Messages;

static void collect_log(Bridge *b, Messages *m)
{
    const PythonApi *py = b->py;
    PyObject *next = py->PyObject_GetAttrString(b->slave, "next_log");
    while (next && m->n < MAX_MESSAGES) {
        PyObject *r = py->PyObject_CallObject(next, NULL);
        if (!r || py->PyTuple_Size(r) != 3) {
            if (r) py->Py_DecRef(r);
            break;
        }
        long status = py->PyLong_AsLong(py->PyTuple_GetItem(r, 0));
        const char *category = py->PyUnicode_AsUTF8(py->PyTuple_GetItem(r, 1));
        const char *message = py->PyUnicode_AsUTF8(py->PyTuple_GetItem(r, 2));
        if (category && message) {
            m->items[m->n].status = valid_status(status);
            m->items[m->n].category = strdup(category);
            m->items[m->n].message = strdup(message);
            m->n++;
        }
        py->Py_DecRef(r);
        if (py->PyErr_Occurred()) py->PyErr_Clear();
    }
    if (next) py->Py_DecRef(next);
    if (py->PyErr_Occurred()) py->PyErr_Clear();
}

static void emit_log(Bridge *b, Messages *m)
{
    for (size_t i = 0; i < m->n; ++i) {
        if (b->log && m->items[i].category && m->items[i].message)
            b->log(b->environment, m->items[i].status, m->items[i].category, m->items[i].message);
        free(m->items[i].category);
        free(m->items[i].message);
    }
    m->n = 0;
}

/* A tuple of the arguments described by `format` (see bridge_call; 'p' is a file-system
 * path); NULL, with the Python error set, on failure. */
static PyObject *arguments(const PythonApi *py, const char *format, va_list ap)
{
    size_t n = strlen(format);
    PyObject *t = py->PyTuple_New((Py_ssize_t)n);
    for (size_t i = 0; t && i < n; ++i) {
        PyObject *item = NULL;
        switch (format[i]) {
        case 's': {
            const char *text = va_arg(ap, const char *);
            text = text ? text : "";
            item = py->PyUnicode_DecodeUTF8(text, (Py_ssize_t)strlen(text), "replace");
            break;
        }
        case 'p': {
            const char *path = va_arg(ap, const char *);
            item = py->PyUnicode_DecodeFSDefault(path ? path : "");
            break;
        }
        case 'i': item = py->PyLong_FromLong(va_arg(ap, int)); break;
        case 'd': item = py->PyFloat_FromDouble(va_arg(ap, double)); break;
        case 'b': {
            const char *data = va_arg(ap, const char *);
            size_t size = va_arg(ap, size_t);
            item = py->PyBytes_FromStringAndSize(data ? data : "", (Py_ssize_t)(data ? size : 0));
            break;
        }
        }
        if (!item || py->PyTuple_SetItem(t, (Py_ssize_t)i, item) != 0) { /* SetItem steals item */
            py->Py_DecRef(t);
            t = NULL;
        }
    }
    return t;
}

static PyObject *build_arguments(const PythonApi *py, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    PyObject *t = arguments(py, format, ap);
    va_end(ap);
    return t;
}

/* Call slave.`method`(*args) where `format` names the arguments (see arguments()); *out, if not NULL,
 * receives a malloc'ed copy of the bytes returned and *out_size their length. */
static int call_slave(Bridge *b, const char *method, void **out, size_t *out_size, const char *format, va_list ap)
{
    const PythonApi *py = b->py;
    char text[2048];
    int status = STATUS_ERROR;
    Messages messages;
    messages.n = 0;
    if (out) { *out = NULL; *out_size = 0; }
    PyGILState_STATE gil = py->PyGILState_Ensure();
    PyObject *args = arguments(py, format, ap);
    PyObject *f = args ? py->PyObject_GetAttrString(b->slave, method) : NULL;
    PyObject *r = f ? py->PyObject_CallObject(f, args) : NULL;
    char *data = NULL;
    Py_ssize_t size = 0;
    if (r && py->PyTuple_Size(r) == 2 && py->PyBytes_AsStringAndSize(py->PyTuple_GetItem(r, 1), &data, &size) == 0) {
        status = valid_status(py->PyLong_AsLong(py->PyTuple_GetItem(r, 0)));
        if (out && size > 0 && (*out = malloc((size_t)size))) {
            memcpy(*out, data, (size_t)size);
            *out_size = (size_t)size;
        } else if (out && size > 0) {
            status = STATUS_ERROR;
        }
    }
    text[0] = 0;
    if (py->PyErr_Occurred()) {
        exception_text(py, text, sizeof text);
        status = STATUS_ERROR;
    }
    if (r) py->Py_DecRef(r);
    if (f) py->Py_DecRef(f);
    if (args) py->Py_DecRef(args);
    collect_log(b, &messages);
    py->PyGILState_Release(gil);
    emit_log(b, &messages);
    if (text[0]) {
        char message[2200];
        snprintf(message, sizeof message, "armrobot FMU: %s failed: %s", method, text);
        bridge_log(b, STATUS_ERROR, message);
    }
    if (status > STATUS_WARNING && out) {
        free(*out);
        *out = NULL;
        *out_size = 0;
    }
    return status;
}

static int bridge_call(Bridge *b, const char *method, void **out, size_t *out_size, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    int s = call_slave(b, method, out, out_size, format, ap);
    va_end(ap);
    return s;
}

/* Import `module_name` from the FMU's `resources` folder, which is on sys.path only while the
 * import runs: the FMU's package (named after its build) then finds its submodules through its
 * own __path__, and no deleted folder is left on the path for a later import to find. */
static PyObject *import_from(const PythonApi *py, const char *resources, const char *module_name)
{
    PyObject *path = py->PySys_GetObject("path"); /* borrowed */
    PyObject *folder = py->PyUnicode_DecodeFSDefault(resources);
    if (!path || !folder) {
        if (folder) py->Py_DecRef(folder);
        return NULL;
    }
    int inserted = py->PySequence_Contains(path, folder) == 0 && py->PyList_Insert(path, 0, folder) == 0;
    PyObject *module = py->PyErr_Occurred() ? NULL : py->PyImport_ImportModule(module_name);
    if (inserted) {
        PyObject *type = NULL, *value = NULL, *trace = NULL;
        py->PyErr_Fetch(&type, &value, &trace); /* an import error is kept across the removal */
        PyObject *remove = py->PyObject_GetAttrString(path, "remove");
        PyObject *args = remove ? build_arguments(py, "p", resources) : NULL;
        PyObject *r = args ? py->PyObject_CallObject(remove, args) : NULL;
        if (r) py->Py_DecRef(r);
        if (args) py->Py_DecRef(args);
        if (remove) py->Py_DecRef(remove);
        if (py->PyErr_Occurred()) py->PyErr_Clear();
        py->PyErr_Restore(type, value, trace);
    }
    py->Py_DecRef(folder);
    return module;
}

Unit *unit_new(const UnitStart *start)
{
    char why[2048];
    Bridge *b = calloc(1, sizeof *b);
    if (!b)
        return NULL;
    b->log = start->log;
    b->environment = start->environment;
    b->logging_on = start->logging_on;
    const char *resources = start->resources;
    char *module_name = config_value(resources, "module");
    char *libpython = config_value(resources, "libpython"), *home = config_value(resources, "home");
    b->py = module_name ? python_api(libpython, home, why, sizeof why) : NULL;
    if (!module_name)
        snprintf(why, sizeof why, "%s/%s is missing or names no module: is the resource location right?", resources,
                 CONFIG_FILE);
    free(libpython);
    free(home);
    if (!b->py) {
        char message[2200];
        snprintf(message, sizeof message, "armrobot FMU: cannot start: %s", why);
        bridge_log(b, STATUS_FATAL, message);
        free(module_name);
        free(b);
        return NULL;
    }
    const PythonApi *py = b->py;
    Messages messages;
    messages.n = 0;
    PyGILState_STATE gil = py->PyGILState_Ensure();
    PyObject *module = import_from(py, resources, module_name);
    PyObject *make = module ? py->PyObject_GetAttrString(module, "instantiate") : NULL;
    PyObject *args = make ? build_arguments(py, "pssii", resources, start->instance_name, start->token,
                                            start->fmi_version, start->logging_on) : NULL;
    if (args)
        b->slave = py->PyObject_CallObject(make, args);
    why[0] = 0;
    if (py->PyErr_Occurred())
        exception_text(py, why, sizeof why);
    if (args) py->Py_DecRef(args);
    if (make) py->Py_DecRef(make);
    if (module) py->Py_DecRef(module);
    if (b->slave)
        collect_log(b, &messages);
    py->PyGILState_Release(gil);
    emit_log(b, &messages);
    if (!b->slave) {
        char message[2400];
        snprintf(message, sizeof message, "armrobot FMU: cannot instantiate (module %s, Python resources %s): %s",
                 module_name, resources, why[0] ? why : "no slave");
        bridge_log(b, STATUS_FATAL, message);
        free(module_name);
        free(b);
        return NULL;
    }
    free(module_name);
    return b;
}

void unit_set_logging(Bridge *b, int on)
{
    b->logging_on = on;
    bridge_call(b, "set_debug_logging", NULL, NULL, "i", on);
}

int unit_initialize(Bridge *b, double start_time)
{
    return bridge_call(b, "enter_initialization_mode", NULL, NULL, "d", start_time);
}

int unit_start(Bridge *b) { return bridge_call(b, "exit_initialization_mode", NULL, NULL, ""); }
int unit_terminate(Bridge *b) { return bridge_call(b, "terminate", NULL, NULL, ""); }
int unit_reset(Bridge *b) { return bridge_call(b, "reset", NULL, NULL, ""); }
int unit_do_step(Bridge *b, double t, double h) { return bridge_call(b, "do_step", NULL, NULL, "dd", t, h); }

int unit_time(Bridge *b, double *time)
{
    void *out;
    size_t size;
    int s = bridge_call(b, "current_time", &out, &size, "");
    if (s <= STATUS_WARNING && size == sizeof *time)
        memcpy(time, out, sizeof *time);
    else if (s <= STATUS_WARNING)
        s = STATUS_ERROR;
    free(out);
    return s;
}

int unit_get(Bridge *b, ValueKind kind, const unsigned *vr, size_t n, void *values)
{
    if (n == 0)
        return STATUS_OK;
    if (!vr || !values) {
        bridge_log(b, STATUS_ERROR, "armrobot FMU: get: NULL arrays");
        return STATUS_ERROR;
    }
    void *out;
    size_t got, size = n * KIND_SIZES[kind];
    int s = bridge_call(b, "get", &out, &got, "sb", KIND_NAMES[kind], (const char *)vr, n * sizeof *vr);
    if (s <= STATUS_WARNING && got == size)
        memcpy(values, out, size);
    else if (s <= STATUS_WARNING)
        s = STATUS_ERROR;
    free(out);
    return s;
}

int unit_set(Bridge *b, ValueKind kind, const unsigned *vr, size_t n, const void *values)
{
    if (n == 0)
        return STATUS_OK;
    if (!vr || !values) {
        bridge_log(b, STATUS_ERROR, "armrobot FMU: set: NULL arrays");
        return STATUS_ERROR;
    }
    return bridge_call(b, "set", NULL, NULL, "sbb", KIND_NAMES[kind], (const char *)vr, n * sizeof *vr,
                       (const char *)values, n * KIND_SIZES[kind]);
}

int unit_get_strings(Bridge *b, const unsigned *vr, size_t n, const char **values)
{
    if (n == 0)
        return STATUS_OK;
    if (!vr || !values) {
        bridge_log(b, STATUS_ERROR, "armrobot FMU: get string: NULL arrays");
        return STATUS_ERROR;
    }
    void *out;
    size_t size;
    int s = bridge_call(b, "get", &out, &size, "sb", "string", (const char *)vr, n * sizeof *vr);
    if (s > STATUS_WARNING) {
        free(out);
        return s;
    }
    if (size == 0 || ((char *)out)[size - 1] != 0) { /* each string ends with a NUL */
        free(out);
        return STATUS_ERROR;
    }
    const char **pointers = calloc(n, sizeof *pointers);
    size_t found = 0;
    for (size_t k = 0; pointers && k < size && found < n; ++found) {
        pointers[found] = (const char *)out + k;
        k += strlen(pointers[found]) + 1;
    }
    if (!pointers || found != n) {
        free(pointers);
        free(out);
        return STATUS_ERROR;
    }
    free(b->strings);
    free(b->string_values);
    b->strings = out;
    b->string_values = pointers;
    memcpy(values, pointers, n * sizeof *pointers);
    return s;
}

int unit_set_strings(Bridge *b, const unsigned *vr, size_t n, const char *const *values)
{
    size_t size = 0;
    if (n && (!vr || !values)) {
        bridge_log(b, STATUS_ERROR, "armrobot FMU: set string: NULL arrays");
        return STATUS_ERROR;
    }
    for (size_t k = 0; k < n; ++k) {
        if (!values[k]) {
            bridge_log(b, STATUS_ERROR, "armrobot FMU: a NULL string value is refused");
            return STATUS_ERROR;
        }
        size += strlen(values[k]) + 1;
    }
    char *joined = malloc(size + 1), *p = joined;
    if (!joined)
        return STATUS_ERROR;
    for (size_t k = 0; k < n; ++k) {
        strcpy(p, values[k]);
        p += strlen(values[k]) + 1;
    }
    int s = n ? bridge_call(b, "set", NULL, NULL, "sbb", "string", (const char *)vr, n * sizeof *vr, joined, size)
              : STATUS_OK;
    free(joined);
    return s;
}

int unit_save(Bridge *b, void **bytes, size_t *size)
{
    *bytes = NULL;
    *size = 0;
    return bridge_call(b, "get_state", bytes, size, "");
}

int unit_restore(Bridge *b, const void *bytes, size_t size)
{
    return bridge_call(b, "set_state", NULL, NULL, "b", (const char *)bytes, size);
}

void unit_free(Bridge *b)
{
    if (!b)
        return;
    const PythonApi *py = b->py;
    PyGILState_STATE gil = py->PyGILState_Ensure();
    py->Py_DecRef(b->slave);
    if (py->PyErr_Occurred()) py->PyErr_Clear();
    py->PyGILState_Release(gil);
    free(b->strings);
    free(b->string_values);
    free(b);
}
