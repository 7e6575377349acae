/*
 * sbuf.c - a growing text buffer (see sbuf.h).
 */
#include "sbuf.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void sbuf_free (sbuf_t *b)
{
    free (b->data);
    memset (b, 0, sizeof *b);
}

void sbuf_reserve (sbuf_t *b, size_t extra)
{
    if (b->failed || b->len + extra < b->cap)
        return;
    size_t cap = b->cap ? b->cap : 4096;
    while (b->len + extra >= cap)
        cap *= 2;
    char *p = realloc (b->data, cap);
    if (!p) {
        b->failed = 1;
        return;
    }
    b->data = p;
    b->cap = cap;
}

void sbuf_printf (sbuf_t *b, const char *fmt, ...)
{
    va_list ap;
    /* Most appends are short: one vsnprintf into reserved room, a second
     * only when the text did not fit. */
    sbuf_reserve (b, 256);
    if (b->failed)
        return;
    va_start (ap, fmt);
    int n = vsnprintf (b->data + b->len, b->cap - b->len, fmt, ap);
    va_end (ap);
    if (n < 0) {
        b->failed = 1;
        return;
    }
    if ((size_t) n >= b->cap - b->len) {
        sbuf_reserve (b, (size_t) n + 1);
        if (b->failed)
            return;
        va_start (ap, fmt);
        vsnprintf (b->data + b->len, b->cap - b->len, fmt, ap);
        va_end (ap);
    }
    b->len += (size_t) n;
}
