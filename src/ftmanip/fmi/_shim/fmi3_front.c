/*
 * fmi3_front.c -- the FMI 3.0 front end's instances (the front end's parts: fmi3_front.h): their
 * instantiation (the checks, the slave module imported, ftmanip.fmi.fmi3.instantiate), the life
 * cycle (initialization, terminate, reset, free) and fmi3DoStep; and what every call of the front
 * end uses: the instance's logger, the messages the slave queued forwarded to the importer, a Python
 * failure logged.  fmi3GetVersion and fmi3SetDebugLogging.
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fmi3_front.h"

/* ------------------------------------------------------------- what every call uses */
static void log_to(Inst* s, fmi3Status status, const char* category, const char* msg)
{
    ftm_call_note(&s->log, (int)status);
    if (s->logger && (s->logging || status >= fmi3Error)) s->logger(s->env, status, category ? category : "", msg);
}

void ftm3_logf(Inst* s, fmi3Status status, const char* fmt, ...)
{
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    log_to(s, status, status >= fmi3Error ? "logStatusError" : "logAll", buf);
}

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

void ftm3_py_failure(Inst* s, const char* call)
{
    char text[512];
    py_error_text(text, sizeof text);
    ftm3_logf(s, fmi3Error, "%s: %s", call, text);
}

void ftm3_flush(Inst* s)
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

fmi3Status ftm3_call_void(Inst* s, const char* call, PyObject* res)
{
    if (!res) {
        ftm3_py_failure(s, call);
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

void ftm3_log_plain(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, fmi3Status st, const char* msg)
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
        ftm3_log_plain(logMessage, instanceEnvironment, fmi3Error, ftm_python_error());
        return NULL;
    }
    if (!ftm_py_resolve()) {
        snprintf(why, sizeof why, "the Python C API in this process lacks %s", ftm_py_missing());
        ftm3_log_plain(logMessage, instanceEnvironment, fmi3Error, why);
        return NULL;
    }
    if (eventModeUsed) {
        ftm3_log_plain(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateCoSimulation: eventModeUsed = true, "
                       "but this FMU has no events (hasEventMode is false): instantiate it with eventModeUsed = false");
        return NULL;
    }
    if (!resourcePath || !*resourcePath) {
        ftm3_log_plain(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateCoSimulation: no resourcePath "
                       "given: this FMU runs the Python code in its resources folder");
        return NULL;
    }
    snprintf(resources, sizeof resources, "%s", resourcePath);
    size_t len = strlen(resources);
    while (len > 1 && resources[len - 1] == '/') resources[--len] = 0;
    struct stat sb;
    if (stat(resources, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
        snprintf(why, sizeof why, "fmi3InstantiateCoSimulation: resourcePath %.900s: no such folder", resourcePath);
        ftm3_log_plain(logMessage, instanceEnvironment, fmi3Error, why);
        return NULL;
    }
    if (!token_ok(resources, instantiationToken, why, sizeof why)) {
        ftm3_log_plain(logMessage, instanceEnvironment, fmi3Error, why);
        return NULL;
    }
    if (!model_identifier(model, sizeof model)) {
        ftm3_log_plain(logMessage, instanceEnvironment, fmi3Fatal, "cannot tell this FMU's model identifier");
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
    if (ok) ftm3_flush(s);   /* what the slave logged while it was created */
    if (!ok) {
        if (s->inst) py.DecRef(s->inst);
        if (s->dirty_name) py.DecRef(s->dirty_name);
    }
    py.GILState_Release(g);
    if (!ok) {
        ftm3_log_plain(logMessage, instanceEnvironment, fmi3Error, why);
        s->magic = 0;
        free(s->name);
        free(s);
        return NULL;
    }
    return s;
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
    st = ftm3_call_void(s, call_, fn ? py.CallFunctionObjArgs(fn, tol, start, stop, NULL) : NULL);
    PyObject* o[] = {tol, stop, start, name, fn};
    for (int i = 0; i < 5; i++) if (o[i]) py.DecRef(o[i]);
    LEAVE();
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    ENTER(c, "fmi3ExitInitializationMode");
    st = ftm3_call_void(s, call_, py.CallMethod(s->inst, "exit_initialization_mode", NULL));
    LEAVE();
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    ENTER(c, "fmi3Terminate");
    st = ftm3_call_void(s, call_, py.CallMethod(s->inst, "terminate", NULL));
    LEAVE();
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    ENTER(c, "fmi3Reset");
    st = ftm3_call_void(s, call_, py.CallMethod(s->inst, "reset", NULL));
    if (!attach(s)) {
        ftm3_logf(s, fmi3Fatal, "fmi3Reset: the new slave lacks what fmi3_front.c uses");
        st = fmi3Fatal;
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
        ftm3_py_failure(s, call_);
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
