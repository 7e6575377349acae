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

int db_stored_episodes (PGconn *conn, const char *study_id, uint32_t n_events,
                        uint32_t n_configs, uint32_t episodes, uint8_t *done, char *err,
                        size_t err_len)
{
    if (!conn || !study_id || (!done && n_events && n_configs && episodes)) {
        err_set (err, err_len, "db_stored_episodes: missing connection, study id or buffer");
        return -1;
    }
    const char *p1[1] = {study_id};
    PGresult *r = db_exec_params (conn,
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

/* The study ids of a batch (borrowed from its units) and the keys of the
 * episodes its insert really added, for the per-feeder sums. */
typedef struct {
    const char **name;
    size_t n;
} studies_t;

typedef struct {
    db_episode_key_t *key;
    size_t n;
} fresh_t;

/* Reads the RETURNING rows (study_id, event_idx, config_idx, episode) of
 * the episode insert into keys whose study is an index into studies, the
 * distinct study ids of the units. 0 / -1 (memory). */
static int s_fresh_keys (const PGresult *r, const Resil__UnitResult *const *units,
                         size_t n_units, fresh_t *fresh, studies_t *studies, char *err,
                         size_t err_len)
{
    studies->name = calloc (n_units, sizeof *studies->name);
    size_t n = (size_t) PQntuples (r);
    fresh->key = calloc (n ? n : 1, sizeof *fresh->key);
    if (!studies->name || !fresh->key)
        return err_fail (err, err_len, "storing episodes: out of memory");
    for (size_t u = 0; u < n_units; u++) {
        size_t s = 0;
        while (s < studies->n && strcmp (studies->name[s], units[u]->study_id) != 0)
            s++;
        if (s == studies->n)
            studies->name[studies->n++] = units[u]->study_id;
    }
    for (size_t i = 0; i < n; i++) {
        const char *sid = PQgetvalue (r, (int) i, 0);
        uint32_t s = 0;
        while (s < studies->n && strcmp (studies->name[s], sid) != 0)
            s++;
        if (s == studies->n)
            return err_fail (err, err_len, "storing episodes: the insert returned study %s, "
                             "which is in no unit of the batch", sid);
        fresh->key[fresh->n++] = (db_episode_key_t){
            .study = s,
            .event = (uint32_t) strtoul (PQgetvalue (r, (int) i, 1), NULL, 10),
            .config = (uint32_t) strtoul (PQgetvalue (r, (int) i, 2), NULL, 10),
            .episode = (uint32_t) strtoul (PQgetvalue (r, (int) i, 3), NULL, 10)};
    }
    return 0;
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
    fresh_t fresh = {0};
    studies_t studies = {0};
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
    db_copy_t c;
    if (rc == 0)
        rc = db_copy_begin (&c, conn,
                            "COPY resil_stage_episodes (study_id, event_idx, config_idx, episode, "
                            "peak, duration, auc, n_failed, trajectory, worker, "
                            "has_feeder_hours) FROM STDIN",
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
                /* Nothing out: every feeder's value is known to be 0.
                 * Customers out but no values: a worker that does not fill
                 * them, whose episode counts in no per-feeder mean. */
                sbuf_printf (&c.buf, "\t%s\n",
                             db_bool_text (ep->n_feeder_ids > 0 || ep->auc == 0.0));
                rc = db_copy_row_done (&c, err, err_len);
            }
        }
        rc = db_copy_close (&c, rc, err, err_len);
    }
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
        else {
            if (n_new)
                *n_new = (uint64_t) PQntuples (r);
            rc = s_fresh_keys (r, units, n_units, &fresh, &studies, err, err_len);
            PQclear (r);
        }
    }
    /* Coupled episodes' flood rows and every episode's per-feeder
     * customer-hours commit with their episodes. */
    if (rc == 0)
        rc = db_flood_store_units (conn, units, n_units, err, err_len);
    if (rc == 0)
        rc = db_compare_store_units (conn, units, n_units, fresh.key, fresh.n,
                                     (const char *const *) studies.name, err, err_len);
    free (fresh.key);
    free (studies.name);
    if (rc == 0)
        rc = db_exec_cmd (conn, "COMMIT", "storing episodes: COMMIT", err, err_len);
    if (rc != 0) {
        db_rollback (conn);
        if (n_new)
            *n_new = 0;
    }
    return rc;
}

