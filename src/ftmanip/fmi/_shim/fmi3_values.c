/*
 * fmi3_values.c -- the FMI 3.0 front end's typed get and set functions (the front end's parts:
 * fmi3_front.h): Float64, Int32, Boolean and String through ftmanip.fmi.fmi3.Instance, and the
 * types this FMU has no variables of.
 *
 * Fast path (the same as the FMI 2.0 shim's): fmi3GetFloat64 / fmi3SetFloat64 of variables that need
 * no Python code (the slave's _ft_direct masks) read and write the slave's value list directly;
 * consecutive Float64 variables go to the slave's get_span / set_span; everything else goes through
 * Instance's methods.  (fmi3DoStep, which calls the slave's do_step directly, is in fmi3_front.c.)
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_front.h"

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
        ftm3_py_failure(s, call_);
        st = fmi3Error;
    } else if (res == py.None) {
        st = fmi3Error;  /* logged by the Python side */
    } else if (py.ListSize(res) != (ptrdiff_t)nValues) {
        ftm3_logf(s, fmi3Error, "fmi3GetFloat64: the slave returned a wrong number of values");
        st = fmi3Error;
    } else {
        for (size_t i = 0; i < nValues; i++) values[i] = py.FloatAsDouble(py.ListGetItem(res, (ptrdiff_t)i));
        if (py.ErrOccurred()) {
            ftm3_py_failure(s, call_);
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
        st = ftm3_call_void(s, call_, vals ? py.CallFunction(s->set_span, "nnO", (ptrdiff_t)lo, (ptrdiff_t)hi, vals)
                                           : NULL);
    } else {
        vrs = vr_tuple(vr, nvr);
        st = ftm3_call_void(s, call_, vrs && vals ? py.CallMethod(s->inst, "set_float64", "OO", vrs, vals) : NULL);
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
        if (s->log.worst < fmi3Error) ftm3_logf(s, fmi3Error, "fmi3Get: the slave returned no values");
    } else if (!res) {
        ftm3_py_failure(s, "fmi3Get");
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
    PyObject* res = vrs && vals ? py.CallMethod(s->inst, "set_typed", "sOO", kind, vrs, vals) : NULL;
    fmi3Status st = ftm3_call_void(s, "fmi3Set", res);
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
            ftm3_logf(s, fmi3Error, "fmi3Get" #Name ": value reference %u is unknown: this FMU has "  \
                      "no " #Name " variables", (unsigned)vr[0]);                                     \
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
            ftm3_logf(s, fmi3Error, "fmi3Set" #Name ": value reference %u is unknown: this FMU has "  \
                      "no " #Name " variables", (unsigned)vr[0]);                                     \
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
        ftm3_logf(s, fmi3Error, "fmi3GetBinary: value reference %u is unknown: this FMU has no Binary variables",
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
        ftm3_logf(s, fmi3Error, "fmi3SetBinary: value reference %u is unknown: this FMU has no Binary variables",
                  (unsigned)vr[0]);
        st = fmi3Error;
    }
    LEAVE();
}
