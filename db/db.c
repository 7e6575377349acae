/*
 * db.c - reaching the database (see db.h): connecting with quiet notices,
 * and bringing its schema up to date from the numbered schemas/NNN_*.sql
 * migrations built into the library (db_schemas.h), each applied once and
 * recorded in resil.schema_migrations.
 *
 * The rest of the database layer is split by job: db_area_store.c and
 * db_study.c store areas and studies, db_units.c stores episode batches,
 * db_finalize.c computes the summaries, db_flood.c the flood side, and
 * db_util.c holds the helpers they share (db_int.h).
 */
#include "db.h"
#include "db_int.h"
#include "db_schemas.h"
#include "errmsg.h"

#include <ctype.h>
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

/* One built-in migration with its version: the number its file name
 * starts with, as resil.schema_migrations records it. */
typedef struct {
    int version;
    const db_schema_t *schema;
} migration_t;

static int s_cmp_migration (const void *a, const void *b)
{
    const migration_t *x = a, *y = b;
    return (x->version > y->version) - (x->version < y->version);
}

/* The built-in NNN_*.sql migrations, sorted by version (a name not of that
 * form is skipped, as it was when they were read from a folder). Caller
 * frees *out. */
static int s_list_migrations (migration_t **out, size_t *n_out, char *err, size_t err_len)
{
    migration_t *list = calloc (db_n_schemas ? db_n_schemas : 1, sizeof *list);
    if (!list)
        return err_fail (err, err_len, "migrations: out of memory");
    size_t n = 0;
    for (size_t i = 0; i < db_n_schemas; i++) {
        const char *nm = db_schemas[i].name;
        size_t len = strlen (nm);
        if (len < 6 || !isdigit ((unsigned char) nm[0]) || strcmp (nm + len - 4, ".sql") != 0)
            continue;
        char *end;
        long v = strtol (nm, &end, 10);
        if (*end != '_' || v <= 0 || v > 1000000)
            continue;
        list[n].version = (int) v;
        list[n].schema = &db_schemas[i];
        n++;
    }
    qsort (list, n, sizeof *list, s_cmp_migration);
    for (size_t i = 1; i < n; i++)
        if (list[i].version == list[i - 1].version) {
            err_set (err, err_len, "migrations: %s and %s share version %d",
                     list[i - 1].schema->name, list[i].schema->name, list[i].version);
            free (list);
            return -1;
        }
    *out = list;
    *n_out = n;
    return 0;
}

/* Applies one migration unless resil.schema_migrations has its version:
 * its text and its row in one transaction, so a failed one leaves no trace
 * and is tried again on the next start. */
static int s_apply_migration (PGconn *conn, const migration_t *m, char *err, size_t err_len)
{
    char ver[16], step[320];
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
    snprintf (step, sizeof step, "migration %s", m->schema->name);
    const char *p2[2] = {ver, m->schema->name};
    int rc = db_exec_cmd (conn, "BEGIN", step, err, err_len);
    if (rc == 0)
        rc = db_exec_cmd (conn, m->schema->sql, step, err, err_len);
    if (rc == 0)
        rc = db_exec_params_cmd (conn,
                                 "INSERT INTO resil.schema_migrations (version, name) "
                                 "VALUES ($1, $2)",
                                 2, p2, step, err, err_len);
    if (rc == 0)
        rc = db_exec_cmd (conn, "COMMIT", step, err, err_len);
    if (rc != 0)
        db_rollback (conn);
    return rc;
}

int db_migrate (PGconn *conn, char *err, size_t err_len)
{
    if (!conn) {
        err_set (err, err_len, "migrations: no database connection");
        return -1;
    }
    migration_t *list = NULL;
    size_t n = 0;
    if (s_list_migrations (&list, &n, err, err_len) != 0)
        return -1;
    if (n == 0) {
        free (list);
        return err_fail (err, err_len, "migrations: none built in (schemas/NNN_*.sql)");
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
        rc = s_apply_migration (conn, &list[i], err, err_len);
    free (list);
    char ignore[8];
    db_exec_params_cmd (conn, "SELECT pg_advisory_unlock ($1::int, $2::int)", 2, lk,
                        "migrations: releasing the advisory lock", ignore, sizeof ignore);
    return rc;
}
