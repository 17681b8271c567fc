/*
 * fmi3_front.h -- the private header of the FMI 3.0 front end (the fmi3_*.c files, one library with
 * the shim's FMI-version neutral files: setup.py, shim_sources(fmi=3)).  Each file holds one part
 * of the FMI 3.0 co-simulation API of ftmanip's FMUs (their FMI 3.0 editions):
 *
 *   fmi3_front.c        instances: instantiation, the life cycle, doStep; how a call logs, merges
 *                       its status and forwards the messages the slave queued
 *   fmi3_values.c       the typed get / set functions, with the Float64 fast path
 *   fmi3_state.c        the FMU state: get, set, free, serialize, deserialize
 *   fmi3_unsupported.c  what this FMU does not declare it can do: model exchange, scheduled
 *                       execution, event mode, clocks, derivatives, configuration mode
 *
 * Why: the FMI 3.0 edition of an FMU runs the same Python slave as its FMI 2.0 edition (an FtSlave:
 * the same checks, statuses, messages and numbers), so this library implements the FMI 3.0 C API
 * itself and calls that slave through ftmanip.fmi.fmi3.Instance, which expands the array value
 * references into the slave's rows.  No pythonfmu3 and no numpy: nothing but the CPython C API,
 * resolved at run time from the process (a Python host's interpreter, or one started for a host
 * without Python).  That part is the status shim's own FMI-version neutral code (shim.h:
 * python_runtime.c, cpython.c, logger.c, loader.c), linked into this library.
 *
 * Statuses are chosen as in the FMI 2.0 shim: a call returns the worst status of the messages the
 * slave logged during it (capped at fmi3Error), or worse if the call itself failed.  Messages of
 * status >= fmi3Error always reach the importer's logger, the others when logging is on.
 *
 * The contract with the Python side is ftmanip.fmi.fmi3.FMI3_CONTRACT (FTMANIP_FMI3_CONTRACT here).
 *
 * Only the FMI 3.0 functions are exported: what this header declares is hidden inside the library
 * (FTM3_INTERNAL, besides the build's -fvisibility=hidden).
 */
#ifndef FTMANIP_FMI3_FRONT_H
#define FTMANIP_FMI3_FRONT_H

#include <stddef.h>

#include "fmi3Functions.h" /* the official FMI 3.0 headers (the build passes fmpy's c-code folder) */

#ifndef FTMANIP_FMI3_CONTRACT
#error "FTMANIP_FMI3_CONTRACT (ftmanip.fmi.fmi3.FMI3_CONTRACT) must be given by the build"
#endif

#include "shim.h" /* the shim's FMI-version neutral pieces: Python start-up, CPython functions, logger */

#define py ftm_py
#define gil ftm_py_gil

#define FTM3_INTERNAL __attribute__((visibility("hidden")))

/* ------------------------------------------------------------------------------ instances */
#define LIVE_MAGIC 0x66746d616e693321ULL

typedef struct {
    unsigned long long magic;
    char* name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    int logging;
    ftm_call_log log;     /* the worst status logged during the current call */
    PyObject* inst;       /* ftmanip.fmi.fmi3.Instance */
    PyObject* values;     /* the slave's value list */
    PyObject* slave;
    PyObject* queue;
    PyObject* step;
    PyObject* get_span;   /* the slave's get_span / set_span (handover contract): one block of rows */
    PyObject* set_span;
    PyObject* direct;     /* bytes 2n */
    PyObject* sizes;      /* bytes n + 1 */
    PyObject* dirty_name;
    const unsigned char* get_mask;
    const unsigned char* set_mask;
    const unsigned char* size_of;
    size_t n;
    int has_ft;
    char** strings;       /* fmi3GetString's results, valid until the next call */
    size_t n_strings;
} Inst;

#define LIVE(c) ((c) && ((Inst*)(c))->magic == LIVE_MAGIC)

/* fmi3_front.c: a message of the instance at status (printf format; logged as the slave's are). */
FTM3_INTERNAL void ftm3_logf(Inst* s, fmi3Status status, const char* fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* A message to the importer's logger before there is an instance (category logStatusError). */
FTM3_INTERNAL void ftm3_log_plain(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, fmi3Status st,
                                  const char* msg);
/* A Python exception where none should be (the Python side catches everything): logged, fmi3Error. */
FTM3_INTERNAL void ftm3_py_failure(Inst* s, const char* call);
/* Forward the messages the slave queued, with FMI 3.0 names (Instance.drain). */
FTM3_INTERNAL void ftm3_flush(Inst* s);
/* inst.<method>(args) for its effect (statuses come from the messages): res is the call's result. */
FTM3_INTERNAL fmi3Status ftm3_call_void(Inst* s, const char* call, PyObject* res);

/* A call's status merged with the worst one logged during it (capped at fmi3Error). */
static inline fmi3Status ftm3_merge(Inst* s, fmi3Status st)
{
    return (fmi3Status)ftm_call_status(&s->log, (int)st, fmi3Error);
}

/* Every call on an instance: ENTER(c, "fmi3Name") checks it, takes the GIL and starts the call's
   log (s, st and call_ in scope); LEAVE() forwards the messages and returns the merged status. */
#define ENTER(c, call)                                              \
    if (!LIVE(c)) return fmi3Error;                                 \
    Inst* s = (Inst*)(c);                                           \
    int g_ = gil();                                                 \
    ftm_call_begin(&s->log);                                        \
    fmi3Status st = fmi3OK;                                         \
    const char* call_ = call;                                       \
    (void)call_
#define LEAVE()                                                     \
    ftm3_flush(s);                                                  \
    py.GILState_Release(g_);                                        \
    return ftm3_merge(s, st)

#endif /* FTMANIP_FMI3_FRONT_H */
