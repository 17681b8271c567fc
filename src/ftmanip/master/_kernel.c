/*
 * _kernel.c -- the inner loop of ftmanip's fixed-step master in C (loaded by kernel.py).
 *
 * Why: a communication point is a fixed sequence of FMI calls and buffer copies (two sequences:
 * with and without recording). Run from Python a point costs about 6 us more in the interpreter
 * and in ctypes (measured, docs/performance.md); here it costs the calls themselves. The
 * sequences ("programs") are built once by algorithm.py from the same plan the Python loop
 * executes, so both make the same calls with the same arguments in the same order: identical
 * results.
 */
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

typedef int (*get_real_f)(void*, const unsigned*, size_t, double*);
typedef int (*set_real_f)(void*, const unsigned*, size_t, const double*);
typedef int (*do_step_f)(void*, double, double, int);
/* FMI 3.0 (fmi3GetFloat64, fmi3SetFloat64, fmi3DoStep): arrays, so a count of values beside the
   count of value references, and doStep's results in its arguments */
typedef int (*get_f64_f)(void*, const unsigned*, size_t, double*, size_t);
typedef int (*set_f64_f)(void*, const unsigned*, size_t, const double*, size_t);
typedef int (*do_step3_f)(void*, double, double, bool, bool*, bool*, bool*, double*);

#define FTM_STOPPED (-1)

enum { OP_COPY = 0, OP_SET_REAL = 1, OP_GET_REAL = 2, OP_DO_STEP = 3, OP_RECORD = 4, OP_RECORD_TIME = 5,
       OP_SET_F64 = 6, OP_GET_F64 = 7, OP_DO_STEP3 = 8 };

typedef struct {
    int kind;
    void* fn;             /* fmi2SetReal / fmi2GetReal / fmi2DoStep of the FMU */
    void* component;
    const unsigned* vr;
    size_t n;             /* values (set/get) or bytes (copy, record) */
    double* values;       /* set/get: the value array; copy: destination */
    const double* src;    /* copy, record: source */
    size_t offset;        /* record: byte offset in the row; FMI 3.0 set/get: the number of value references */
} Op;

static int run_ops(const Op* ops, size_t n_ops, double t, double h, double* row, int* recorded, size_t* failed)
{
    for (size_t i = 0; i < n_ops; i++) {
        const Op* o = &ops[i];
        int st = 0;
        switch (o->kind) {
        case OP_COPY: memmove(o->values, o->src, o->n); break;
        case OP_SET_REAL: st = ((set_real_f)o->fn)(o->component, o->vr, o->n, o->values); break;
        case OP_GET_REAL: st = ((get_real_f)o->fn)(o->component, o->vr, o->n, o->values); break;
        case OP_DO_STEP: st = ((do_step_f)o->fn)(o->component, t, h, 1); break;
        case OP_SET_F64: st = ((set_f64_f)o->fn)(o->component, o->vr, o->offset, o->values, o->n); break;
        case OP_GET_F64: st = ((get_f64_f)o->fn)(o->component, o->vr, o->offset, o->values, o->n); break;
        case OP_DO_STEP3: {
            bool event = false, terminate = false, early = false;
            double last = t;
            st = ((do_step3_f)o->fn)(o->component, t, h, true, &event, &terminate, &early, &last);
            if (st <= 1 && terminate) st = 3; /* the FMU asked to end the simulation: as the Python loop */
            break;
        }
        case OP_RECORD: if (row) memcpy((char*)row + o->offset, o->src, o->n); break;
        case OP_RECORD_TIME: if (row) { row[0] = t; *recorded = 1; } break;
        default: st = 4;
        }
        if (st > 1) {
            *failed = i;
            return st;
        }
    }
    return 0;
}

/* Communication points k = k_begin .. k_end - 1 at t = t0 + k h.  Points with k % every == 0 run
   the ``full`` program (all outputs read and recorded as row *n_rows of ``rows``, then stepped;
   no row beyond ``capacity``), the others the ``plain`` one (connected outputs only).  The calls take
   noSetFMUStatePriorToCurrentPoint = true, as the Python loop does.  Returns 0, or the first
   status above fmi2Warning with the point and the op index (full program: n_plain + index), or
   FTM_STOPPED with *fail_k the first point not run when *stop is set: it is read before every
   point (a signal handler sets it), and every ``check_every`` points ``check_signals`` (Python's
   PyErr_CheckSignals) runs the pending handlers, for FMUs whose steps run no Python code. */
__attribute__((visibility("default")))
int ftm_run(const Op* plain, size_t n_plain, const Op* full, size_t n_full, double t0, double h,
            long long k_begin, long long k_end, long long every,
            double* rows, size_t row_len, long long capacity, long long* n_rows,
            long long* fail_k, long long* fail_op,
            const volatile int* stop, int (*check_signals)(void), long long check_every)
{
    long long countdown = check_every;
    for (long long k = k_begin; k < k_end; k++) {
        const double t = t0 + (double)k * h;
        if (check_signals && --countdown <= 0) {
            countdown = check_every;
            if (check_signals() < 0) {  /* a handler raised: the exception is pending for ctypes */
                *fail_k = k;
                return FTM_STOPPED;
            }
        }
        if (*stop) {
            *fail_k = k;
            return FTM_STOPPED;
        }
        size_t failed = 0;
        int st, recorded = 0;
        if (k % every == 0) {
            double* row = *n_rows < capacity ? rows + (size_t)*n_rows * row_len : NULL;
            st = run_ops(full, n_full, t, h, row, &recorded, &failed);
            if (recorded) (*n_rows)++;  /* kept even if a later call of the point fails */
            failed += n_plain;
        } else {
            st = run_ops(plain, n_plain, t, h, NULL, &recorded, &failed);
        }
        if (st) {
            *fail_k = k;
            *fail_op = (long long)failed;
            return st;
        }
    }
    return 0;
}
