/* Finding the CPython API at run time; see python_api.h. */
#define _GNU_SOURCE
#include "python_api.h"

#include <dlfcn.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <unistd.h>

static PythonApi api;
static int loaded = 0;
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

#define FIND(name)                                                        \
    do {                                                                  \
        *(void **)(&api.name) = dlsym(library, #name);                    \
        if (!api.name) {                                                  \
            snprintf(why, why_size, "Python C-API function %s not found", #name); \
            return 0;                                                     \
        }                                                                 \
    } while (0)

static int find_all(void *library, char *why, size_t why_size)
{
    FIND(Py_IsInitialized);
    FIND(Py_InitializeEx);
    FIND(PyEval_SaveThread);
    FIND(PyGILState_Ensure);
    FIND(PyGILState_Release);
    FIND(PyImport_ImportModule);
    FIND(PyObject_GetAttrString);
    FIND(PyObject_CallObject);
    FIND(PyObject_Str);
    FIND(Py_DecRef);
    FIND(PyTuple_New);
    FIND(PyTuple_SetItem);
    FIND(PyTuple_GetItem);
    FIND(PyTuple_Size);
    FIND(PyBytes_FromStringAndSize);
    FIND(PyBytes_AsStringAndSize);
    FIND(PyUnicode_DecodeUTF8);
    FIND(PyUnicode_DecodeFSDefault);
    FIND(PyUnicode_AsUTF8);
    FIND(PyLong_FromLong);
    FIND(PyLong_AsLong);
    FIND(PyFloat_FromDouble);
    FIND(PySys_GetObject);
    FIND(PyList_Insert);
    FIND(PySequence_Contains);
    FIND(PyErr_Occurred);
    FIND(PyErr_Fetch);
    FIND(PyErr_Restore);
    FIND(PyErr_Clear);
    return 1;
}

/* An interpreter started here would guess its home from the importer's executable and
 * could pick up another Python's standard library: it gets the recorded one. */
static void set_home(void *library, const char *home)
{
    void *(*decode)(const char *, size_t *) = (void *(*)(const char *, size_t *))dlsym(library, "Py_DecodeLocale");
    void (*set)(const void *) = (void (*)(const void *))dlsym(library, "Py_SetPythonHome");
    void *wide = decode && home && *home && !getenv("PYTHONHOME") ? decode(home, NULL) : NULL;
    if (set && wide)
        set(wide); /* kept for the process's lifetime, as Python requires */
}

/* Copies of this binary loaded side by side (two armrobot FMUs, or one FMU unpacked twice)
 * each have their own statics: starting the interpreter is serialised across them by a
 * lock on the libpython file they share (flock locks conflict between opens). */
static int lock_file(const char *path)
{
    int fd = path && *path ? open(path, O_RDONLY | O_CLOEXEC) : -1;
    if (fd >= 0)
        flock(fd, LOCK_EX);
    return fd;
}

static void unlock_file(int fd)
{
    if (fd >= 0) {
        flock(fd, LOCK_UN);
        close(fd);
    }
}

const PythonApi *python_api(const char *libpython, const char *home, char *why, size_t why_size)
{
    pthread_mutex_lock(&lock);
    if (!loaded) {
        int fd = lock_file(libpython);
        void *library = RTLD_DEFAULT;
        /* the importer's own interpreter first: a second one in the process would be fatal */
        if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") && find_all(RTLD_DEFAULT, why, why_size)) {
            loaded = 1;
        } else if (libpython && *libpython) {
            library = dlopen(libpython, RTLD_NOW | RTLD_GLOBAL);
            if (!library)
                snprintf(why, why_size, "no Python in this process and %s cannot be loaded: %s", libpython,
                         dlerror());
            else if (find_all(library, why, why_size))
                loaded = 1;
            else
                dlclose(library);
        } else {
            snprintf(why, why_size, "no Python in this process and no libpython recorded in the FMU");
        }
        if (loaded && !api.Py_IsInitialized()) {
            set_home(library, home);
            api.Py_InitializeEx(0);   /* no signal handlers: they belong to the importer */
            api.PyEval_SaveThread();  /* every call takes the GIL with PyGILState_Ensure */
        }
        unlock_file(fd);
    }
    pthread_mutex_unlock(&lock);
    return loaded ? &api : NULL;
}
