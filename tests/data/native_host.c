/* A minimal non-Python FMI 2.0 co-simulation host for tests/native/test_native_host.py:
 *   native_host <unzipped FMU dir> <modelIdentifier> <guid> <steps> <h> <vr>...
 * instantiates, initialises, makes <steps> doSteps of <h> and prints the Reals <vr>... with %.17g,
 * after a first line "fast=<ftmanipFastPath(c)>" (-1 without that ftmanip shim symbol).
 * Exit status: 0 on success, 2 usage, 3 load, 4 instantiate, 5 a call failed. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void* C;
typedef int S; /* fmi2Status */
typedef struct {
    void (*logger)(void*, const char*, int, const char*, const char*, ...);
    void* (*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void*);
    void (*stepFinished)(void*, int);
    void* env;
} Callbacks;

static void logger(void* env, const char* name, int status, const char* cat, const char* msg, ...)
{
    (void)env; (void)cat;
    va_list ap;
    va_start(ap, msg);
    fprintf(stderr, "[%s %d] ", name, status);
    vfprintf(stderr, msg, ap);
    fputc('\n', stderr);
    va_end(ap);
}

typedef C (*Instantiate)(const char*, int, const char*, const char*, const Callbacks*, int, int);
typedef S (*Setup)(C, int, double, double, int, double);
typedef S (*Plain)(C);
typedef S (*Step)(C, double, double, int);
typedef S (*GetReal)(C, const unsigned*, size_t, double*);
typedef void (*Free)(C);
#define SYM(T, name) T name = (T)dlsym(lib, #name); if (!name) { fprintf(stderr, "no %s\n", #name); return 3; }

int main(int argc, char** argv)
{
    if (argc < 6) return 2;
    char path[4096], uri[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    void* lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 3; }
    SYM(Instantiate, fmi2Instantiate)
    SYM(Setup, fmi2SetupExperiment)
    SYM(Plain, fmi2EnterInitializationMode)
    SYM(Plain, fmi2ExitInitializationMode)
    SYM(Step, fmi2DoStep)
    SYM(GetReal, fmi2GetReal)
    SYM(Plain, fmi2Terminate)
    SYM(Free, fmi2FreeInstance)
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    C c = fmi2Instantiate("host", 1, argv[3], uri, &cb, 0, 0);
    if (!c) return 4;
    long steps = atol(argv[4]);
    double h = atof(argv[5]);
    int (*fast)(C) = (int (*)(C))dlsym(lib, "ftmanipFastPath");
    printf("fast=%d\n", fast ? fast(c) : -1);
    if (fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) > 1 || fmi2EnterInitializationMode(c) > 1 ||
        fmi2ExitInitializationMode(c) > 1) return 5;
    for (long k = 0; k < steps; k++)
        if (fmi2DoStep(c, k * h, h, 1) > 1) return 5;
    for (int i = 6; i < argc; i++) {
        unsigned vr = (unsigned)atol(argv[i]);
        double v;
        if (fmi2GetReal(c, &vr, 1, &v) > 1) return 5;
        printf("%.17g\n", v);
    }
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    return 0;
}
