/* The link between an FMU instance and its Python slave; see bridge.h. */
#define _GNU_SOURCE
#include "bridge.h"

#include "kernel.h"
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

struct Bridge {
    const PythonApi *py;
    PyObject *slave;
    BridgeLog log;
    void *environment;
    char *strings; /* the last string values got, NUL-separated */
    const char **string_values;
    int has_kernel; /* ask the slave for a kernel: it has a kernel() method (an older slave has none) and has not
                       said this instance can have none (the full plant, the kernel disabled) */
    Kernel *kernel; /* the native kernel, NULL when inactive: every call goes to Python */
    int dirty;      /* the kernel's state changed since it was loaded: Python must be synced */
    char refused[512]; /* why the last blob was refused: the same reason is logged once, not per call */
};

typedef struct {
    void *data;
    size_t size;
} State;

void bridge_log(Bridge *bridge, int status, const char *message)
{
    if (bridge->log)
        bridge->log(bridge->environment, status,
                    status == STATUS_FATAL   ? "logStatusFatal"
                    : status == STATUS_ERROR ? "logStatusError"
                    : status != STATUS_OK    ? "logStatusWarning"
                                             : "logInfo",
                    message);
}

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

/* bridge_call without the kernel protocol: the slave's method itself */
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

static int call_slave_with(Bridge *b, const char *method, void **out, size_t *out_size, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    int s = call_slave(b, method, out, out_size, format, ap);
    va_end(ap);
    return s;
}

/* Before a call into Python: hand the kernel's state to the slave if it moved since the load. */
static int sync_kernel(Bridge *b, const char *method)
{
    if (!b->kernel || !b->dirty)
        return STATUS_OK;
    size_t size;
    const double *data = kernel_sync(b->kernel, &size);
    int s = call_slave_with(b, "kernel_sync", NULL, NULL, "b", (const char *)data, size);
    if (s > STATUS_WARNING) {
        char message[256];
        snprintf(message, sizeof message, "armrobot FMU: native kernel: the state could not be handed to Python; "
                 "%s not called", method);
        bridge_log(b, s, message);
    } else {
        b->dirty = 0;
    }
    return s;
}

/* After a call into Python: the kernel of the slave's new state (or none). */
static void load_kernel(Bridge *b)
{
    kernel_free(b->kernel);
    b->kernel = NULL;
    b->dirty = 0;
    if (!b->has_kernel)
        return;
    void *blob;
    size_t size;
    int s = call_slave_with(b, "kernel", &blob, &size, "");
    if (s <= STATUS_WARNING && size == 1) { /* this instance can have no kernel (full plant, disabled): stop asking */
        b->has_kernel = 0;
    } else if (s <= STATUS_WARNING && size > 0) {
        char why[sizeof b->refused], message[sizeof b->refused + 64];
        b->kernel = kernel_load(blob, size, why, sizeof why);
        if (!b->kernel && strcmp(why, b->refused) != 0) {
            snprintf(message, sizeof message, "armrobot FMU: native kernel refused: %s", why);
            bridge_log(b, STATUS_ERROR, message);
        }
        snprintf(b->refused, sizeof b->refused, "%s", b->kernel ? "" : why);
    }
    free(blob);
}

/* A call into Python with the kernel protocol: the state handed over first, and afterwards the
 * kernel reloaded unless the call only reads (a get, an FMU state, the time), which moves
 * nothing the kernel holds: it stays as synced. */
static int protocol_call(Bridge *b, int reads, const char *method, void **out, size_t *out_size, const char *format,
                         va_list ap)
{
    if (out) { *out = NULL; *out_size = 0; }
    int s = sync_kernel(b, method);
    if (s > STATUS_WARNING)
        return s;
    s = call_slave(b, method, out, out_size, format, ap);
    if (!reads)
        load_kernel(b);
    return s;
}

int bridge_call(Bridge *b, const char *method, void **out, size_t *out_size, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    int s = protocol_call(b, 0, method, out, out_size, format, ap);
    va_end(ap);
    return s;
}

/* bridge_call of a method that changes nothing in the slave */
static int bridge_read(Bridge *b, const char *method, void **out, size_t *out_size, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    int s = protocol_call(b, 1, method, out, out_size, format, ap);
    va_end(ap);
    return s;
}

int bridge_do_step(Bridge *b, double t, double h)
{
    if (b->kernel && kernel_step(b->kernel, t, h)) {
        b->dirty = 1;
        return STATUS_OK;
    }
    return bridge_call(b, "do_step", NULL, NULL, "dd", t, h); /* Python takes it or says why not */
}

int bridge_time(Bridge *b, double *time)
{
    if (b->kernel) {
        *time = kernel_time(b->kernel);
        return STATUS_OK;
    }
    void *out;
    size_t size;
    int s = bridge_read(b, "current_time", &out, &size, "");
    if (s <= STATUS_WARNING && size == sizeof *time)
        memcpy(time, out, sizeof *time);
    else if (s <= STATUS_WARNING)
        s = STATUS_ERROR;
    free(out);
    return s;
}

Bridge *bridge_new(const char *resources, const char *instance_name, const char *token, int fmi_version,
                   int logging_on, BridgeLog log, void *environment)
{
    char why[2048];
    Bridge *b = calloc(1, sizeof *b);
    if (!b)
        return NULL;
    b->log = log;
    b->environment = environment;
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
    /* the FMU's resources hold its own copy of armrobot, under a package name of its build */
    PyObject *path = py->PySys_GetObject("path"); /* borrowed */
    PyObject *folder = py->PyUnicode_DecodeFSDefault(resources);
    if (path && folder && py->PySequence_Contains(path, folder) == 0)
        py->PyList_Insert(path, 0, folder);
    PyObject *module = folder && !py->PyErr_Occurred() ? py->PyImport_ImportModule(module_name) : NULL;
    PyObject *make = module ? py->PyObject_GetAttrString(module, "instantiate") : NULL;
    PyObject *args = make ? build_arguments(py, "pssii", resources, instance_name, token, fmi_version, logging_on)
                          : NULL;
    if (args)
        b->slave = py->PyObject_CallObject(make, args);
    why[0] = 0;
    if (py->PyErr_Occurred())
        exception_text(py, why, sizeof why);
    if (args) py->Py_DecRef(args);
    if (make) py->Py_DecRef(make);
    if (module) py->Py_DecRef(module);
    if (folder) py->Py_DecRef(folder);
    if (b->slave) {
        PyObject *kernel = py->PyObject_GetAttrString(b->slave, "kernel");
        b->has_kernel = kernel != NULL;
        if (kernel) py->Py_DecRef(kernel);
        if (py->PyErr_Occurred()) py->PyErr_Clear(); /* no kernel(): everything runs in Python */
        collect_log(b, &messages);
    }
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

/* Whether a get or set of `kind` is the kernel's to answer (float64 only, whole arrays). */
static int kernel_kind(const Bridge *b, const char *kind, size_t n, size_t size)
{
    return b->kernel && strcmp(kind, "float64") == 0 && size == n * sizeof(double);
}

static int forward_get(Bridge *b, const char *kind, const unsigned *vr, size_t n, void *values, size_t size);

/* A float64 get the kernel answers in part (outputs, inputs) and Python the rest (parameters,
 * time, an output the kernel cannot give): every output has the same value whatever is read
 * with it, and an importer that reads every real each step (libcosim) keeps the kernel's
 * speed. The state does not change in between: a get moves nothing. */
static int kernel_get_split(Bridge *b, const unsigned *vr, size_t n, double *values)
{
    unsigned *rest = malloc(n * sizeof *rest);
    size_t *where = malloc(n * sizeof *where), m = 0;
    double *got = malloc(n * sizeof *got);
    int s = STATUS_ERROR;
    if (rest && where && got) {
        for (size_t i = 0; i < n; ++i)
            if (!kernel_get(b->kernel, &vr[i], 1, &values[i])) {
                rest[m] = vr[i];
                where[m++] = i;
            }
        s = m ? forward_get(b, "float64", rest, m, got, m * sizeof *got) : STATUS_OK;
        for (size_t j = 0; m && s <= STATUS_WARNING && j < m; ++j)
            values[where[j]] = got[j];
    }
    free(rest);
    free(where);
    free(got);
    return s;
}

int bridge_get_values(Bridge *b, const char *kind, const unsigned *vr, size_t n, void *values, size_t size)
{
    if (n == 0)
        return STATUS_OK;
    if (kernel_kind(b, kind, n, size)) /* all the kernel's (every step's case), else split */
        return kernel_get(b->kernel, vr, n, values) ? STATUS_OK : kernel_get_split(b, vr, n, values);
    return forward_get(b, kind, vr, n, values, size);
}

/* a get answered by the slave */
static int forward_get(Bridge *b, const char *kind, const unsigned *vr, size_t n, void *values, size_t size)
{
    void *out;
    size_t got;
    int s = bridge_read(b, "get", &out, &got, "sb", kind, (const char *)vr, n * sizeof *vr);
    if (s <= STATUS_WARNING && got == size)
        memcpy(values, out, size);
    else if (s <= STATUS_WARNING)
        s = STATUS_ERROR;
    free(out);
    return s;
}

int bridge_set_values(Bridge *b, const char *kind, const unsigned *vr, size_t n, const void *values, size_t size)
{
    if (n == 0)
        return STATUS_OK;
    if (kernel_kind(b, kind, n, size) && kernel_set_inputs(b->kernel, vr, n, values)) {
        b->dirty = 1;
        return STATUS_OK;
    }
    return bridge_call(b, "set", NULL, NULL, "sbb", kind, (const char *)vr, n * sizeof *vr, (const char *)values,
                       size);
}

int bridge_get_strings(Bridge *b, const unsigned *vr, size_t n, const char **values)
{
    if (n == 0)
        return STATUS_OK;
    void *out;
    size_t size;
    int s = bridge_read(b, "get", &out, &size, "sb", "string", (const char *)vr, n * sizeof *vr);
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

int bridge_set_strings(Bridge *b, const unsigned *vr, size_t n, const char *const *values)
{
    size_t size = 0;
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
    int s = bridge_set_values(b, "string", vr, n, joined, size);
    free(joined);
    return s;
}

/* `data` (malloc'ed, size bytes) into *state, allocated if NULL */
static int keep_state(void **state, void *data, size_t size)
{
    State *s = *state ? *state : calloc(1, sizeof *s);
    if (!s) {
        free(data);
        return STATUS_ERROR;
    }
    free(s->data);
    s->data = data;
    s->size = size;
    *state = s;
    return STATUS_OK;
}

int bridge_get_state(Bridge *b, void **state)
{
    void *data;
    size_t size;
    int s = bridge_read(b, "get_state", &data, &size, "");
    if (s > STATUS_WARNING) {
        free(data);
        return s;
    }
    return keep_state(state, data, size) == STATUS_OK ? s : STATUS_ERROR;
}

int bridge_set_state(Bridge *b, const void *state)
{
    if (!state) {
        bridge_log(b, STATUS_ERROR, "armrobot FMU: setting a NULL FMU state is refused");
        return STATUS_ERROR;
    }
    const State *s = state;
    return bridge_call(b, "set_state", NULL, NULL, "b", (const char *)s->data, s->size);
}

void bridge_free_state(void **state)
{
    if (state && *state) {
        free(((State *)*state)->data);
        free(*state);
        *state = NULL;
    }
}

size_t bridge_state_size(const void *state) { return state ? ((const State *)state)->size : 0; }

void bridge_serialize_state(const void *state, void *out)
{
    if (state && ((const State *)state)->size)
        memcpy(out, ((const State *)state)->data, ((const State *)state)->size);
}

int bridge_deserialize_state(const void *data, size_t size, void **state)
{
    void *copy = malloc(size ? size : 1);
    if (!copy)
        return STATUS_ERROR;
    if (size)
        memcpy(copy, data, size);
    return keep_state(state, copy, size); /* the slave checks the state when it is set */
}

void bridge_free(Bridge *b)
{
    if (!b)
        return;
    const PythonApi *py = b->py;
    PyGILState_STATE gil = py->PyGILState_Ensure();
    py->Py_DecRef(b->slave);
    if (py->PyErr_Occurred()) py->PyErr_Clear();
    py->PyGILState_Release(gil);
    kernel_free(b->kernel);
    free(b->strings);
    free(b->string_values);
    free(b);
}

static int hex(int c) { return isdigit(c) ? c - '0' : tolower(c) - 'a' + 10; }

char *bridge_path_from_uri(const char *uri)
{
    if (!uri || strncmp(uri, "file:", 5) != 0)
        return NULL;
    const char *p = uri + 5;
    if (strncmp(p, "///", 3) == 0)
        p += 2;                              /* file:///path */
    else if (strncmp(p, "//localhost/", 12) == 0)
        p += 11;                             /* file://localhost/path */
    else if (strncmp(p, "//", 2) == 0)
        return NULL;                         /* another host */
    char *path = malloc(strlen(p) + 1), *q = path;
    if (!path)
        return NULL;
    for (; *p; ++p) {
        if (p[0] == '%' && isxdigit((unsigned char)p[1]) && isxdigit((unsigned char)p[2])) {
            *q++ = (char)(hex((unsigned char)p[1]) * 16 + hex((unsigned char)p[2]));
            p += 2;
        } else {
            *q++ = *p;
        }
    }
    *q = 0;
    return path;
}

char *bridge_path_beside_binary(const char *relative)
{
    Dl_info info;
    if (!dladdr((void *)bridge_path_beside_binary, &info) || !info.dli_fname)
        return NULL;
    char *copy = realpath(info.dli_fname, NULL); /* dli_fname may be relative to the working folder */
    char *path = copy ? malloc(strlen(copy) + strlen(relative) + 2) : NULL;
    if (path)
        sprintf(path, "%s/%s", dirname(copy), relative);
    free(copy);
    return path;
}
