/*
 * db_util.c - the helpers every database module shares (see db_int.h): the
 * text buffer COPY rows and array literals are built in, query wrappers
 * that turn a failed result into "<step>: <reason>", and COPY in text and
 * binary format with every PQputCopyData / PQputCopyEnd / PQgetResult
 * checked.
 */
#include "db_int.h"
#include "errmsg.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Rows are sent once the buffer holds this much; also the largest slice
 * handed to PQputCopyData, whose length is an int. */
#define COPY_FLUSH_BYTES (1u << 20)

/* Room for a server reason: libpq's message with DETAIL, HINT and CONTEXT
 * lines fits; the caller's err buffer is what finally bounds it. */
#define REASON_LEN 2048

/* ---- Text buffer ------------------------------------------------------ */

void sbuf_copy_text (sbuf_t *b, const char *s)
{
    for (; *s; s++) {
        sbuf_reserve (b, 3);
        if (b->failed)
            return;
        char c = *s;
        if (c == '\\' || c == '\t' || c == '\n' || c == '\r') {
            b->data[b->len++] = '\\';
            c = c == '\t' ? 't' : c == '\n' ? 'n' : c == '\r' ? 'r' : '\\';
        }
        b->data[b->len++] = c;
        b->data[b->len] = '\0';
    }
}

void sbuf_double (sbuf_t *b, double v)
{
    if (isnan (v))
        sbuf_printf (b, "\\N");
    else
        sbuf_printf (b, "%.17g", v);
}

void sbuf_uint_array (sbuf_t *b, const uint32_t *v, size_t n)
{
    sbuf_printf (b, "{");
    for (size_t i = 0; i < n; i++)
        sbuf_printf (b, i ? ",%u" : "%u", v[i]);
    sbuf_printf (b, "}");
}

const char *db_bool_text (int b) { return b ? "t" : "f"; }

/* ---- Queries ---------------------------------------------------------- */

const char *pq_reason (PGconn *conn, const PGresult *res, char *buf, size_t len)
{
    const char *m = res ? PQresultErrorMessage (res) : NULL;
    if (!m || !*m)
        m = PQerrorMessage (conn);
    if (!m || !*m)
        m = "unknown error";
    snprintf (buf, len, "%s", m);
    for (char *q = buf; *q; q++)
        if (*q == '\n' || *q == '\t')
            *q = ' ';
    size_t n = strlen (buf);
    while (n > 0 && buf[n - 1] == ' ')
        buf[--n] = '\0';
    return buf;
}

/* err = "<step>: <reason>" for a failed result (or connection). */
static void s_fail_step (PGconn *conn, const PGresult *res, const char *step, const char *what,
                       char *err, size_t err_len)
{
    char why[REASON_LEN];
    err_set (err, err_len, "%s: %s%s", step, what, pq_reason (conn, res, why, sizeof why));
}

int db_exec_cmd (PGconn *conn, const char *sql, const char *step, char *err, size_t err_len)
{
    PGresult *r = PQexec (conn, sql);
    ExecStatusType st = PQresultStatus (r);
    int rc = (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) ? 0 : -1;
    if (rc != 0)
        s_fail_step (conn, r, step, "", err, err_len);
    PQclear (r);
    return rc;
}

PGresult *db_exec_params (PGconn *conn, const char *sql, int n, const char *const *vals,
                          const char *step, char *err, size_t err_len)
{
    PGresult *r = PQexecParams (conn, sql, n, NULL, vals, NULL, NULL, 0);
    ExecStatusType st = PQresultStatus (r);
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK)
        return r;
    s_fail_step (conn, r, step, "", err, err_len);
    PQclear (r);
    return NULL;
}

int db_exec_params_cmd (PGconn *conn, const char *sql, int n, const char *const *vals,
                        const char *step, char *err, size_t err_len)
{
    PGresult *r = db_exec_params (conn, sql, n, vals, step, err, err_len);
    if (!r)
        return -1;
    PQclear (r);
    return 0;
}

void db_rollback (PGconn *conn)
{
    /* A lost connection has nothing to roll back, and an idle one has no
     * transaction; either way a ROLLBACK would only add a warning. */
    if (PQstatus (conn) != CONNECTION_OK)
        return;
    if (PQtransactionStatus (conn) == PQTRANS_IDLE)
        return;
    PGresult *r = PQexec (conn, "ROLLBACK");
    PQclear (r);
}

/* ---- COPY ------------------------------------------------------------- */

int db_copy_begin (db_copy_t *c, PGconn *conn, const char *sql, const char *step, char *err,
                   size_t err_len)
{
    memset (c, 0, sizeof *c);
    c->conn = conn;
    c->step = step;
    PGresult *r = PQexec (conn, sql);
    int ok = PQresultStatus (r) == PGRES_COPY_IN;
    if (!ok)
        s_fail_step (conn, r, step, "starting COPY: ", err, err_len);
    PQclear (r);
    return ok ? 0 : -1;
}

/* Sends the buffered rows, in slices PQputCopyData's int length can hold. */
static int s_copy_flush (db_copy_t *c, char *err, size_t err_len)
{
    if (c->buf.failed) {
        err_set (err, err_len, "%s: out of memory building COPY rows", c->step);
        return -1;
    }
    for (size_t off = 0; off < c->buf.len;) {
        size_t k = c->buf.len - off > COPY_FLUSH_BYTES ? COPY_FLUSH_BYTES : c->buf.len - off;
        if (PQputCopyData (c->conn, c->buf.data + off, (int) k) != 1) {
            s_fail_step (c->conn, NULL, c->step, "sending COPY data: ", err, err_len);
            return -1;
        }
        off += k;
    }
    c->buf.len = 0;
    return 0;
}

int db_copy_row_done (db_copy_t *c, char *err, size_t err_len)
{
    if (c->buf.failed || c->buf.len >= COPY_FLUSH_BYTES)
        return s_copy_flush (c, err, err_len);
    return 0;
}

int db_copy_end (db_copy_t *c, int ok, char *err, size_t err_len)
{
    int rc = 0;
    /* The binary trailer: a field count of -1. */
    if (ok && c->binary) {
        static const char trailer[2] = {'\xff', '\xff'};
        sbuf_reserve (&c->buf, sizeof trailer);
        if (!c->buf.failed) {
            memcpy (c->buf.data + c->buf.len, trailer, sizeof trailer);
            c->buf.len += sizeof trailer;
        }
    }
    if (ok && s_copy_flush (c, err, err_len) != 0)
        ok = 0, rc = -1;
    if (PQputCopyEnd (c->conn, ok ? NULL : "aborted by client") != 1) {
        if (rc == 0)
            s_fail_step (c->conn, NULL, c->step, "ending COPY: ", err, err_len);
        rc = -1;
    }
    /* Every result is drained, so the connection is ready for the next
     * statement (or the ROLLBACK) whatever happened. */
    PGresult *r;
    while ((r = PQgetResult (c->conn)) != NULL) {
        if (PQresultStatus (r) != PGRES_COMMAND_OK) {
            if (rc == 0 && ok)
                s_fail_step (c->conn, r, c->step, "", err, err_len);
            rc = -1;
        }
        PQclear (r);
    }
    if (!ok)
        rc = -1;
    sbuf_free (&c->buf);
    return rc;
}

int db_copy_close (db_copy_t *c, int rc, char *err, size_t err_len)
{
    int end = db_copy_end (c, rc == 0, err, err_len);
    return rc == 0 && end == 0 ? 0 : -1;
}

int db_copy_buffer (PGconn *conn, const char *sql, sbuf_t *b, const char *step, char *err,
                    size_t err_len)
{
    if (b->failed) {
        err_set (err, err_len, "%s: out of memory building COPY rows", step);
        sbuf_free (b);
        return -1;
    }
    db_copy_t c;
    if (db_copy_begin (&c, conn, sql, step, err, err_len) != 0) {
        sbuf_free (b);
        return -1;
    }
    c.buf = *b;
    memset (b, 0, sizeof *b);
    return db_copy_end (&c, 1, err, err_len);
}

int db_stage_copy (PGconn *conn, const char *create_sql, const char *copy_sql, sbuf_t *b,
                   const char *step, char *err, size_t err_len)
{
    if (db_exec_params_cmd (conn, create_sql, 0, NULL, step, err, err_len) != 0) {
        sbuf_free (b);
        return -1;
    }
    return db_copy_buffer (conn, copy_sql, b, step, err, err_len);
}

/* ---- COPY in binary format -------------------------------------------- */

/* Appends n raw bytes. */
static void s_put (sbuf_t *b, const void *p, size_t n)
{
    sbuf_reserve (b, n);
    if (b->failed)
        return;
    memcpy (b->data + b->len, p, n);
    b->len += n;
}

/* Appends v's low `bytes` bytes, most significant first (network order). */
static void s_put_be (sbuf_t *b, uint64_t v, int bytes)
{
    unsigned char o[8];
    for (int i = 0; i < bytes; i++)
        o[i] = (unsigned char) (v >> (8 * (bytes - 1 - i)));
    s_put (b, o, (size_t) bytes);
}

/* Appends v's low `bytes` bytes, least significant first (EWKB's NDR). */
static void s_put_le (sbuf_t *b, uint64_t v, int bytes)
{
    unsigned char o[8];
    for (int i = 0; i < bytes; i++)
        o[i] = (unsigned char) (v >> (8 * i));
    s_put (b, o, (size_t) bytes);
}

static uint64_t s_bits64 (double v)
{
    uint64_t u;
    memcpy (&u, &v, sizeof u);
    return u;
}

int db_copy_begin_binary (db_copy_t *c, PGconn *conn, const char *sql, const char *step,
                          char *err, size_t err_len)
{
    if (db_copy_begin (c, conn, sql, step, err, err_len) != 0)
        return -1;
    c->binary = 1;
    /* Signature, flags (no OIDs), header extension length 0. */
    static const char sig[11] = {'P', 'G', 'C', 'O', 'P', 'Y', '\n', '\xff', '\r', '\n', '\0'};
    s_put (&c->buf, sig, sizeof sig);
    s_put_be (&c->buf, 0, 4);
    s_put_be (&c->buf, 0, 4);
    return 0;
}

void db_bin_row (sbuf_t *b, uint16_t n_fields) { s_put_be (b, n_fields, 2); }

void db_bin_null (sbuf_t *b) { s_put_be (b, 0xffffffffu, 4); }

void db_bin_int4 (sbuf_t *b, int32_t v)
{
    s_put_be (b, 4, 4);
    s_put_be (b, (uint32_t) v, 4);
}

void db_bin_int8 (sbuf_t *b, int64_t v)
{
    s_put_be (b, 8, 4);
    s_put_be (b, (uint64_t) v, 8);
}

void db_bin_float4 (sbuf_t *b, float v)
{
    uint32_t u;
    memcpy (&u, &v, sizeof u);
    s_put_be (b, 4, 4);
    s_put_be (b, u, 4);
}

void db_bin_float8 (sbuf_t *b, double v)
{
    s_put_be (b, 8, 4);
    s_put_be (b, s_bits64 (v), 8);
}

void db_bin_bool (sbuf_t *b, int v)
{
    s_put_be (b, 1, 4);
    s_put_be (b, v ? 1 : 0, 1);
}

void db_bin_text (sbuf_t *b, const char *s)
{
    size_t n = strlen (s);
    s_put_be (b, (uint32_t) n, 4);
    s_put (b, s, n);
}

/* Writes v big-endian at p. */
static unsigned char *s_be32 (unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char) (v >> 24);
    p[1] = (unsigned char) (v >> 16);
    p[2] = (unsigned char) (v >> 8);
    p[3] = (unsigned char) v;
    return p + 4;
}

/* PostgreSQL's oid of int4, the element type named in a binary array. */
#define PG_INT4_OID 23u

void db_bin_int4_array (sbuf_t *b, const uint32_t *v, size_t n)
{
    /* array_recv's layout: dimensions, has-nulls flag, element type, then
     * per dimension its length and lower bound, then each element as its
     * length and value. An empty array has no dimension. */
    size_t body = 12 + (n ? 8 : 0) + 8 * n;
    sbuf_reserve (b, 4 + body);
    if (b->failed)
        return;
    unsigned char *p = (unsigned char *) b->data + b->len;
    p = s_be32 (p, (uint32_t) body);
    p = s_be32 (p, n ? 1u : 0u);
    p = s_be32 (p, 0);
    p = s_be32 (p, PG_INT4_OID);
    if (n) {
        p = s_be32 (p, (uint32_t) n);
        p = s_be32 (p, 1);
    }
    for (size_t i = 0; i < n; i++) {
        p = s_be32 (p, 4);
        p = s_be32 (p, v[i]);
    }
    b->len += 4 + body;
}

/* EWKB geometry types and the flag saying an SRID follows the type. */
#define EWKB_POINT 1u
#define EWKB_LINESTRING 2u
#define EWKB_POLYGON 3u
#define EWKB_SRID_FLAG 0x20000000u

/* The field length and the EWKB header: byte order, type, SRID. */
static void s_ewkb_head (sbuf_t *b, size_t payload, uint32_t type, int32_t srid)
{
    s_put_be (b, (uint32_t) (1 + 4 + 4 + payload), 4);
    s_put_le (b, 1, 1);
    s_put_le (b, type | EWKB_SRID_FLAG, 4);
    s_put_le (b, (uint32_t) srid, 4);
}

static void s_ewkb_xy (sbuf_t *b, double x, double y)
{
    s_put_le (b, s_bits64 (x), 8);
    s_put_le (b, s_bits64 (y), 8);
}

void db_bin_point (sbuf_t *b, int32_t srid, double x, double y)
{
    s_ewkb_head (b, 16, EWKB_POINT, srid);
    s_ewkb_xy (b, x, y);
}

void db_bin_linestring (sbuf_t *b, int32_t srid, const double *x, const double *y, uint32_t n)
{
    s_ewkb_head (b, 4 + 16 * (size_t) n, EWKB_LINESTRING, srid);
    s_put_le (b, n, 4);
    for (uint32_t i = 0; i < n; i++)
        s_ewkb_xy (b, x[i], y[i]);
}

void db_bin_box (sbuf_t *b, int32_t srid, const double box[4])
{
    s_ewkb_head (b, 4 + 4 + 5 * 16, EWKB_POLYGON, srid);
    s_put_le (b, 1, 4);
    s_put_le (b, 5, 4);
    s_ewkb_xy (b, box[0], box[1]);
    s_ewkb_xy (b, box[2], box[1]);
    s_ewkb_xy (b, box[2], box[3]);
    s_ewkb_xy (b, box[0], box[3]);
    s_ewkb_xy (b, box[0], box[1]);
}
