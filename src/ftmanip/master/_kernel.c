/*
 * _kernel.c -- the inner loop of ftmanip's fixed-step master in C (loaded by kernel.py).
 *
 * Why: between two recorded points a communication point is a fixed sequence of FMI calls and
 * buffer copies. Run from Python that sequence costs about 6 us per point in the interpreter and
 * in ctypes (measured, docs/performance.md); here it costs the calls themselves. The sequence
 * ("program") is built once by algorithm.py from the same plan the Python loop executes, so both
 * give the same calls with the same arguments in the same order: identical results.
 */
#include <stddef.h>
#include <string.h>

typedef int (*get_real_f)(void*, const unsigned*, size_t, double*);
typedef int (*set_real_f)(void*, const unsigned*, size_t, const double*);
typedef int (*do_step_f)(void*, double, double, int);

enum { OP_COPY = 0, OP_SET_REAL = 1, OP_GET_REAL = 2, OP_DO_STEP = 3 };

typedef struct {
    int kind;
    void* fn;             /* fmi2SetReal / fmi2GetReal / fmi2DoStep of the FMU */
    void* component;
    const unsigned* vr;
    size_t n;             /* values (set/get) or bytes (copy) */
    double* values;       /* set/get: the value array; copy: destination */
    const double* src;    /* copy: source */
} Op;

/* Communication points k = k_begin .. k_end - 1 at t = t0 + k h, each running the program (the
   calls take noSetFMUStatePriorToCurrentPoint = true, as the Python loop does). Returns 0, or
   the first status above fmi2Warning with the point and the op index that returned it. */
__attribute__((visibility("default")))
int ftm_run(const Op* ops, size_t n_ops, double t0, double h, long long k_begin, long long k_end,
            long long* fail_k, long long* fail_op)
{
    for (long long k = k_begin; k < k_end; k++) {
        const double t = t0 + (double)k * h;
        for (size_t i = 0; i < n_ops; i++) {
            const Op* o = &ops[i];
            int st = 0;
            switch (o->kind) {
            case OP_COPY: memmove(o->values, o->src, o->n); break;
            case OP_SET_REAL: st = ((set_real_f)o->fn)(o->component, o->vr, o->n, o->values); break;
            case OP_GET_REAL: st = ((get_real_f)o->fn)(o->component, o->vr, o->n, o->values); break;
            case OP_DO_STEP: st = ((do_step_f)o->fn)(o->component, t, h, 1); break;
            default: st = 4;
            }
            if (st > 1) {
                *fail_k = k;
                *fail_op = (long long)i;
                return st;
            }
        }
    }
    return 0;
}
