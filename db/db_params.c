/*
 * db_params.c - the database side of parameter uncertainty (db.h,
 * "Parameter uncertainty"; schemas/014_episode_params.sql): checking and
 * storing the values each episode drew for its configuration's uncertain
 * fields, with its episode and in its transaction.
 */
#include "db.h"
#include "db_int.h"
#include "errmsg.h"

#include "params.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int db_params_check_units (const Resil__UnitResult *const *units, size_t n_units, char *err,
                           size_t err_len)
{
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        for (size_t i = 0; ur && i < ur->n_episodes; i++) {
            const Resil__EpisodeResult *ep = ur->episodes[i];
            if (!ep || (ep->n_param_fields == 0 && ep->n_param_values == 0))
                continue;
            if (ep->n_param_fields != ep->n_param_values)
                return err_fail (err, err_len,
                                 "unit %" PRIu64 " episode %u: %zu parameter fields but %zu "
                                 "values", ur->unit_id, ep->episode, ep->n_param_fields,
                                 ep->n_param_values);
            bool seen[PARAM_COUNT] = {false};
            for (size_t k = 0; k < ep->n_param_fields; k++) {
                int p = param_from_name (ep->param_fields[k]);
                if (p < 0 || seen[p])
                    return err_fail (err, err_len,
                                     "unit %" PRIu64 " episode %u: parameter field \"%.64s\" is "
                                     "%s", ur->unit_id, ep->episode,
                                     ep->param_fields[k] ? ep->param_fields[k] : "",
                                     p < 0 ? "not one a distribution may be on" : "given twice");
                seen[p] = true;
                double v = ep->param_values[k];
                if (!isfinite (v) || v < 0)
                    return err_fail (err, err_len,
                                     "unit %" PRIu64 " episode %u: %s = %g is negative or not "
                                     "finite", ur->unit_id, ep->episode, param_name (p), v);
            }
        }
    }
    return 0;
}

/* The uncertain fields of (study, event, config) as the keys query found
 * them ("fragility_factor,k_v", sorted), or "" when the configuration has
 * none. */
static const char *s_fields_of (const PGresult *keys, const Resil__UnitResult *ur)
{
    char ev[16], cf[16];
    snprintf (ev, sizeof ev, "%u", ur->event);
    snprintf (cf, sizeof cf, "%u", ur->config);
    for (int r = 0; keys && r < PQntuples (keys); r++)
        if (strcmp (PQgetvalue (keys, r, 0), ur->study_id) == 0
            && strcmp (PQgetvalue (keys, r, 1), ev) == 0
            && strcmp (PQgetvalue (keys, r, 2), cf) == 0)
            return PQgetvalue (keys, r, 5);
    return "";
}

/* Whether an episode's fields are exactly those of the comma-separated
 * list (fields passed db_params_check_units: known, each once). */
static bool s_same_fields (const Resil__EpisodeResult *ep, const char *list)
{
    size_t n = 0;
    for (const char *q = list; *q; n++) {
        size_t len = strcspn (q, ",");
        bool found = false;
        for (size_t k = 0; k < ep->n_param_fields && !found; k++)
            found = strlen (ep->param_fields[k]) == len
                    && strncmp (ep->param_fields[k], q, len) == 0;
        if (!found)
            return false;
        q += len + (q[len] == ',');
    }
    return n == ep->n_param_fields;
}

int db_params_check_configs (const Resil__UnitResult *const *units, size_t n_units,
                             const PGresult *keys, char *err, size_t err_len)
{
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        const char *want = s_fields_of (keys, ur);
        for (size_t i = 0; i < ur->n_episodes; i++) {
            const Resil__EpisodeResult *ep = ur->episodes[i];
            if (s_same_fields (ep, want))
                continue;
            if (!want[0])
                return err_fail (err, err_len,
                                 "unit %" PRIu64 " episode %u: drawn values for a configuration "
                                 "(%u) without distributions", ur->unit_id, ep->episode,
                                 ur->config);
            return err_fail (err, err_len,
                             "unit %" PRIu64 " episode %u: its drawn values are not one for "
                             "each of its configuration's distributions (%s)%s", ur->unit_id,
                             ep->episode, want,
                             ep->n_param_fields ? "" : "; a worker older than them?");
        }
    }
    return 0;
}

int db_params_store_units (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                           char *err, size_t err_len)
{
    sbuf_t b = {0};
    size_t n_rows = 0;
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        for (size_t i = 0; i < ur->n_episodes; i++) {
            const Resil__EpisodeResult *ep = ur->episodes[i];
            for (size_t k = 0; k < ep->n_param_fields; k++) {
                sbuf_copy_text (&b, ur->study_id);
                sbuf_printf (&b, "\t%u\t%u\t%u\t", ur->event, ur->config, ep->episode);
                sbuf_copy_text (&b, ep->param_fields[k]);
                sbuf_printf (&b, "\t");
                sbuf_double (&b, ep->param_values[k]);
                sbuf_printf (&b, "\n");
                n_rows++;
            }
        }
    }
    if (n_rows == 0) {
        sbuf_free (&b);
        return 0;
    }
    int rc = db_stage_copy (
        conn,
        "CREATE TEMP TABLE IF NOT EXISTS resil_stage_params ("
        " study_id text, event_idx integer, config_idx integer, episode integer,"
        " field text, value float8) ON COMMIT DELETE ROWS",
        "COPY resil_stage_params (study_id, event_idx, config_idx, episode, field, value)"
        " FROM STDIN",
        &b, "storing drawn parameters", err, err_len);
    sbuf_free (&b);
    if (rc != 0)
        return -1;
    return db_exec_params_cmd (
        conn,
        "INSERT INTO resil.episode_params (study_id, event_idx, config_idx, episode, field, value)"
        " SELECT study_id, event_idx, config_idx, episode, field, value FROM resil_stage_params"
        " ON CONFLICT DO NOTHING",
        0, NULL, "storing resil.episode_params", err, err_len);
}
