/*
 * cpython.c -- the Python C API, resolved at run time from the process (FMI-version neutral;
 * shim.h): one binary for CPython 3.8 .. 3.13, linked to no libpython (pythonfmu's library links
 * none either).  Public functions only.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>

#include "shim.h"

struct ftm_cpython ftm_py;
static int py_state = 0; /* 0 unresolved, 1 available, -1 unavailable */
static char py_missing[64];

int ftm_py_resolve(void)
{
    if (py_state) return py_state > 0;
#define PYSYM(field, name) \
    if (!(*(void**)&ftm_py.field = dlsym(RTLD_DEFAULT, name))) return snprintf(py_missing, sizeof py_missing, "%s", name), (py_state = -1), 0
    PYSYM(GILState_Ensure, "PyGILState_Ensure");
    PYSYM(GILState_Release, "PyGILState_Release");
    PYSYM(IncRef, "Py_IncRef");
    PYSYM(DecRef, "Py_DecRef");
    PYSYM(ImportModule, "PyImport_ImportModule");
    PYSYM(GetAttrString, "PyObject_GetAttrString");
    PYSYM(CallFunctionObjArgs, "PyObject_CallFunctionObjArgs");
    PYSYM(TupleNew, "PyTuple_New");
    PYSYM(TupleSetItem, "PyTuple_SetItem");
    PYSYM(LongFromUnsignedLong, "PyLong_FromUnsignedLong");
    PYSYM(LongAsLong, "PyLong_AsLong");
    PYSYM(FloatFromDouble, "PyFloat_FromDouble");
    PYSYM(FloatAsDouble, "PyFloat_AsDouble");
    PYSYM(ListSize, "PyList_Size");
    PYSYM(BytesAsString, "PyBytes_AsString");
    PYSYM(BytesSize, "PyBytes_Size");
    PYSYM(ListGetItem, "PyList_GetItem");
    PYSYM(ObjectSize, "PyObject_Size");
    PYSYM(SequenceGetItem, "PySequence_GetItem");
    PYSYM(SequenceDelSlice, "PySequence_DelSlice");
    PYSYM(ObjectIsTrue, "PyObject_IsTrue");
    PYSYM(ObjectStr, "PyObject_Str");
    PYSYM(UnicodeAsUTF8, "PyUnicode_AsUTF8");
    PYSYM(ErrOccurred, "PyErr_Occurred");
    PYSYM(ErrClear, "PyErr_Clear");
    PYSYM(GILState_GetThisThreadState, "PyGILState_GetThisThreadState");
    PYSYM(EvalSaveThread, "PyEval_SaveThread");
    PYSYM(ListSetItem, "PyList_SetItem");
    PYSYM(ObjectSetAttr, "PyObject_SetAttr");
    PYSYM(UnicodeFromString, "PyUnicode_FromString");
    PYSYM(BuildValue, "Py_BuildValue");
    PYSYM(BoolFromLong, "PyBool_FromLong");
    PYSYM(CallMethod, "PyObject_CallMethod");
    PYSYM(CallFunction, "PyObject_CallFunction");
    PYSYM(TupleGetItem, "PyTuple_GetItem");
    PYSYM(LongFromLong, "PyLong_FromLong");
    PYSYM(BytesFromStringAndSize, "PyBytes_FromStringAndSize");
    PYSYM(RunSimpleString, "PyRun_SimpleString");
    *(void**)&ftm_py.ErrGetRaisedException = dlsym(RTLD_DEFAULT, "PyErr_GetRaisedException");
    if (!ftm_py.ErrGetRaisedException) PYSYM(ErrFetch, "PyErr_Fetch");
#undef PYSYM
    /* None and True, kept for good (they are never freed): the public way to the same objects */
    int g = ftm_py.GILState_Ensure();
    ftm_py.None = ftm_py.BuildValue("");
    ftm_py.True = ftm_py.BoolFromLong(1);
    ftm_py.GILState_Release(g);
    if (!ftm_py.None || !ftm_py.True) return snprintf(py_missing, sizeof py_missing, "None or True"), (py_state = -1), 0;
    py_state = 1;
    return 1;
}

const char* ftm_py_missing(void) { return py_missing; }

/* The GIL for a call that comes back often (the fast path).  A host thread that Python does not
   know (a non-Python host) gets a Python thread state once and keeps it: otherwise every
   PyGILState_Ensure / Release pair
   creates and deletes one, with its frame stack mapped and unmapped (measured with perf: a C host
   spent most of its time in page faults and munmap). */
int ftm_py_gil(void)
{
    static __thread int kept = 0;
    if (!kept) {
        kept = 1;
        if (!ftm_py.GILState_GetThisThreadState()) {
            ftm_py.GILState_Ensure();   /* the thread state that stays (never released) ... */
            ftm_py.EvalSaveThread();    /* ... without holding the GIL */
        }
    }
    return ftm_py.GILState_Ensure();
}
