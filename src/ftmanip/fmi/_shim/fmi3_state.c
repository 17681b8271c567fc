/*
 * fmi3_state.c -- the FMI 3.0 front end's FMU state (the front end's parts: fmi3_front.h):
 * fmi3GetFMUState, fmi3SetFMUState, fmi3FreeFMUState and the serialization, each state a Python
 * object of ftmanip.fmi.fmi3.Instance (get_state, set_state, serialize, deserialize) behind a
 * marked block, so that a NULL, freed or foreign state is an error, not a crash.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi3_front.h"

#define STATE_MAGIC 0x66746d3373746174ULL

typedef struct { unsigned long long magic; PyObject* obj; } State;

/* ---------------------------------------------------------------------------- FMU state */
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState* FMUState)
{
    ENTER(c, "fmi3GetFMUState");
    if (!FMUState) {
        ftm3_logf(s, fmi3Error, "fmi3GetFMUState: FMUState is NULL");
        st = fmi3Error;
    } else {
        PyObject* obj = py.CallMethod(s->inst, "get_state", NULL);
        if (!obj) {
            ftm3_py_failure(s, call_);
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
        ftm3_logf(s, fmi3Error, "%s: FMUState is not a state of this FMU (NULL or freed)", call);
        return NULL;
    }
    return x;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState)
{
    ENTER(c, "fmi3SetFMUState");
    State* x = state_of(s, FMUState, call_);
    if (!x) st = fmi3Error;
    else st = ftm3_call_void(s, call_, py.CallMethod(s->inst, "set_state", "O", x->obj));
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
    if (!b) ftm3_py_failure(s, call);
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
        ftm3_logf(s, fmi3Error, "fmi3SerializeFMUState: size = %zu is too small: the state takes %zd bytes "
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
        ftm3_py_failure(s, call_);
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
