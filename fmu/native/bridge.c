/* The link between an FMU instance and its Python slave; see bridge.h. */
#define _GNU_SOURCE
#include "bridge.h"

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
};

typedef struct {
    void *data;
    size_t size;
} State;

void bridge_log(Bridge *bridge, int status, const char *message)
{
    if (bridge->log)
        bridge->log(bridge->environment, status, status >= STATUS_ERROR ? "logStatusError" : "logInfo", message);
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

static void drain_log(Bridge *b)
{
    const PythonApi *py = b->py;
    for (;;) {
        PyObject *r = NULL, *next = py->PyObject_GetAttrString(b->slave, "next_log");
        if (next) {
            r = py->PyObject_CallObject(next, NULL);
            py->Py_DecRef(next);
        }
        if (!r || py->PyTuple_Size(r) != 3) {
            if (r) py->Py_DecRef(r);
            if (py->PyErr_Occurred()) py->PyErr_Clear();
            return;
        }
        const char *category = py->PyUnicode_AsUTF8(py->PyTuple_GetItem(r, 1));
        const char *message = py->PyUnicode_AsUTF8(py->PyTuple_GetItem(r, 2));
        if (b->log && category && message)
            b->log(b->environment, (int)py->PyLong_AsLong(py->PyTuple_GetItem(r, 0)), category, message);
        if (py->PyErr_Occurred()) py->PyErr_Clear();
        py->Py_DecRef(r);
    }
}

/* A tuple of the arguments described by `format` (see bridge_call); NULL on failure. */
static PyObject *arguments(const PythonApi *py, const char *format, va_list ap)
{
    size_t n = strlen(format);
    PyObject *t = py->PyTuple_New((Py_ssize_t)n);
    for (size_t i = 0; t && i < n; ++i) {
        PyObject *item = NULL;
        switch (format[i]) {
        case 's': item = py->PyUnicode_FromString(va_arg(ap, const char *)); break;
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

int bridge_call(Bridge *b, const char *method, void **out, size_t *out_size, const char *format, ...)
{
    const PythonApi *py = b->py;
    char text[2048];
    int status = STATUS_ERROR;
    if (out) { *out = NULL; *out_size = 0; }
    PyGILState_STATE gil = py->PyGILState_Ensure();
    va_list ap;
    va_start(ap, format);
    PyObject *args = arguments(py, format, ap);
    va_end(ap);
    PyObject *f = args ? py->PyObject_GetAttrString(b->slave, method) : NULL;
    PyObject *r = f ? py->PyObject_CallObject(f, args) : NULL;
    char *data = NULL;
    Py_ssize_t size = 0;
    if (r && py->PyTuple_Size(r) == 2 && py->PyBytes_AsStringAndSize(py->PyTuple_GetItem(r, 1), &data, &size) == 0) {
        status = (int)py->PyLong_AsLong(py->PyTuple_GetItem(r, 0));
        if (out && size > 0 && (*out = malloc((size_t)size))) {
            memcpy(*out, data, (size_t)size);
            *out_size = (size_t)size;
        } else if (out && size > 0) {
            status = STATUS_ERROR;
        }
    }
    if (py->PyErr_Occurred()) {
        exception_text(py, text, sizeof text);
        status = STATUS_ERROR;
    } else {
        text[0] = 0;
    }
    if (r) py->Py_DecRef(r);
    if (f) py->Py_DecRef(f);
    if (args) py->Py_DecRef(args);
    drain_log(b);
    py->PyGILState_Release(gil);
    if (text[0]) {
        char message[2200];
        snprintf(message, sizeof message, "armrobot FMU: %s failed: %s", method, text);
        bridge_log(b, STATUS_ERROR, message);
    }
    return status;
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
    PyGILState_STATE gil = py->PyGILState_Ensure();
    /* the FMU's resources hold its own copy of armrobot, under a package name of its build */
    PyObject *path = py->PySys_GetObject("path"); /* borrowed */
    PyObject *folder = py->PyUnicode_FromString(resources);
    if (path && folder && py->PySequence_Contains(path, folder) == 0)
        py->PyList_Insert(path, 0, folder);
    if (folder) py->Py_DecRef(folder);
    PyObject *module = py->PyImport_ImportModule(module_name);
    PyObject *make = module ? py->PyObject_GetAttrString(module, "instantiate") : NULL;
    PyObject *args = make ? py->PyTuple_New(5) : NULL;
    if (args) {
        py->PyTuple_SetItem(args, 0, py->PyUnicode_FromString(resources));
        py->PyTuple_SetItem(args, 1, py->PyUnicode_FromString(instance_name ? instance_name : ""));
        py->PyTuple_SetItem(args, 2, py->PyUnicode_FromString(token ? token : ""));
        py->PyTuple_SetItem(args, 3, py->PyLong_FromLong(fmi_version));
        py->PyTuple_SetItem(args, 4, py->PyLong_FromLong(logging_on));
        b->slave = py->PyObject_CallObject(make, args);
    }
    why[0] = 0;
    if (py->PyErr_Occurred())
        exception_text(py, why, sizeof why);
    if (args) py->Py_DecRef(args);
    if (make) py->Py_DecRef(make);
    if (module) py->Py_DecRef(module);
    if (b->slave)
        drain_log(b);
    py->PyGILState_Release(gil);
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

int bridge_get_values(Bridge *b, const char *kind, const unsigned *vr, size_t n, void *values, size_t size)
{
    if (n == 0)
        return STATUS_OK;
    void *out;
    size_t got;
    int s = bridge_call(b, "get", &out, &got, "sb", kind, (const char *)vr, n * sizeof *vr);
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
    return bridge_call(b, "set", NULL, NULL, "sbb", kind, (const char *)vr, n * sizeof *vr, (const char *)values,
                       size);
}

int bridge_get_strings(Bridge *b, const unsigned *vr, size_t n, const char **values)
{
    if (n == 0)
        return STATUS_OK;
    void *out;
    size_t size;
    int s = bridge_call(b, "get", &out, &size, "sb", "string", (const char *)vr, n * sizeof *vr);
    if (s > STATUS_WARNING) {
        free(out);
        return s;
    }
    const char **pointers = calloc(n, sizeof *pointers); /* each string ends with a NUL */
    size_t found = 0;
    for (size_t k = 0; pointers && k < size && found < n; ++found) {
        pointers[found] = (const char *)out + k;
        k += strlen(pointers[found]) + 1;
    }
    if (!pointers || found != n || size == 0 || ((char *)out)[size - 1] != 0) {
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
    int s = bridge_call(b, "get_state", &data, &size, "");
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
    char *copy = strdup(info.dli_fname);
    char *path = copy ? malloc(strlen(copy) + strlen(relative) + 2) : NULL;
    if (path)
        sprintf(path, "%s/%s", dirname(copy), relative);
    free(copy);
    return path;
}
