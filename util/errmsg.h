/*
 * errmsg.h - the project's one way of filling a caller's error buffer.
 *
 * Every library function reports failure as -1 (or NULL) with a message in
 * a `char *err, size_t err_len` buffer the caller owns. err_set formats into
 * it (NULL or zero-length buffers are ignored) and trims trailing newlines
 * and spaces, so multi-line library messages (libpq's) print as one line.
 */
#ifndef RESIL_ERRMSG_H
#define RESIL_ERRMSG_H

#include <stddef.h>

void err_set (char *err, size_t err_len, const char *fmt, ...)
    __attribute__ ((format (printf, 3, 4)));

/* err_set, then returns -1: `return err_fail (err, len, "...", ...);`. */
int err_fail (char *err, size_t err_len, const char *fmt, ...)
    __attribute__ ((format (printf, 3, 4)));

#endif
