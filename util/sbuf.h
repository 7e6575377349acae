/*
 * sbuf.h - a growing NUL-terminated text buffer, for building COPY rows,
 * SQL literals and files (GeoJSON) piece by piece.
 */
#ifndef RESIL_SBUF_H
#define RESIL_SBUF_H

#include <stddef.h>

/* A growing NUL-terminated text buffer; a zeroed sbuf_t is empty and ready.
 * An allocation failure sets failed and later appends are ignored, so a
 * caller builds a whole row or literal and checks failed once. The caller
 * owns data (sbuf_free). */
typedef struct {
    char *data;
    size_t len, cap;
    int failed;
} sbuf_t;

/* Frees the text and leaves b empty and reusable. */
void sbuf_free (sbuf_t *b);

/* Makes room for extra more bytes and a NUL, for callers that write into
 * data directly (checking failed first). */
void sbuf_reserve (sbuf_t *b, size_t extra);

void sbuf_printf (sbuf_t *b, const char *fmt, ...) __attribute__ ((format (printf, 2, 3)));

#endif
