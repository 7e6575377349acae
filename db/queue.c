/*
 * queue.c - the queue of studies (see queue.h).
 */
#include "queue.h"

#include "db_int.h"
#include "errmsg.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The advisory lock key of the broker serving the queue (DB_LOCK_CLASS). */
#define DB_LOCK_QUEUE 2

static void s_copy_state (char state[QUEUE_STATE_LEN], const char *v)
{
    snprintf (state, QUEUE_STATE_LEN, "%s", v ? v : "");
}

int db_queue_submit (PGconn *conn, const study_t *s, const char *json, int priority,
                     bool *added, char state[QUEUE_STATE_LEN], char *err, size_t err_len)
{
    char prio[16];
    snprintf (prio, sizeof prio, "%d", priority);
    const char *p[4] = {s->id, s->name, json, prio};
    /* xmax = 0 tells a row this statement inserted (or updated) from one it
     * only found. */
    PGresult *r = db_exec_params (
        conn,
        "INSERT INTO resil.queue (study_id, name, spec, priority) VALUES ($1, $2, $3::jsonb, $4)"
        " ON CONFLICT (study_id) DO UPDATE SET state = 'queued', priority = EXCLUDED.priority,"
        "  seq = nextval (pg_get_serial_sequence ('resil.queue', 'seq')),"
        "  submitted_at = now (), submitted_by = session_user, reason = NULL,"
        "  finished_at = NULL"
        "  WHERE resil.queue.state IN ('failed', 'cancelled')"
        " RETURNING state",
        4, p, "queue: submitting", err, err_len);
    if (!r)
        return -1;
    *added = PQntuples (r) == 1;
    PQclear (r);
    return db_queue_state (conn, s->id, state, err, err_len);
}

int db_queue_lock (PGconn *conn, char *err, size_t err_len)
{
    char cls[16], key[16];
    snprintf (cls, sizeof cls, "%d", DB_LOCK_CLASS);
    snprintf (key, sizeof key, "%d", DB_LOCK_QUEUE);
    const char *p[2] = {cls, key};
    PGresult *r = db_exec_params (conn, "SELECT pg_try_advisory_lock ($1::int, $2::int)", 2, p,
                                  "queue: taking the broker lock", err, err_len);
    if (!r)
        return -1;
    int got = PQgetvalue (r, 0, 0)[0] == 't';
    PQclear (r);
    return got;
}

char *db_queue_take (PGconn *conn, const char *broker, char *study_id, size_t id_len,
                     char *err, size_t err_len)
{
    err_set (err, err_len, "%s", "");
    const char *p[1] = {broker};
    PGresult *r = db_exec_params (
        conn,
        "UPDATE resil.queue SET state = 'running', started_at = now (), broker = $1,"
        " finished_at = NULL, reason = NULL"
        " WHERE study_id = (SELECT study_id FROM resil.queue"
        "  WHERE state IN ('queued', 'running')"
        "  ORDER BY state = 'running' DESC, priority DESC, seq LIMIT 1 FOR UPDATE)"
        " RETURNING study_id, spec::text",
        1, p, "queue: taking the next study", err, err_len);
    if (!r)
        return NULL;
    char *spec = NULL;
    if (PQntuples (r) == 1) {
        snprintf (study_id, id_len, "%s", PQgetvalue (r, 0, 0));
        spec = strdup (PQgetvalue (r, 0, 1));
        if (!spec)
            err_set (err, err_len, "queue: out of memory");
    }
    PQclear (r);
    return spec;
}

int db_queue_progress (PGconn *conn, const char *study_id, uint64_t done, uint64_t total,
                       char *err, size_t err_len)
{
    char d[24], t[24];
    snprintf (d, sizeof d, "%" PRIu64, done);
    snprintf (t, sizeof t, "%" PRIu64, total);
    const char *p[3] = {study_id, d, t};
    return db_exec_params_cmd (conn,
                               "UPDATE resil.queue SET episodes_done = $2, episodes_total = $3,"
                               " updated_at = now () WHERE study_id = $1",
                               3, p, "queue: recording progress", err, err_len);
}

int db_queue_finish (PGconn *conn, const char *study_id, const char *state, const char *reason,
                     char *err, size_t err_len)
{
    const char *p[3] = {study_id, state, reason};
    return db_exec_params_cmd (conn,
                               "UPDATE resil.queue SET state = $2, reason = $3,"
                               " finished_at = now () WHERE study_id = $1 AND state = 'running'",
                               3, p, "queue: ending a study", err, err_len);
}

int db_queue_state (PGconn *conn, const char *study_id, char state[QUEUE_STATE_LEN], char *err,
                    size_t err_len)
{
    const char *p[1] = {study_id};
    PGresult *r = db_exec_params (conn, "SELECT state FROM resil.queue WHERE study_id = $1", 1,
                                  p, "queue: reading a study's state", err, err_len);
    if (!r)
        return -1;
    s_copy_state (state, PQntuples (r) == 1 ? PQgetvalue (r, 0, 0) : "");
    PQclear (r);
    return 0;
}

int db_queue_cancel (PGconn *conn, const char *study_id, char was[QUEUE_STATE_LEN], char *err,
                     size_t err_len)
{
    if (db_queue_state (conn, study_id, was, err, err_len) != 0)
        return -1;
    const char *p[1] = {study_id};
    return db_exec_params_cmd (conn,
                               "UPDATE resil.queue SET state = 'cancelled', finished_at = now (),"
                               " reason = 'cancelled by ' || session_user"
                               " WHERE study_id = $1 AND state IN ('queued', 'running')",
                               1, p, "queue: cancelling", err, err_len);
}

int db_queue_depth (PGconn *conn, int64_t *n, char *err, size_t err_len)
{
    PGresult *r = db_exec_params (conn, "SELECT count(*) FROM resil.queue WHERE state = 'queued'",
                                  0, NULL, "queue: counting the waiting studies", err, err_len);
    if (!r)
        return -1;
    *n = strtoll (PQgetvalue (r, 0, 0), NULL, 10);
    PQclear (r);
    return 0;
}

static void s_field (char *dst, size_t cap, const PGresult *r, int row, int col)
{
    snprintf (dst, cap, "%s", PQgetisnull (r, row, col) ? "" : PQgetvalue (r, row, col));
}

static int64_t s_count (const PGresult *r, int row, int col)
{
    return PQgetisnull (r, row, col) ? -1 : strtoll (PQgetvalue (r, row, col), NULL, 10);
}

int db_queue_list (PGconn *conn, size_t limit, queue_row_t **rows, size_t *n, char *err,
                   size_t err_len)
{
    *rows = NULL;
    *n = 0;
    char lim[24];
    snprintf (lim, sizeof lim, "%zu", limit);
    const char *p[1] = {limit ? lim : NULL};
    PGresult *r = db_exec_params (
        conn,
        "(SELECT study_id, name, state, priority, submitted_at::text, started_at::text,"
        "  finished_at::text, updated_at::text, broker, reason, episodes_total, episodes_done,"
        "  0 AS part, priority AS k1, seq AS k2 FROM resil.queue"
        "  WHERE state IN ('queued', 'running'))"
        " UNION ALL"
        " (SELECT study_id, name, state, priority, submitted_at::text, started_at::text,"
        "  finished_at::text, updated_at::text, broker, reason, episodes_total, episodes_done,"
        "  1, 0, -extract (epoch FROM finished_at)::bigint FROM resil.queue"
        "  WHERE state NOT IN ('queued', 'running') ORDER BY finished_at DESC LIMIT $1::bigint)"
        " ORDER BY part, k1 DESC, k2",
        1, p, "queue: listing", err, err_len);
    if (!r)
        return -1;
    int m = PQntuples (r);
    queue_row_t *out = calloc (m > 0 ? (size_t) m : 1, sizeof *out);
    if (!out) {
        PQclear (r);
        return err_fail (err, err_len, "queue: out of memory");
    }
    for (int i = 0; i < m; i++) {
        queue_row_t *q = &out[i];
        s_field (q->study_id, sizeof q->study_id, r, i, 0);
        s_field (q->name, sizeof q->name, r, i, 1);
        s_field (q->state, sizeof q->state, r, i, 2);
        q->priority = atoi (PQgetvalue (r, i, 3));
        s_field (q->submitted_at, sizeof q->submitted_at, r, i, 4);
        s_field (q->started_at, sizeof q->started_at, r, i, 5);
        s_field (q->finished_at, sizeof q->finished_at, r, i, 6);
        s_field (q->updated_at, sizeof q->updated_at, r, i, 7);
        s_field (q->broker, sizeof q->broker, r, i, 8);
        s_field (q->reason, sizeof q->reason, r, i, 9);
        q->episodes_total = s_count (r, i, 10);
        q->episodes_done = s_count (r, i, 11);
    }
    PQclear (r);
    *rows = out;
    *n = (size_t) m;
    return 0;
}
