/* The CPython C-API functions the FMU binary calls, looked up at run time.
 *
 * The binary links no libpython: inside a Python process (fmpy, libcosimpy, ...) it uses
 * that process's own interpreter, whatever its 3.x version; in any other importer it
 * loads the libpython named in the FMU's resources. Only functions of the stable ABI
 * are used, so that one binary serves every Python 3.10+.
 */
#ifndef ARMROBOT_PYTHON_API_H
#define ARMROBOT_PYTHON_API_H

#include <stddef.h>
#include <sys/types.h>

typedef struct _object PyObject;
typedef ssize_t Py_ssize_t;
typedef int PyGILState_STATE; /* an enum in CPython: int-sized */
typedef struct _ts PyThreadState;

typedef struct {
    int (*Py_IsInitialized)(void);
    void (*Py_InitializeEx)(int);
    PyThreadState *(*PyEval_SaveThread)(void);
    PyGILState_STATE (*PyGILState_Ensure)(void);
    void (*PyGILState_Release)(PyGILState_STATE);
    PyObject *(*PyImport_ImportModule)(const char *);
    PyObject *(*PyObject_GetAttrString)(PyObject *, const char *);
    PyObject *(*PyObject_CallObject)(PyObject *, PyObject *);
    PyObject *(*PyObject_Str)(PyObject *);
    void (*Py_DecRef)(PyObject *);
    PyObject *(*PyTuple_New)(Py_ssize_t);
    int (*PyTuple_SetItem)(PyObject *, Py_ssize_t, PyObject *);
    PyObject *(*PyTuple_GetItem)(PyObject *, Py_ssize_t);
    Py_ssize_t (*PyTuple_Size)(PyObject *);
    PyObject *(*PyBytes_FromStringAndSize)(const char *, Py_ssize_t);
    int (*PyBytes_AsStringAndSize)(PyObject *, char **, Py_ssize_t *);
    PyObject *(*PyUnicode_DecodeUTF8)(const char *, Py_ssize_t, const char *);
    PyObject *(*PyUnicode_DecodeFSDefault)(const char *);
    const char *(*PyUnicode_AsUTF8)(PyObject *);
    PyObject *(*PyLong_FromLong)(long);
    long (*PyLong_AsLong)(PyObject *);
    PyObject *(*PyFloat_FromDouble)(double);
    PyObject *(*PySys_GetObject)(const char *);
    int (*PyList_Insert)(PyObject *, Py_ssize_t, PyObject *);
    int (*PySequence_Contains)(PyObject *, PyObject *);
    PyObject *(*PyErr_Occurred)(void);
    void (*PyErr_Fetch)(PyObject **, PyObject **, PyObject **);
    void (*PyErr_Restore)(PyObject *, PyObject *, PyObject *);
    void (*PyErr_Clear)(void);
} PythonApi;

/* The API, loaded once per process (thread-safe); NULL and a reason in `why` if no
 * Python can be found. Without a Python in the process, `libpython` (may be NULL) is
 * loaded and started with `home` as its PYTHONHOME unless that variable is set. */
const PythonApi *python_api(const char *libpython, const char *home, char *why, size_t why_size);

#endif
