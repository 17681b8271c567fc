/*
 * logger.c -- the logger core (FMI-version neutral; shim.h): messages escaped for importers.
 *
 * The shim's messages, and the Python side's it forwards, reach the importer as the format string
 * of its logger callback.  '%' is doubled, so that a message shows verbatim both in importers that
 * vsnprintf it and in ones that print it as it is (apart from %%).  The worst-status record of a
 * call is inline in shim.h (it runs on every call).
 */
#include <stdlib.h>
#include <string.h>

#include "shim.h"

char* ftm_escaped(const char* message)
{
    const char* m = message ? message : "";
    size_t n = strlen(m), extra = 0;
    for (size_t i = 0; i < n; i++) extra += (m[i] == '%');
    char* buf = (char*)malloc(n + extra + 1);
    if (!buf) return NULL;
    for (size_t i = 0, j = 0; i <= n; i++) {
        buf[j++] = m[i];
        if (m[i] == '%') buf[j++] = '%';
    }
    return buf;
}

void ftm_escape_into(char* out, size_t size, const char* message)
{
    size_t k = 0;
    if (!size) return;
    for (const char* p = message ? message : ""; *p && k + 2 < size; p++) {
        if (*p == '%') out[k++] = '%';
        out[k++] = *p;
    }
    out[k] = 0;
}
