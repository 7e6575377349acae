/*
 * db.c - PostgreSQL/PostGIS access for the whole project (see db.h):
 * connecting, migrations, storing studies with their areas and events,
 * storing episode batches exactly once, and computing the summaries.
 *
 * Every write is one transaction that either commits whole or is rolled
 * back; bulk rows go through COPY in text format, built in a growing buffer
 * that is flushed every megabyte so a city area never sits in memory twice.
 */
#include "db.h"

#include "stats.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Advisory lock keys ("resl" in ASCII): migrations take the session lock,
 * study storing takes transaction locks in the same class. */
#define DB_LOCK_CLASS 1919251308
#define DB_LOCK_MIGRATE 1
#define COPY_FLUSH_BYTES (1u << 20)

/* ---- Small helpers -------------------------------------------------------- */

typedef struct {
    char *data;
    size_t len, cap;
    int failed; /* allocation failure: later appends are ignored */
} sbuf_t;

static void sbuf_free (sbuf_t *b)
{
    free (b->data);
    memset (b, 0, sizeof *b);
}

static void sbuf_reserve (sbuf_t *b, size_t extra)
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

static void sbuf_printf (sbuf_t *b, const char *fmt, ...) __attribute__ ((format (printf, 2, 3)));

static void sbuf_printf (sbuf_t *b, const char *fmt, ...)
{
    va_list ap;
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

/* Appends s escaped for a COPY text-format field. */
static void sbuf_copy_text (sbuf_t *b, const char *s)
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

/* A double as COPY text: %.17g round-trips exactly; NAN is SQL NULL. */
static void sbuf_double (sbuf_t *b, double v)
{
    if (isnan (v))
        sbuf_printf (b, "\\N");
    else
        sbuf_printf (b, "%.17g", v);
}

static void set_err (char *err, size_t err_len, const char *fmt, ...)
    __attribute__ ((format (printf, 3, 4)));

static void set_err (char *err, size_t err_len, const char *fmt, ...)
{
    if (!err || err_len == 0)
        return;
    va_list ap;
    va_start (ap, fmt);
    vsnprintf (err, err_len, fmt, ap);
    va_end (ap);
    /* libpq messages span lines ("...failed: ...\n\tIs the server
     * running...?\n"); a log line must stay one line. */
    for (char *q = err; *q; q++)
        if (*q == '\n' || *q == '\t')
            *q = ' ';
    size_t n = strlen (err);
    while (n > 0 && (err[n - 1] == '\n' || err[n - 1] == ' '))
        err[--n] = '\0';
}

/* The server's reason for a failed result (or the connection's). */
static const char *pq_reason (PGconn *conn, const PGresult *res)
{
    const char *m = res ? PQresultErrorMessage (res) : NULL;
    if (!m || !*m)
        m = PQerrorMessage (conn);
    if (!m || !*m)
        m = "unknown error";
    return m;
}

/* Runs a fixed statement (no parameters). 0 / -1 with err naming step. */
static int exec_cmd (PGconn *conn, const char *sql, const char *step, char *err, size_t err_len)
{
    PGresult *r = PQexec (conn, sql);
    ExecStatusType st = PQresultStatus (r);
    int rc = (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) ? 0 : -1;
    if (rc != 0)
        set_err (err, err_len, "%s: %s", step, pq_reason (conn, r));
    PQclear (r);
    return rc;
}

/* PQexecParams with text parameters; returns the result when its status
 * is COMMAND_OK or TUPLES_OK, else NULL with err set. Caller clears it. */
static PGresult *exec_params (PGconn *conn, const char *sql, int n, const char *const *vals,
                              const char *step, char *err, size_t err_len)
{
    PGresult *r = PQexecParams (conn, sql, n, NULL, vals, NULL, NULL, 0);
    ExecStatusType st = PQresultStatus (r);
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK)
        return r;
    set_err (err, err_len, "%s: %s", step, pq_reason (conn, r));
    PQclear (r);
    return NULL;
}

static int exec_params_cmd (PGconn *conn, const char *sql, int n, const char *const *vals,
                            const char *step, char *err, size_t err_len)
{
    PGresult *r = exec_params (conn, sql, n, vals, step, err, err_len);
    if (!r)
        return -1;
    PQclear (r);
    return 0;
}

/* Rolls back after an error, keeping the first error message. */
static void rollback (PGconn *conn)
{
    if (PQstatus (conn) != CONNECTION_OK)
        return;
    if (PQtransactionStatus (conn) == PQTRANS_IDLE)
        return;
    PGresult *r = PQexec (conn, "ROLLBACK");
    PQclear (r);
}

/* ---- COPY --------------------------------------------------------------- */

typedef struct {
    PGconn *conn;
    const char *step;
    sbuf_t buf;
} copy_t;

static int copy_begin (copy_t *c, PGconn *conn, const char *sql, const char *step,
                       char *err, size_t err_len)
{
    memset (c, 0, sizeof *c);
    c->conn = conn;
    c->step = step;
    PGresult *r = PQexec (conn, sql);
    if (PQresultStatus (r) != PGRES_COPY_IN) {
        set_err (err, err_len, "%s: starting COPY: %s", step, pq_reason (conn, r));
        PQclear (r);
        return -1;
    }
    PQclear (r);
    return 0;
}

static int copy_flush (copy_t *c, char *err, size_t err_len)
{
    if (c->buf.failed) {
        set_err (err, err_len, "%s: out of memory building COPY rows", c->step);
        return -1;
    }
    if (c->buf.len == 0)
        return 0;
    if (PQputCopyData (c->conn, c->buf.data, (int) c->buf.len) != 1) {
        set_err (err, err_len, "%s: sending COPY data: %s", c->step, PQerrorMessage (c->conn));
        return -1;
    }
    c->buf.len = 0;
    return 0;
}

/* Flushes when the buffer passed the threshold; call after each row. */
static int copy_row_done (copy_t *c, char *err, size_t err_len)
{
    if (c->buf.failed || c->buf.len >= COPY_FLUSH_BYTES)
        return copy_flush (c, err, err_len);
    return 0;
}

/* Ends the COPY: with ok == 0 it is aborted (the server then fails it).
 * Returns 0 only when the server accepted every row. */
static int copy_end (copy_t *c, int ok, char *err, size_t err_len)
{
    int rc = 0;
    if (ok && copy_flush (c, err, err_len) != 0)
        ok = 0, rc = -1;
    if (PQputCopyEnd (c->conn, ok ? NULL : "aborted by client") != 1) {
        if (rc == 0)
            set_err (err, err_len, "%s: ending COPY: %s", c->step, PQerrorMessage (c->conn));
        rc = -1;
    }
    PGresult *r;
    while ((r = PQgetResult (c->conn)) != NULL) {
        if (PQresultStatus (r) != PGRES_COMMAND_OK) {
            if (rc == 0 && ok)
                set_err (err, err_len, "%s: %s", c->step, pq_reason (c->conn, r));
            rc = -1;
        }
        PQclear (r);
    }
    if (!ok)
        rc = -1;
    sbuf_free (&c->buf);
    return rc;
}

/* Ends a COPY whose rows were built with status rc: the result is 0 only
 * when both the rows and the server's answer were good. */
static int copy_close (copy_t *c, int rc, char *err, size_t err_len)
{
    int end = copy_end (c, rc == 0, err, err_len);
    return rc == 0 && end == 0 ? 0 : -1;
}

/* ---- Connection and migrations ----------------------------------------- */

/* Notices (e.g. "relation already exists, skipping") are expected chatter
 * of idempotent DDL; they must not reach stderr as unstructured lines. */
static void quiet_notice (void *arg, const char *message)
{
    (void) arg;
    (void) message;
}

PGconn *db_connect (const char *conninfo, char *err, size_t err_len)
{
    PGconn *conn = PQconnectdb (conninfo ? conninfo : "");
    if (!conn) {
        set_err (err, err_len, "cannot connect to PostgreSQL: out of memory");
        return NULL;
    }
    if (PQstatus (conn) != CONNECTION_OK) {
        set_err (err, err_len, "cannot connect to PostgreSQL: %s", PQerrorMessage (conn));
        PQfinish (conn);
        return NULL;
    }
    PQsetNoticeProcessor (conn, quiet_notice, NULL);
    if (exec_cmd (conn, "SET client_min_messages TO warning", "configuring session", err,
                  err_len) != 0) {
        PQfinish (conn);
        return NULL;
    }
    return conn;
}

typedef struct {
    int version;
    char name[256];
} migration_t;

static int cmp_migration (const void *a, const void *b)
{
    const migration_t *x = a, *y = b;
    return (x->version > y->version) - (x->version < y->version);
}

/* Lists NNN_*.sql in dir, sorted by version. Caller frees *out. */
static int list_migrations (const char *dir, migration_t **out, size_t *n_out, char *err,
                            size_t err_len)
{
    DIR *d = opendir (dir);
    if (!d) {
        set_err (err, err_len, "migrations: cannot open %s: %s", dir, strerror (errno));
        return -1;
    }
    migration_t *list = NULL;
    size_t n = 0, cap = 0;
    struct dirent *de;
    while ((de = readdir (d)) != NULL) {
        const char *nm = de->d_name;
        size_t len = strlen (nm);
        if (len < 6 || len >= sizeof list[0].name || !isdigit ((unsigned char) nm[0]) ||
            strcmp (nm + len - 4, ".sql") != 0)
            continue;
        char *end;
        long v = strtol (nm, &end, 10);
        if (*end != '_' || v <= 0 || v > 1000000)
            continue;
        if (n == cap) {
            cap = cap ? cap * 2 : 8;
            migration_t *p = realloc (list, cap * sizeof *list);
            if (!p) {
                free (list);
                closedir (d);
                set_err (err, err_len, "migrations: out of memory");
                return -1;
            }
            list = p;
        }
        list[n].version = (int) v;
        snprintf (list[n].name, sizeof list[n].name, "%s", nm);
        n++;
    }
    closedir (d);
    qsort (list, n, sizeof *list, cmp_migration);
    for (size_t i = 1; i < n; i++)
        if (list[i].version == list[i - 1].version) {
            set_err (err, err_len, "migrations: %s and %s share version %d", list[i - 1].name,
                     list[i].name, list[i].version);
            free (list);
            return -1;
        }
    *out = list;
    *n_out = n;
    return 0;
}

static char *read_file (const char *path, char *err, size_t err_len)
{
    FILE *f = fopen (path, "rb");
    if (!f) {
        set_err (err, err_len, "migrations: cannot open %s: %s", path, strerror (errno));
        return NULL;
    }
    sbuf_t b = {0};
    char chunk[8192];
    size_t k;
    while ((k = fread (chunk, 1, sizeof chunk, f)) > 0) {
        sbuf_reserve (&b, k + 1);
        if (b.failed)
            break;
        memcpy (b.data + b.len, chunk, k);
        b.len += k;
        b.data[b.len] = '\0';
    }
    int bad = ferror (f) || b.failed || !b.data;
    fclose (f);
    if (bad) {
        set_err (err, err_len, "migrations: cannot read %s", path);
        sbuf_free (&b);
        return NULL;
    }
    return b.data;
}

static int apply_migration (PGconn *conn, const char *dir, const migration_t *m, char *err,
                            size_t err_len)
{
    char ver[16], path[4096], step[320];
    snprintf (ver, sizeof ver, "%d", m->version);
    const char *p1[1] = {ver};
    PGresult *r = exec_params (conn, "SELECT 1 FROM resil.schema_migrations WHERE version = $1",
                               1, p1, "migrations: reading resil.schema_migrations", err,
                               err_len);
    if (!r)
        return -1;
    int done = PQntuples (r) > 0;
    PQclear (r);
    if (done)
        return 0;
    snprintf (path, sizeof path, "%s/%s", dir, m->name);
    char *sql = read_file (path, err, err_len);
    if (!sql)
        return -1;
    snprintf (step, sizeof step, "migration %s", m->name);
    const char *p2[2] = {ver, m->name};
    int rc = exec_cmd (conn, "BEGIN", step, err, err_len);
    if (rc == 0)
        rc = exec_cmd (conn, sql, step, err, err_len);
    if (rc == 0)
        rc = exec_params_cmd (conn,
                              "INSERT INTO resil.schema_migrations (version, name) "
                              "VALUES ($1, $2)",
                              2, p2, step, err, err_len);
    if (rc == 0)
        rc = exec_cmd (conn, "COMMIT", step, err, err_len);
    if (rc != 0)
        rollback (conn);
    free (sql);
    return rc;
}

int db_migrate (PGconn *conn, char *err, size_t err_len)
{
    if (!conn) {
        set_err (err, err_len, "migrations: no database connection");
        return -1;
    }
    const char *dir = getenv ("RESIL_SCHEMA_DIR");
    if (!dir || !*dir)
        dir = RESIL_SOURCE_DIR "/schemas";
    migration_t *list = NULL;
    size_t n = 0;
    if (list_migrations (dir, &list, &n, err, err_len) != 0)
        return -1;
    if (n == 0) {
        set_err (err, err_len, "migrations: no NNN_*.sql files in %s", dir);
        free (list);
        return -1;
    }
    char cls[16], key[16];
    snprintf (cls, sizeof cls, "%d", DB_LOCK_CLASS);
    snprintf (key, sizeof key, "%d", DB_LOCK_MIGRATE);
    const char *lk[2] = {cls, key};
    if (exec_params_cmd (conn, "SELECT pg_advisory_lock ($1::int, $2::int)", 2, lk,
                         "migrations: taking the advisory lock", err, err_len) != 0) {
        free (list);
        return -1;
    }
    /* The bookkeeping table itself is created outside the numbered files
     * so that the first migration can be recorded like any other. */
    int rc = exec_cmd (conn,
                       "CREATE SCHEMA IF NOT EXISTS resil; "
                       "CREATE TABLE IF NOT EXISTS resil.schema_migrations ("
                       " version integer PRIMARY KEY, name text NOT NULL,"
                       " applied_at timestamptz NOT NULL DEFAULT now())",
                       "migrations: creating resil.schema_migrations", err, err_len);
    for (size_t i = 0; rc == 0 && i < n; i++)
        rc = apply_migration (conn, dir, &list[i], err, err_len);
    free (list);
    char ignore[8];
    exec_params_cmd (conn, "SELECT pg_advisory_unlock ($1::int, $2::int)", 2, lk,
                     "migrations: releasing the advisory lock", ignore, sizeof ignore);
    return rc;
}

/* ---- Storing a study ---------------------------------------------------- */

/* Checks every index of the area against its array before any row is
 * built, so that bad input is an error message and never a stray read. */
static int check_area (const area_t *a, char *err, size_t err_len)
{
    if (!a->name[0]) {
        set_err (err, err_len, "area: name is empty");
        return -1;
    }
    if (a->srid <= 0) {
        set_err (err, err_len, "area %s: srid must be positive, got %d", a->name, (int) a->srid);
        return -1;
    }
    for (uint32_t e = 0; e < a->n_edges; e++) {
        if (a->edge_from[e] >= a->n_nodes || a->edge_to[e] >= a->n_nodes) {
            set_err (err, err_len, "area %s: components[%u] refers to a node out of range",
                     a->name, e);
            return -1;
        }
        if (!comp_kind_name (a->edge_kind[e])) {
            set_err (err, err_len, "area %s: components[%u].kind %u is not a kind", a->name, e,
                     (unsigned) a->edge_kind[e]);
            return -1;
        }
        if (a->edge_feeder[e] >= a->n_feeders || a->edge_patch[e] >= a->n_patches) {
            set_err (err, err_len, "area %s: components[%u] refers to a feeder or patch out of "
                     "range", a->name, e);
            return -1;
        }
    }
    for (uint32_t f = 0; f < a->n_feeders; f++)
        if (a->feeder_root[f] >= a->n_nodes) {
            set_err (err, err_len, "area %s: feeders[%u].root out of range", a->name, f);
            return -1;
        }
    for (uint32_t c = 0; c < a->n_customers; c++)
        if (a->cust_node[c] >= a->n_nodes || a->cust_count[c] > INT32_MAX) {
            set_err (err, err_len, "area %s: customers[%u] has a bad node or count", a->name, c);
            return -1;
        }
    return 0;
}

static const char *bool_text (int b) { return b ? "t" : "f"; }

static int store_area_rows (PGconn *conn, const area_t *a, const char *area_id, char *err,
                            size_t err_len)
{
    int rc = 0;
    copy_t c;
    int srid = (int) a->srid;
    uint32_t *node_feeder = malloc ((size_t) (a->n_nodes ? a->n_nodes : 1) * sizeof *node_feeder);
    uint32_t *f_edges = calloc (a->n_feeders ? a->n_feeders : 1, sizeof *f_edges);
    uint32_t *f_points = calloc (a->n_feeders ? a->n_feeders : 1, sizeof *f_points);
    uint64_t *f_cust = calloc (a->n_feeders ? a->n_feeders : 1, sizeof *f_cust);
    if (!node_feeder || !f_edges || !f_points || !f_cust) {
        set_err (err, err_len, "area %s: out of memory", a->name);
        rc = -1;
        goto done;
    }
    for (uint32_t i = 0; i < a->n_nodes; i++)
        node_feeder[i] = UINT32_MAX;
    for (uint32_t f = 0; f < a->n_feeders; f++)
        node_feeder[a->feeder_root[f]] = f;
    for (uint32_t e = 0; e < a->n_edges; e++) {
        node_feeder[a->edge_to[e]] = a->edge_feeder[e];
        f_edges[a->edge_feeder[e]]++;
    }
    for (uint32_t k = 0; k < a->n_customers; k++) {
        uint32_t f = node_feeder[a->cust_node[k]];
        if (f != UINT32_MAX) {
            f_points[f]++;
            f_cust[f] += a->cust_count[k];
        }
    }

    /* Nodes. */
    rc = copy_begin (&c, conn, "COPY resil.nodes (area_id, node_id, feeder, geom) FROM STDIN",
                     "storing resil.nodes", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t i = 0; rc == 0 && i < a->n_nodes; i++) {
        sbuf_printf (&c.buf, "%s\t%u\t", area_id, i);
        if (node_feeder[i] == UINT32_MAX)
            sbuf_printf (&c.buf, "\\N");
        else
            sbuf_printf (&c.buf, "%u", node_feeder[i]);
        sbuf_printf (&c.buf, "\tSRID=%d;POINT(%.17g %.17g)\n", srid, a->node_x[i], a->node_y[i]);
        rc = copy_row_done (&c, err, err_len);
    }
    rc = copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Components. */
    rc = copy_begin (&c, conn,
                     "COPY resil.components (area_id, edge_id, kind, feeder, overhead, veg, "
                     "length_m, patch, from_node, to_node, geom) FROM STDIN",
                     "storing resil.components", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t e = 0; rc == 0 && e < a->n_edges; e++) {
        uint32_t u = a->edge_from[e], v = a->edge_to[e];
        sbuf_printf (&c.buf, "%s\t%u\t%s\t%u\t%s\t%.9g\t%.17g\t%u\t%u\t%u\t"
                             "SRID=%d;LINESTRING(%.17g %.17g,%.17g %.17g)\n",
                     area_id, e, comp_kind_name (a->edge_kind[e]), a->edge_feeder[e],
                     bool_text (a->edge_overhead[e]), (double) a->edge_veg[e], a->edge_length[e],
                     a->edge_patch[e], u, v, srid, a->node_x[u], a->node_y[u], a->node_x[v],
                     a->node_y[v]);
        rc = copy_row_done (&c, err, err_len);
    }
    rc = copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Customers. */
    rc = copy_begin (&c, conn,
                     "COPY resil.customers (area_id, cust_id, node_id, feeder, customers, geom) "
                     "FROM STDIN",
                     "storing resil.customers", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t k = 0; rc == 0 && k < a->n_customers; k++) {
        uint32_t f = node_feeder[a->cust_node[k]];
        sbuf_printf (&c.buf, "%s\t%u\t%u\t", area_id, k, a->cust_node[k]);
        if (f == UINT32_MAX)
            sbuf_printf (&c.buf, "\\N");
        else
            sbuf_printf (&c.buf, "%u", f);
        sbuf_printf (&c.buf, "\t%u\tSRID=%d;POINT(%.17g %.17g)\n", a->cust_count[k], srid,
                     a->cust_x[k], a->cust_y[k]);
        rc = copy_row_done (&c, err, err_len);
    }
    rc = copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Patches: axis-aligned boxes as closed counter-clockwise rings. */
    rc = copy_begin (&c, conn, "COPY resil.patches (area_id, patch_id, geom) FROM STDIN",
                     "storing resil.patches", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t p = 0; rc == 0 && p < a->n_patches; p++) {
        const double *b = a->patch_box + 4 * (size_t) p;
        sbuf_printf (&c.buf,
                     "%s\t%u\tSRID=%d;POLYGON((%.17g %.17g,%.17g %.17g,%.17g %.17g,"
                     "%.17g %.17g,%.17g %.17g))\n",
                     area_id, p, srid, b[0], b[1], b[2], b[1], b[2], b[3], b[0], b[3], b[0], b[1]);
        rc = copy_row_done (&c, err, err_len);
    }
    rc = copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Depots. */
    rc = copy_begin (&c, conn, "COPY resil.depots (area_id, depot_id, geom) FROM STDIN",
                     "storing resil.depots", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t d = 0; rc == 0 && d < a->n_depots; d++) {
        sbuf_printf (&c.buf, "%s\t%u\tSRID=%d;POINT(%.17g %.17g)\n", area_id, d, srid,
                     a->depot_x[d], a->depot_y[d]);
        rc = copy_row_done (&c, err, err_len);
    }
    rc = copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Feeders with their sizes, for analysts joining results to feeders. */
    rc = copy_begin (&c, conn,
                     "COPY resil.feeders (area_id, feeder_id, root_node, n_components, "
                     "n_customer_points, n_customers) FROM STDIN",
                     "storing resil.feeders", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t f = 0; rc == 0 && f < a->n_feeders; f++) {
        sbuf_printf (&c.buf, "%s\t%u\t%u\t%u\t%u\t%" PRIu64 "\n", area_id, f, a->feeder_root[f],
                     f_edges[f], f_points[f], f_cust[f]);
        rc = copy_row_done (&c, err, err_len);
    }
    rc = copy_close (&c, rc, err, err_len);

done:
    free (node_feeder);
    free (f_edges);
    free (f_points);
    free (f_cust);
    return rc;
}

/* The sewer layer's rows (schemas/002_sewer.sql) and its counts on the
 * areas row. The whole area is validated first: the sewer arrays are read
 * through their offsets and indexes, and area_validate is what makes those
 * safe to follow. */
static int store_sewer_rows (PGconn *conn, const area_t *a, const char *area_id, char *err,
                             size_t err_len)
{
    char why[256];
    if (area_validate (a, why, sizeof why) != 0) {
        set_err (err, err_len, "area %s: %s", a->name, why);
        return -1;
    }
    int rc = 0;
    copy_t c;
    int srid = (int) a->srid;
    size_t ns = a->n_sewer_nodes ? a->n_sewer_nodes : 1;
    uint8_t *kind = calloc (ns, 1); /* 0 junction, 1 wet well, 2 outfall */
    uint32_t *node_feeder = malloc ((size_t) (a->n_nodes ? a->n_nodes : 1) * sizeof *node_feeder);
    if (!kind || !node_feeder) {
        set_err (err, err_len, "area %s: out of memory", a->name);
        rc = -1;
        goto done;
    }
    for (uint32_t i = 0; i < a->n_nodes; i++)
        node_feeder[i] = UINT32_MAX;
    for (uint32_t f = 0; f < a->n_feeders; f++)
        node_feeder[a->feeder_root[f]] = f;
    for (uint32_t e = 0; e < a->n_edges; e++)
        node_feeder[a->edge_to[e]] = a->edge_feeder[e];
    for (uint32_t n = 0; n < a->n_sewer_nodes; n++)
        kind[n] = 2;
    for (uint32_t k = 0; k < a->n_conduits; k++)
        kind[a->conduit_from[k]] = 0;
    for (uint32_t p = 0; p < a->n_pumps; p++)
        kind[a->pump_node[p]] = 1;

    static const char *const kind_names[] = {"junction", "wet_well", "outfall"};
    rc = copy_begin (&c, conn,
                     "COPY resil.sewer_nodes (area_id, sewer_node_id, kind, geom) FROM STDIN",
                     "storing resil.sewer_nodes", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t n = 0; rc == 0 && n < a->n_sewer_nodes; n++) {
        sbuf_printf (&c.buf, "%s\t%u\t%s\tSRID=%d;POINT(%.17g %.17g)\n", area_id, n,
                     kind_names[kind[n]], srid, a->sewer_x[n], a->sewer_y[n]);
        rc = copy_row_done (&c, err, err_len);
    }
    rc = copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    rc = copy_begin (&c, conn,
                     "COPY resil.conduits (area_id, conduit_id, from_node, to_node, length_m, "
                     "geom) FROM STDIN",
                     "storing resil.conduits", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t k = 0; rc == 0 && k < a->n_conduits; k++) {
        sbuf_printf (&c.buf, "%s\t%u\t%u\t%u\t%.17g\tSRID=%d;LINESTRING(", area_id, k,
                     a->conduit_from[k], a->conduit_to[k], a->conduit_length[k], srid);
        for (uint32_t v = a->conduit_vert[k]; v < a->conduit_vert[k + 1]; v++)
            sbuf_printf (&c.buf, "%s%.17g %.17g", v > a->conduit_vert[k] ? "," : "",
                         a->vert_x[v], a->vert_y[v]);
        sbuf_printf (&c.buf, ")\n");
        rc = copy_row_done (&c, err, err_len);
    }
    rc = copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    rc = copy_begin (&c, conn,
                     "COPY resil.pumps (area_id, pump_id, sewer_node_id, power_node, feeder, "
                     "geom) FROM STDIN",
                     "storing resil.pumps", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t p = 0; rc == 0 && p < a->n_pumps; p++) {
        uint32_t w = a->pump_node[p], bus = a->pump_power_node[p];
        sbuf_printf (&c.buf, "%s\t%u\t%u\t%u\t", area_id, p, w, bus);
        if (node_feeder[bus] == UINT32_MAX)
            sbuf_printf (&c.buf, "\\N");
        else
            sbuf_printf (&c.buf, "%u", node_feeder[bus]);
        sbuf_printf (&c.buf, "\tSRID=%d;POINT(%.17g %.17g)\n", srid, a->sewer_x[w],
                     a->sewer_y[w]);
        rc = copy_row_done (&c, err, err_len);
    }
    rc = copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    char v[4][24];
    snprintf (v[0], sizeof v[0], "%s", area_id);
    snprintf (v[1], sizeof v[1], "%u", a->n_sewer_nodes);
    snprintf (v[2], sizeof v[2], "%u", a->n_conduits);
    snprintf (v[3], sizeof v[3], "%u", a->n_pumps);
    const char *p4[4] = {v[0], v[1], v[2], v[3]};
    rc = exec_params_cmd (conn,
                          "UPDATE resil.areas SET n_sewer_nodes = $2, n_conduits = $3, "
                          "n_pumps = $4 WHERE area_id = $1",
                          4, p4, "storing the sewer counts on resil.areas", err, err_len);
done:
    free (kind);
    free (node_feeder);
    return rc;
}

/* The area row, and its rows in every area table when it is new. Writes
 * the area's id as text to area_id. An area stored before the sewer tables
 * existed (schemas/002_sewer.sql) gets its sewer rows the next time a study
 * on it is stored, so that a database migrated in place is complete. */
static int store_area (PGconn *conn, const area_t *a, char *area_id, size_t id_len, char *err,
                       size_t err_len)
{
    char cls[16];
    snprintf (cls, sizeof cls, "%d", DB_LOCK_CLASS);
    const char *lk[2] = {cls, a->name};
    /* Two studies storing the same new area at once: the second waits here
     * and then finds the area stored. */
    if (exec_params_cmd (conn, "SELECT pg_advisory_xact_lock ($1::int, hashtext ($2))", 2, lk,
                         "storing the area: advisory lock", err, err_len) != 0)
        return -1;
    const char *p1[1] = {a->name};
    PGresult *r = exec_params (conn, "SELECT area_id FROM resil.areas WHERE name = $1", 1, p1,
                               "storing the area: looking it up", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) > 0) {
        snprintf (area_id, id_len, "%s", PQgetvalue (r, 0, 0));
        PQclear (r);
        if (!a->sewer_x)
            return 0;
        const char *pa[1] = {area_id};
        r = exec_params (conn, "SELECT 1 FROM resil.sewer_nodes WHERE area_id = $1 LIMIT 1",
                         1, pa, "storing the area: looking up its sewer layer", err, err_len);
        if (!r)
            return -1;
        int stored = PQntuples (r) > 0;
        PQclear (r);
        return stored ? 0 : store_sewer_rows (conn, a, area_id, err, err_len);
    }
    PQclear (r);
    char v[8][24];
    snprintf (v[0], sizeof v[0], "%d", (int) a->srid);
    snprintf (v[1], sizeof v[1], "%u", a->n_nodes);
    snprintf (v[2], sizeof v[2], "%u", a->n_edges);
    snprintf (v[3], sizeof v[3], "%u", a->n_feeders);
    snprintf (v[4], sizeof v[4], "%u", a->n_customers);
    snprintf (v[5], sizeof v[5], "%" PRIu64, area_total_customers (a));
    snprintf (v[6], sizeof v[6], "%u", a->n_patches);
    snprintf (v[7], sizeof v[7], "%u", a->n_depots);
    const char *p9[9] = {a->name, v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]};
    r = exec_params (conn,
                     "INSERT INTO resil.areas (name, srid, n_nodes, n_components, n_feeders, "
                     "n_customer_points, n_customers, n_patches, n_depots) "
                     "VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9) RETURNING area_id",
                     9, p9, "storing resil.areas", err, err_len);
    if (!r)
        return -1;
    snprintf (area_id, id_len, "%s", PQgetvalue (r, 0, 0));
    PQclear (r);
    if (store_area_rows (conn, a, area_id, err, err_len) != 0)
        return -1;
    return a->sewer_x ? store_sewer_rows (conn, a, area_id, err, err_len) : 0;
}

/* The public face of store_area. An importer that must do more in the same
 * transaction (replacing a sewer layer, checking what is stored) opens it
 * itself; anyone else gets a transaction of their own here. */
int db_store_area (PGconn *conn, const area_t *area, int32_t *area_id, char *err,
                   size_t err_len)
{
    if (!conn || !area) {
        set_err (err, err_len, "db_store_area: missing connection or area");
        return -1;
    }
    if (check_area (area, err, err_len) != 0)
        return -1;
    int own = PQtransactionStatus (conn) == PQTRANS_IDLE;
    if (own && exec_cmd (conn, "BEGIN", "db_store_area: BEGIN", err, err_len) != 0)
        return -1;
    char id[24];
    int rc = store_area (conn, area, id, sizeof id, err, err_len);
    if (rc == 0 && own)
        rc = exec_cmd (conn, "COMMIT", "db_store_area: COMMIT", err, err_len);
    if (rc != 0) {
        if (own)
            rollback (conn);
        return -1;
    }
    if (area_id)
        *area_id = (int32_t) strtol (id, NULL, 10);
    return 0;
}

/* A configuration as JSON with the field names of study.h / the spec. */
static json_t *config_json (const config_t *c)
{
    json_t *kinds = json_object ();
    for (int k = 0; k < KIND_COUNT; k++)
        json_object_set_new (kinds, comp_kind_name (k),
                             json_pack ("{s:f, s:f}", "theta", c->kind[k].theta, "beta",
                                        c->kind[k].beta));
    const char *pol = policy_name ((int) c->policy);
    const char *rs = repair_start_name ((int) c->repair_start);
    return json_pack ("{s:s, s:f, s:o, s:f, s:f, s:b, s:I, s:f, s:f, s:f, s:s, s:f, s:f, s:f,"
                      " s:f, s:s, s:f}",
                      "name", c->name, "fragility_factor", c->fragility_factor, "kind", kinds,
                      "k_v", c->k_v, "l_ref", c->l_ref, "services_overhead",
                      (int) c->services_overhead, "crews", (json_int_t) c->crews,
                      "repair_min_h", c->repair_min_h, "repair_max_h", c->repair_max_h,
                      "speed_kmh", c->speed_kmh, "policy", pol ? pol : "unknown", "w_c", c->w_c,
                      "w_b", c->w_b, "w_d", c->w_d, "backlog_ramp_h", c->backlog_ramp_h,
                      "repair_start", rs ? rs : "unknown", "safety_gust", c->safety_gust);
}

/* The resolved study as JSON: what resil.studies.spec holds. */
static json_t *study_json (const study_t *s, const event_t *events, uint32_t n_events)
{
    json_t *cfgs = json_array ();
    for (uint32_t i = 0; i < s->n_configs; i++)
        json_array_append_new (cfgs, config_json (&s->configs[i]));
    json_t *evs = json_array ();
    for (uint32_t i = 0; i < n_events; i++)
        json_array_append_new (evs, json_string (events[i].name));
    /* A uint64 seed above INT64_MAX does not fit a JSON integer in jansson;
     * the seed column is exact in every case. */
    json_t *seed = s->seed <= (uint64_t) INT64_MAX ? json_integer ((json_int_t) s->seed) : NULL;
    if (!seed) {
        char t[24];
        snprintf (t, sizeof t, "%" PRIu64, s->seed);
        seed = json_string (t);
    }
    json_t *asrc = json_pack ("{s:s, s:s, s:s}", "generator", s->area_source.generator, "preset",
                              s->area_source.preset, "seed", "");
    char aseed[24];
    snprintf (aseed, sizeof aseed, "%" PRIu64, s->area_source.seed);
    if (asrc)
        json_object_set_new (asrc, "seed",
                             s->area_source.seed <= (uint64_t) INT64_MAX
                                 ? json_integer ((json_int_t) s->area_source.seed)
                                 : json_string (aseed));
    return json_pack ("{s:s, s:s, s:o, s:I, s:I, s:o, s:o, s:o, s:f}", "name", s->name, "id",
                      s->id, "seed", seed, "episodes", (json_int_t) s->episodes,
                      "unit_episodes", (json_int_t) s->unit_episodes, "area", asrc, "events",
                      evs, "configs", cfgs, "ladder_tolerance", s->ladder_tolerance);
}

static char *json_text (json_t *j)
{
    if (!j)
        return NULL;
    /* 15 significant digits print spec values as written (0.05, not
     * 0.050000000000000003) and are far finer than any parameter. */
    char *t = json_dumps (j, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION (15));
    json_decref (j);
    return t;
}

/* An unsigned array as a PostgreSQL array literal. */
static void sbuf_uint_array (sbuf_t *b, const uint32_t *v, size_t n)
{
    sbuf_printf (b, "{");
    for (size_t i = 0; i < n; i++)
        sbuf_printf (b, i ? ",%u" : "%u", v[i]);
    sbuf_printf (b, "}");
}

static int store_events (PGconn *conn, const study_t *s, const event_t *events,
                         uint32_t n_events, char *err, size_t err_len)
{
    int rc = 0;
    for (uint32_t i = 0; rc == 0 && i < n_events; i++) {
        const event_t *ev = &events[i];
        double scratch_one;
        double *scratch = ev->n_patches > 1 ? malloc (ev->n_patches * sizeof *scratch)
                                            : &scratch_one;
        if (!scratch) {
            set_err (err, err_len, "events[%u]: out of memory", i);
            return -1;
        }
        bool typed = stats_wind_typed (ev->gust, ev->n_hours, ev->n_patches, scratch);
        if (scratch != &scratch_one)
            free (scratch);
        char idx[16], start[24], nh[16], np[16], pk[32], du[32], au[32];
        snprintf (idx, sizeof idx, "%u", i);
        snprintf (start, sizeof start, "%" PRId64, ev->start_unix);
        snprintf (nh, sizeof nh, "%u", ev->n_hours);
        snprintf (np, sizeof np, "%u", ev->n_patches);
        sbuf_t obs = {0};
        const char *obs_p = NULL, *pk_p = NULL, *du_p = NULL, *au_p = NULL;
        if (ev->n_observed > 0) {
            double peak, dur, auc;
            stats_observed_metrics (ev->observed, ev->n_observed, &peak, &dur, &auc);
            snprintf (pk, sizeof pk, "%.17g", peak);
            snprintf (du, sizeof du, "%.17g", dur);
            snprintf (au, sizeof au, "%.17g", auc);
            sbuf_uint_array (&obs, ev->observed, ev->n_observed);
            if (obs.failed) {
                sbuf_free (&obs);
                set_err (err, err_len, "events[%u]: out of memory", i);
                return -1;
            }
            obs_p = obs.data, pk_p = pk, du_p = du, au_p = au;
        }
        const char *p[11] = {s->id, idx, ev->name, start, nh, np, typed ? "t" : "f",
                             obs_p, pk_p, du_p, au_p};
        char step[128];
        snprintf (step, sizeof step, "storing resil.events[%u] (%s)", i, ev->name);
        rc = exec_params_cmd (conn,
                              "INSERT INTO resil.events (study_id, event_idx, name, start_time, "
                              "n_hours, n_patches, wind_typed, observed, obs_peak, obs_duration, "
                              "obs_auc) VALUES ($1, $2, $3, to_timestamp ($4::float8), $5, $6, "
                              "$7, $8, $9, $10, $11)",
                              11, p, step, err, err_len);
        sbuf_free (&obs);
    }
    if (rc != 0)
        return rc;

    copy_t c;
    if (copy_begin (&c, conn,
                    "COPY resil.event_gusts (study_id, event_idx, patch_id, gust) FROM STDIN",
                    "storing resil.event_gusts", err, err_len) != 0)
        return -1;
    for (uint32_t i = 0; rc == 0 && i < n_events; i++) {
        const event_t *ev = &events[i];
        for (uint32_t p = 0; rc == 0 && p < ev->n_patches; p++) {
            sbuf_copy_text (&c.buf, s->id);
            sbuf_printf (&c.buf, "\t%u\t%u\t{", i, p);
            for (uint32_t h = 0; h < ev->n_hours; h++)
                sbuf_printf (&c.buf, h ? ",%.9g" : "%.9g",
                             (double) ev->gust[(size_t) h * ev->n_patches + p]);
            sbuf_printf (&c.buf, "}\n");
            rc = copy_row_done (&c, err, err_len);
        }
    }
    return copy_close (&c, rc, err, err_len);
}

static int store_study_rows (PGconn *conn, const study_t *s, const event_t *events,
                             uint32_t n_events, const char *area_id, char *err, size_t err_len)
{
    char seed[24], eps[16], ue[16];
    snprintf (seed, sizeof seed, "%" PRIu64, s->seed);
    snprintf (eps, sizeof eps, "%u", s->episodes);
    snprintf (ue, sizeof ue, "%u", s->unit_episodes ? s->unit_episodes : 50);
    char *spec = json_text (study_json (s, events, n_events));
    if (!spec) {
        set_err (err, err_len, "study %s: cannot build its JSON spec", s->id);
        return -1;
    }
    const char *p[7] = {s->id, s->name, seed, eps, ue, area_id, spec};
    int rc = exec_params_cmd (conn,
                              "INSERT INTO resil.studies (study_id, name, seed, episodes, "
                              "unit_episodes, area_id, spec) VALUES ($1, $2, $3, $4, $5, $6, "
                              "$7::jsonb)",
                              7, p, "storing resil.studies", err, err_len);
    free (spec);
    for (uint32_t i = 0; rc == 0 && i < s->n_configs; i++) {
        char idx[16];
        snprintf (idx, sizeof idx, "%u", i);
        char *params = json_text (config_json (&s->configs[i]));
        if (!params) {
            set_err (err, err_len, "configs[%u]: cannot build its JSON", i);
            return -1;
        }
        const char *pc[4] = {s->id, idx, s->configs[i].name, params};
        rc = exec_params_cmd (conn,
                              "INSERT INTO resil.configs (study_id, config_idx, name, params) "
                              "VALUES ($1, $2, $3, $4::jsonb)",
                              4, pc, "storing resil.configs", err, err_len);
        free (params);
    }
    if (rc == 0)
        rc = store_events (conn, s, events, n_events, err, err_len);
    return rc;
}

int db_store_study (PGconn *conn, const study_t *study, const area_t *area,
                    const event_t *events, uint32_t n_events, char *err, size_t err_len)
{
    if (!conn || !study || !area || (n_events > 0 && !events)) {
        set_err (err, err_len, "db_store_study: missing connection, study, area or events");
        return -1;
    }
    if (!study->id[0]) {
        set_err (err, err_len, "db_store_study: the study has no id");
        return -1;
    }
    if (study->episodes == 0 || study->episodes > INT32_MAX) {
        set_err (err, err_len, "study %s: episodes must be in 1..%d, got %u", study->id,
                 INT32_MAX, study->episodes);
        return -1;
    }
    if (check_area (area, err, err_len) != 0)
        return -1;
    for (uint32_t i = 0; i < n_events; i++) {
        const event_t *ev = &events[i];
        if ((ev->n_hours && ev->n_patches && !ev->gust) || (ev->n_observed && !ev->observed)) {
            set_err (err, err_len, "events[%u] (%s): missing gust or observed values", i,
                     ev->name);
            return -1;
        }
        if (ev->n_patches != area->n_patches) {
            set_err (err, err_len, "events[%u] (%s): %u gust patches, the area has %u", i,
                     ev->name, ev->n_patches, area->n_patches);
            return -1;
        }
        for (uint32_t h = 0; h < ev->n_observed; h++)
            if (ev->observed[h] > INT32_MAX) {
                set_err (err, err_len, "events[%u].observed[%u]: %u is out of range", i, h,
                         ev->observed[h]);
                return -1;
            }
    }

    if (exec_cmd (conn, "BEGIN", "db_store_study: BEGIN", err, err_len) != 0)
        return -1;
    char area_id[24];
    int rc = store_area (conn, area, area_id, sizeof area_id, err, err_len);
    if (rc == 0) {
        char cls[16];
        snprintf (cls, sizeof cls, "%d", DB_LOCK_CLASS);
        const char *lk[2] = {cls, study->id};
        rc = exec_params_cmd (conn, "SELECT pg_advisory_xact_lock ($1::int, hashtext ($2))", 2,
                              lk, "storing the study: advisory lock", err, err_len);
    }
    if (rc == 0) {
        const char *p1[1] = {study->id};
        PGresult *r = exec_params (conn, "SELECT 1 FROM resil.studies WHERE study_id = $1", 1,
                                   p1, "storing the study: looking it up", err, err_len);
        if (!r)
            rc = -1;
        else {
            int exists = PQntuples (r) > 0;
            PQclear (r);
            if (!exists)
                rc = store_study_rows (conn, study, events, n_events, area_id, err, err_len);
        }
    }
    if (rc == 0)
        rc = exec_cmd (conn, "COMMIT", "db_store_study: COMMIT", err, err_len);
    if (rc != 0)
        rollback (conn);
    return rc;
}

int db_stored_episodes (PGconn *conn, const char *study_id, uint32_t n_events,
                        uint32_t n_configs, uint32_t episodes, uint8_t *done, char *err,
                        size_t err_len)
{
    if (!conn || !study_id || (!done && n_events && n_configs && episodes)) {
        set_err (err, err_len, "db_stored_episodes: missing connection, study id or buffer");
        return -1;
    }
    const char *p1[1] = {study_id};
    PGresult *r = exec_params (conn,
                               "SELECT event_idx, config_idx, episode FROM resil.episodes "
                               "WHERE study_id = $1",
                               1, p1, "reading stored episodes", err, err_len);
    if (!r)
        return -1;
    int n = PQntuples (r);
    for (int i = 0; i < n; i++) {
        unsigned long e = strtoul (PQgetvalue (r, i, 0), NULL, 10);
        unsigned long c = strtoul (PQgetvalue (r, i, 1), NULL, 10);
        unsigned long k = strtoul (PQgetvalue (r, i, 2), NULL, 10);
        /* Rows outside the study's current shape are not episodes the
         * broker can plan; ignoring them keeps the index in bounds. */
        if (e < n_events && c < n_configs && k < episodes)
            done[((size_t) e * n_configs + c) * episodes + k] = 1;
    }
    PQclear (r);
    return 0;
}

/* ---- Storing episode batches -------------------------------------------- */

static int check_units (const Resil__UnitResult *const *units, size_t n_units, char *err,
                        size_t err_len)
{
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        if (!ur || !ur->study_id || !ur->study_id[0]) {
            set_err (err, err_len, "unit results[%zu]: no study id", u);
            return -1;
        }
        if (ur->event > INT32_MAX || ur->config > INT32_MAX) {
            set_err (err, err_len, "unit %" PRIu64 ": event or configuration index out of range",
                     ur->unit_id);
            return -1;
        }
        for (size_t i = 0; i < ur->n_episodes; i++) {
            const Resil__EpisodeResult *ep = ur->episodes[i];
            if (!ep || ep->episode > INT32_MAX || ep->n_failed > INT32_MAX) {
                set_err (err, err_len, "unit %" PRIu64 ": episode %zu out of range", ur->unit_id,
                         i);
                return -1;
            }
            if (!isfinite (ep->peak) || !isfinite (ep->duration) || !isfinite (ep->auc)) {
                set_err (err, err_len, "unit %" PRIu64 " episode %u: a metric is not finite",
                         ur->unit_id, ep->episode);
                return -1;
            }
            for (size_t h = 0; h < ep->n_trajectory; h++)
                if (ep->trajectory[h] > INT32_MAX) {
                    set_err (err, err_len,
                             "unit %" PRIu64 " episode %u: trajectory[%zu] out of range",
                             ur->unit_id, ep->episode, h);
                    return -1;
                }
        }
    }
    return 0;
}

int db_store_units (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                    uint64_t *n_new, char *err, size_t err_len)
{
    if (n_new)
        *n_new = 0;
    if (!conn || (n_units && !units)) {
        set_err (err, err_len, "db_store_units: missing connection or units");
        return -1;
    }
    if (n_units == 0)
        return 0;
    if (check_units (units, n_units, err, err_len) != 0 ||
        db_flood_check_units (units, n_units, err, err_len) != 0)
        return -1;
    int rc = exec_cmd (conn, "BEGIN", "storing episodes: BEGIN", err, err_len);
    if (rc != 0)
        return -1;
    /* The staging table lives for the session and empties at each commit,
     * so a batch costs no catalog changes after the first. */
    rc = exec_cmd (conn,
                   "CREATE TEMP TABLE IF NOT EXISTS resil_stage_episodes ("
                   " study_id text, event_idx integer, config_idx integer, episode integer,"
                   " peak double precision, duration double precision, auc double precision,"
                   " n_failed integer, trajectory integer[], worker text)"
                   " ON COMMIT DELETE ROWS",
                   "storing episodes: staging table", err, err_len);
    copy_t c;
    if (rc == 0)
        rc = copy_begin (&c, conn,
                         "COPY resil_stage_episodes (study_id, event_idx, config_idx, episode, "
                         "peak, duration, auc, n_failed, trajectory, worker) FROM STDIN",
                         "storing episodes", err, err_len);
    if (rc == 0) {
        for (size_t u = 0; rc == 0 && u < n_units; u++) {
            const Resil__UnitResult *ur = units[u];
            for (size_t i = 0; rc == 0 && i < ur->n_episodes; i++) {
                const Resil__EpisodeResult *ep = ur->episodes[i];
                sbuf_copy_text (&c.buf, ur->study_id);
                sbuf_printf (&c.buf, "\t%u\t%u\t%u\t", ur->event, ur->config, ep->episode);
                sbuf_double (&c.buf, ep->peak);
                sbuf_printf (&c.buf, "\t");
                sbuf_double (&c.buf, ep->duration);
                sbuf_printf (&c.buf, "\t");
                sbuf_double (&c.buf, ep->auc);
                sbuf_printf (&c.buf, "\t%u\t", ep->n_failed);
                sbuf_uint_array (&c.buf, ep->trajectory, ep->n_trajectory);
                sbuf_printf (&c.buf, "\t");
                if (ur->worker && ur->worker[0])
                    sbuf_copy_text (&c.buf, ur->worker);
                else
                    sbuf_printf (&c.buf, "\\N");
                sbuf_printf (&c.buf, "\n");
                rc = copy_row_done (&c, err, err_len);
            }
        }
        rc = copy_close (&c, rc, err, err_len);
    }
    if (rc == 0) {
        PGresult *r = exec_params (conn,
                                   "INSERT INTO resil.episodes (study_id, event_idx, config_idx, "
                                   "episode, peak, duration, auc, n_failed, trajectory, worker) "
                                   "SELECT study_id, event_idx, config_idx, episode, peak, "
                                   "duration, auc, n_failed, trajectory, worker "
                                   "FROM resil_stage_episodes ON CONFLICT DO NOTHING",
                                   0, NULL, "storing episodes: insert", err, err_len);
        if (!r)
            rc = -1;
        else {
            if (n_new)
                *n_new = strtoull (PQcmdTuples (r), NULL, 10);
            PQclear (r);
        }
    }
    /* Coupled episodes' flood rows commit with their episodes. */
    if (rc == 0)
        rc = db_flood_store_units (conn, units, n_units, err, err_len);
    if (rc == 0)
        rc = exec_cmd (conn, "COMMIT", "storing episodes: COMMIT", err, err_len);
    if (rc != 0) {
        rollback (conn);
        if (n_new)
            *n_new = 0;
    }
    return rc;
}

/* ---- Summaries ---------------------------------------------------------- */

typedef struct {
    int present;                          /* has episodes */
    uint32_t n;
    stats_summary_t all[STATS_N_METRICS];
    stats_compare_t cmp[STATS_N_METRICS];
    size_t n_rungs;
    uint32_t rungs[STATS_LADDER_MAX];
    stats_summary_t ladder[STATS_LADDER_MAX][STATS_N_METRICS];
    int stable;                           /* rung index or -1 */
} group_t;

typedef struct {
    int idx;
    int has_obs;
    double obs[STATS_N_METRICS];
} fin_event_t;

typedef struct {
    int idx;
    double f;
    int family;
} fin_config_t;

static int cmp_config_f (const void *a, const void *b)
{
    const fin_config_t *x = *(fin_config_t *const *) a, *y = *(fin_config_t *const *) b;
    if (x->f != y->f)
        return (x->f > y->f) - (x->f < y->f);
    return (x->idx > y->idx) - (x->idx < y->idx);
}

/* Summarises one (event, configuration) group; vals[m] hold its episodes'
 * metric m in episode order. */
static int summarise_group (group_t *g, double *const vals[STATS_N_METRICS], size_t n,
                            const fin_event_t *ev, double tol, double *scratch)
{
    memset (g, 0, sizeof *g);
    g->present = 1;
    g->n = (uint32_t) n;
    for (int m = 0; m < STATS_N_METRICS; m++) {
        if (stats_summarise (vals[m], n, scratch, &g->all[m]) != 0)
            return -1;
        if (ev->has_obs)
            stats_compare (&g->all[m], ev->obs[m], &g->cmp[m]);
    }
    g->n_rungs = stats_ladder_rungs ((uint32_t) n, g->rungs);
    for (size_t i = 0; i < g->n_rungs; i++)
        for (int m = 0; m < STATS_N_METRICS; m++)
            if (stats_summarise (vals[m], g->rungs[i], scratch, &g->ladder[i][m]) != 0)
                return -1;
    g->stable = stats_stable_from ((const stats_summary_t (*)[STATS_N_METRICS]) g->ladder,
                                   g->n_rungs, tol);
    return 0;
}

static double field_double (const PGresult *r, int row, int col)
{
    return PQgetisnull (r, row, col) ? NAN : strtod (PQgetvalue (r, row, col), NULL);
}

static void sbuf_summary_cols (sbuf_t *b, const stats_summary_t *s)
{
    sbuf_printf (b, "\t");
    sbuf_double (b, s->mean);
    sbuf_printf (b, "\t");
    sbuf_double (b, s->sd);
    sbuf_printf (b, "\t");
    sbuf_double (b, s->p05);
    sbuf_printf (b, "\t");
    sbuf_double (b, s->p50);
    sbuf_printf (b, "\t");
    sbuf_double (b, s->p95);
}

/* Writes every computed row; the old ones were deleted by the caller. */
static int write_summaries (PGconn *conn, const char *study_id, const group_t *groups,
                            const fin_event_t *evs, int ne, const fin_config_t *cfs, int nc,
                            double tol, char *err, size_t err_len)
{
    copy_t c;
    int rc = copy_begin (&c, conn,
                         "COPY resil.summaries (study_id, event_idx, config_idx, metric, n, mean, "
                         "sd, p05, p50, p95, observed, ratio, strict_hit, pragmatic_hit) FROM STDIN",
                         "finalize: resil.summaries", err, err_len);
    if (rc != 0)
        return -1;
    for (int e = 0; e < ne; e++)
        for (int k = 0; k < nc; k++) {
            const group_t *g = &groups[(size_t) e * nc + k];
            if (!g->present)
                continue;
            for (int m = 0; m < STATS_N_METRICS; m++) {
                sbuf_copy_text (&c.buf, study_id);
                sbuf_printf (&c.buf, "\t%d\t%d\t%s\t%u", evs[e].idx, cfs[k].idx,
                             stats_metric_name (m), g->n);
                sbuf_summary_cols (&c.buf, &g->all[m]);
                if (evs[e].has_obs) {
                    const stats_compare_t *cm = &g->cmp[m];
                    sbuf_printf (&c.buf, "\t");
                    sbuf_double (&c.buf, evs[e].obs[m]);
                    sbuf_printf (&c.buf, "\t");
                    sbuf_double (&c.buf, cm->has_ratio ? cm->ratio : NAN);
                    sbuf_printf (&c.buf, "\t%s\t%s\n", bool_text (cm->strict_hit),
                                 cm->has_ratio ? bool_text (cm->pragmatic_hit) : "\\N");
                } else
                    sbuf_printf (&c.buf, "\t\\N\t\\N\t\\N\t\\N\n");
            }
            rc = copy_row_done (&c, err, err_len);
            if (rc != 0)
                break;
        }
    if (copy_end (&c, rc == 0, err, err_len) != 0 || rc != 0)
        return -1;

    rc = copy_begin (&c, conn,
                     "COPY resil.ladders (study_id, event_idx, config_idx, n, metric, mean, sd, "
                     "p05, p50, p95) FROM STDIN",
                     "finalize: resil.ladders", err, err_len);
    if (rc != 0)
        return -1;
    for (int e = 0; e < ne; e++)
        for (int k = 0; k < nc; k++) {
            const group_t *g = &groups[(size_t) e * nc + k];
            for (size_t i = 0; g->present && i < g->n_rungs; i++)
                for (int m = 0; m < STATS_N_METRICS; m++) {
                    sbuf_copy_text (&c.buf, study_id);
                    sbuf_printf (&c.buf, "\t%d\t%d\t%u\t%s", evs[e].idx, cfs[k].idx, g->rungs[i],
                                 stats_metric_name (m));
                    sbuf_summary_cols (&c.buf, &g->ladder[i][m]);
                    sbuf_printf (&c.buf, "\n");
                }
            if ((rc = copy_row_done (&c, err, err_len)) != 0)
                break;
        }
    if (copy_end (&c, rc == 0, err, err_len) != 0 || rc != 0)
        return -1;

    rc = copy_begin (&c, conn,
                     "COPY resil.stabilisation (study_id, event_idx, config_idx, tolerance, "
                     "stable_from_n) FROM STDIN",
                     "finalize: resil.stabilisation", err, err_len);
    if (rc != 0)
        return -1;
    for (int e = 0; e < ne; e++)
        for (int k = 0; k < nc; k++) {
            const group_t *g = &groups[(size_t) e * nc + k];
            if (!g->present)
                continue;
            sbuf_copy_text (&c.buf, study_id);
            sbuf_printf (&c.buf, "\t%d\t%d\t%.17g\t", evs[e].idx, cfs[k].idx, tol);
            if (g->stable >= 0)
                sbuf_printf (&c.buf, "%u\n", g->rungs[g->stable]);
            else
                sbuf_printf (&c.buf, "\\N\n");
        }
    if (copy_end (&c, 1, err, err_len) != 0)
        return -1;

    /* Hit counts: events with an observation and episodes count; a
     * pragmatic hit needs a defined ratio (observed > 0). */
    rc = copy_begin (&c, conn,
                     "COPY resil.hit_counts (study_id, config_idx, metric, n_events, "
                     "strict_hits, pragmatic_hits) FROM STDIN",
                     "finalize: resil.hit_counts", err, err_len);
    if (rc != 0)
        return -1;
    for (int k = 0; k < nc; k++)
        for (int m = 0; m < STATS_N_METRICS; m++) {
            int n_ev = 0, strict = 0, prag = 0;
            for (int e = 0; e < ne; e++) {
                const group_t *g = &groups[(size_t) e * nc + k];
                if (!g->present || !evs[e].has_obs)
                    continue;
                n_ev++;
                strict += g->cmp[m].strict_hit;
                prag += g->cmp[m].has_ratio && g->cmp[m].pragmatic_hit;
            }
            sbuf_copy_text (&c.buf, study_id);
            sbuf_printf (&c.buf, "\t%d\t%s\t%d\t%d\t%d\n", cfs[k].idx, stats_metric_name (m),
                         n_ev, strict, prag);
        }
    if (copy_end (&c, 1, err, err_len) != 0)
        return -1;

    /* Sensitivity: families with at least two distinct fragility factors. */
    const fin_config_t **sorted = malloc ((size_t) (nc ? nc : 1) * sizeof *sorted);
    double *series[STATS_N_METRICS];
    for (int m = 0; m < STATS_N_METRICS; m++)
        series[m] = malloc ((size_t) (nc ? nc : 1) * sizeof (double));
    if (!sorted || !series[0] || !series[1] || !series[2]) {
        free (sorted);
        for (int m = 0; m < STATS_N_METRICS; m++)
            free (series[m]);
        set_err (err, err_len, "finalize: out of memory");
        return -1;
    }
    copy_t cs, cm;
    rc = copy_begin (&cs, conn,
                     "COPY resil.sensitivity (study_id, family, fragility_factor, config_idx, "
                     "metric, mean_ratio, n_events) FROM STDIN",
                     "finalize: resil.sensitivity", err, err_len);
    sbuf_t mono = {0};
    for (int k = 0; rc == 0 && k < nc; k++) {
        if (cfs[k].family != cfs[k].idx)
            continue;
        int n_f = 0;
        for (int j = 0; j < nc; j++)
            if (cfs[j].family == cfs[k].idx)
                sorted[n_f++] = &cfs[j];
        qsort (sorted, (size_t) n_f, sizeof *sorted, cmp_config_f);
        /* One point per distinct F: the lowest-index configuration. */
        int n_pts = 0;
        for (int j = 0; j < n_f; j++)
            if (n_pts == 0 || sorted[n_pts - 1]->f != sorted[j]->f)
                sorted[n_pts++] = sorted[j];
        if (n_pts < 2)
            continue;
        for (int j = 0; j < n_pts; j++) {
            int pos = (int) (sorted[j] - cfs);
            for (int m = 0; m < STATS_N_METRICS; m++) {
                double sum = 0;
                int n_ev = 0;
                for (int e = 0; e < ne; e++) {
                    const group_t *g = &groups[(size_t) e * nc + pos];
                    if (g->present && evs[e].has_obs && g->cmp[m].has_ratio) {
                        sum += g->cmp[m].ratio;
                        n_ev++;
                    }
                }
                series[m][j] = n_ev ? sum / n_ev : NAN;
                sbuf_copy_text (&cs.buf, study_id);
                sbuf_printf (&cs.buf, "\t%d\t%.17g\t%d\t%s\t", cfs[k].idx, sorted[j]->f,
                             sorted[j]->idx, stats_metric_name (m));
                sbuf_double (&cs.buf, series[m][j]);
                sbuf_printf (&cs.buf, "\t%d\n", n_ev);
            }
        }
        for (int m = 0; m < STATS_N_METRICS; m++) {
            int dir = stats_direction (series[m], (size_t) n_pts);
            int undefined = 0;
            for (int j = 0; j < n_pts; j++)
                undefined |= isnan (series[m][j]);
            sbuf_copy_text (&mono, study_id);
            if (undefined)
                sbuf_printf (&mono, "\t%d\t%s\t\\N\t\\N\n", cfs[k].idx, stats_metric_name (m));
            else
                sbuf_printf (&mono, "\t%d\t%s\t%s\t%s\n", cfs[k].idx, stats_metric_name (m),
                             bool_text (dir != 2),
                             dir == 1 ? "increasing" : dir == -1 ? "decreasing"
                                                     : dir == 0 ? "constant" : "none");
        }
    }
    if (rc == 0)
        rc = copy_end (&cs, 1, err, err_len);
    free (sorted);
    for (int m = 0; m < STATS_N_METRICS; m++)
        free (series[m]);
    if (rc == 0)
        rc = copy_begin (&cm, conn,
                         "COPY resil.sensitivity_monotone (study_id, family, metric, monotone, "
                         "direction) FROM STDIN",
                         "finalize: resil.sensitivity_monotone", err, err_len);
    if (rc == 0) {
        cm.buf = mono;
        mono.data = NULL;
        rc = copy_end (&cm, 1, err, err_len);
    }
    sbuf_free (&mono);
    return rc;
}

/* Reads everything finalize needs and computes the groups. */
static int finalize_compute (PGconn *conn, const char *study_id, double tol, group_t **groups_out,
                             fin_event_t **evs_out, int *ne_out, fin_config_t **cfs_out,
                             int *nc_out, char *err, size_t err_len)
{
    const char *p1[1] = {study_id};
    group_t *groups = NULL;
    fin_event_t *evs = NULL;
    fin_config_t *cfs = NULL;
    double *vals[STATS_N_METRICS] = {NULL, NULL, NULL};
    double *scratch = NULL;
    PGresult *re = NULL, *rcf = NULL, *rep = NULL;
    int rc = -1;

    re = exec_params (conn,
                      "SELECT event_idx, obs_peak, obs_duration, obs_auc FROM resil.events "
                      "WHERE study_id = $1 ORDER BY event_idx",
                      1, p1, "finalize: reading events", err, err_len);
    if (!re)
        goto done;
    /* A family is the lowest config_idx among configurations whose
     * parameters are equal once name and fragility_factor are removed. */
    rcf = exec_params (conn,
                       "SELECT config_idx, (params->>'fragility_factor')::float8, "
                       " min (config_idx) OVER (PARTITION BY params - 'name' - 'fragility_factor') "
                       "FROM resil.configs WHERE study_id = $1 ORDER BY config_idx",
                       1, p1, "finalize: reading configurations", err, err_len);
    if (!rcf)
        goto done;
    int ne = PQntuples (re), nc = PQntuples (rcf);
    evs = calloc ((size_t) (ne ? ne : 1), sizeof *evs);
    cfs = calloc ((size_t) (nc ? nc : 1), sizeof *cfs);
    groups = calloc ((size_t) (ne ? ne : 1) * (size_t) (nc ? nc : 1), sizeof *groups);
    if (!evs || !cfs || !groups) {
        set_err (err, err_len, "finalize: out of memory");
        goto done;
    }
    for (int e = 0; e < ne; e++) {
        evs[e].idx = atoi (PQgetvalue (re, e, 0));
        evs[e].has_obs = !PQgetisnull (re, e, 1);
        for (int m = 0; m < STATS_N_METRICS; m++)
            evs[e].obs[m] = field_double (re, e, 1 + m);
    }
    for (int k = 0; k < nc; k++) {
        cfs[k].idx = atoi (PQgetvalue (rcf, k, 0));
        cfs[k].f = field_double (rcf, k, 1);
        cfs[k].family = atoi (PQgetvalue (rcf, k, 2));
    }

    rep = exec_params (conn,
                       "SELECT event_idx, config_idx, peak, duration, auc FROM resil.episodes "
                       "WHERE study_id = $1 ORDER BY event_idx, config_idx, episode",
                       1, p1, "finalize: reading episodes", err, err_len);
    if (!rep)
        goto done;
    int n = PQntuples (rep);
    for (int m = 0; m < STATS_N_METRICS; m++)
        vals[m] = malloc ((size_t) (n ? n : 1) * sizeof (double));
    scratch = malloc ((size_t) (n ? n : 1) * sizeof (double));
    if (!vals[0] || !vals[1] || !vals[2] || !scratch) {
        set_err (err, err_len, "finalize: out of memory for %d episodes", n);
        goto done;
    }
    for (int i = 0; i < n; i++)
        for (int m = 0; m < STATS_N_METRICS; m++)
            vals[m][i] = field_double (rep, i, 2 + m);
    /* Episodes arrive grouped; map each run to its (event, config) slot.
     * Indexes are positions in the ordered event and config lists, found
     * by a walk that advances with the ordered rows. */
    int i = 0, ei = 0, ci = 0;
    while (i < n) {
        int e_idx = atoi (PQgetvalue (rep, i, 0)), c_idx = atoi (PQgetvalue (rep, i, 1));
        int j = i + 1;
        while (j < n && atoi (PQgetvalue (rep, j, 0)) == e_idx &&
               atoi (PQgetvalue (rep, j, 1)) == c_idx)
            j++;
        while (ei < ne && evs[ei].idx < e_idx)
            ei++, ci = 0;
        while (ci < nc && cfs[ci].idx < c_idx)
            ci++;
        if (ei < ne && evs[ei].idx == e_idx && ci < nc && cfs[ci].idx == c_idx) {
            double *gv[STATS_N_METRICS] = {vals[0] + i, vals[1] + i, vals[2] + i};
            if (summarise_group (&groups[(size_t) ei * nc + ci], gv, (size_t) (j - i), &evs[ei],
                                 tol, scratch) != 0) {
                set_err (err, err_len, "finalize: summarising event %d configuration %d", e_idx,
                         c_idx);
                goto done;
            }
        }
        i = j;
    }
    *groups_out = groups, *evs_out = evs, *cfs_out = cfs;
    *ne_out = ne, *nc_out = nc;
    groups = NULL, evs = NULL, cfs = NULL;
    rc = 0;
done:
    PQclear (re);
    PQclear (rcf);
    PQclear (rep);
    for (int m = 0; m < STATS_N_METRICS; m++)
        free (vals[m]);
    free (scratch);
    free (groups);
    free (evs);
    free (cfs);
    return rc;
}

int db_finalize (PGconn *conn, const char *study_id, char *err, size_t err_len)
{
    if (!conn || !study_id || !study_id[0]) {
        set_err (err, err_len, "db_finalize: missing connection or study id");
        return -1;
    }
    const char *p1[1] = {study_id};
    if (exec_cmd (conn, "BEGIN", "finalize: BEGIN", err, err_len) != 0)
        return -1;
    /* Locking the study row serialises two finalizers of the same study. */
    PGresult *r = exec_params (conn,
                               "SELECT coalesce ((spec->>'ladder_tolerance')::float8, 0.05) "
                               "FROM resil.studies WHERE study_id = $1 FOR UPDATE",
                               1, p1, "finalize: reading the study", err, err_len);
    if (!r) {
        rollback (conn);
        return -1;
    }
    if (PQntuples (r) == 0) {
        PQclear (r);
        rollback (conn);
        set_err (err, err_len, "finalize: study %s is not stored", study_id);
        return -1;
    }
    double tol = strtod (PQgetvalue (r, 0, 0), NULL);
    PQclear (r);
    if (!(tol > 0))
        tol = 0.05;

    group_t *groups = NULL;
    fin_event_t *evs = NULL;
    fin_config_t *cfs = NULL;
    int ne = 0, nc = 0;
    int rc = finalize_compute (conn, study_id, tol, &groups, &evs, &ne, &cfs, &nc, err, err_len);
    static const char *deletes[] = {
        "DELETE FROM resil.summaries WHERE study_id = $1",
        "DELETE FROM resil.ladders WHERE study_id = $1",
        "DELETE FROM resil.stabilisation WHERE study_id = $1",
        "DELETE FROM resil.hit_counts WHERE study_id = $1",
        "DELETE FROM resil.sensitivity WHERE study_id = $1",
        "DELETE FROM resil.sensitivity_monotone WHERE study_id = $1",
    };
    for (size_t d = 0; rc == 0 && d < sizeof deletes / sizeof deletes[0]; d++)
        rc = exec_params_cmd (conn, deletes[d], 1, p1, "finalize: clearing old summaries", err,
                              err_len);
    if (rc == 0)
        rc = write_summaries (conn, study_id, groups, evs, ne, cfs, nc, tol, err, err_len);
    if (rc == 0)
        rc = db_flood_finalize (conn, study_id, err, err_len);
    if (rc == 0)
        rc = exec_cmd (conn, "COMMIT", "finalize: COMMIT", err, err_len);
    if (rc != 0)
        rollback (conn);
    free (groups);
    free (evs);
    free (cfs);
    return rc;
}
