/*
 * errmsg.c - filling a caller's error buffer (see errmsg.h).
 */
#include "errmsg.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static void s_err_vset (char *err, size_t err_len, const char *fmt, va_list ap)
    __attribute__ ((format (printf, 3, 0)));

static void s_err_vset (char *err, size_t err_len, const char *fmt, va_list ap)
{
    if (!err || err_len == 0)
        return;
    vsnprintf (err, err_len, fmt, ap);
    size_t n = strlen (err);
    while (n > 0 && (err[n - 1] == '\n' || err[n - 1] == ' ' || err[n - 1] == '\r'))
        err[--n] = '\0';
}

void err_set (char *err, size_t err_len, const char *fmt, ...)
{
    va_list ap;
    va_start (ap, fmt);
    s_err_vset (err, err_len, fmt, ap);
    va_end (ap);
}

int err_fail (char *err, size_t err_len, const char *fmt, ...)
{
    va_list ap;
    va_start (ap, fmt);
    s_err_vset (err, err_len, fmt, ap);
    va_end (ap);
    return -1;
}
