/*
 * fast_path.c -- fmi2GetReal, fmi2SetReal and fmi2DoStep straight to the Python slave (FMI 2.0;
 * shim.h; docs/notes/fmi-glue.md; about 10 us per closed-loop step, docs/performance.md).
 *
 * pythonfmu's C++ wrapper looks each method up by name, builds lists element by element and scans
 * the log queue with several attribute lookups on every call.  Instead the shim keeps the slave's
 * bound get_real / set_real / do_step (and get_span / set_span for consecutive value references,
 * the same without per-element work), forwards the queued log messages itself, and reads and
 * writes the Reals that need no Python code (the slave's direct_masks) straight from and into the
 * slave's value list.  Same methods, same values, same messages: the results are identical.  The
 * slave is handed over at instantiation by ftmanip.fmi.handover.take_pending, under the native
 * contract FTM_CONTRACT (listed in ftmanip.fmi.handover).  If anything is missing, or with
 * FTMANIP_FMI_FASTPATH=0, every call goes through pythonfmu as before.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "shim.h"

#define py ftm_py

static int fast_enabled(void)
{
    const char* env = getenv("FTMANIP_FMI_FASTPATH");
    return !(env && strcmp(env, "0") == 0);
}

void ftm2_fast_drop(Shim* s)
{
    if (!s->get_real) return;
    int g = py.GILState_Ensure();
    py.DecRef(s->get_real); py.DecRef(s->set_real); py.DecRef(s->do_step); py.DecRef(s->queue);
    PyObject* opt[] = {s->get_span, s->set_span, s->values, s->direct, s->slave, s->stale_name};
    for (int i = 0; i < 6; i++) if (opt[i]) py.DecRef(opt[i]);
    py.GILState_Release(g);
    s->get_real = s->set_real = s->do_step = s->queue = s->get_span = s->set_span = s->values = s->direct = NULL;
    s->slave = s->stale_name = NULL;
    s->direct_mask = s->set_mask = NULL;
    s->direct_len = s->set_len = 0;
}

/* Take the slave that ftmanip.fmi.slave created during the real fmi2Instantiate / fmi2Reset, check
   that it keeps this binary's native contract (FTM_CONTRACT: the names and meanings the fast path
   relies on, listed in ftmanip.fmi.handover), and unless FTMANIP_FMI_FASTPATH=0 keep what the fast
   path calls.  0, with why, if the slave cannot be checked or keeps another contract. */
int ftm2_fast_attach(Shim* s, char* why, size_t nwhy)
{
    ftm2_fast_drop(s);
    if (!ftm_py_resolve()) return snprintf(why, nwhy, "the Python C API in this process lacks %s", ftm_py_missing()), 0;
    int g = py.GILState_Ensure();
    PyObject *mod = py.ImportModule("ftmanip.fmi.handover"), *take = NULL, *slave = NULL, *name = NULL, *contract = NULL;
    if (mod) take = py.GetAttrString(mod, "take_pending");
    if (take) slave = py.CallFunctionObjArgs(take, NULL);
    if (slave) name = py.GetAttrString(slave, "instance_name");
    const char* n = name ? py.UnicodeAsUTF8(name) : NULL;
    int found = n && strcmp(n, s->name) == 0;
    long version = -1;
    if (found) {
        contract = py.GetAttrString(slave, "native_contract");
        version = contract ? py.LongAsLong(contract) : -1;
    }
    if (py.ErrOccurred()) py.ErrClear();
    int ok = version == FTM_CONTRACT;
    if (!found)
        snprintf(why, nwhy, "the FMU's Python slave was not handed over (ftmanip.fmi.handover.take_pending gave no "
                 "slave named %.200s): its ftmanip does not belong to this binary; rebuild the FMU (ftmanip build)",
                 s->name);
    else if (version < 0)
        snprintf(why, nwhy, "native contract mismatch: this FMU's binary keeps version %d, its Python slave states "
                 "none (no native_contract: version 1 or older); rebuild the FMU (ftmanip build)", FTM_CONTRACT);
    else if (!ok)
        snprintf(why, nwhy, "native contract mismatch: this FMU's binary keeps version %d, its Python slave "
                 "version %ld (ftmanip.fmi.handover.NATIVE_CONTRACT); rebuild the FMU (ftmanip build)",
                 FTM_CONTRACT, version);
    if (ok && fast_enabled()) {
        s->get_real = py.GetAttrString(slave, "get_real");
        s->set_real = py.GetAttrString(slave, "set_real");
        s->do_step = py.GetAttrString(slave, "do_step");
        s->queue = py.GetAttrString(slave, "log_queue");
        s->get_span = py.GetAttrString(slave, "get_span");
        s->set_span = py.GetAttrString(slave, "set_span");
        s->values = py.GetAttrString(slave, "values");
        s->direct = py.GetAttrString(slave, "direct_masks");  /* bytes: [0, n) get mask, [n, 2n) set mask */
        PyObject* ft = py.GetAttrString(slave, "has_computed_outputs");
        s->stale_name = py.UnicodeFromString("outputs_stale");
        ptrdiff_t nv = s->values ? py.ListSize(s->values) : -1;
        ptrdiff_t nd = s->direct ? py.BytesSize(s->direct) : -1;
        if (nv >= 0 && nd == 2 * nv && ft && s->stale_name) {
            s->direct_mask = py.BytesAsString(s->direct);
            s->direct_len = (size_t)nv;
            s->set_mask = s->direct_mask + nv;
            s->set_len = (size_t)nv;
            s->computed = py.ObjectIsTrue(ft) == 1;
            s->slave = slave;
            py.IncRef(slave);
        }
        if (ft) py.DecRef(ft);
        if (py.ErrOccurred()) py.ErrClear();
    }
    PyObject* objs[] = {contract, name, slave, take, mod};
    for (int i = 0; i < 5; i++) if (objs[i]) py.DecRef(objs[i]);
    int complete = s->get_real && s->set_real && s->do_step && s->queue;
    py.GILState_Release(g);
    if (!complete) {
        PyObject* o[] = {s->get_real, s->set_real, s->do_step, s->queue, s->get_span, s->set_span,
                         s->values, s->direct, s->slave, s->stale_name};
        s->get_real = s->set_real = s->do_step = s->queue = s->get_span = s->set_span = s->values = s->direct = NULL;
        s->slave = s->stale_name = NULL;
        s->direct_mask = s->set_mask = NULL;
        s->direct_len = s->set_len = 0;
        g = py.GILState_Ensure();
        for (int i = 0; i < 10; i++) if (o[i]) py.DecRef(o[i]);
        py.GILState_Release(g);
    }
    return ok;
}

/* Forward the messages the call queued (what pythonfmu does at the end of every call). */
static void fast_flush(Shim* s)
{
    ptrdiff_t n = py.ObjectSize(s->queue);
    for (ptrdiff_t i = 0; i < n; i++) {
        PyObject* m = py.SequenceGetItem(s->queue, i);
        if (!m) break;
        PyObject *st = py.GetAttrString(m, "status"), *cat = py.GetAttrString(m, "category"),
                 *msg = py.GetAttrString(m, "msg");
        PyObject *cs = cat && cat != py.None ? py.ObjectStr(cat) : NULL, *ms = msg ? py.ObjectStr(msg) : NULL;
        long status = st ? py.LongAsLong(st) : fmi2Error;
        const char* c = cs ? py.UnicodeAsUTF8(cs) : "";
        const char* t = ms ? py.UnicodeAsUTF8(ms) : "";
        if (py.ErrOccurred()) py.ErrClear();
        ftm2_logger(s, s->name, (fmi2Status)(status < 0 || status > fmi2Fatal ? fmi2Error : status), c ? c : "", t ? t : "");
        PyObject* objs[] = {ms, cs, msg, cat, st, m};
        for (int k = 0; k < 6; k++) if (objs[k]) py.DecRef(objs[k]);
    }
    if (n > 0) py.SequenceDelSlice(s->queue, 0, n);
    if (py.ErrOccurred()) py.ErrClear();
}

/* A Python exception escaped the slave (its base class catches everything, so this is a bug):
   log it with its text and fail the call with fmi2Error. */
static void fast_exception(Shim* s, const char* call)
{
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    if (py.ErrGetRaisedException) value = py.ErrGetRaisedException();
    else py.ErrFetch(&type, &value, &tb);
    PyObject* str = value ? py.ObjectStr(value) : NULL;
    const char* text = str ? py.UnicodeAsUTF8(str) : NULL;
    char buf[1024];
    snprintf(buf, sizeof(buf), "%s: Python exception in the slave: %s", call, text ? text : "(no message)");
    if (py.ErrOccurred()) py.ErrClear();
    PyObject* objs[] = {str, type, value, tb};
    for (int i = 0; i < 4; i++) if (objs[i]) py.DecRef(objs[i]);
    ftm2_logger(s, s->name, fmi2Error, "logStatusError", buf);
}

static PyObject* vr_tuple(const fmi2ValueReference vr[], size_t n)
{
    PyObject* t = py.TupleNew((ptrdiff_t)n);
    if (!t) return NULL;
    for (size_t i = 0; i < n; i++) py.TupleSetItem(t, (ptrdiff_t)i, py.LongFromUnsignedLong(vr[i]));
    return t;
}

static int consecutive(const fmi2ValueReference vr[], size_t n)
{
    for (size_t i = 1; i < n; i++)
        if (vr[i] != vr[0] + i) return 0;
    return n > 0;
}

/* Values that need no Python code (no output computed on read): copied from the value list. */
static int direct_get(Shim* s, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    const char* m = s->direct_mask;
    if (!m) return 0;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= s->direct_len || !m[vr[i]]) return 0;
    for (size_t i = 0; i < n; i++) {
        PyObject* x = py.ListGetItem(s->values, (ptrdiff_t)vr[i]);  /* borrowed */
        v[i] = x ? py.FloatAsDouble(x) : 0.0;
    }
    if (py.ErrOccurred()) {  /* not a float (a bug of the slave): let Python say it */
        py.ErrClear();
        return 0;
    }
    return 1;
}

fmi2Status ftm2_fast_get_real(Shim* s, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    int g = ftm_py_gil();
    ftm_call_begin(&s->log);
    fmi2Status st = fmi2OK;
    if (direct_get(s, vr, n, v)) {
        py.GILState_Release(g);
        return fmi2OK;
    }
    PyObject *a = NULL, *b = NULL, *res = NULL;
    if (s->get_span && consecutive(vr, n)) {  /* get_span(lo, hi) = get_real(range(lo, hi)) */
        a = py.LongFromUnsignedLong(vr[0]);
        b = py.LongFromUnsignedLong(vr[0] + n);
        if (a && b) res = py.CallFunctionObjArgs(s->get_span, a, b, NULL);
    } else {
        a = vr_tuple(vr, n);
        if (a) res = py.CallFunctionObjArgs(s->get_real, a, NULL);
    }
    ptrdiff_t m = res ? py.ListSize(res) : -1;  /* both return a list */
    if (m == (ptrdiff_t)n) {
        for (size_t i = 0; i < n; i++) v[i] = py.FloatAsDouble(py.ListGetItem(res, (ptrdiff_t)i));
    }
    if (py.ErrOccurred()) {
        fast_exception(s, "fmi2GetReal");
        st = fmi2Error;
    } else if (m != (ptrdiff_t)n) {
        ftm2_logger(s, s->name, fmi2Error, "logStatusError", "fmi2GetReal: the slave returned a wrong number of values");
        st = fmi2Error;
    }
    PyObject* objs[] = {res, b, a};
    for (int i = 0; i < 3; i++) if (objs[i]) py.DecRef(objs[i]);
    fast_flush(s);
    py.GILState_Release(g);
    return ftm2_merge(s, st);
}

/* Finite values of Real inputs (always settable, nothing to do but mark the computed outputs
   stale, as set_real does): stored straight into the value list. */
static int direct_set(Shim* s, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    const char* m = s->set_mask;
    if (!m) return 0;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= s->set_len || !m[vr[i]] || !isfinite(v[i])) return 0;
    for (size_t i = 0; i < n; i++) {
        PyObject* x = py.FloatFromDouble(v[i]);
        if (!x || py.ListSetItem(s->values, (ptrdiff_t)vr[i], x) != 0) {  /* steals x */
            py.ErrClear();
            return 0;  /* the Python path then sets them all (and reports what failed) */
        }
    }
    if (s->computed && py.ObjectSetAttr(s->slave, s->stale_name, py.True) != 0) {
        py.ErrClear();
        return 0;
    }
    return 1;
}

fmi2Status ftm2_fast_set_real(Shim* s, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    int g = ftm_py_gil();
    ftm_call_begin(&s->log);
    fmi2Status st = fmi2OK;
    if (direct_set(s, vr, n, v)) {
        py.GILState_Release(g);
        return fmi2OK;
    }
    PyObject *a = NULL, *b = NULL, *res = NULL;
    PyObject* vals = py.TupleNew((ptrdiff_t)n);
    if (vals)
        for (size_t i = 0; i < n; i++) py.TupleSetItem(vals, (ptrdiff_t)i, py.FloatFromDouble(v[i]));
    if (s->set_span && consecutive(vr, n)) {  /* set_span(lo, hi, values) = set_real(range(lo, hi), values) */
        a = py.LongFromUnsignedLong(vr[0]);
        b = py.LongFromUnsignedLong(vr[0] + n);
        if (a && b && vals) res = py.CallFunctionObjArgs(s->set_span, a, b, vals, NULL);
    } else {
        a = vr_tuple(vr, n);
        if (a && vals) res = py.CallFunctionObjArgs(s->set_real, a, vals, NULL);
    }
    if (!res) {
        fast_exception(s, "fmi2SetReal");
        st = fmi2Error;
    }
    PyObject* objs[] = {res, vals, b, a};
    for (int i = 0; i < 4; i++) if (objs[i]) py.DecRef(objs[i]);
    fast_flush(s);
    py.GILState_Release(g);
    return ftm2_merge(s, st);
}

fmi2Status ftm2_fast_do_step(Shim* s, fmi2Real t, fmi2Real h)
{
    int g = ftm_py_gil();
    ftm_call_begin(&s->log);
    fmi2Status st = fmi2OK;
    PyObject *pt = py.FloatFromDouble(t), *ph = py.FloatFromDouble(h);
    PyObject* res = pt && ph ? py.CallFunctionObjArgs(s->do_step, pt, ph, NULL) : NULL;
    if (!res) {
        fast_exception(s, "fmi2DoStep");
        st = fmi2Error;
    } else if (!py.ObjectIsTrue(res)) {
        st = fmi2Discard; /* as pythonfmu: do_step returned False */
        s->terminated = 1;
    } else {
        s->last_time = t + h; /* as pythonfmu's wrapper: the step succeeded */
        s->stepped = 1;
    }
    PyObject* objs[] = {res, ph, pt};
    for (int i = 0; i < 3; i++) if (objs[i]) py.DecRef(objs[i]);
    fast_flush(s);
    py.GILState_Release(g);
    return ftm2_merge(s, st);
}
