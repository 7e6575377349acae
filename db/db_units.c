/*
 * db_units.c - episode batches (db.h): storing the episodes of a batch of
 * unit results exactly once, with their flood rows (db_flood.c), and
 * with their flood rows (db_flood.c) and drawn parameters (db_params.c),
 * and reading back which episodes of a study are already stored so that a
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

int db_units_check (const Resil__UnitResult *const *units, size_t n_units, char *err,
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

/* A batch's units as parallel array literals for unnest: each unit's study,
 * event, configuration and first and last episode. */
typedef struct {
    sbuf_t study, event, config, lo, hi;
} s_ranges_t;

/* Appends s to a text[] literal as one quoted element: runs of plain bytes
 * at once, a backslash before each quote or backslash. */
static void s_array_text (sbuf_t *b, const char *s)
{
    sbuf_printf (b, "%s\"", b->len > 1 ? "," : "");
    while (*s) {
        size_t n = strcspn (s, "\"\\");
        sbuf_printf (b, "%.*s", (int) n, s);
        s += n;
        if (*s)
            sbuf_printf (b, "\\%c", *s++);
    }
    sbuf_printf (b, "\"");
}

static void s_ranges_free (s_ranges_t *r)
{
    sbuf_free (&r->study);
    sbuf_free (&r->event);
    sbuf_free (&r->config);
    sbuf_free (&r->lo);
    sbuf_free (&r->hi);
}

/* The first and last episode of a unit; 0 when it has none. */
static int s_unit_range (const Resil__UnitResult *ur, uint32_t *lo, uint32_t *hi)
{
    *lo = UINT32_MAX;
    *hi = 0;
    for (size_t i = 0; i < ur->n_episodes; i++) {
        uint32_t e = ur->episodes[i]->episode;
        *lo = e < *lo ? e : *lo;
        *hi = e > *hi ? e : *hi;
    }
    return ur->n_episodes > 0;
}

/* The units' ranges (a unit with no episode has none). 0 / -1 (memory). */
static int s_ranges (const Resil__UnitResult *const *units, size_t n_units, s_ranges_t *r)
{
    memset (r, 0, sizeof *r);
    sbuf_t *all[5] = {&r->study, &r->event, &r->config, &r->lo, &r->hi};
    for (int k = 0; k < 5; k++)
        sbuf_printf (all[k], "{");
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        uint32_t lo, hi;
        if (!s_unit_range (ur, &lo, &hi))
            continue;
        const char *sep = r->event.len > 1 ? "," : "";
        s_array_text (&r->study, ur->study_id);
        sbuf_printf (&r->event, "%s%u", sep, ur->event);
        sbuf_printf (&r->config, "%s%u", sep, ur->config);
        sbuf_printf (&r->lo, "%s%u", sep, lo);
        sbuf_printf (&r->hi, "%s%u", sep, hi);
    }
    int failed = 0;
    for (int k = 0; k < 5; k++) {
        sbuf_printf (all[k], "}");
        failed |= all[k]->failed;
    }
    return failed ? -1 : 0;
}

/* The batch's events and configurations exist in their study: checked once
 * per batch over its distinct (study, event, config) keys, in place of
 * foreign keys checked row by row (schemas/010_episode_checks.sql). The
 * same query lists the uncertain fields of the batch's configurations that
 * have distributions, against which every episode's drawn values are
 * checked (db_params_check_configs; a batch of plain configurations gets
 * no rows). 0, or -1 naming the first missing key or the first episode
 * whose values do not match. */
static int s_check_keys (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                         const s_ranges_t *r, char *err, size_t err_len)
{
    const char *p[3] = {r->study.data, r->event.data, r->config.data};
    PGresult *res = db_exec_params (
        conn,
        "SELECT k.s, k.e, k.c, e.study_id IS NULL, c.study_id IS NULL,"
        " array_to_string (ARRAY (SELECT jsonb_object_keys (c.params -> 'distributions')"
        "  ORDER BY 1), ',')"
        " FROM (SELECT DISTINCT s, e, c FROM unnest ($1::text[], $2::int[], $3::int[])"
        "       AS u (s, e, c)) k"
        " LEFT JOIN resil.events e ON e.study_id = k.s AND e.event_idx = k.e"
        " LEFT JOIN resil.configs c ON c.study_id = k.s AND c.config_idx = k.c"
        " WHERE e.study_id IS NULL OR c.study_id IS NULL OR c.params ? 'distributions'"
        " ORDER BY e.study_id IS NULL OR c.study_id IS NULL DESC, 1, 2, 3",
        3, p, "storing episodes: checking events and configurations", err, err_len);
    if (!res)
        return -1;
    int rc = 0;
    if (PQntuples (res) > 0
        && (strcmp (PQgetvalue (res, 0, 3), "t") == 0 || strcmp (PQgetvalue (res, 0, 4), "t") == 0)) {
        int no_event = strcmp (PQgetvalue (res, 0, 3), "t") == 0;
        rc = err_fail (err, err_len, "storing episodes: study %s has no %s %s",
                       PQgetvalue (res, 0, 0), no_event ? "event" : "configuration",
                       PQgetvalue (res, 0, no_event ? 1 : 2));
    }
    if (rc == 0 && db_params_check_configs (units, n_units, res, err, err_len) != 0)
        rc = -1;
    PQclear (res);
    return rc;
}

/* Whether no episode of the batch can be stored already: no key twice in
 * the batch, and no stored episode within any unit's range (one index range
 * scan per unit). 1 fresh, 0 not, -1 on a database error. */
static int s_batch_fresh (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                          const s_ranges_t *r, char *err, size_t err_len)
{
    /* Units of one cell whose episode ranges overlap may hold a key twice
     * (a reissued unit delivered twice in the batch): not fresh. Pairwise
     * over the batch's few dozen units. */
    for (size_t u = 0; u < n_units; u++) {
        uint32_t alo, ahi;
        if (!s_unit_range (units[u], &alo, &ahi))
            continue;
        for (size_t v = u + 1; v < n_units; v++) {
            const Resil__UnitResult *a = units[u], *b = units[v];
            uint32_t blo, bhi;
            if (s_unit_range (b, &blo, &bhi) && a->event == b->event && a->config == b->config
                && alo <= bhi && blo <= ahi && strcmp (a->study_id, b->study_id) == 0)
                return 0;
        }
    }
    const char *p[5] = {r->study.data, r->event.data, r->config.data, r->lo.data, r->hi.data};
    PGresult *res = db_exec_params (
        conn,
        "SELECT EXISTS (SELECT 1 FROM unnest ($1::text[], $2::int[], $3::int[], $4::int[],"
        " $5::int[]) AS k (s, e, c, lo, hi) JOIN resil.episodes x ON x.study_id = k.s"
        " AND x.event_idx = k.e AND x.config_idx = k.c AND x.episode BETWEEN k.lo AND k.hi)",
        5, p, "storing episodes: looking for stored ones", err, err_len);
    if (!res)
        return -1;
    int fresh = strcmp (PQgetvalue (res, 0, 0), "f") == 0;
    PQclear (res);
    return fresh;
}

/* Binary COPY of the units' episode rows through sql (11 columns, as in
 * resil.episodes). 0 / -1. */
static int s_copy_episodes (PGconn *conn, const char *sql, const Resil__UnitResult *const *units,
                            size_t n_units, char *err, size_t err_len)
{
    /* No number is printed here or parsed by the server: the values were
     * checked (finite, within int4). */
    db_copy_t c;
    if (db_copy_begin_binary (&c, conn, sql, "storing episodes", err, err_len) != 0)
        return -1;
    int rc = 0;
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
            /* Nothing out: every feeder's value is known to be 0. Customers
             * out but no values: a worker that does not fill them, whose
             * episode counts in no per-feeder mean. */
            db_bin_bool (&c.buf, ep->n_feeder_ids > 0 || ep->auc == 0.0);
            rc = db_copy_row_done (&c, err, err_len);
        }
    }
    return db_copy_close (&c, rc, err, err_len);
}

#define S_EPISODE_COLUMNS                                                                     \
    "(study_id, event_idx, config_idx, episode, peak, duration, auc, n_failed, trajectory, "  \
    "worker, has_feeder_hours)"

/* The fast way, for a batch none of whose episodes is stored: straight into
 * resil.episodes, every episode new. */
static int s_store_fresh (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                          uint64_t *n_new, char *err, size_t err_len)
{
    int rc = s_copy_episodes (conn, "COPY resil.episodes " S_EPISODE_COLUMNS
                                    " FROM STDIN (FORMAT binary)",
                              units, n_units, err, err_len);
    if (rc == 0)
        rc = db_flood_store_units (conn, units, n_units, err, err_len);
    if (rc == 0)
        rc = db_params_store_units (conn, units, n_units, err, err_len);
    if (rc == 0)
        rc = db_compare_store_units (conn, units, n_units, NULL, err, err_len);
    if (rc == 0 && n_new)
        for (size_t u = 0; u < n_units; u++)
            *n_new += units[u]->n_episodes;
    return rc;
}

/* The general way: through a staging table and an insert that skips the
 * episodes already stored, whose RETURNING rows say which ones were new. */
static int s_store_staged (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                           uint64_t *n_new, char *err, size_t err_len)
{
    /* The staging table lives for the session and empties at each commit,
     * so a batch costs no catalog changes after the first. */
    int rc = db_exec_cmd (conn,
                          "CREATE TEMP TABLE IF NOT EXISTS resil_stage_episodes ("
                          " study_id text, event_idx integer, config_idx integer, episode integer,"
                          " peak double precision, duration double precision, auc double precision,"
                          " n_failed integer, trajectory integer[], worker text,"
                          " has_feeder_hours boolean) ON COMMIT DELETE ROWS",
                          "storing episodes: staging table", err, err_len);
    if (rc == 0)
        rc = s_copy_episodes (conn, "COPY resil_stage_episodes " S_EPISODE_COLUMNS
                                    " FROM STDIN (FORMAT binary)",
                              units, n_units, err, err_len);
    if (rc != 0)
        return -1;
    PGresult *r = db_exec_params (conn,
                                  "INSERT INTO resil.episodes " S_EPISODE_COLUMNS
                                  " SELECT study_id, event_idx, config_idx, episode, peak,"
                                  " duration, auc, n_failed, trajectory, worker, has_feeder_hours"
                                  " FROM resil_stage_episodes ON CONFLICT DO NOTHING"
                                  " RETURNING study_id, event_idx, config_idx, episode",
                                  0, NULL, "storing episodes: insert", err, err_len);
    if (!r)
        return -1;
    if (n_new)
        *n_new = (uint64_t) PQntuples (r);
    /* Coupled episodes' flood rows and the per-feeder customer-hours of the
     * episodes this insert added commit with them. */
    rc = db_flood_store_units (conn, units, n_units, err, err_len);
    if (rc == 0)
        rc = db_params_store_units (conn, units, n_units, err, err_len);
    if (rc == 0)
        rc = db_compare_store_units (conn, units, n_units, r, err, err_len);
    PQclear (r);
    return rc;
}

/* One transaction storing the batch, the fast way when `fast`. 0 / -1
 * (rolled back). */
static int s_store_tx (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                       const s_ranges_t *ranges, int try_fast, int *was_fast, uint64_t *n_new,
                       char *err, size_t err_len)
{
    *was_fast = 0;
    if (n_new)
        *n_new = 0;
    if (db_exec_cmd (conn, "BEGIN", "storing episodes: BEGIN", err, err_len) != 0)
        return -1;
    int rc = s_check_keys (conn, units, n_units, ranges, err, err_len);
    int fresh = 0;
    if (rc == 0 && try_fast) {
        fresh = s_batch_fresh (conn, units, n_units, ranges, err, err_len);
        rc = fresh < 0 ? -1 : 0;
    }
    if (rc == 0) {
        *was_fast = fresh == 1;
        rc = fresh == 1 ? s_store_fresh (conn, units, n_units, n_new, err, err_len)
                        : s_store_staged (conn, units, n_units, n_new, err, err_len);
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
    if (db_units_check (units, n_units, err, err_len) != 0 ||
        db_flood_check_units (units, n_units, err, err_len) != 0 ||
        db_params_check_units (units, n_units, err, err_len) != 0 ||
        db_compare_check_units (units, n_units, err, err_len) != 0)
        return -1;
    s_ranges_t ranges;
    if (s_ranges (units, n_units, &ranges) != 0) {
        s_ranges_free (&ranges);
        return err_fail (err, err_len, "storing episodes: out of memory");
    }
    int fast = 0;
    int rc = s_store_tx (conn, units, n_units, &ranges, 1, &fast, n_new, err, err_len);
    /* The fast way collides when another session stored one of the
     * episodes between the look and the COPY (a unique violation): the
     * general way then settles it. */
    if (rc != 0 && fast && PQstatus (conn) == CONNECTION_OK)
        rc = s_store_tx (conn, units, n_units, &ranges, 0, &fast, n_new, err, err_len);
    s_ranges_free (&ranges);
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
