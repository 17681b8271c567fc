/*
 * shim.h -- the one header of ftmanip's status shim: one shared library per FMU, built by setup.py
 * from the C files of this folder, each with one job:
 *
 *   fmi2_status_shim.c  the FMI 2.0 front end: every fmi2 function forwarded to pythonfmu's library,
 *                       the status merged with the worst one the Python side logged; the
 *                       instantiation checks
 *   fmi2_fast_path.c    fmi2GetReal / fmi2SetReal / fmi2DoStep straight to the Python slave (the
 *                       native contract with ftmanip.fmi.handover)
 *   logger.c            the logger core: the worst status of a call, messages escaped for importers
 *   python_runtime.c    a Python for hosts that have none, started and ended on a thread of its own
 *   loader.c            the wrapped library loaded once per process (ELF build id), the modules of
 *                       gone FMUs dropped, the exit order
 *   cpython.c           the CPython functions, resolved at run time from the process
 *
 * Files named fmiN_*.c belong to FMI N.0; the others know no FMI version.  The FMI 2.0 library is
 * the fmi2_*.c files and the neutral ones (setup.py); a front end for another FMI version
 * (fmi3_*.c, the FMI 3.0 front end: its private header fmi3_front.h says which file does what)
 * reuses the neutral files and the first part of this header.  The FMI 2.0 part below
 * is seen by files that include fmi2Functions.h before this header.  Only the FMI functions are
 * exported (-fvisibility=hidden): what is declared here stays inside the library.
 */
#ifndef FTMANIP_SHIM_H
#define FTMANIP_SHIM_H

#include <stddef.h>

/* The native contract this C code keeps with the Python side (ftmanip.fmi.handover lists it).  The
   build passes the Python side's number; the two must agree, so a change of either side that the
   other does not follow stops the build. */
#define FTM_CONTRACT 2
#ifndef FTMANIP_NATIVE_CONTRACT
#error "FTMANIP_NATIVE_CONTRACT (ftmanip.fmi.handover.NATIVE_CONTRACT) must be given by the build"
#elif FTMANIP_NATIVE_CONTRACT != FTM_CONTRACT
#error "ftmanip.fmi.handover.NATIVE_CONTRACT is not the contract this C code keeps (FTM_CONTRACT in shim.h)"
#endif

#define FTM_EXPORT __attribute__((visibility("default"))) /* not FMI: the FMI headers export those */

/* ------------------------------------------------------------------ FMI-version neutral */

/* logger.c: the worst status seen while one call runs (statuses ordered as FMI 2.0 and 3.0 order
   them: OK < Warning < Discard < Error < Fatal), and messages made safe for importers that treat
   them as printf formats. */
typedef struct { int worst; } ftm_call_log;
static inline void ftm_call_begin(ftm_call_log* log) { log->worst = 0; }
static inline void ftm_call_note(ftm_call_log* log, int status) { if (status > log->worst) log->worst = status; }
/* What a call returns: its own status, raised to the worst one logged during it (that part capped
   at cap, the Error status: a logged Fatal does not end the instance). */
static inline int ftm_call_status(const ftm_call_log* log, int status, int cap)
{
    int w = log->worst > cap ? cap : log->worst;
    return status >= w ? status : w;
}
char* ftm_escaped(const char* message);                          /* malloc'd, '%' doubled; NULL: no memory */
void ftm_escape_into(char* out, size_t size, const char* message); /* the same into out, truncated */

/* python_runtime.c: a Python in the process.  1 if one runs (the host's, or one started here on a
   thread of its own in a host without any); else 0 and ftm_python_error() says why, in one line. */
int ftm_ensure_python(void);
const char* ftm_python_error(void); /* "" when there was no failure */
void ftm_stop_python(void);         /* at exit, after the wrapped library let go of Python */

/* loader.c: the wrapped library (file, beside this shim's own file), loaded at the first call once
   Python runs, and the same copy for every FMU in the process that ships the same binary (its GNU
   build id).  NULL if Python or the library cannot be loaded (ftm_python_error() or dlerror()).
   ftm_forget_stale_modules: before an instantiation, drop the Python modules of FMUs whose
   unpacked folders are gone. */
void* ftm_wrapped_library(const char* file);
void ftm_forget_stale_modules(void);

/* cpython.c: the CPython functions used, resolved at run time from the process (one binary for
   CPython 3.8 .. 3.13, linked to no libpython), public C API only. */
typedef void PyObject; /* opaque: only functions of the C API are used */
struct ftm_cpython {
    int (*GILState_Ensure)(void);
    void (*GILState_Release)(int);
    void (*IncRef)(PyObject*);
    void (*DecRef)(PyObject*);
    PyObject* (*ImportModule)(const char*);
    PyObject* (*GetAttrString)(PyObject*, const char*);
    PyObject* (*CallFunctionObjArgs)(PyObject*, ...);
    PyObject* (*TupleNew)(ptrdiff_t);
    int (*TupleSetItem)(PyObject*, ptrdiff_t, PyObject*);
    PyObject* (*LongFromUnsignedLong)(unsigned long);
    long (*LongAsLong)(PyObject*);
    PyObject* (*FloatFromDouble)(double);
    double (*FloatAsDouble)(PyObject*);
    ptrdiff_t (*ListSize)(PyObject*);
    char* (*BytesAsString)(PyObject*);
    ptrdiff_t (*BytesSize)(PyObject*);
    PyObject* (*ListGetItem)(PyObject*, ptrdiff_t);
    ptrdiff_t (*ObjectSize)(PyObject*);
    PyObject* (*SequenceGetItem)(PyObject*, ptrdiff_t);
    int (*SequenceDelSlice)(PyObject*, ptrdiff_t, ptrdiff_t);
    int (*ObjectIsTrue)(PyObject*);
    PyObject* (*ObjectStr)(PyObject*);
    const char* (*UnicodeAsUTF8)(PyObject*);
    PyObject* (*ErrOccurred)(void);
    PyObject* (*ErrGetRaisedException)(void);            /* 3.12+; else ErrFetch (deprecated there) */
    void (*ErrFetch)(PyObject**, PyObject**, PyObject**);
    void (*ErrClear)(void);
    PyObject* (*BuildValue)(const char*, ...);
    PyObject* (*BoolFromLong)(long);
    PyObject* None;                                      /* from public calls, not _Py_NoneStruct */
    PyObject* True;
    void* (*GILState_GetThisThreadState)(void);
    void* (*EvalSaveThread)(void);
    int (*ListSetItem)(PyObject*, ptrdiff_t, PyObject*);
    int (*ObjectSetAttr)(PyObject*, PyObject*, PyObject*);
    PyObject* (*UnicodeFromString)(const char*);
    /* used by the FMI 3.0 front end (fmi3_*.c) */
    PyObject* (*CallMethod)(PyObject*, const char*, const char*, ...);
    PyObject* (*CallFunction)(PyObject*, const char*, ...);
    PyObject* (*TupleGetItem)(PyObject*, ptrdiff_t);
    PyObject* (*LongFromLong)(long);
    PyObject* (*BytesFromStringAndSize)(const char*, ptrdiff_t);
    int (*RunSimpleString)(const char*);
};
extern struct ftm_cpython ftm_py;
int ftm_py_resolve(void);          /* 1 once ftm_py is complete; 0: ftm_py_missing() names what lacks */
const char* ftm_py_missing(void);
int ftm_py_gil(void);              /* PyGILState_Ensure for a call that comes back often (see cpython.c) */

/* ------------------------------------------------------------------------------ FMI 2.0 */
#ifdef fmi2Functions_h

#define FTM2_WRAPPED_LIBRARY "pythonfmu-export.so" /* pythonfmu 0.7.0's, beside this shim */

typedef struct {
    fmi2Component real;
    unsigned long long magic;     /* FTM2_LIVE while the instance exists: catches NULL, freed and foreign pointers */
    fmi2CallbackFunctions user;   /* importer's callbacks */
    fmi2CallbackFunctions mine;   /* callbacks handed to pythonfmu (must outlive the instance) */
    int user_logging;
    ftm_call_log log;             /* the worst status logged during the current call */
    char* name;                   /* instance name (for the messages of the fast path) */
    PyObject* get_real;           /* fast path: bound methods of the Python slave and its log queue */
    PyObject* set_real;
    PyObject* do_step;
    PyObject* queue;
    PyObject* get_span;           /* optional: the same for consecutive value references */
    PyObject* set_span;
    PyObject* values;             /* optional: the slave's value list (never rebound) and ... */
    PyObject* direct;             /* ... bytes: which value references to read, then to write, in it */
    const char* direct_mask;
    size_t direct_len;
    PyObject* slave;              /* optional: for stores straight into values (Real inputs) */
    PyObject* stale_name;         /* "outputs_stale", set to True after such a store if computed */
    const char* set_mask;
    size_t set_len;
    int computed;                 /* the slave's has_computed_outputs */
    int stepped;                  /* fmi2LastSuccessfulTime and fmi2Terminated, kept by the shim for */
    double last_time;             /* both paths (fast doSteps never pass pythonfmu's wrapper, which */
    int terminated;               /* kept its own): the end of the last OK step; a step discarded */
} Shim;

/* A host that calls with NULL or with an instance it freed gets fmi2Error, not a crash, wherever
   that can be seen: the instance's marker is cleared before its memory is freed (a freed block that
   was reused by another instance cannot be told apart). */
#define FTM2_LIVE 0x66746d616e697021ULL
#define LIVE(c) ((c) && ((Shim*)(c))->magic == FTM2_LIVE)

/* A call's status merged with the worst one logged during it (capped at fmi2Error). */
static inline fmi2Status ftm2_merge(Shim* s, fmi2Status st)
{
    return (fmi2Status)ftm_call_status(&s->log, (int)st, (int)fmi2Error);
}

/* fmi2_status_shim.c: the logger pythonfmu and the fast path log through (records the status,
   forwards errors always, the rest when the importer enabled logging). */
void ftm2_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                 fmi2String message, ...);

/* fmi2_fast_path.c */
int ftm2_fast_attach(Shim* s, char* why, size_t nwhy); /* take the new slave; 0 with why: refuse it */
void ftm2_fast_drop(Shim* s);
fmi2Status ftm2_fast_get_real(Shim* s, const fmi2ValueReference vr[], size_t n, fmi2Real v[]);
fmi2Status ftm2_fast_set_real(Shim* s, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]);
fmi2Status ftm2_fast_do_step(Shim* s, fmi2Real t, fmi2Real h);

#endif /* fmi2Functions_h */
#endif /* FTMANIP_SHIM_H */
