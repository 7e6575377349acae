/*
 * db.c - reaching the database (see db.h): connecting with quiet notices,
 * and bringing its schema up to date from the numbered schemas/NNN_*.sql
 * migrations, each applied once and recorded in resil.schema_migrations.
 *
 * The rest of the database layer is split by job: db_area_store.c and
 * db_study.c store areas and studies, db_units.c stores episode batches,
 * db_finalize.c computes the summaries, db_flood.c the flood side, and
 * db_util.c holds the helpers they share (db_int.h).
 */
#include "db.h"
#include "db_int.h"
#include "errmsg.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- Connection and migrations ----------------------------------------- */

/* Notices (e.g. "relation already exists, skipping") are expected chatter
 * of idempotent DDL; they must not reach stderr as unstructured lines. */
static void s_quiet_notice (void *arg, const char *message)
{
    (void) arg;
    (void) message;
}

PGconn *db_connect (const char *conninfo, char *err, size_t err_len)
{
    PGconn *conn = PQconnectdb (conninfo ? conninfo : "");
    if (!conn) {
        err_set (err, err_len, "cannot connect to PostgreSQL: out of memory");
        return NULL;
    }
    if (PQstatus (conn) != CONNECTION_OK) {
        char why[1024];
        err_set (err, err_len, "cannot connect to PostgreSQL: %s",
                 pq_reason (conn, NULL, why, sizeof why));
        PQfinish (conn);
        return NULL;
    }
    PQsetNoticeProcessor (conn, s_quiet_notice, NULL);
    if (db_exec_cmd (conn, "SET client_min_messages TO warning", "configuring session", err,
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

static int s_cmp_migration (const void *a, const void *b)
{
    const migration_t *x = a, *y = b;
    return (x->version > y->version) - (x->version < y->version);
}

/* Lists NNN_*.sql in dir, sorted by version. Caller frees *out. */
static int s_list_migrations (const char *dir, migration_t **out, size_t *n_out, char *err,
                            size_t err_len)
{
    DIR *d = opendir (dir);
    if (!d) {
        err_set (err, err_len, "migrations: cannot open %s: %s", dir, strerror (errno));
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
                err_set (err, err_len, "migrations: out of memory");
                return -1;
            }
            list = p;
        }
        list[n].version = (int) v;
        snprintf (list[n].name, sizeof list[n].name, "%s", nm);
        n++;
    }
    closedir (d);
    qsort (list, n, sizeof *list, s_cmp_migration);
    for (size_t i = 1; i < n; i++)
        if (list[i].version == list[i - 1].version) {
            err_set (err, err_len, "migrations: %s and %s share version %d", list[i - 1].name,
                     list[i].name, list[i].version);
            free (list);
            return -1;
        }
    *out = list;
    *n_out = n;
    return 0;
}

static char *s_read_file (const char *path, char *err, size_t err_len)
{
    FILE *f = fopen (path, "rb");
    if (!f) {
        err_set (err, err_len, "migrations: cannot open %s: %s", path, strerror (errno));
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
        err_set (err, err_len, "migrations: cannot read %s", path);
        sbuf_free (&b);
        return NULL;
    }
    return b.data;
}

static int s_apply_migration (PGconn *conn, const char *dir, const migration_t *m, char *err,
                            size_t err_len)
{
    char ver[16], path[4096], step[320];
    snprintf (ver, sizeof ver, "%d", m->version);
    const char *p1[1] = {ver};
    PGresult *r = db_exec_params (conn, "SELECT 1 FROM resil.schema_migrations WHERE version = $1",
                                  1, p1, "migrations: reading resil.schema_migrations", err,
                                  err_len);
    if (!r)
        return -1;
    int done = PQntuples (r) > 0;
    PQclear (r);
    if (done)
        return 0;
    snprintf (path, sizeof path, "%s/%s", dir, m->name);
    char *sql = s_read_file (path, err, err_len);
    if (!sql)
        return -1;
    snprintf (step, sizeof step, "migration %s", m->name);
    const char *p2[2] = {ver, m->name};
    int rc = db_exec_cmd (conn, "BEGIN", step, err, err_len);
    if (rc == 0)
        rc = db_exec_cmd (conn, sql, step, err, err_len);
    if (rc == 0)
        rc = db_exec_params_cmd (conn,
                                 "INSERT INTO resil.schema_migrations (version, name) "
                                 "VALUES ($1, $2)",
                                 2, p2, step, err, err_len);
    if (rc == 0)
        rc = db_exec_cmd (conn, "COMMIT", step, err, err_len);
    if (rc != 0)
        db_rollback (conn);
    free (sql);
    return rc;
}

int db_migrate (PGconn *conn, char *err, size_t err_len)
{
    if (!conn) {
        err_set (err, err_len, "migrations: no database connection");
        return -1;
    }
    const char *dir = getenv ("RESIL_SCHEMA_DIR");
    if (!dir || !*dir)
        dir = RESIL_SOURCE_DIR "/schemas";
    migration_t *list = NULL;
    size_t n = 0;
    if (s_list_migrations (dir, &list, &n, err, err_len) != 0)
        return -1;
    if (n == 0) {
        err_set (err, err_len, "migrations: no NNN_*.sql files in %s", dir);
        free (list);
        return -1;
    }
    char cls[16], key[16];
    snprintf (cls, sizeof cls, "%d", DB_LOCK_CLASS);
    snprintf (key, sizeof key, "%d", DB_LOCK_MIGRATE);
    const char *lk[2] = {cls, key};
    if (db_exec_params_cmd (conn, "SELECT pg_advisory_lock ($1::int, $2::int)", 2, lk,
                            "migrations: taking the advisory lock", err, err_len) != 0) {
        free (list);
        return -1;
    }
    /* The bookkeeping table itself is created outside the numbered files
     * so that the first migration can be recorded like any other. */
    int rc = db_exec_cmd (conn,
                          "CREATE SCHEMA IF NOT EXISTS resil; "
                          "CREATE TABLE IF NOT EXISTS resil.schema_migrations ("
                          " version integer PRIMARY KEY, name text NOT NULL,"
                          " applied_at timestamptz NOT NULL DEFAULT now())",
                          "migrations: creating resil.schema_migrations", err, err_len);
    for (size_t i = 0; rc == 0 && i < n; i++)
        rc = s_apply_migration (conn, dir, &list[i], err, err_len);
    free (list);
    char ignore[8];
    db_exec_params_cmd (conn, "SELECT pg_advisory_unlock ($1::int, $2::int)", 2, lk,
                        "migrations: releasing the advisory lock", ignore, sizeof ignore);
    return rc;
}
