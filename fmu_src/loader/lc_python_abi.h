/* The part of CPython's stable ABI (the limited API of CPython 3.9, PEP 384/652) the loader
 * calls, as a table of function pointers filled with dlsym at run time: nothing is linked
 * against libpython and no Python.h is needed, so one binary works with any CPython 3.9 or
 * newer (tested with 3.9 to 3.13).  The only layouts used are the opaque PyObject pointer,
 * Py_ssize_t and the values of PyGILState_STATE, all fixed by the stable ABI.
 *
 * Part of lc_loader.c (included once). */
#ifndef LC_PYTHON_ABI_H
#define LC_PYTHON_ABI_H

#include <stddef.h>
#include <stdint.h>
#include <wchar.h>

typedef struct _object PyObject;
typedef struct _ts PyThreadState;
typedef intptr_t Py_ssize_t; /* ssize_t on POSIX, the same width on Windows */
typedef int PyGILState_STATE;
#define LC_GIL_UNLOCKED 1    /* PyGILState_UNLOCKED */

/* X(return type, name, parameters): every function of the table */
#define LC_PY_FUNCTIONS(X)                                                                              \
    X(int, Py_IsInitialized, (void))                                                                    \
    X(const char *, Py_GetVersion, (void))                                                              \
    X(void, Py_InitializeEx, (int))                                                                     \
    X(wchar_t *, Py_DecodeLocale, (const char *, size_t *))                                             \
    X(PyThreadState *, PyEval_SaveThread, (void))                                                       \
    X(PyGILState_STATE, PyGILState_Ensure, (void))                                                      \
    X(void, PyGILState_Release, (PyGILState_STATE))                                                     \
    X(PyThreadState *, PyGILState_GetThisThreadState, (void))                                           \
    X(PyObject *, PyImport_ImportModule, (const char *))                                                \
    X(PyObject *, PySys_GetObject, (const char *))                                                      \
    X(int, PySys_SetObject, (const char *, PyObject *))                                                 \
    X(PyObject *, PyObject_GetAttrString, (PyObject *, const char *))                                   \
    X(PyObject *, PyObject_CallObject, (PyObject *, PyObject *))                                        \
    X(PyObject *, PyObject_Call, (PyObject *, PyObject *, PyObject *))                                  \
    X(int, PyObject_IsTrue, (PyObject *))                                                               \
    X(PyObject *, PyObject_Repr, (PyObject *))                                                          \
    X(PyObject *, PyUnicode_FromString, (const char *))                                                 \
    X(PyObject *, PyUnicode_AsUTF8String, (PyObject *))                                                 \
    X(char *, PyBytes_AsString, (PyObject *))                                                           \
    X(Py_ssize_t, PyBytes_Size, (PyObject *))                                                           \
    X(PyObject *, PyBytes_FromStringAndSize, (const char *, Py_ssize_t))                                \
    X(PyObject *, PyMemoryView_FromMemory, (char *, Py_ssize_t, int))                                   \
    X(PyObject *, PyFloat_FromDouble, (double))                                                         \
    X(double, PyFloat_AsDouble, (PyObject *))                                                           \
    X(PyObject *, PyLong_FromLong, (long))                                                              \
    X(PyObject *, PyLong_FromUnsignedLong, (unsigned long))                                             \
    X(long, PyLong_AsLong, (PyObject *))                                                                \
    X(PyObject *, PyBool_FromLong, (long))                                                              \
    X(PyObject *, PyList_New, (Py_ssize_t))                                                             \
    X(Py_ssize_t, PyList_Size, (PyObject *))                                                            \
    X(PyObject *, PyList_GetItem, (PyObject *, Py_ssize_t))                                             \
    X(int, PyList_SetItem, (PyObject *, Py_ssize_t, PyObject *))                                        \
    X(int, PyList_SetSlice, (PyObject *, Py_ssize_t, Py_ssize_t, PyObject *))                           \
    X(int, PyList_Insert, (PyObject *, Py_ssize_t, PyObject *))                                         \
    X(PyObject *, PyTuple_New, (Py_ssize_t))                                                            \
    X(int, PyTuple_SetItem, (PyObject *, Py_ssize_t, PyObject *))                                       \
    X(Py_ssize_t, PyTuple_Size, (PyObject *))                                                           \
    X(PyObject *, PyTuple_GetItem, (PyObject *, Py_ssize_t))                                            \
    X(PyObject *, PyDict_New, (void))                                                                   \
    X(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *))                                \
    X(int, PyDict_Next, (PyObject *, Py_ssize_t *, PyObject **, PyObject **))                           \
    X(PyObject *, PyModule_GetDict, (PyObject *))                                                       \
    X(PyObject *, PyErr_Occurred, (void))                                                               \
    X(void, PyErr_Clear, (void))                                                                        \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **))                                       \
    X(void, PyErr_Restore, (PyObject *, PyObject *, PyObject *))                                        \
    X(void, Py_IncRef, (PyObject *))                                                                    \
    X(void, Py_DecRef, (PyObject *))

#define LC_PY_FIELD(ret, name, params) ret(*name) params;
static struct {
    int resolved; /* 1: every function and Py_None resolved */
    int loaded;   /* 1: and the interpreter is started and checked (set last: python_gone reads it) */
    LC_PY_FUNCTIONS(LC_PY_FIELD)
    PyObject *none;                              /* _Py_NoneStruct */
    void (*Py_SetPythonHome)(const wchar_t *);   /* optional: deprecated since 3.11 */
    void (*Py_SetProgramName)(const wchar_t *);  /* optional */
    int (*finalizing)(void);                     /* optional: Py_IsFinalizing (3.13), _Py_IsFinalizing (3.9-3.12) */
    /* optional, the pre-initialization flags (global variables, deprecated since 3.12 but read by
     * Py_InitializeEx in 3.9-3.13; the limited API has no PyConfig) */
    int *isolated_flag, *ignore_environment_flag, *no_user_site_flag, *dont_write_bytecode_flag;
} py;
#undef LC_PY_FIELD

/* Fill the table from `lookup` (the process's symbols, or a libpython just loaded); returns
 * NULL, or the name of the first symbol missing. */
static const char *py_load_api(void *(*lookup)(void *, const char *), void *handle)
{
    if (py.resolved) return NULL;
#define LC_PY_GET(ret, name, params)                                                                    \
    *(void **)(&py.name) = lookup(handle, #name);                                                       \
    if (!py.name) return #name;
    LC_PY_FUNCTIONS(LC_PY_GET)
#undef LC_PY_GET
    py.none = lookup(handle, "_Py_NoneStruct");
    if (!py.none) return "_Py_NoneStruct";
    *(void **)(&py.Py_SetPythonHome) = lookup(handle, "Py_SetPythonHome");
    *(void **)(&py.Py_SetProgramName) = lookup(handle, "Py_SetProgramName");
    *(void **)(&py.finalizing) = lookup(handle, "Py_IsFinalizing");
    if (!py.finalizing) *(void **)(&py.finalizing) = lookup(handle, "_Py_IsFinalizing");
    py.isolated_flag = lookup(handle, "Py_IsolatedFlag");
    py.ignore_environment_flag = lookup(handle, "Py_IgnoreEnvironmentFlag");
    py.no_user_site_flag = lookup(handle, "Py_NoUserSiteDirectory");
    py.dont_write_bytecode_flag = lookup(handle, "Py_DontWriteBytecodeFlag");
    py.resolved = 1;
    return NULL;
}

static void py_xdecref(PyObject *o)
{
    if (o) py.Py_DecRef(o);
}

/* The UTF-8 text of a str object into out (the empty string if it is not one). */
static void py_text(PyObject *s, char *out, size_t n)
{
    PyObject *b = s ? py.PyUnicode_AsUTF8String(s) : NULL;
    const char *t = b ? py.PyBytes_AsString(b) : NULL;
    snprintf(out, n, "%s", t ? t : "");
    py_xdecref(b);
    if (!t && py.PyErr_Occurred()) py.PyErr_Clear();
}

#endif
