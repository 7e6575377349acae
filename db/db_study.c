/*
 * db_study.c - storing a resolved study (db_store_study in db.h): its
 * resil.studies row with the resolved spec as JSON, its configurations,
 * its events with their hourly patch gusts and observed trajectories, and
 * its area (db_area_store.c), all in one transaction; for a synthetic area
 * also the area's survey points (synth_survey.h), when it has none.
 *
 * A study is stored once: storing the same study id again finds it and
 * leaves it as it is, so a broker restarted on a study resumes it.
 */
#include "db.h"
#include "db_import.h"
#include "db_int.h"
#include "errmsg.h"

#include "dist.h"
#include "params.h"
#include "stats.h"
#include "synth.h"
#include "synth_survey.h"

#include <inttypes.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static json_t *s_config_json_fields (const config_t *c);

/* The configuration's distributions, {"fragility_factor": {"lognormal":
 * {"median": 0.8, "sigma": 0.1}}, ...} keyed by field path, or NULL when
 * it has none. */
static json_t *s_dists_json (const config_t *c)
{
    if (params_count (c) == 0)
        return NULL;
    json_t *all = json_object ();
    for (int p = 0; all && p < PARAM_COUNT; p++) {
        const dist_t *d = &c->dist[p];
        if (d->kind == DIST_NONE)
            continue;
        json_t *ps = json_object ();
        for (int i = 0; ps && i < dist_n_params ((int) d->kind); i++)
            json_object_set_new (ps, dist_param_name ((int) d->kind, i), json_real (d->p[i]));
        json_object_set_new (all, param_name (p), json_pack ("{s:o}", dist_name ((int) d->kind),
                                                             ps));
    }
    return all;
}

/* A configuration as JSON with the field names of study.h / the spec; a
 * configuration with distributions lists them under "distributions" (its
 * uncertain fields hold their medians), one without has no such key. */
static json_t *s_config_json (const config_t *c)
{
    json_t *j = s_config_json_fields (c);
    json_t *d = s_dists_json (c);
    if (j && d)
        json_object_set_new (j, "distributions", d);
    else
        json_decref (d);
    return j;
}

/* The fields of a configuration, each as one number. */
static json_t *s_config_json_fields (const config_t *c)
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
static json_t *s_study_json (const study_t *s, const event_t *events, uint32_t n_events)
{
    json_t *cfgs = json_array ();
    for (uint32_t i = 0; i < s->n_configs; i++)
        json_array_append_new (cfgs, s_config_json (&s->configs[i]));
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
    json_t *doc = json_pack ("{s:s, s:s, s:o, s:I, s:I, s:o, s:o, s:o, s:f}", "name", s->name,
                             "id", s->id, "seed", seed, "episodes", (json_int_t) s->episodes,
                             "unit_episodes", (json_int_t) s->unit_episodes, "area", asrc,
                             "events", evs, "configs", cfgs, "ladder_tolerance",
                             s->ladder_tolerance);
    if (doc && s->baseline[0])
        json_object_set_new (doc, "baseline", json_string (s->baseline));
    if (doc && s->stopping.on) {
        json_t *ms = json_array ();
        static const char *names[3] = {"peak", "duration", "auc"};
        for (int m = 0; m < 3; m++)
            if (s->stopping.metrics & (1u << m))
                json_array_append_new (ms, json_string (names[m]));
        json_object_set_new (doc, "stopping",
                             json_pack ("{s:f, s:o, s:I, s:I}", "rel_half_width",
                                        s->stopping.rel_half_width, "metrics", ms, "min",
                                        (json_int_t) s->stopping.min, "max",
                                        (json_int_t) s->stopping.max));
    }
    return doc;
}

static char *s_json_text (json_t *j)
{
    if (!j)
        return NULL;
    /* 15 significant digits print spec values as written (0.05, not
     * 0.050000000000000003) and are far finer than any parameter. */
    char *t = json_dumps (j, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION (15));
    json_decref (j);
    return t;
}

static int s_store_events (PGconn *conn, const study_t *s, const event_t *events,
                         uint32_t n_events, char *err, size_t err_len)
{
    int rc = 0;
    for (uint32_t i = 0; rc == 0 && i < n_events; i++) {
        const event_t *ev = &events[i];
        double scratch_one;
        double *scratch = ev->n_patches > 1 ? malloc (ev->n_patches * sizeof *scratch)
                                            : &scratch_one;
        if (!scratch) {
            err_set (err, err_len, "events[%u]: out of memory", i);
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
                err_set (err, err_len, "events[%u]: out of memory", i);
                return -1;
            }
            obs_p = obs.data, pk_p = pk, du_p = du, au_p = au;
        }
        const char *p[11] = {s->id, idx, ev->name, start, nh, np, typed ? "t" : "f",
                             obs_p, pk_p, du_p, au_p};
        char step[128];
        snprintf (step, sizeof step, "storing resil.events[%u] (%s)", i, ev->name);
        rc = db_exec_params_cmd (conn,
                                 "INSERT INTO resil.events (study_id, event_idx, name, "
                                 "start_time, n_hours, n_patches, wind_typed, observed, "
                                 "obs_peak, obs_duration, obs_auc) VALUES ($1, $2, $3, "
                                 "to_timestamp ($4::float8), $5, $6, $7, $8, $9, $10, $11)",
                                 11, p, step, err, err_len);
        sbuf_free (&obs);
    }
    if (rc != 0)
        return rc;

    db_copy_t c;
    if (db_copy_begin (&c, conn,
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
            rc = db_copy_row_done (&c, err, err_len);
        }
    }
    return db_copy_close (&c, rc, err, err_len);
}

static int s_store_study_rows (PGconn *conn, const study_t *s, const event_t *events,
                             uint32_t n_events, const char *area_id, char *err, size_t err_len)
{
    char seed[24], eps[16], ue[16];
    snprintf (seed, sizeof seed, "%" PRIu64, s->seed);
    snprintf (eps, sizeof eps, "%u", s->episodes);
    snprintf (ue, sizeof ue, "%u", s->unit_episodes ? s->unit_episodes : 50);
    char *spec = s_json_text (s_study_json (s, events, n_events));
    if (!spec) {
        err_set (err, err_len, "study %s: cannot build its JSON spec", s->id);
        return -1;
    }
    const char *p[7] = {s->id, s->name, seed, eps, ue, area_id, spec};
    int rc = db_exec_params_cmd (conn,
                                 "INSERT INTO resil.studies (study_id, name, seed, episodes, "
                                 "unit_episodes, area_id, spec) VALUES ($1, $2, $3, $4, $5, $6, "
                                 "$7::jsonb)",
                                 7, p, "storing resil.studies", err, err_len);
    free (spec);
    for (uint32_t i = 0; rc == 0 && i < s->n_configs; i++) {
        char idx[16];
        snprintf (idx, sizeof idx, "%u", i);
        char *params = s_json_text (s_config_json (&s->configs[i]));
        if (!params) {
            err_set (err, err_len, "configs[%u]: cannot build its JSON", i);
            return -1;
        }
        const char *pc[4] = {s->id, idx, s->configs[i].name, params};
        rc = db_exec_params_cmd (conn,
                                 "INSERT INTO resil.configs (study_id, config_idx, name, params) "
                                 "VALUES ($1, $2, $3, $4::jsonb)",
                                 4, pc, "storing resil.configs", err, err_len);
        free (params);
    }
    if (rc == 0)
        rc = s_store_events (conn, s, events, n_events, err, err_len);
    return rc;
}

/* The survey of a synthetic study's area (synth_survey_bundled with
 * SYNTH_SURVEY_SEED), into *out in the area's SRID, when the study's area
 * comes from the synthetic generator - the study says so and the area has
 * the name synth_area gives it, which hand-built areas do not - and the
 * database holds no survey points for it yet: a synthetic area gets its
 * survey the first time a study stores it (or the first time after this
 * was added, for an area stored before), and a survey imported onto it
 * stays. Otherwise *out stays empty. Generated here, before the study's
 * transaction, because it runs a truth episode per bundled storm (about
 * a second on the city); db_put_survey_if_none looks again under the
 * area's lock. */
static int s_synthetic_survey (PGconn *conn, const study_t *study, const area_t *area,
                               survey_t *out, char *err, size_t err_len)
{
    memset (out, 0, sizeof *out);
    const area_source_t *src = &study->area_source;
    char name[sizeof area->name];
    if (strcmp (src->generator, "synthetic") != 0
        || synth_area_name (src->preset, src->seed, name, sizeof name) != 0
        || strcmp (name, area->name) != 0)
        return 0;
    long have = 0;
    if (db_survey_count (conn, area->name, &have, err, err_len) != 0)
        return -1;
    if (have > 0)
        return 0;
    synth_survey_t sv;
    char serr[512];
    if (synth_survey_bundled (area, SYNTH_SURVEY_SEED, NULL, &sv, serr, sizeof serr) != 0)
        return err_fail (err, err_len, "the synthetic area's survey: %s", serr);
    size_t cap = sv.n ? sv.n : 1;
    out->x = malloc (cap * sizeof *out->x);
    out->y = malloc (cap * sizeof *out->y);
    out->r = malloc (cap * sizeof *out->r);
    int rc = 0;
    if (!out->x || !out->y || !out->r) {
        survey_free (out);
        rc = err_fail (err, err_len, "the synthetic area's survey: out of memory");
    } else {
        memcpy (out->x, sv.x, sv.n * sizeof *out->x);
        memcpy (out->y, sv.y, sv.n * sizeof *out->y);
        memcpy (out->r, sv.response, sv.n * sizeof *out->r);
        out->n = out->cap_x = out->cap_y = out->cap_r = sv.n;
        out->geo = false;
    }
    synth_survey_free (&sv);
    return rc;
}

int db_store_study (PGconn *conn, const study_t *study, const area_t *area,
                    const event_t *events, uint32_t n_events, char *err, size_t err_len)
{
    if (!conn || !study || !area || (n_events > 0 && !events)) {
        err_set (err, err_len, "db_store_study: missing connection, study, area or events");
        return -1;
    }
    if (!study->id[0]) {
        err_set (err, err_len, "db_store_study: the study has no id");
        return -1;
    }
    if (study->episodes == 0 || study->episodes > INT32_MAX) {
        err_set (err, err_len, "study %s: episodes must be in 1..%d, got %u", study->id,
                 INT32_MAX, study->episodes);
        return -1;
    }
    if (db_area_check (area, err, err_len) != 0)
        return -1;
    for (uint32_t i = 0; i < n_events; i++) {
        const event_t *ev = &events[i];
        if ((ev->n_hours && ev->n_patches && !ev->gust) || (ev->n_observed && !ev->observed)) {
            err_set (err, err_len, "events[%u] (%s): missing gust or observed values", i,
                     ev->name);
            return -1;
        }
        if (ev->n_patches != area->n_patches) {
            err_set (err, err_len, "events[%u] (%s): %u gust patches, the area has %u", i,
                     ev->name, ev->n_patches, area->n_patches);
            return -1;
        }
        for (uint32_t h = 0; h < ev->n_observed; h++)
            if (ev->observed[h] > INT32_MAX) {
                err_set (err, err_len, "events[%u].observed[%u]: %u is out of range", i, h,
                         ev->observed[h]);
                return -1;
            }
    }

    survey_t survey;
    if (s_synthetic_survey (conn, study, area, &survey, err, err_len) != 0)
        return -1;
    if (db_exec_cmd (conn, "BEGIN", "db_store_study: BEGIN", err, err_len) != 0) {
        survey_free (&survey);
        return -1;
    }
    char area_id[24];
    int rc = db_area_put (conn, area, area_id, sizeof area_id, err, err_len);
    if (rc == 0 && survey.n > 0) {
        /* Under the area's lock, which db_area_put took. */
        db_survey_summary_t sum;
        char source[96];
        snprintf (source, sizeof source, "synthetic survey (synth_survey, seed %" PRIu64 ")",
                  SYNTH_SURVEY_SEED);
        rc = db_put_survey_if_none (conn, area_id, &survey, source, &sum, err, err_len);
    }
    survey_free (&survey);
    if (rc == 0) {
        char cls[16];
        snprintf (cls, sizeof cls, "%d", DB_LOCK_CLASS);
        const char *lk[2] = {cls, study->id};
        rc = db_exec_params_cmd (conn, "SELECT pg_advisory_xact_lock ($1::int, hashtext ($2))", 2,
                                 lk, "storing the study: advisory lock", err, err_len);
    }
    if (rc == 0) {
        const char *p1[1] = {study->id};
        PGresult *r = db_exec_params (conn, "SELECT 1 FROM resil.studies WHERE study_id = $1", 1,
                                      p1, "storing the study: looking it up", err, err_len);
        if (!r)
            rc = -1;
        else {
            int exists = PQntuples (r) > 0;
            PQclear (r);
            if (!exists)
                rc = s_store_study_rows (conn, study, events, n_events, area_id, err, err_len);
        }
    }
    if (rc == 0)
        rc = db_exec_cmd (conn, "COMMIT", "db_store_study: COMMIT", err, err_len);
    if (rc != 0)
        db_rollback (conn);
    return rc;
}

