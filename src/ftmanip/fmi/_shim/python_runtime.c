/*
 * python_runtime.c -- a Python runtime for hosts that have none (FMI-version neutral; shim.h).
 *
 * fmusim, the FMI Compliance Checker, OMSimulator, Simulink, Dymola: pythonfmu's library needs the
 * CPython API in the process but links no libpython, since in a Python host (fmpy, libcosimpy,
 * ecospy) it uses the host's interpreter.  So if the process has no Python, load one with
 * RTLD_GLOBAL before pythonfmu's library: $FTMANIP_LIBPYTHON if set, else the libpython the FMU was
 * built with, else the first libpython3.N.so.1.0 the dynamic loader finds, N = 13 down to 8.  A
 * process that has a Python keeps it: no second libpython is ever loaded into it.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "shim.h"

#ifndef FTMANIP_BUILT_LIBPYTHON
#define FTMANIP_BUILT_LIBPYTHON ""
#endif
#define FTMANIP_MIN_PYTHON_MINOR 8
static char python_error[1024];

/* The interpreter this shim starts in a host without Python.  pythonfmu would call Py_Initialize,
   which ends the process (abort) when the installation is unusable (PYTHONHOME pointing nowhere, a
   stdlib missing); Py_InitializeFromConfig returns that as a status instead, so it becomes an FMI
   error.  pythonfmu then finds Python initialised and leaves it alone.  As pythonfmu did, the
   interpreter lives in a thread of its own, so that Py_FinalizeEx at exit runs in the thread that
   initialised it whatever thread the host exits from. */
typedef struct { int type; const char* func; const char* err_msg; int exitcode; } PyStatus_; /* 3.8 .. 3.13 */
static struct {
    pthread_t thread;
    pthread_mutex_t mutex;
    pthread_cond_t cond;
    int state;          /* 0 starting, 1 running, 2 finalize requested, -1 failed */
    char error[512];
} owner = {.mutex = PTHREAD_MUTEX_INITIALIZER, .cond = PTHREAD_COND_INITIALIZER};

static void owner_set(int state)
{
    pthread_mutex_lock(&owner.mutex);
    owner.state = state;
    pthread_cond_broadcast(&owner.cond);
    pthread_mutex_unlock(&owner.mutex);
}

static void* owner_main(void* libpython)
{
    void (*init_config)(void*) = (void (*)(void*))dlsym(libpython, "PyConfig_InitPythonConfig");
    void (*clear_config)(void*) = (void (*)(void*))dlsym(libpython, "PyConfig_Clear");
    PyStatus_ (*init)(const void*) = (PyStatus_ (*)(const void*))dlsym(libpython, "Py_InitializeFromConfig");
    int (*failed)(PyStatus_) = (int (*)(PyStatus_))dlsym(libpython, "PyStatus_Exception");
    void* (*save)(void) = (void* (*)(void))dlsym(libpython, "PyEval_SaveThread");
    void (*restore)(void*) = (void (*)(void*))dlsym(libpython, "PyEval_RestoreThread");
    int (*finalize)(void) = (int (*)(void))dlsym(libpython, "Py_FinalizeEx");
    if (!init_config || !clear_config || !init || !failed || !save || !restore || !finalize) {
        snprintf(owner.error, sizeof owner.error, "its initialisation API (PyConfig) is missing");
        owner_set(-1);
        return NULL;
    }
    void* config = calloc(1, 16384); /* PyConfig is opaque here; it is under 1 KiB in 3.8 .. 3.13 */
    if (!config) {
        snprintf(owner.error, sizeof owner.error, "out of memory");
        owner_set(-1);
        return NULL;
    }
    init_config(config); /* what Py_Initialize uses: the environment (PYTHONHOME, PYTHONPATH, ...) */
    PyStatus_ st = init(config);
    clear_config(config);
    free(config);
    if (failed(st)) {
        snprintf(owner.error, sizeof owner.error, "%s%s%s", st.func ? st.func : "", st.func ? ": " : "",
                 st.err_msg ? st.err_msg : (st.type == 2 ? "it exited" : "unknown error"));
        owner_set(-1);
        return NULL;
    }
    /* threading's main thread is this one (the thread that finalizes), not the host thread that
       happens to import threading first: else threading's shutdown in Py_FinalizeEx waits for
       that host thread, which keeps its thread state until exit (ftm_py_gil), and the exit hangs */
    int (*run)(const char*) = (int (*)(const char*))dlsym(libpython, "PyRun_SimpleString");
    if (run) run("import threading");
    void* tstate = save(); /* the GIL for whoever calls */
    owner_set(1);
    pthread_mutex_lock(&owner.mutex);
    while (owner.state != 2) pthread_cond_wait(&owner.cond, &owner.mutex);
    pthread_mutex_unlock(&owner.mutex);
    restore(tstate);
    finalize();
    return NULL;
}


/* 1 if this shim started the interpreter and it runs. */
static int start_python(void* libpython, const char* which)
{
    if (pthread_create(&owner.thread, NULL, owner_main, libpython) != 0) {
        snprintf(python_error, sizeof python_error, "cannot start a thread for Python");
        return 0;
    }
    pthread_mutex_lock(&owner.mutex);
    while (owner.state == 0) pthread_cond_wait(&owner.cond, &owner.mutex);
    int ok = owner.state == 1;
    pthread_mutex_unlock(&owner.mutex);
    if (ok) {
        /* the thread runs this shim's code until exit: stay mapped, and end Python at exit even if
           pythonfmu's library never loads (loader.c's exit handler does it first when it does) */
        Dl_info self;
        if (dladdr((void*)&start_python, &self) && self.dli_fname)
            dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
        atexit(ftm_stop_python);
        return 1;
    }
    pthread_join(owner.thread, NULL);
    const char* home = getenv("PYTHONHOME");
    if (home)
        snprintf(python_error, sizeof python_error,
                 "Python (%s) cannot start with PYTHONHOME=%s (%s): unset PYTHONHOME, or set it to the prefix "
                 "of a Python installation (the folder holding lib/python3.N)", which, home, owner.error);
    else
        snprintf(python_error, sizeof python_error,
                 "Python (%s) cannot start (%s): its installation is incomplete; repair it, or set "
                 "FTMANIP_LIBPYTHON to another libpython", which, owner.error);
    return 0;
}

/* At exit, after pythonfmu has let go: the interpreter this shim started ends in its thread. */
void ftm_stop_python(void)
{
    pthread_mutex_lock(&owner.mutex);
    int running = owner.state == 1;
    pthread_mutex_unlock(&owner.mutex);
    if (!running) return;
    owner_set(2);
    pthread_join(owner.thread, NULL);
}

int ftm_ensure_python(void)
{
    static int result = 0; /* 0 not yet, 1 usable, -1 not (python_error says why); decided once */
    if (result) return result > 0;
    int (*initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (initialized && initialized()) return (result = 1); /* a Python host, or one that started it */
    const char* env = getenv("FTMANIP_LIBPYTHON");
    const char* which = NULL;
    void* h = NULL;
    char name[64];
    if (initialized) {
        h = RTLD_DEFAULT; /* a libpython is loaded, not started: start it */
        which = "the libpython in the process";
    } else if (env && *env) {
        which = env;
        h = dlopen(env, RTLD_NOW | RTLD_GLOBAL);
        if (!h) {
            snprintf(python_error, sizeof python_error, "FTMANIP_LIBPYTHON=%s cannot be loaded: %s", env, dlerror());
            return (result = -1), 0;
        }
    } else {
        if (FTMANIP_BUILT_LIBPYTHON[0]) h = dlopen(which = FTMANIP_BUILT_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL);
        for (int minor = 13; !h && minor >= FTMANIP_MIN_PYTHON_MINOR; minor--) {
            snprintf(name, sizeof name, "libpython3.%d.so.1.0", minor);
            h = dlopen(which = name, RTLD_NOW | RTLD_GLOBAL);
        }
        if (!h) {
            snprintf(python_error, sizeof python_error,
                     "no CPython >= 3.%d shared library found (tried %s%slibpython3.13 to 3.%d.so.1.0): install "
                     "one (e.g. apt install libpython3.11) or set FTMANIP_LIBPYTHON to its path",
                     FTMANIP_MIN_PYTHON_MINOR, FTMANIP_BUILT_LIBPYTHON, FTMANIP_BUILT_LIBPYTHON[0] ? ", " : "",
                     FTMANIP_MIN_PYTHON_MINOR);
            return (result = -1), 0;
        }
    }
    const char* (*version)(void) = (const char* (*)(void))dlsym(h, "Py_GetVersion");
    int major = 0, minor = 0;
    if (!version || sscanf(version(), "%d.%d", &major, &minor) != 2 || major != 3
        || minor < FTMANIP_MIN_PYTHON_MINOR) {
        snprintf(python_error, sizeof python_error,
                 "%s is Python %.20s: the FMU needs CPython >= 3.%d (set FTMANIP_LIBPYTHON to another)", which,
                 version ? version() : "of unknown version", FTMANIP_MIN_PYTHON_MINOR);
        return (result = -1), 0;
    }
    return (result = start_python(h, which) ? 1 : -1) > 0;
}

const char* ftm_python_error(void) { return python_error; }
