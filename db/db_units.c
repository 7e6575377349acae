/*
 * db_units.c - episode batches (db.h): storing the episodes of a batch of
 * unit results exactly once, with their flood rows (db_flood.c), and
 * reading back which episodes of a study are already stored so that a
 * restarted broker plans only the missing ones.
 */
#include "db.h"
#include "db_compare.h"
#include "db_int.h"
#include "errmsg.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- Storing episode batches -------------------------------------------- */

static int s_check_units (const Resil__UnitResult *const *units, size_t n_units, char *err,
                        size_t err_len)
{
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        if (!ur || !ur->study_id || !ur->study_id[0]) {
            err_set (err, err_len, "unit results[%zu]: no study id", u);
            return -1;
        }
        if (ur->event > INT32_MAX || ur->config > INT32_MAX) {
            err_set (err, err_len, "unit %" PRIu64 ": event or configuration index out of range",
                     ur->unit_id);
            return -1;
        }
        for (size_t i = 0; i < ur->n_episodes; i++) {
            const Resil__EpisodeResult *ep = ur->episodes[i];
            if (!ep || ep->episode > INT32_MAX || ep->n_failed > INT32_MAX) {
                err_set (err, err_len, "unit %" PRIu64 ": episode %zu out of range", ur->unit_id,
                         i);
                return -1;
            }
            if (!isfinite (ep->peak) || !isfinite (ep->duration) || !isfinite (ep->auc)) {
                err_set (err, err_len, "unit %" PRIu64 " episode %u: a metric is not finite",
                         ur->unit_id, ep->episode);
                return -1;
            }
            for (size_t h = 0; h < ep->n_trajectory; h++)
                if (ep->trajectory[h] > INT32_MAX) {
                    err_set (err, err_len,
                             "unit %" PRIu64 " episode %u: trajectory[%zu] out of range",
                             ur->unit_id, ep->episode, h);
                    return -1;
                }
        }
    }
    return 0;
}

/* The staged episodes' events and configurations exist in their study:
 * checked once per batch over its few distinct (study, event, config)
 * keys, in place of foreign keys checked row by row
 * (schemas/010_episode_checks.sql). 0, or -1 naming the first missing one. */
static int s_check_keys (PGconn *conn, char *err, size_t err_len)
{
    PGresult *r = db_exec_params (
        conn,
        "WITH k AS (SELECT DISTINCT study_id, event_idx, config_idx FROM resil_stage_episodes)"
        " SELECT k.study_id, k.event_idx, k.config_idx, e.study_id IS NULL"
        " FROM k LEFT JOIN resil.events e USING (study_id, event_idx)"
        " LEFT JOIN resil.configs c USING (study_id, config_idx)"
        " WHERE e.study_id IS NULL OR c.study_id IS NULL"
        " ORDER BY 1, 2, 3 LIMIT 1",
        0, NULL, "storing episodes: checking events and configurations", err, err_len);
    if (!r)
        return -1;
    int rc = 0;
    if (PQntuples (r) > 0) {
        int no_event = strcmp (PQgetvalue (r, 0, 3), "t") == 0;
        rc = err_fail (err, err_len, "storing episodes: study %s has no %s %s",
                       PQgetvalue (r, 0, 0), no_event ? "event" : "configuration",
                       PQgetvalue (r, 0, no_event ? 1 : 2));
    }
    PQclear (r);
    return rc;
}

int db_store_units (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                    uint64_t *n_new, char *err, size_t err_len)
{
    if (n_new)
        *n_new = 0;
    if (!conn || (n_units && !units)) {
        err_set (err, err_len, "db_store_units: missing connection or units");
        return -1;
    }
    if (n_units == 0)
        return 0;
    if (s_check_units (units, n_units, err, err_len) != 0 ||
        db_flood_check_units (units, n_units, err, err_len) != 0 ||
        db_compare_check_units (units, n_units, err, err_len) != 0)
        return -1;
    int rc = db_exec_cmd (conn, "BEGIN", "storing episodes: BEGIN", err, err_len);
    if (rc != 0)
        return -1;
    /* The staging table lives for the session and empties at each commit,
     * so a batch costs no catalog changes after the first. */
    rc = db_exec_cmd (conn,
                      "CREATE TEMP TABLE IF NOT EXISTS resil_stage_episodes ("
                      " study_id text, event_idx integer, config_idx integer, episode integer,"
                      " peak double precision, duration double precision, auc double precision,"
                      " n_failed integer, trajectory integer[], worker text,"
                      " has_feeder_hours boolean) ON COMMIT DELETE ROWS",
                      "storing episodes: staging table", err, err_len);
    /* Binary COPY: no number is printed here or parsed by the server (the
     * values were checked above: finite, within int4). */
    db_copy_t c;
    if (rc == 0)
        rc = db_copy_begin_binary (&c, conn,
                                   "COPY resil_stage_episodes (study_id, event_idx, config_idx, "
                                   "episode, peak, duration, auc, n_failed, trajectory, worker, "
                                   "has_feeder_hours) FROM STDIN (FORMAT binary)",
                                   "storing episodes", err, err_len);
    if (rc == 0) {
        for (size_t u = 0; rc == 0 && u < n_units; u++) {
            const Resil__UnitResult *ur = units[u];
            for (size_t i = 0; rc == 0 && i < ur->n_episodes; i++) {
                const Resil__EpisodeResult *ep = ur->episodes[i];
                db_bin_row (&c.buf, 11);
                db_bin_text (&c.buf, ur->study_id);
                db_bin_int4 (&c.buf, (int32_t) ur->event);
                db_bin_int4 (&c.buf, (int32_t) ur->config);
                db_bin_int4 (&c.buf, (int32_t) ep->episode);
                db_bin_float8 (&c.buf, ep->peak);
                db_bin_float8 (&c.buf, ep->duration);
                db_bin_float8 (&c.buf, ep->auc);
                db_bin_int4 (&c.buf, (int32_t) ep->n_failed);
                db_bin_int4_array (&c.buf, ep->trajectory, ep->n_trajectory);
                if (ur->worker && ur->worker[0])
                    db_bin_text (&c.buf, ur->worker);
                else
                    db_bin_null (&c.buf);
                /* Nothing out: every feeder's value is known to be 0.
                 * Customers out but no values: a worker that does not fill
                 * them, whose episode counts in no per-feeder mean. */
                db_bin_bool (&c.buf, ep->n_feeder_ids > 0 || ep->auc == 0.0);
                rc = db_copy_row_done (&c, err, err_len);
            }
        }
        rc = db_copy_close (&c, rc, err, err_len);
    }
    if (rc == 0)
        rc = s_check_keys (conn, err, err_len);
    if (rc == 0) {
        PGresult *r = db_exec_params (conn,
                                      "INSERT INTO resil.episodes (study_id, event_idx, "
                                      "config_idx, episode, peak, duration, auc, n_failed, "
                                      "trajectory, worker, has_feeder_hours) SELECT study_id, "
                                      "event_idx, config_idx, episode, peak, duration, auc, "
                                      "n_failed, trajectory, worker, has_feeder_hours "
                                      "FROM resil_stage_episodes ON CONFLICT DO NOTHING "
                                      "RETURNING study_id, event_idx, config_idx, episode",
                                      0, NULL, "storing episodes: insert", err, err_len);
        if (!r)
            rc = -1;
        if (rc == 0 && n_new)
            *n_new = (uint64_t) PQntuples (r);
        /* Coupled episodes' flood rows and the per-feeder customer-hours of
         * the episodes this insert added commit with them. */
        if (rc == 0)
            rc = db_flood_store_units (conn, units, n_units, err, err_len);
        if (rc == 0)
            rc = db_compare_store_units (conn, units, n_units, r, err, err_len);
        PQclear (r);
    }
    if (rc == 0)
        rc = db_exec_cmd (conn, "COMMIT", "storing episodes: COMMIT", err, err_len);
    if (rc != 0) {
        db_rollback (conn);
        if (n_new)
            *n_new = 0;
    }
    return rc;
}


/* ---- Stored episodes as runs -------------------------------------------- */

/* Turns the stored-episode words of the query below, which arrive in
 * (event, config, word) order, into runs of consecutive episodes. */
typedef struct {
    db_episode_run_fn fn;
    void *arg;
    int open;                 /* a run is being extended */
    uint32_t event, config, first, last;
} s_runs_t;

static int s_run_flush (s_runs_t *st, char *err, size_t err_len)
{
    if (!st->open)
        return 0;
    st->open = 0;
    return st->fn (st->arg, st->event, st->config, st->first, st->last, err, err_len);
}

/* One word: episodes 64 w + b for each bit b set in bits. */
static int s_run_word (s_runs_t *st, uint32_t event, uint32_t config, uint64_t w, uint64_t bits,
                       char *err, size_t err_len)
{
    if (st->open && (event != st->event || config != st->config)
        && s_run_flush (st, err, err_len) != 0)
        return -1;
    st->event = event;
    st->config = config;
    while (bits) {
        int b = __builtin_ctzll (bits);
        bits &= bits - 1;
        uint64_t ep = 64 * w + (uint64_t) b;
        if (ep > UINT32_MAX)
            break;
        if (st->open && ep == (uint64_t) st->last + 1) {
            st->last = (uint32_t) ep;
            continue;
        }
        if (s_run_flush (st, err, err_len) != 0)
            return -1;
        st->open = 1;
        st->first = st->last = (uint32_t) ep;
    }
    return 0;
}

/* One result row: event, config, word index, the word's bits. Rows with a
 * negative index cannot name an episode of any study and are skipped. */
static int s_run_row (s_runs_t *st, const PGresult *r, int row, char *err, size_t err_len)
{
    long long e = strtoll (PQgetvalue (r, row, 0), NULL, 10);
    long long c = strtoll (PQgetvalue (r, row, 1), NULL, 10);
    long long w = strtoll (PQgetvalue (r, row, 2), NULL, 10);
    uint64_t bits = (uint64_t) strtoll (PQgetvalue (r, row, 3), NULL, 10);
    if (e < 0 || c < 0 || w < 0 || e > (long long) UINT32_MAX || c > (long long) UINT32_MAX)
        return 0;
    return s_run_word (st, (uint32_t) e, (uint32_t) c, (uint64_t) w, bits, err, err_len);
}

/* Sends the words query and streams its rows into st. 0 / -1. */
static int s_stream_words (PGconn *conn, const char *study_id, s_runs_t *st, char *err,
                           size_t err_len)
{
    /* Each group of 64 episodes as one bigint of bits: the server reads
     * every stored key once (a parallel scan, no sort of the episodes),
     * and what travels and is walked here is a 64th of the rows. */
    const char *sql =
        "SELECT event_idx, config_idx, episode / 64, bit_or (1::bigint << (episode % 64)) "
        "FROM resil.episodes WHERE study_id = $1 GROUP BY 1, 2, 3 ORDER BY 1, 2, 3";
    const char *p1[1] = {study_id};
    if (!PQsendQueryParams (conn, sql, 1, NULL, p1, NULL, NULL, 0)) {
        char why[512];
        err_set (err, err_len, "reading stored episodes: %s",
                 pq_reason (conn, NULL, why, sizeof why));
        return -1;
    }
    /* A row at a time, so that 10^7 stored episodes never arrive as one
     * result; if single-row mode cannot be set the result comes whole. */
    PQsetSingleRowMode (conn);
    int rc = 0;
    PGresult *r;
    /* Every result is drained, so the connection is ready for the next
     * statement whatever happened. */
    while ((r = PQgetResult (conn)) != NULL) {
        ExecStatusType status = PQresultStatus (r);
        if (status == PGRES_SINGLE_TUPLE || status == PGRES_TUPLES_OK) {
            for (int i = 0; rc == 0 && i < PQntuples (r); i++)
                rc = s_run_row (st, r, i, err, err_len);
        } else if (rc == 0) {
            char why[512];
            err_set (err, err_len, "reading stored episodes: %s",
                     pq_reason (conn, r, why, sizeof why));
            rc = -1;
        }
        PQclear (r);
    }
    if (rc == 0)
        rc = s_run_flush (st, err, err_len);
    return rc;
}

int db_stored_episode_runs (PGconn *conn, const char *study_id, db_episode_run_fn fn,
                            void *arg, char *err, size_t err_len)
{
    if (!conn || !study_id || !fn) {
        err_set (err, err_len, "db_stored_episode_runs: missing connection, study id or "
                               "callback");
        return -1;
    }
    /* JIT compiling the scan costs a quarter of a second and saves nothing
     * on a query this simple; SET LOCAL keeps the change to this
     * transaction (or to the caller's, when one is open). */
    int own = PQtransactionStatus (conn) == PQTRANS_IDLE;
    if (own && db_exec_cmd (conn, "BEGIN", "reading stored episodes: BEGIN", err, err_len) != 0)
        return -1;
    s_runs_t st = {.fn = fn, .arg = arg};
    int rc = db_exec_cmd (conn, "SET LOCAL jit = off", "reading stored episodes: SET", err,
                          err_len);
    if (rc == 0)
        rc = s_stream_words (conn, study_id, &st, err, err_len);
    if (own && rc == 0)
        rc = db_exec_cmd (conn, "COMMIT", "reading stored episodes: COMMIT", err, err_len);
    if (own && rc != 0)
        db_rollback (conn);
    return rc;
}
