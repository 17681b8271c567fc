/*
 * fmi2_status_shim.c -- thin FMI 2.0 co-simulation front end for pythonfmu 0.7.0 FMUs (shim.h: the
 * other files of this library and their jobs).
 *
 * Why: the pythonfmu 0.7.0 C++ wrapper can only return fmi2OK, fmi2Discard (do_step returned
 * False) or fmi2Fatal (any Python exception). There is no way for Python code to return
 * fmi2Error or fmi2Warning. This shim sits in binaries/<platform>/<modelIdentifier>.so, loads
 * the unmodified pythonfmu library (binaries/<platform>/pythonfmu-export.so, next to it) and
 * forwards every call. While a call runs it records the worst status of the messages the
 * Python side logs; it returns max(real status, worst logged status) with the logged part capped
 * at fmi2Error. So the Python side selects the status by logging with that status.
 *
 * It also keeps the real library's logging always on (otherwise pythonfmu drops every message
 * and the status cannot be seen) and filters itself: messages with status >= fmi2Error are always
 * forwarded to the importer's logger, the others only if the importer enabled logging
 * (loggingOn / fmi2SetDebugLogging). Category filtering of fmi2SetDebugLogging is not applied.
 *
 * fmi2GetReal, fmi2SetReal and fmi2DoStep take the fast path (fast_path.c) when the instance's
 * slave was handed over.
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fmi2Functions.h" /* the official FMI 2.0 headers (the build passes fmpy's c-code folder) */
#include "shim.h"

static void* sym(const char* name)
{
    void* lib = ftm_wrapped_library(FTM2_WRAPPED_LIBRARY);
    return lib ? dlsym(lib, name) : NULL;
}

void ftm2_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                 fmi2String message, ...)
{
    Shim* s = (Shim*)env;
    ftm_call_note(&s->log, (int)status);
    if (s->user.logger && (s->user_logging || status >= fmi2Error)) {
        char* buf = ftm_escaped(message);
        if (!buf) return;
        s->user.logger(s->user.componentEnvironment, name, status, category ? category : "", buf);
        free(buf);
    }
}

#define REAL(c) (((Shim*)(c))->real)
#define BEGIN(c) ftm_call_begin(&((Shim*)(c))->log)
#define CALL(name, c, ...)                                                        \
    do {                                                                          \
        static name##TYPE* f_ = NULL;                                             \
        if (!LIVE(c)) return fmi2Error;                                           \
        if (!f_) f_ = (name##TYPE*)sym(#name);                                    \
        if (!f_) return fmi2Fatal;                                                \
        BEGIN(c);                                                                 \
        fmi2Status st_ = f_(REAL(c), ##__VA_ARGS__);                              \
        return ftm2_merge((Shim*)(c), st_);                                       \
    } while (0)

/* Not FMI: 1 if this instance uses the fast path (for tests and diagnostics). */
FTM_EXPORT int ftmanipFastPath(fmi2Component c) { return LIVE(c) && ((Shim*)c)->get_real ? 1 : 0; }

/* A message of the shim's own, as the format string ('%' doubled): hosts that do not apply printf
   formatting (fmpy's logger callbacks) show it as it is. */
static void log_plain(const fmi2CallbackFunctions* functions, fmi2String instanceName, fmi2Status status,
                      const char* msg)
{
    char fmt[2048];
    if (!functions || !functions->logger) return;
    ftm_escape_into(fmt, sizeof fmt, msg);
    functions->logger(functions->componentEnvironment, instanceName, status, "", fmt);
}

/* The folder of a file: URI (file:///p, file:/p, file://localhost/p; %XX decoded, into path), or 0
   with why. */
static int resource_folder_ok(const char* uri, char* why, size_t n, char* path, size_t path_n)
{
    const char* p = uri;
    if (!p || !*p) return snprintf(why, n, "no fmuResourceLocation given"), 0;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    else return snprintf(why, n, "fmuResourceLocation %.900s is not a file: URI", uri), 0;
    size_t k = 0;
    for (; *p && k + 1 < path_n; p++) {
        if (p[0] == '%' && isxdigit((unsigned char)p[1]) && isxdigit((unsigned char)p[2])) {
            char hex[3] = {p[1], p[2], 0};
            path[k++] = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            path[k++] = *p;
        }
    }
    path[k] = 0;
    struct stat st;
    if (stat(path, &st) != 0 || !S_ISDIR(st.st_mode))
        return snprintf(why, n, "fmuResourceLocation %.900s: no such folder", uri), 0;
    return 1;
}

/* The unzipped FMU's modelDescription.xml (beside the resources folder ``resources``): 1 if the
   importer's GUID is its guid and the interface requested is one it declares (or if the importer
   did not unpack it), else 0 with why.  An
   importer that passes another FMU's GUID, or asks a co-simulation FMU for model exchange, would
   otherwise get a component that does not match what it read. */
static int check_description(const char* text, const char* md, fmi2Type type, fmi2String guid, char* why,
                             size_t n);

static int matches_description(const char* resources, fmi2Type type, fmi2String guid, char* why, size_t n)
{
    char md[4200];
    size_t len = strlen(resources);
    while (len > 1 && resources[len - 1] == '/') len--;
    const char* slash = memrchr(resources, '/', len);
    if (!slash) return snprintf(why, n, "no modelDescription.xml beside %.900s", resources), 0;
    snprintf(md, sizeof md, "%.*s/modelDescription.xml", (int)(slash - resources), resources);
    FILE* f = fopen(md, "rb");
    if (!f) return 1;  /* not unpacked (fmpy's simulate_fmu unpacks binaries/ and resources/ only): no check */
    const size_t cap = 1 << 20;  /* the root element and the interface elements come first */
    char* text = (char*)malloc(cap);
    if (!text) return fclose(f), snprintf(why, n, "out of memory"), 0;
    size_t got = fread(text, 1, cap - 1, f);
    fclose(f);
    text[got] = 0;
    int ok = check_description(text, md, type, guid, why, n);
    free(text);
    return ok;
}

static int check_description(const char* text, const char* md, fmi2Type type, fmi2String guid, char* why, size_t n)
{
    const char* root = strstr(text, "<fmiModelDescription");
    const char* g = root;
    while (g && (g = strstr(g + 1, "guid=\"")) && !isspace((unsigned char)g[-1])) {}
    const char* end = g ? strchr(g + 6, '"') : NULL;
    if (!end) return snprintf(why, n, "%.900s declares no guid", md), 0;
    g += 6;
    if (!guid || strlen(guid) != (size_t)(end - g) || strncmp(guid, g, (size_t)(end - g)) != 0)
        return snprintf(why, n, "fmi2Instantiate: fmuGUID \"%.64s\" is not this FMU's guid \"%.*s\" "
                        "(modelDescription.xml of another FMU or version?)", guid ? guid : "(null)",
                        (int)(end - g) > 64 ? 64 : (int)(end - g), g), 0;
    if (type == fmi2ModelExchange && !strstr(text, "<ModelExchange"))
        return snprintf(why, n, "fmi2Instantiate: fmuType fmi2ModelExchange requested, but this FMU implements "
                        "co-simulation only"), 0;
    if (type != fmi2ModelExchange && type != fmi2CoSimulation)
        return snprintf(why, n, "fmi2Instantiate: fmuType %d is neither fmi2ModelExchange nor fmi2CoSimulation",
                        (int)type), 0;
    return 1;
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    fmi2InstantiateTYPE* f = (fmi2InstantiateTYPE*)sym("fmi2Instantiate");
    if (f) ftm_forget_stale_modules();
    char why[1024];
    if (!f) {
        const char* python_error = ftm_python_error();
        if (!python_error[0])
            snprintf(why, sizeof why, "cannot load " FTM2_WRAPPED_LIBRARY " next to the FMU binary: %s", dlerror());
        log_plain(functions, instanceName, python_error[0] ? fmi2Error : fmi2Fatal, python_error[0] ? python_error : why);
        return NULL;
    }
    char resources[4096];
    if (!resource_folder_ok(fmuResourceLocation, why, sizeof why, resources, sizeof resources)
            || !matches_description(resources, fmuType, fmuGUID, why, sizeof why)) {
        log_plain(functions, instanceName, fmi2Error, why);
        return NULL;
    }
    Shim* s = (Shim*)calloc(1, sizeof(Shim));
    if (!s) return NULL;
    s->magic = FTM2_LIVE;
    if (functions) s->user = *functions;
    s->mine = s->user;
    s->mine.logger = ftm2_logger;
    s->mine.componentEnvironment = s;
    s->user_logging = loggingOn ? 1 : 0;
    s->name = strdup(instanceName ? instanceName : "");
    s->real = f(instanceName, fmuType, fmuGUID, fmuResourceLocation, &s->mine, visible, 1);
    if (s->real && s->name && !ftm2_fast_attach(s, why, sizeof why)) {
        log_plain(functions, instanceName, fmi2Error, why);
        ((fmi2FreeInstanceTYPE*)sym("fmi2FreeInstance"))(s->real);
        s->real = NULL;
    }
    if (!s->real || !s->name) {
        free(s->name);
        free(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (!LIVE(c)) return;
    ((Shim*)c)->magic = 0;
    fmi2FreeInstanceTYPE* f = (fmi2FreeInstanceTYPE*)sym("fmi2FreeInstance");
    ftm2_fast_drop((Shim*)c);
    if (f) f(REAL(c));
    free(((Shim*)c)->name);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[])
{
    (void)n; (void)cats;
    if (!LIVE(c)) return fmi2Error;
    ((Shim*)c)->user_logging = loggingOn ? 1 : 0;
    return fmi2OK; /* the real library keeps logging on with no category filter */
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stopDef, fmi2Real stop)
{ CALL(fmi2SetupExperiment, c, tolDef, tol, start, stopDef, stop); }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { CALL(fmi2EnterInitializationMode, c); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { CALL(fmi2ExitInitializationMode, c); }
fmi2Status fmi2Terminate(fmi2Component c) { CALL(fmi2Terminate, c); }
fmi2Status fmi2Reset(fmi2Component c)
{
    /* pythonfmu's reset creates a new Python slave: hand the fast path the new one */
    static fmi2ResetTYPE* f_ = NULL;
    if (!LIVE(c)) return fmi2Error;
    if (!f_) f_ = (fmi2ResetTYPE*)sym("fmi2Reset");
    if (!f_) return fmi2Fatal;
    ftm2_fast_drop((Shim*)c);
    ((Shim*)c)->stepped = ((Shim*)c)->terminated = 0;
    BEGIN(c);
    fmi2Status st = ftm2_merge((Shim*)c, f_(REAL(c)));
    char why[512];
    if (st < fmi2Error) ftm2_fast_attach((Shim*)c, why, sizeof why); /* the same class as at instantiation */
    return st;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    if (!LIVE(c)) return fmi2Error;
    if (((Shim*)c)->get_real) return ftm2_fast_get_real((Shim*)c, vr, n, v);
    CALL(fmi2GetReal, c, vr, n, v);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { CALL(fmi2GetInteger, c, vr, n, v); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { CALL(fmi2GetBoolean, c, vr, n, v); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { CALL(fmi2GetString, c, vr, n, v); }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    if (!LIVE(c)) return fmi2Error;
    if (((Shim*)c)->set_real) return ftm2_fast_set_real((Shim*)c, vr, n, v);
    CALL(fmi2SetReal, c, vr, n, v);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { CALL(fmi2SetInteger, c, vr, n, v); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { CALL(fmi2SetBoolean, c, vr, n, v); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { CALL(fmi2SetString, c, vr, n, v); }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s) { CALL(fmi2GetFMUstate, c, s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { CALL(fmi2SetFMUstate, c, s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s) { CALL(fmi2FreeFMUstate, c, s); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* n) { CALL(fmi2SerializedFMUstateSize, c, s, n); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { CALL(fmi2SerializeFMUstate, c, s, b, n); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s) { CALL(fmi2DeSerializeFMUstate, c, b, n, s); }

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{ CALL(fmi2GetDirectionalDerivative, c, u, nu, z, nz, dv, dz); }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real v[])
{ CALL(fmi2SetRealInputDerivatives, c, vr, n, order, v); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real v[])
{ CALL(fmi2GetRealOutputDerivatives, c, vr, n, order, v); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    static fmi2DoStepTYPE* f_ = NULL;
    if (!LIVE(c)) return fmi2Error;
    Shim* s = (Shim*)c;
    if (s->do_step) return ftm2_fast_do_step(s, t, h);
    if (!f_) f_ = (fmi2DoStepTYPE*)sym("fmi2DoStep");
    if (!f_) return fmi2Fatal;
    BEGIN(c);
    fmi2Status raw = f_(REAL(c), t, h, noSetPrior);
    if (raw == fmi2OK) {
        s->last_time = t + h;
        s->stepped = 1;
    } else if (raw == fmi2Discard) {
        s->terminated = 1; /* as pythonfmu: do_step returned False */
    }
    return ftm2_merge(s, raw);
}
fmi2Status fmi2CancelStep(fmi2Component c) { CALL(fmi2CancelStep, c); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status* v) { CALL(fmi2GetStatus, c, k, v); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real* v)
{
    if (LIVE(c) && k == fmi2LastSuccessfulTime && v) {
        *v = ((Shim*)c)->stepped ? ((Shim*)c)->last_time : NAN; /* no successful step since instantiate or reset */
        return fmi2OK;
    }
    CALL(fmi2GetRealStatus, c, k, v);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer* v) { CALL(fmi2GetIntegerStatus, c, k, v); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean* v)
{
    if (LIVE(c) && k == fmi2Terminated && v) {
        *v = ((Shim*)c)->terminated;
        return fmi2OK;
    }
    CALL(fmi2GetBooleanStatus, c, k, v);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String* v) { CALL(fmi2GetStringStatus, c, k, v); }
