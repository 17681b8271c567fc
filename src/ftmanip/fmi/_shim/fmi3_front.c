/*
 * fmi3_front.c -- the FMI 3.0 co-simulation API of ftmanip's FMUs (their FMI 3.0 editions).
 *
 * Why: the FMI 3.0 edition of an FMU runs the same Python slave as its FMI 2.0 edition (an FtSlave:
 * the same checks, statuses, messages and numbers), so this library implements the FMI 3.0 C API
 * itself and calls that slave through ftmanip.fmi.fmi3.Instance, which expands the array value
 * references into the slave's rows.  No pythonfmu3 and no numpy: nothing but the CPython C API,
 * resolved at run time from the process (a Python host's interpreter, or one started for a host
 * without Python).  That part is the status shim's own FMI-version neutral code (../shim.h:
 * python_runtime.c, cpython.c, logger.c, loader.c), linked into this library.
 *
 * Statuses are chosen as in the FMI 2.0 shim: a call returns the worst status of the messages the
 * slave logged during it (capped at fmi3Error), or worse if the call itself failed.  Messages of
 * status >= fmi3Error always reach the importer's logger, the others when logging is on.
 *
 * Fast path (the same as the FMI 2.0 shim's): fmi3GetFloat64 / fmi3SetFloat64 of variables that need
 * no Python code (the slave's _ft_direct masks) read and write the slave's value list directly;
 * fmi3DoStep calls the slave's do_step; everything else goes through Instance's methods.
 *
 * The contract with the Python side is ftmanip.fmi.fmi3.FMI3_CONTRACT (FTMANIP_FMI3_CONTRACT here).
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fmi3Functions.h" /* the official FMI 3.0 headers (the build passes fmpy's c-code folder) */

#ifndef FTMANIP_FMI3_CONTRACT
#error "FTMANIP_FMI3_CONTRACT (ftmanip.fmi.fmi3.FMI3_CONTRACT) must be given by the build"
#endif

#include "shim.h" /* the shim's FMI-version neutral pieces: Python start-up, CPython functions, logger */

#define py ftm_py
#define gil ftm_py_gil

/* ------------------------------------------------------------------------------ instances */
#define LIVE_MAGIC 0x66746d616e693321ULL
#define STATE_MAGIC 0x66746d3373746174ULL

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

typedef struct { unsigned long long magic; PyObject* obj; } State;

#define LIVE(c) ((c) && ((Inst*)(c))->magic == LIVE_MAGIC)

static void log_to(Inst* s, fmi3Status status, const char* category, const char* msg)
{
    ftm_call_note(&s->log, (int)status);
    if (s->logger && (s->logging || status >= fmi3Error)) s->logger(s->env, status, category ? category : "", msg);
}

static void logf_(Inst* s, fmi3Status status, const char* fmt, ...)
{
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    log_to(s, status, status >= fmi3Error ? "logStatusError" : "logAll", buf);
}

static fmi3Status merge(Inst* s, fmi3Status st) { return (fmi3Status)ftm_call_status(&s->log, (int)st, fmi3Error); }

/* The pending Python exception as one line ("Type: message"; cleared), into text. */
static void py_error_text(char* text, size_t n)
{
    snprintf(text, n, "(no Python exception)");
    if (!py.ErrOccurred()) return;
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    if (py.ErrGetRaisedException) value = py.ErrGetRaisedException();
    else py.ErrFetch(&type, &value, &tb);
    PyObject* cls = value ? py.GetAttrString(value, "__class__") : NULL;
    PyObject* cname = cls ? py.GetAttrString(cls, "__name__") : NULL;
    PyObject* str = value ? py.ObjectStr(value) : NULL;
    const char* c = cname ? py.UnicodeAsUTF8(cname) : NULL;
    const char* m = str ? py.UnicodeAsUTF8(str) : NULL;
    snprintf(text, n, "%s: %s", c ? c : "exception", m ? m : "");
    if (py.ErrOccurred()) py.ErrClear();
    PyObject* o[] = {str, cname, cls, type, value, tb};
    for (int i = 0; i < 6; i++) if (o[i]) py.DecRef(o[i]);
}

/* A Python exception where none should be (the Python side catches everything): logged, fmi3Error. */
static void py_failure(Inst* s, const char* call)
{
    char text[512];
    py_error_text(text, sizeof text);
    logf_(s, fmi3Error, "%s: %s", call, text);
}

/* Forward the messages the slave queued, with FMI 3.0 names (Instance.drain). */
static void flush(Inst* s)
{
    if (py.ListSize(s->queue) <= 0) {
        if (py.ErrOccurred()) py.ErrClear();
        return;
    }
    PyObject* msgs = py.CallMethod(s->inst, "drain", NULL);
    ptrdiff_t n = msgs ? py.ListSize(msgs) : -1;
    for (ptrdiff_t i = 0; i < n; i++) {
        PyObject* m = py.ListGetItem(msgs, i);  /* borrowed: (status, category, message) */
        PyObject *st = py.TupleGetItem(m, 0), *cat = py.TupleGetItem(m, 1), *msg = py.TupleGetItem(m, 2);
        long status = st ? py.LongAsLong(st) : fmi3Error;
        const char* c = cat && cat != py.None ? py.UnicodeAsUTF8(cat) : "";
        const char* t = msg ? py.UnicodeAsUTF8(msg) : "";
        if (py.ErrOccurred()) py.ErrClear();
        log_to(s, (fmi3Status)(status < 0 || status > fmi3Fatal ? fmi3Error : status), c ? c : "", t ? t : "");
    }
    if (msgs) py.DecRef(msgs);
    if (py.ErrOccurred()) py.ErrClear();
}

static void detach(Inst* s)
{
    PyObject* o[] = {s->values, s->slave, s->queue, s->step, s->direct, s->sizes, s->get_span, s->set_span};
    for (int i = 0; i < 8; i++) if (o[i]) py.DecRef(o[i]);
    s->values = s->slave = s->queue = s->step = s->direct = s->sizes = s->get_span = s->set_span = NULL;
    s->get_mask = s->set_mask = s->size_of = NULL;
    s->n = 0;
}

/* Take what the calls use from the Instance (after instantiation and fmi3Reset): 0 if incomplete. */
static int attach(Inst* s)
{
    detach(s);
    s->values = py.GetAttrString(s->inst, "values");
    s->slave = py.GetAttrString(s->inst, "slave");
    s->queue = py.GetAttrString(s->inst, "queue");
    s->step = py.GetAttrString(s->inst, "step");
    s->direct = py.GetAttrString(s->inst, "direct");
    s->sizes = py.GetAttrString(s->inst, "sizes");
    s->get_span = s->slave ? py.GetAttrString(s->slave, "get_span") : NULL;
    s->set_span = s->slave ? py.GetAttrString(s->slave, "set_span") : NULL;
    PyObject* ft = py.GetAttrString(s->inst, "has_computed_outputs");
    s->has_ft = ft ? py.ObjectIsTrue(ft) == 1 : 0;
    if (ft) py.DecRef(ft);
    ptrdiff_t nv = s->values ? py.ListSize(s->values) : -1;
    if (nv < 0 || !s->slave || !s->queue || !s->step || !s->direct || !s->sizes || !s->get_span || !s->set_span
        || py.BytesSize(s->direct) != 2 * nv || py.BytesSize(s->sizes) != nv + 1) {
        if (py.ErrOccurred()) py.ErrClear();
        detach(s);
        return 0;
    }
    s->n = (size_t)nv;
    s->get_mask = (const unsigned char*)py.BytesAsString(s->direct);
    s->set_mask = s->get_mask + nv;
    s->size_of = (const unsigned char*)py.BytesAsString(s->sizes);
    return 1;
}

static int fast_enabled(void)
{
    const char* env = getenv("FTMANIP_FMI_FASTPATH");
    return !(env && strcmp(env, "0") == 0);
}

/* The rows of vr[0..nvr) if every one can be read (get) or written (set) straight from the value
   list and they hold nValues values in all; else 0 (the Python path decides and reports). */
static int direct_rows(const Inst* s, const unsigned char* mask, const fmi3ValueReference vr[], size_t nvr,
                       size_t nValues)
{
    if (!mask || !fast_enabled()) return 0;
    size_t total = 0;
    for (size_t i = 0; i < nvr; i++) {
        size_t lo = vr[i], k = lo < s->n ? s->size_of[lo] : 0;
        if (!k) return 0;
        for (size_t j = lo; j < lo + k; j++)
            if (!mask[j]) return 0;
        total += k;
    }
    return total == nValues;
}

/* The rows lo .. hi - 1 if vr[0..nvr) are Float64 variables one after the other in the table
   holding nValues values in all (a master's usual request: consecutive arrays); else 0.  Such a
   block goes to the slave's get_span / set_span, the same as get_real / set_real of its rows. */
static int span_rows(const Inst* s, const fmi3ValueReference vr[], size_t nvr, size_t nValues, size_t* lo,
                     size_t* hi)
{
    if (!nvr || !fast_enabled()) return 0;
    size_t end = vr[0];
    for (size_t i = 0; i < nvr; i++) {
        size_t k = vr[i] < s->n ? s->size_of[vr[i]] : 0;
        if (!k || vr[i] != end) return 0;
        end += k;
    }
    *lo = vr[0];
    *hi = end;
    return end - vr[0] == nValues;
}

static PyObject* vr_tuple(const fmi3ValueReference vr[], size_t n)
{
    PyObject* t = py.TupleNew((ptrdiff_t)n);
    if (!t) return NULL;
    for (size_t i = 0; i < n; i++) py.TupleSetItem(t, (ptrdiff_t)i, py.LongFromUnsignedLong(vr[i]));
    return t;
}

#define ENTER(c, call)                                              \
    if (!LIVE(c)) return fmi3Error;                                 \
    Inst* s = (Inst*)(c);                                           \
    int g_ = gil();                                                 \
    ftm_call_begin(&s->log);                                        \
    fmi3Status st = fmi3OK;                                         \
    const char* call_ = call;                                       \
    (void)call_
#define LEAVE()                                                     \
    flush(s);                                                       \
    py.GILState_Release(g_);                                        \
    return merge(s, st)

/* inst.<method>(args) for its effect (statuses come from the messages). */
static fmi3Status call_void(Inst* s, const char* call, PyObject* res)
{
    if (!res) {
        py_failure(s, call);
        return fmi3Error;
    }
    py.DecRef(res);
    return fmi3OK;
}

/* ------------------------------------------------------------------------------ the API */
const char* fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t n, const fmi3String categories[])
{
    (void)n; (void)categories;
    if (!LIVE(c)) return fmi3Error;
    ((Inst*)c)->logging = loggingOn ? 1 : 0;
    return fmi3OK;
}

static void log_plain(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, fmi3Status st, const char* msg)
{
    if (logger) logger(env, st, "logStatusError", msg);
}

/* The model identifier: this library's file name without its extension. */
static int model_identifier(char* out, size_t n)
{
    Dl_info info;
    if (!dladdr((void*)&model_identifier, &info) || !info.dli_fname) return 0;
    const char* base = strrchr(info.dli_fname, '/');
    snprintf(out, n, "%s", base ? base + 1 : info.dli_fname);
    char* dot = strrchr(out, '.');
    if (dot) *dot = 0;
    for (char* p = out; *p; p++)
        if (!(*p == '_' || isalnum((unsigned char)*p))) return 0;
    return *out != 0;
}

/* The instantiationToken of the modelDescription.xml beside resourcePath's folder: 1 if it is
   the importer's (or the description is not unpacked there), else 0 with why. */
static int token_ok(const char* resources, const char* token, char* why, size_t n)
{
    char md[4200];
    size_t len = strlen(resources);
    while (len > 1 && resources[len - 1] == '/') len--;
    const char* slash = memrchr(resources, '/', len);
    if (!slash) return 1;
    snprintf(md, sizeof md, "%.*s/modelDescription.xml", (int)(slash - resources), resources);
    FILE* f = fopen(md, "rb");
    if (!f) return 1;
    char head[8192];
    size_t got = fread(head, 1, sizeof head - 1, f);
    fclose(f);
    head[got] = 0;
    const char* t = strstr(head, "instantiationToken=\"");
    const char* end = t ? strchr(t + 20, '"') : NULL;
    if (!end) return snprintf(why, n, "%.900s declares no instantiationToken", md), 0;
    t += 20;
    if (!token || strlen(token) != (size_t)(end - t) || strncmp(token, t, (size_t)(end - t)) != 0)
        return snprintf(why, n, "fmi3InstantiateCoSimulation: instantiationToken \"%.64s\" is not this FMU's "
                        "\"%.*s\" (modelDescription.xml of another FMU or version?)", token ? token : "(null)",
                        (int)(end - t) > 64 ? 64 : (int)(end - t), t), 0;
    return 1;
}

/* Before an instantiation: the modules of FMUs whose folders are gone forgotten (the shim's
   ftm_forget_stale_modules), then this FMU's resources folder first on sys.path (the slave module
   and its ftmanip are imported from there, as pythonfmu does for the FMI 2.0 edition). */
static int prepare_path(const char* resources)
{
    for (const char* p = resources; *p; p++)  /* it goes in as a Python string literal */
        if (*p == '\'' || *p == '\\' || (unsigned char)*p < 32) return 0;
    static const char* code = "(lambda sys, res: res in sys.path or sys.path.insert(0, res))(__import__('sys'), '%s')";
    size_t n = strlen(code) + strlen(resources) + 1;
    char* text = (char*)malloc(n);
    if (!text) return 0;
    snprintf(text, n, code, resources);
    int rc = py.RunSimpleString(text);
    free(text);
    return rc == 0;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    char why[1200], model[256], resources[4096];
    if (!ftm_ensure_python()) {
        log_plain(logMessage, instanceEnvironment, fmi3Error, ftm_python_error());
        return NULL;
    }
    if (!ftm_py_resolve()) {
        snprintf(why, sizeof why, "the Python C API in this process lacks %s", ftm_py_missing());
        log_plain(logMessage, instanceEnvironment, fmi3Error, why);
        return NULL;
    }
    if (eventModeUsed) {
        log_plain(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateCoSimulation: eventModeUsed = true, "
                  "but this FMU has no events (hasEventMode is false): instantiate it with eventModeUsed = false");
        return NULL;
    }
    if (!resourcePath || !*resourcePath) {
        log_plain(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateCoSimulation: no resourcePath given: "
                  "this FMU runs the Python code in its resources folder");
        return NULL;
    }
    snprintf(resources, sizeof resources, "%s", resourcePath);
    size_t len = strlen(resources);
    while (len > 1 && resources[len - 1] == '/') resources[--len] = 0;
    struct stat sb;
    if (stat(resources, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
        snprintf(why, sizeof why, "fmi3InstantiateCoSimulation: resourcePath %.900s: no such folder", resourcePath);
        log_plain(logMessage, instanceEnvironment, fmi3Error, why);
        return NULL;
    }
    if (!token_ok(resources, instantiationToken, why, sizeof why)) {
        log_plain(logMessage, instanceEnvironment, fmi3Error, why);
        return NULL;
    }
    if (!model_identifier(model, sizeof model)) {
        log_plain(logMessage, instanceEnvironment, fmi3Fatal, "cannot tell this FMU's model identifier");
        return NULL;
    }
    Inst* s = (Inst*)calloc(1, sizeof(Inst));
    if (!s) return NULL;
    s->magic = LIVE_MAGIC;
    s->name = strdup(instanceName ? instanceName : "");
    s->env = instanceEnvironment;
    s->logger = logMessage;
    s->logging = loggingOn ? 1 : 0;
    ftm_forget_stale_modules();
    int g = gil();
    PyObject *mod = NULL, *front = NULL, *contract = NULL, *res = NULL;
    why[0] = 0;
    if (!prepare_path(resources)) {
        snprintf(why, sizeof why, "cannot put the FMU's resources folder %.900s on Python's path", resources);
    } else if (!(mod = py.ImportModule(model))) {
        char text[400];
        py_error_text(text, sizeof text);
        snprintf(why, sizeof why, "cannot import the FMU's slave module %.100s from %.600s (%.399s)", model, resources, text);
    } else if (!(front = py.ImportModule("ftmanip.fmi.fmi3"))
               || !(contract = py.GetAttrString(front, "FMI3_CONTRACT"))) {
        snprintf(why, sizeof why, "the FMU's ftmanip has no FMI 3.0 interface (ftmanip.fmi.fmi3): rebuild the FMU "
                 "(ftmanip build)");
    } else if (py.LongAsLong(contract) != FTMANIP_FMI3_CONTRACT) {
        snprintf(why, sizeof why, "native contract mismatch: this FMU's binary keeps FMI 3.0 contract %d, its Python "
                 "side version %ld (ftmanip.fmi.fmi3.FMI3_CONTRACT); rebuild the FMU (ftmanip build)",
                 FTMANIP_FMI3_CONTRACT, py.LongAsLong(contract));
    } else if (!(res = py.CallMethod(front, "instantiate", "Oss", mod, s->name, resources))) {
        snprintf(why, sizeof why, "ftmanip.fmi.fmi3.instantiate failed");
    } else {
        PyObject* inst = py.TupleGetItem(res, 0);
        PyObject* err = py.TupleGetItem(res, 1);
        if (inst && inst != py.None) {
            s->inst = inst;
            py.IncRef(inst);
        } else {
            const char* t = err && err != py.None ? py.UnicodeAsUTF8(err) : NULL;
            snprintf(why, sizeof why, "%s", t ? t : "the slave could not be created");
        }
    }
    if (py.ErrOccurred()) py.ErrClear();
    PyObject* o[] = {res, contract, front, mod};
    for (int i = 0; i < 4; i++) if (o[i]) py.DecRef(o[i]);
    s->dirty_name = py.UnicodeFromString("outputs_stale");
    int ok = s->inst && s->dirty_name && attach(s);
    if (s->inst && !ok && !why[0]) snprintf(why, sizeof why, "the FMU's Python slave lacks what fmi3_front.c uses");
    if (ok) flush(s);   /* what the slave logged while it was created */
    if (!ok) {
        if (s->inst) py.DecRef(s->inst);
        if (s->dirty_name) py.DecRef(s->dirty_name);
    }
    py.GILState_Release(g);
    if (!ok) {
        log_plain(logMessage, instanceEnvironment, fmi3Error, why);
        s->magic = 0;
        free(s->name);
        free(s);
        return NULL;
    }
    return s;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    log_plain(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateModelExchange: this FMU implements "
              "co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    log_plain(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateScheduledExecution: this FMU implements "
              "co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    if (!LIVE(c)) return;
    Inst* s = (Inst*)c;
    s->magic = 0;
    int g = gil();
    detach(s);
    py.DecRef(s->inst);
    py.DecRef(s->dirty_name);
    py.GILState_Release(g);
    for (size_t i = 0; i < s->n_strings; i++) free(s->strings[i]);
    free(s->strings);
    free(s->name);
    free(s);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    ENTER(c, "fmi3EnterInitializationMode");
    PyObject* tol = toleranceDefined ? py.FloatFromDouble(tolerance) : (py.IncRef(py.None), py.None);
    PyObject* stop = stopTimeDefined ? py.FloatFromDouble(stopTime) : (py.IncRef(py.None), py.None);
    PyObject* start = py.FloatFromDouble(startTime);
    PyObject* name = py.UnicodeFromString("enter_initialization_mode");
    PyObject* fn = py.GetAttrString(s->inst, "enter_initialization_mode");
    st = call_void(s, call_, fn ? py.CallFunctionObjArgs(fn, tol, start, stop, NULL) : NULL);
    PyObject* o[] = {tol, stop, start, name, fn};
    for (int i = 0; i < 5; i++) if (o[i]) py.DecRef(o[i]);
    LEAVE();
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    ENTER(c, "fmi3ExitInitializationMode");
    st = call_void(s, call_, py.CallMethod(s->inst, "exit_initialization_mode", NULL));
    LEAVE();
}

fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    ENTER(c, "fmi3EnterEventMode");
    logf_(s, fmi3Error, "fmi3EnterEventMode: this FMU has no event mode (hasEventMode is false)");
    st = fmi3Error;
    LEAVE();
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    ENTER(c, "fmi3Terminate");
    st = call_void(s, call_, py.CallMethod(s->inst, "terminate", NULL));
    LEAVE();
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    ENTER(c, "fmi3Reset");
    st = call_void(s, call_, py.CallMethod(s->inst, "reset", NULL));
    if (!attach(s)) {
        logf_(s, fmi3Fatal, "fmi3Reset: the new slave lacks what fmi3_front.c uses");
        st = fmi3Fatal;
    }
    LEAVE();
}

/* ---------------------------------------------------------------------------- Float64 */
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues)
{
    ENTER(c, "fmi3GetFloat64");
    if (direct_rows(s, s->get_mask, vr, nvr, nValues)) {
        size_t k = 0;
        for (size_t i = 0; i < nvr; i++)
            for (size_t j = vr[i], e = vr[i] + s->size_of[vr[i]]; j < e; j++) {
                PyObject* x = py.ListGetItem(s->values, (ptrdiff_t)j);  /* borrowed */
                values[k++] = x ? py.FloatAsDouble(x) : 0.0;
            }
        if (!py.ErrOccurred()) {
            py.GILState_Release(g_);
            return fmi3OK;
        }
        py.ErrClear();  /* not a float (a bug of the slave): the Python path says so */
    }
    size_t lo, hi;
    PyObject* vrs = NULL;
    PyObject* res;
    if (span_rows(s, vr, nvr, nValues, &lo, &hi)) {
        res = py.CallFunction(s->get_span, "nn", (ptrdiff_t)lo, (ptrdiff_t)hi);
    } else {
        vrs = vr_tuple(vr, nvr);
        res = vrs ? py.CallMethod(s->inst, "get_float64", "On", vrs, (ptrdiff_t)nValues) : NULL;
    }
    if (!res) {
        py_failure(s, call_);
        st = fmi3Error;
    } else if (res == py.None) {
        st = fmi3Error;  /* logged by the Python side */
    } else if (py.ListSize(res) != (ptrdiff_t)nValues) {
        logf_(s, fmi3Error, "fmi3GetFloat64: the slave returned a wrong number of values");
        st = fmi3Error;
    } else {
        for (size_t i = 0; i < nValues; i++) values[i] = py.FloatAsDouble(py.ListGetItem(res, (ptrdiff_t)i));
        if (py.ErrOccurred()) {
            py_failure(s, call_);
            st = fmi3Error;
        }
    }
    if (res) py.DecRef(res);
    if (vrs) py.DecRef(vrs);
    LEAVE();
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t nValues)
{
    ENTER(c, "fmi3SetFloat64");
    if (direct_rows(s, s->set_mask, vr, nvr, nValues)) {
        int ok = 1;
        for (size_t i = 0; i < nValues && ok; i++) ok = isfinite(values[i]);
        size_t k = 0;
        for (size_t i = 0; i < nvr && ok; i++)
            for (size_t j = vr[i], e = vr[i] + s->size_of[vr[i]]; j < e && ok; j++) {
                PyObject* x = py.FloatFromDouble(values[k++]);
                ok = x && py.ListSetItem(s->values, (ptrdiff_t)j, x) == 0;  /* steals x */
            }
        if (ok && s->has_ft) ok = py.ObjectSetAttr(s->slave, s->dirty_name, py.True) == 0;
        if (ok) {
            py.GILState_Release(g_);
            return fmi3OK;
        }
        if (py.ErrOccurred()) py.ErrClear();  /* the Python path sets them all and reports */
    }
    size_t lo, hi;
    PyObject* vrs = NULL;
    PyObject* vals = py.TupleNew((ptrdiff_t)nValues);
    if (vals)
        for (size_t i = 0; i < nValues; i++) py.TupleSetItem(vals, (ptrdiff_t)i, py.FloatFromDouble(values[i]));
    if (span_rows(s, vr, nvr, nValues, &lo, &hi)) {
        st = call_void(s, call_, vals ? py.CallFunction(s->set_span, "nnO", (ptrdiff_t)lo, (ptrdiff_t)hi, vals) : NULL);
    } else {
        vrs = vr_tuple(vr, nvr);
        st = call_void(s, call_, vrs && vals ? py.CallMethod(s->inst, "set_float64", "OO", vrs, vals) : NULL);
    }
    if (vals) py.DecRef(vals);
    if (vrs) py.DecRef(vrs);
    LEAVE();
}

/* ------------------------------------------------------------------ Int32, Boolean, String */
static PyObject* get_typed(Inst* s, const char* kind, const fmi3ValueReference vr[], size_t nvr, size_t nValues)
{
    PyObject* vrs = vr_tuple(vr, nvr);
    PyObject* res = vrs ? py.CallMethod(s->inst, "get_typed", "sOn", kind, vrs, (ptrdiff_t)nValues) : NULL;
    if (vrs) py.DecRef(vrs);
    if (res && (res == py.None || py.ListSize(res) != (ptrdiff_t)nValues)) {
        py.DecRef(res);
        res = NULL;
        if (py.ErrOccurred()) py.ErrClear();
        if (s->log.worst < fmi3Error) logf_(s, fmi3Error, "fmi3Get: the slave returned no values");
    } else if (!res) {
        py_failure(s, "fmi3Get");
    }
    return res;
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[], size_t nValues)
{
    ENTER(c, "fmi3GetInt32");
    PyObject* res = get_typed(s, "Integer", vr, nvr, nValues);
    if (res) {
        for (size_t i = 0; i < nValues; i++) values[i] = (fmi3Int32)py.LongAsLong(py.ListGetItem(res, (ptrdiff_t)i));
        py.DecRef(res);
    } else st = fmi3Error;
    LEAVE();
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                          size_t nValues)
{
    ENTER(c, "fmi3GetBoolean");
    PyObject* res = get_typed(s, "Boolean", vr, nvr, nValues);
    if (res) {
        for (size_t i = 0; i < nValues; i++) values[i] = py.ObjectIsTrue(py.ListGetItem(res, (ptrdiff_t)i)) == 1;
        py.DecRef(res);
    } else st = fmi3Error;
    LEAVE();
}

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                         size_t nValues)
{
    ENTER(c, "fmi3GetString");
    PyObject* res = get_typed(s, "String", vr, nvr, nValues);
    if (res) {
        for (size_t i = 0; i < s->n_strings; i++) free(s->strings[i]);
        free(s->strings);
        s->strings = (char**)calloc(nValues ? nValues : 1, sizeof(char*));
        s->n_strings = s->strings ? nValues : 0;
        for (size_t i = 0; i < s->n_strings; i++) {
            const char* t = py.UnicodeAsUTF8(py.ListGetItem(res, (ptrdiff_t)i));
            s->strings[i] = strdup(t ? t : "");
            values[i] = s->strings[i];
        }
        if (py.ErrOccurred()) py.ErrClear();
        py.DecRef(res);
    } else st = fmi3Error;
    LEAVE();
}

static fmi3Status set_typed(Inst* s, const char* kind, const fmi3ValueReference vr[], size_t nvr, PyObject* vals)
{
    PyObject* vrs = vr_tuple(vr, nvr);
    fmi3Status st = call_void(s, "fmi3Set", vrs && vals ? py.CallMethod(s->inst, "set_typed", "sOO", kind, vrs, vals)
                                                        : NULL);
    if (vrs) py.DecRef(vrs);
    if (vals) py.DecRef(vals);
    return st;
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                        size_t nValues)
{
    ENTER(c, "fmi3SetInt32");
    PyObject* vals = py.TupleNew((ptrdiff_t)nValues);
    if (vals) for (size_t i = 0; i < nValues; i++) py.TupleSetItem(vals, (ptrdiff_t)i, py.LongFromLong(values[i]));
    st = set_typed(s, "Integer", vr, nvr, vals);
    LEAVE();
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean values[],
                          size_t nValues)
{
    ENTER(c, "fmi3SetBoolean");
    PyObject* vals = py.TupleNew((ptrdiff_t)nValues);
    if (vals) for (size_t i = 0; i < nValues; i++) py.TupleSetItem(vals, (ptrdiff_t)i, py.BoolFromLong(values[i]));
    st = set_typed(s, "Boolean", vr, nvr, vals);
    LEAVE();
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                         size_t nValues)
{
    ENTER(c, "fmi3SetString");
    PyObject* vals = py.TupleNew((ptrdiff_t)nValues);
    if (vals) for (size_t i = 0; i < nValues; i++) py.TupleSetItem(vals, (ptrdiff_t)i, py.UnicodeFromString(values[i] ? values[i] : ""));
    st = set_typed(s, "String", vr, nvr, vals);
    LEAVE();
}

/* Types this FMU has no variables of: any value reference is an error. */
#define NO_TYPE(Name, CType)                                                                          \
    fmi3Status fmi3Get##Name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, CType values[], \
                             size_t nValues)                                                          \
    {                                                                                                 \
        (void)values; (void)nValues;                                                                  \
        ENTER(c, "fmi3Get" #Name);                                                                    \
        if (nvr) {                                                                                    \
            logf_(s, fmi3Error, "fmi3Get" #Name ": value reference %u is unknown: this FMU has no "  \
                  #Name " variables", (unsigned)vr[0]);                                               \
            st = fmi3Error;                                                                           \
        }                                                                                             \
        LEAVE();                                                                                      \
    }                                                                                                 \
    fmi3Status fmi3Set##Name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,               \
                             const CType values[], size_t nValues)                                    \
    {                                                                                                 \
        (void)values; (void)nValues;                                                                  \
        ENTER(c, "fmi3Set" #Name);                                                                    \
        if (nvr) {                                                                                    \
            logf_(s, fmi3Error, "fmi3Set" #Name ": value reference %u is unknown: this FMU has no "  \
                  #Name " variables", (unsigned)vr[0]);                                               \
            st = fmi3Error;                                                                           \
        }                                                                                             \
        LEAVE();                                                                                      \
    }
NO_TYPE(Float32, fmi3Float32)
NO_TYPE(Int8, fmi3Int8)
NO_TYPE(UInt8, fmi3UInt8)
NO_TYPE(Int16, fmi3Int16)
NO_TYPE(UInt16, fmi3UInt16)
NO_TYPE(UInt32, fmi3UInt32)
NO_TYPE(Int64, fmi3Int64)
NO_TYPE(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    ENTER(c, "fmi3GetBinary");
    if (nvr) {
        logf_(s, fmi3Error, "fmi3GetBinary: value reference %u is unknown: this FMU has no Binary variables",
              (unsigned)vr[0]);
        st = fmi3Error;
    }
    LEAVE();
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    ENTER(c, "fmi3SetBinary");
    if (nvr) {
        logf_(s, fmi3Error, "fmi3SetBinary: value reference %u is unknown: this FMU has no Binary variables",
              (unsigned)vr[0]);
        st = fmi3Error;
    }
    LEAVE();
}

/* ----------------------------------------------------------------------------- stepping */
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean* eventHandlingNeeded, fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn,
                      fmi3Float64* lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER(c, "fmi3DoStep");
    if (eventHandlingNeeded) *eventHandlingNeeded = false;
    if (terminateSimulation) *terminateSimulation = false;
    if (earlyReturn) *earlyReturn = false;
    PyObject *pt = py.FloatFromDouble(t), *ph = py.FloatFromDouble(h);
    PyObject* res = pt && ph ? py.CallFunctionObjArgs(s->step, pt, ph, NULL) : NULL;
    int done = 0;
    if (!res) {
        py_failure(s, call_);
        st = fmi3Error;
    } else if (!py.ObjectIsTrue(res)) {
        st = fmi3Discard;  /* as the FMI 2.0 edition: the worst logged status decides (error, discard) */
    } else {
        done = 1;
    }
    if (lastSuccessfulTime) *lastSuccessfulTime = done ? t + h : t;
    PyObject* o[] = {res, ph, pt};
    for (int i = 0; i < 3; i++) if (o[i]) py.DecRef(o[i]);
    LEAVE();
}

fmi3Status fmi3EnterStepMode(fmi3Instance c)
{
    ENTER(c, "fmi3EnterStepMode");
    logf_(s, fmi3Error, "fmi3EnterStepMode: this FMU has no event mode; it is in step mode after "
          "fmi3ExitInitializationMode");
    st = fmi3Error;
    LEAVE();
}

/* ---------------------------------------------------------------------------- FMU state */
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState* FMUState)
{
    ENTER(c, "fmi3GetFMUState");
    if (!FMUState) {
        logf_(s, fmi3Error, "fmi3GetFMUState: FMUState is NULL");
        st = fmi3Error;
    } else {
        PyObject* obj = py.CallMethod(s->inst, "get_state", NULL);
        if (!obj) {
            py_failure(s, call_);
            st = fmi3Error;
        } else {
            State* old = (State*)*FMUState;
            if (old && old->magic == STATE_MAGIC) {  /* FMI 3.0: overwrite a given state */
                py.DecRef(old->obj);
                old->obj = obj;
            } else {
                State* ns = (State*)malloc(sizeof(State));
                if (!ns) {
                    py.DecRef(obj);
                    st = fmi3Error;
                } else {
                    ns->magic = STATE_MAGIC;
                    ns->obj = obj;
                    *FMUState = ns;
                }
            }
        }
    }
    LEAVE();
}

static State* state_of(Inst* s, fmi3FMUState FMUState, const char* call)
{
    State* x = (State*)FMUState;
    if (!x || x->magic != STATE_MAGIC) {
        logf_(s, fmi3Error, "%s: FMUState is not a state of this FMU (NULL or freed)", call);
        return NULL;
    }
    return x;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState)
{
    ENTER(c, "fmi3SetFMUState");
    State* x = state_of(s, FMUState, call_);
    if (!x) st = fmi3Error;
    else st = call_void(s, call_, py.CallMethod(s->inst, "set_state", "O", x->obj));
    LEAVE();
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState* FMUState)
{
    ENTER(c, "fmi3FreeFMUState");
    if (FMUState && *FMUState) {
        State* x = state_of(s, *FMUState, call_);
        if (!x) st = fmi3Error;
        else {
            x->magic = 0;
            py.DecRef(x->obj);
            free(x);
            *FMUState = NULL;
        }
    }
    LEAVE();
}

static PyObject* serialized(Inst* s, fmi3FMUState FMUState, const char* call)
{
    State* x = state_of(s, FMUState, call);
    if (!x) return NULL;
    PyObject* b = py.CallMethod(s->inst, "serialize", "O", x->obj);
    if (!b) py_failure(s, call);
    else if (b == py.None) { py.DecRef(b); b = NULL; }
    return b;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t* size)
{
    ENTER(c, "fmi3SerializedFMUStateSize");
    PyObject* b = serialized(s, FMUState, call_);
    if (!b || !size) st = fmi3Error;
    else *size = (size_t)py.BytesSize(b);
    if (b) py.DecRef(b);
    LEAVE();
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size)
{
    ENTER(c, "fmi3SerializeFMUState");
    PyObject* b = serialized(s, FMUState, call_);
    if (!b) st = fmi3Error;
    else if ((size_t)py.BytesSize(b) > size) {
        logf_(s, fmi3Error, "fmi3SerializeFMUState: size = %zu is too small: the state takes %zd bytes "
              "(fmi3SerializedFMUStateSize)", size, py.BytesSize(b));
        st = fmi3Error;
    } else memcpy(serializedState, py.BytesAsString(b), (size_t)py.BytesSize(b));
    if (b) py.DecRef(b);
    LEAVE();
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState* FMUState)
{
    ENTER(c, "fmi3DeserializeFMUState");
    PyObject* b = py.BytesFromStringAndSize((const char*)serializedState, (ptrdiff_t)size);
    PyObject* obj = b ? py.CallMethod(s->inst, "deserialize", "O", b) : NULL;
    if (b) py.DecRef(b);
    if (!obj) {
        py_failure(s, call_);
        st = fmi3Error;
    } else if (obj == py.None || !FMUState) {
        py.DecRef(obj);
        st = fmi3Error;
    } else {
        State* ns = (State*)malloc(sizeof(State));
        if (!ns) { py.DecRef(obj); st = fmi3Error; }
        else { ns->magic = STATE_MAGIC; ns->obj = obj; *FMUState = ns; }
    }
    LEAVE();
}

/* --------------------------------------------------- what this FMU does not declare it can do */
#define UNSUPPORTED(call, why)  { ENTER(c, call); logf_(s, fmi3Error, call ": " why); st = fmi3Error; LEAVE(); }
#define NO_CAP "this FMU does not provide it (see its modelDescription.xml)"

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference v, size_t* n)
{ (void)v; (void)n; UNSUPPORTED("fmi3GetNumberOfVariableDependencies", "the dependencies are in the modelDescription.xml") }
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference d, size_t e[], fmi3ValueReference i[],
                                       size_t ei[], fmi3DependencyKind k[], size_t n)
{ (void)d; (void)e; (void)i; (void)ei; (void)k; (void)n; UNSUPPORTED("fmi3GetVariableDependencies", "the dependencies are in the modelDescription.xml") }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], size_t ns,
                                        fmi3Float64 sens[], size_t nsens)
{ (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens; UNSUPPORTED("fmi3GetDirectionalDerivative", NO_CAP) }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], size_t ns,
                                    fmi3Float64 sens[], size_t nsens)
{ (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens; UNSUPPORTED("fmi3GetAdjointDerivative", NO_CAP) }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) UNSUPPORTED("fmi3EnterConfigurationMode", "this FMU has no structural parameters")
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) UNSUPPORTED("fmi3ExitConfigurationMode", "this FMU has no structural parameters")
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[])
{ (void)vr; (void)n; (void)v; UNSUPPORTED("fmi3GetClock", "this FMU has no clocks") }
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[])
{ (void)vr; (void)n; (void)v; UNSUPPORTED("fmi3SetClock", "this FMU has no clocks") }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 i[],
                                  fmi3IntervalQualifier q[])
{ (void)vr; (void)n; (void)i; (void)q; UNSUPPORTED("fmi3GetIntervalDecimal", "this FMU has no clocks") }
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[],
                                   fmi3UInt64 b[], fmi3IntervalQualifier q[])
{ (void)vr; (void)n; (void)a; (void)b; (void)q; UNSUPPORTED("fmi3GetIntervalFraction", "this FMU has no clocks") }
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 s_[])
{ (void)vr; (void)n; (void)s_; UNSUPPORTED("fmi3GetShiftDecimal", "this FMU has no clocks") }
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[], fmi3UInt64 b[])
{ (void)vr; (void)n; (void)a; (void)b; UNSUPPORTED("fmi3GetShiftFraction", "this FMU has no clocks") }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 i[])
{ (void)vr; (void)n; (void)i; UNSUPPORTED("fmi3SetIntervalDecimal", "this FMU has no clocks") }
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
                                   const fmi3UInt64 b[])
{ (void)vr; (void)n; (void)a; (void)b; UNSUPPORTED("fmi3SetIntervalFraction", "this FMU has no clocks") }
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s_[])
{ (void)vr; (void)n; (void)s_; UNSUPPORTED("fmi3SetShiftDecimal", "this FMU has no clocks") }
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
                                const fmi3UInt64 b[])
{ (void)vr; (void)n; (void)a; (void)b; UNSUPPORTED("fmi3SetShiftFraction", "this FMU has no clocks") }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) UNSUPPORTED("fmi3EvaluateDiscreteStates", "this FMU has no event mode")
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean* a, fmi3Boolean* b, fmi3Boolean* d, fmi3Boolean* e,
                                    fmi3Boolean* f, fmi3Float64* t)
{ (void)a; (void)b; (void)d; (void)e; (void)f; (void)t; UNSUPPORTED("fmi3UpdateDiscreteStates", "this FMU has no event mode") }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) UNSUPPORTED("fmi3EnterContinuousTimeMode", "this FMU implements co-simulation only")
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean n, fmi3Boolean* e, fmi3Boolean* t)
{ (void)n; (void)e; (void)t; UNSUPPORTED("fmi3CompletedIntegratorStep", "this FMU implements co-simulation only") }
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { (void)t; UNSUPPORTED("fmi3SetTime", "this FMU implements co-simulation only") }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n)
{ (void)x; (void)n; UNSUPPORTED("fmi3SetContinuousStates", "this FMU implements co-simulation only") }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 d[], size_t n)
{ (void)d; (void)n; UNSUPPORTED("fmi3GetContinuousStateDerivatives", "this FMU implements co-simulation only") }
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 e[], size_t n)
{ (void)e; (void)n; UNSUPPORTED("fmi3GetEventIndicators", "this FMU implements co-simulation only") }
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; UNSUPPORTED("fmi3GetContinuousStates", "this FMU implements co-simulation only") }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; UNSUPPORTED("fmi3GetNominalsOfContinuousStates", "this FMU implements co-simulation only") }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t* n)
{ (void)n; UNSUPPORTED("fmi3GetNumberOfEventIndicators", "this FMU implements co-simulation only") }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t* n)
{ (void)n; UNSUPPORTED("fmi3GetNumberOfContinuousStates", "this FMU implements co-simulation only") }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 o[],
                                    fmi3Float64 v[], size_t nv)
{ (void)vr; (void)n; (void)o; (void)v; (void)nv; UNSUPPORTED("fmi3GetOutputDerivatives", NO_CAP) }
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference r, fmi3Float64 t)
{ (void)r; (void)t; UNSUPPORTED("fmi3ActivateModelPartition", "this FMU implements co-simulation only") }
