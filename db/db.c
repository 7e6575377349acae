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
#include <stdbool.h>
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

/* Seconds a connection attempt may take, unless the conninfo or
 * PGCONNECT_TIMEOUT says otherwise. libpq's own default is to wait as long
 * as the operating system does - minutes for a host whose packets vanish
 * (a link down) - and a broker or collector waiting that long in its loop
 * would miss every heartbeat meanwhile. */
#define DB_CONNECT_TIMEOUT "10"

static bool s_sets_timeout (const char *conninfo)
{
    const char *env = getenv ("PGCONNECT_TIMEOUT");
    if (env && *env)
        return true;
    PQconninfoOption *opts = PQconninfoParse (conninfo, NULL);
    bool set = false;
    for (PQconninfoOption *o = opts; o && o->keyword; o++)
        if (strcmp (o->keyword, "connect_timeout") == 0 && o->val && *o->val)
            set = true;
    PQconninfoFree (opts);
    return set;
}

PGconn *db_connect (const char *conninfo, char *err, size_t err_len)
{
    /* The conninfo (or URL) expanded as dbname, then the timeout, which
     * PQreset keeps too. */
    const char *ci = conninfo ? conninfo : "";
    const char *keys[3] = {"dbname", "connect_timeout", NULL};
    const char *vals[3] = {ci, DB_CONNECT_TIMEOUT, NULL};
    if (s_sets_timeout (ci))
        keys[1] = NULL;
    PGconn *conn = PQconnectdbParams (keys, vals, 1);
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
static int s_apply_migration (PGconn *conn, const migration_t *m, int *applied, char *err,
                              size_t err_len)
{
    *applied = 0;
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
    else
        *applied = 1;
    return rc;
}

/* Marks in pending[i] whether list[i] is not yet recorded: all of them when
 * the database has no resil.schema_migrations. Reads only, so any login may
 * ask. Returns the number pending, or -1. */
static int s_pending (PGconn *conn, const migration_t *list, size_t n, bool *pending, char *err,
                      size_t err_len)
{
    PGresult *r = db_exec_params (conn, "SELECT to_regclass ('resil.schema_migrations') IS NOT NULL",
                                  0, NULL, "migrations: looking for resil.schema_migrations", err,
                                  err_len);
    if (!r)
        return -1;
    bool exists = PQgetvalue (r, 0, 0)[0] == 't';
    PQclear (r);
    for (size_t i = 0; i < n; i++)
        pending[i] = true;
    if (exists) {
        r = db_exec_params (conn, "SELECT version FROM resil.schema_migrations", 0, NULL,
                            "migrations: reading resil.schema_migrations", err, err_len);
        if (!r)
            return -1;
        for (int row = 0; row < PQntuples (r); row++) {
            long v = strtol (PQgetvalue (r, row, 0), NULL, 10);
            for (size_t i = 0; i < n; i++)
                if (list[i].version == v)
                    pending[i] = false;
        }
        PQclear (r);
    }
    int count = 0;
    for (size_t i = 0; i < n; i++)
        count += pending[i];
    return count;
}

/* Whether this login may apply migrations: it owns (or is a member of the
 * owner of) schema resil, or, before there is one, may create schemas in
 * the database. When not, err names the first pending migration and who
 * may apply it. 0 / -1. */
static int s_may_migrate (PGconn *conn, const char *first, char *err, size_t err_len)
{
    PGresult *r = db_exec_params (
        conn,
        "SELECT current_user, coalesce ((SELECT pg_has_role (nspowner, 'USAGE')"
        " FROM pg_namespace WHERE nspname = 'resil'),"
        " has_database_privilege (current_database (), 'CREATE')),"
        " (SELECT pg_get_userbyid (nspowner) FROM pg_namespace WHERE nspname = 'resil')",
        0, NULL, "migrations: checking the login's rights", err, err_len);
    if (!r)
        return -1;
    int rc = 0;
    if (PQgetvalue (r, 0, 1)[0] != 't') {
        if (PQgetisnull (r, 0, 2))
            err_set (err, err_len,
                     "migrations: the database has no resil schema and login '%s' may not create "
                     "one; apply the migrations as the database's owner: resil migrate --db "
                     "OWNER_CONNINFO",
                     PQgetvalue (r, 0, 0));
        else
            err_set (err, err_len,
                     "migrations: the schema needs migration %s and login '%s' does not own "
                     "schema resil (owner '%s'); apply it as the owner: resil migrate --db "
                     "OWNER_CONNINFO",
                     first, PQgetvalue (r, 0, 0), PQgetvalue (r, 0, 2));
        rc = -1;
    }
    PQclear (r);
    return rc;
}

int db_migrate_report (PGconn *conn, int *n_applied, int *version, char *err, size_t err_len)
{
    if (n_applied)
        *n_applied = 0;
    if (version)
        *version = 0;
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
    bool *pending = calloc (n, sizeof *pending);
    if (!pending) {
        free (list);
        return err_fail (err, err_len, "migrations: out of memory");
    }
    /* Up to date is the common case of every program start, and the only
     * one a writer or analyst login meets: it reads and changes nothing. */
    int n_pending = s_pending (conn, list, n, pending, err, err_len);
    size_t first = 0;
    while (first < n && n_pending > 0 && !pending[first])
        first++;
    int rc = n_pending < 0 ? -1 : 0;
    if (n_pending > 0)
        rc = s_may_migrate (conn, list[first].schema->name, err, err_len);
    if (rc != 0 || n_pending == 0) {
        if (rc == 0 && version)
            *version = list[n - 1].version;
        free (pending);
        free (list);
        return rc;
    }
    char cls[16], key[16];
    snprintf (cls, sizeof cls, "%d", DB_LOCK_CLASS);
    snprintf (key, sizeof key, "%d", DB_LOCK_MIGRATE);
    const char *lk[2] = {cls, key};
    if (db_exec_params_cmd (conn, "SELECT pg_advisory_lock ($1::int, $2::int)", 2, lk,
                            "migrations: taking the advisory lock", err, err_len) != 0) {
        free (pending);
        free (list);
        return -1;
    }
    /* The bookkeeping table itself is created outside the numbered files
     * so that the first migration can be recorded like any other. */
    rc = db_exec_cmd (conn,
                      "CREATE SCHEMA IF NOT EXISTS resil; "
                      "CREATE TABLE IF NOT EXISTS resil.schema_migrations ("
                      " version integer PRIMARY KEY, name text NOT NULL,"
                      " applied_at timestamptz NOT NULL DEFAULT now())",
                      "migrations: creating resil.schema_migrations", err, err_len);
    /* Each is checked again under the lock: another program may have
     * applied it meanwhile. */
    int n_done = 0;
    for (size_t i = first; rc == 0 && i < n; i++)
        if (pending[i]) {
            int applied = 0;
            rc = s_apply_migration (conn, &list[i], &applied, err, err_len);
            n_done += applied;
        }
    if (n_applied)
        *n_applied = n_done;
    /* A table a migration added is the writer's and the analyst's to use
     * at once (schemas/011_roles.sql). Only by the program that applied
     * one, before it goes on: another's GRANT on every table would race
     * with a broker attaching an area's partitions meanwhile ("tuple
     * concurrently updated"). */
    if (rc == 0 && n_done > 0)
        rc = db_exec_cmd (conn, "SELECT resil.apply_grants ()", "migrations: granting the roles",
                          err, err_len);
    if (rc == 0 && version)
        *version = list[n - 1].version;
    free (pending);
    free (list);
    char ignore[8];
    db_exec_params_cmd (conn, "SELECT pg_advisory_unlock ($1::int, $2::int)", 2, lk,
                        "migrations: releasing the advisory lock", ignore, sizeof ignore);
    return rc;
}

int db_migrate (PGconn *conn, char *err, size_t err_len)
{
    return db_migrate_report (conn, NULL, NULL, err, err_len);
}
