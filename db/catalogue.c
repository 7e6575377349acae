/*
 * catalogue.c - named events of imported areas in PostGIS (see
 * catalogue.h). Arrays travel as PostgreSQL array literals: gusts with 9
 * significant digits (exact for a float) and counts as integers, both read
 * back exactly.
 */
#include "catalogue.h"
#include "db_int.h"
#include "errmsg.h"

#include "stats.h"
#include "storms.h"
#include "utc.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Gusts as a real[] literal: 9 significant digits are exact for a float. */
static void s_sbuf_float_array (sbuf_t *b, const float *v, size_t n)
{
    sbuf_printf (b, "{");
    for (size_t i = 0; i < n; i++)
        sbuf_printf (b, i ? ",%.9g" : "%.9g", (double) v[i]);
    sbuf_printf (b, "}");
}

static bool s_one_of (const char *s, const char *const *list)
{
    for (; s && *list; list++)
        if (strcmp (s, *list) == 0)
            return true;
    return false;
}

/* The alignment rule of catalogue.h for a weather window (w0, wn hours)
 * and a stored observed series (o0, on values): 0 with *offset_h the
 * observed series' first hour on the weather clock, or -1 with both windows
 * and a weather import that satisfies the rule in err. The peak hour is the
 * first hour of the maximum, as curate.h reports it. */
static int s_align_windows (const char *name, int64_t w0, uint32_t wn, int64_t o0,
                          const uint32_t *obs, uint32_t on, uint32_t *offset_h, char *err,
                          size_t err_len)
{
    uint32_t peak = 0;
    for (uint32_t h = 1; h < on; h++)
        if (obs[h] > obs[peak])
            peak = h;
    int64_t d = o0 - w0, peak_t = o0 + 3600 * (int64_t) peak;
    if (d >= 0 && d % 3600 == 0 && peak_t < w0 + 3600 * (int64_t) wn) {
        *offset_h = (uint32_t) (d / 3600);
        return 0;
    }
    char ws[32], os[32], ps[32], fs[32];
    utc_format (w0, UTC_ISO_MINUTES, ws, sizeof ws);
    utc_format (o0, UTC_ISO_MINUTES, os, sizeof os);
    utc_format (peak_t, UTC_ISO_MINUTES, ps, sizeof ps);
    /* The suggested window keeps the weather start when it is usable and
     * reaches the end of the observed series, the window an analyst would
     * pick to see the whole event. */
    int64_t s = d >= 0 && d % 3600 == 0 ? w0 : o0;
    int64_t end = o0 + 3600 * (int64_t) on;
    utc_format (s, UTC_ISO_MINUTES, fs, sizeof fs);
    if (d % 3600 != 0)
        err_set (err, err_len, "event %s: the observed series (from %s, %u h) and the weather "
                 "window (from %s, %u h) are not a whole number of hours apart; both are "
                 "hourly: import the weather again with --start %s --hours %" PRId64,
                 name, os, on, ws, wn, fs, (end - s) / 3600);
    else
        err_set (err, err_len, "event %s: the weather window (from %s, %u h) must cover the "
                 "observed series (from %s, %u h) from its first hour through its peak hour "
                 "%s: import the weather again with --start %s --hours %" PRId64
                 " (or any window holding those hours)",
                 name, ws, wn, os, on, ps, fs, (end - s) / 3600);
    return -1;
}

/* The patch count and name of area area_id (aid, as text). */
static int s_area_patches (PGconn *conn, int32_t area_id, const char *aid, uint32_t *patches,
                           char *name, size_t name_len, char *err, size_t err_len)
{
    const char *pa[1] = {aid};
    PGresult *r = db_exec_params (conn,
                                  "SELECT n_patches, name FROM resil.areas WHERE area_id = $1",
                                  1, pa, "catalogue: looking up the area", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) == 0) {
        PQclear (r);
        return err_fail (err, err_len, "catalogue: no area with id %d", (int) area_id);
    }
    *patches = (uint32_t) strtoul (PQgetvalue (r, 0, 0), NULL, 10);
    snprintf (name, name_len, "%s", PQgetvalue (r, 0, 1));
    PQclear (r);
    return 0;
}

/* Upserts the weather half of ev (its gusts checked first), keeping the
 * observed half of a stored row. */
static int s_store_weather (PGconn *conn, const char *aid, const char *start, const event_t *ev,
                            const char *weather_source, const char *detail, char *err,
                            size_t err_len)
{
    size_t n = (size_t) ev->n_hours * ev->n_patches;
    for (size_t i = 0; i < n; i++)
        if (!isfinite (ev->gust[i]) || ev->gust[i] < 0)
            return err_fail (err, err_len, "event %s: gust of hour %zu, patch %zu is %g",
                             ev->name, i / ev->n_patches, i % ev->n_patches,
                             (double) ev->gust[i]);
    sbuf_t g = {0};
    s_sbuf_float_array (&g, ev->gust, n);
    if (g.failed) {
        sbuf_free (&g);
        return err_fail (err, err_len, "event %s: out of memory", ev->name);
    }
    char nh[16], np[16];
    snprintf (nh, sizeof nh, "%u", ev->n_hours);
    snprintf (np, sizeof np, "%u", ev->n_patches);
    const char *typed = storms_wind_typed (ev) ? "t" : "f";
    const char *p[9] = {aid, ev->name, start, nh, np, g.data, typed, weather_source, detail};
    int rc = db_exec_params_cmd (
        conn,
        "INSERT INTO resil.catalogue_events AS c (area_id, name, start_time, "
        "n_hours, n_patches, gust, wind_typed, weather_source, weather_detail, "
        "weather_at) VALUES ($1, $2, to_timestamp ($3::float8), $4, $5, "
        "$6::real[], $7, $8, $9, now()) "
        "ON CONFLICT (area_id, name) DO UPDATE SET "
        "start_time = EXCLUDED.start_time, n_hours = EXCLUDED.n_hours, "
        "n_patches = EXCLUDED.n_patches, gust = EXCLUDED.gust, "
        "wind_typed = EXCLUDED.wind_typed, "
        "weather_source = EXCLUDED.weather_source, "
        "weather_detail = EXCLUDED.weather_detail, weather_at = now()",
        9, p, "catalogue: storing the weather", err, err_len);
    sbuf_free (&g);
    return rc;
}

/* Upserts the observed half of ev with its metrics, keeping the weather
 * half of a stored row. */
static int s_store_observed (PGconn *conn, const char *aid, const char *start, const event_t *ev,
                             const char *observed_source, char *err, size_t err_len)
{
    for (uint32_t h = 0; h < ev->n_observed; h++)
        if (ev->observed[h] > INT32_MAX)
            return err_fail (err, err_len, "event %s: observed[%u] = %u is out of range",
                             ev->name, h, ev->observed[h]);
    double peak, dur, auc;
    stats_observed_metrics (ev->observed, ev->n_observed, &peak, &dur, &auc);
    char pk[32], du[32], au[32], no[16];
    snprintf (pk, sizeof pk, "%.17g", peak);
    snprintf (du, sizeof du, "%.17g", dur);
    snprintf (au, sizeof au, "%.17g", auc);
    snprintf (no, sizeof no, "%u", ev->n_observed);
    sbuf_t o = {0};
    sbuf_uint_array (&o, ev->observed, ev->n_observed);
    if (o.failed) {
        sbuf_free (&o);
        return err_fail (err, err_len, "event %s: out of memory", ev->name);
    }
    /* A new entry without weather takes the observed window as its
     * window; an existing one keeps its weather window. */
    const char *p[9] = {aid, ev->name, start, no, o.data, pk, du, au, observed_source};
    int rc = db_exec_params_cmd (
        conn,
        "INSERT INTO resil.catalogue_events AS c (area_id, name, start_time, "
        "n_hours, n_patches, observed, obs_start_time, obs_peak, "
        "obs_duration, obs_auc, observed_source, observed_at) "
        "VALUES ($1, $2, to_timestamp ($3::float8), $4, 0, $5::integer[], "
        "to_timestamp ($3::float8), $6, $7, $8, $9, now()) "
        "ON CONFLICT (area_id, name) DO UPDATE SET "
        "observed = EXCLUDED.observed, obs_start_time = EXCLUDED.obs_start_time, "
        "obs_peak = EXCLUDED.obs_peak, obs_duration = EXCLUDED.obs_duration, "
        "obs_auc = EXCLUDED.obs_auc, observed_source = EXCLUDED.observed_source, "
        "observed_at = now()",
        9, p, "catalogue: storing the observed series", err, err_len);
    sbuf_free (&o);
    return rc;
}

/* The rows of catalogue_store_event inside its transaction: each half ev
 * carries, then a load of the stored row to check the alignment rule. */
static int s_store_rows (PGconn *conn, int32_t area_id, const event_t *ev,
                         const char *weather_source, const char *detail,
                         const char *observed_source, char *err, size_t err_len)
{
    char aid[16], start[24], area_name[64];
    snprintf (aid, sizeof aid, "%d", (int) area_id);
    snprintf (start, sizeof start, "%" PRId64, ev->start_unix);
    uint32_t area_patches = 0;
    if (s_area_patches (conn, area_id, aid, &area_patches, area_name, sizeof area_name, err,
                        err_len) != 0)
        return -1;
    if (ev->gust) {
        if (ev->n_patches != area_patches)
            return err_fail (err, err_len, "event %s: %u gust patches, area %s has %u",
                             ev->name, ev->n_patches, area_name, area_patches);
        if (s_store_weather (conn, aid, start, ev, weather_source, detail, err, err_len) != 0)
            return -1;
    }
    if (ev->n_observed > 0 &&
        s_store_observed (conn, aid, start, ev, observed_source, err, err_len) != 0)
        return -1;
    /* What is stored must load: the row, with the half stored before this
     * call, satisfies the alignment rule (catalogue_load_event checks it). */
    event_t check;
    if (catalogue_load_event (conn, area_id, ev->name, &check, NULL, err, err_len) != 0)
        return -1;
    event_free (&check);
    return 0;
}

int catalogue_store_event (PGconn *conn, int32_t area_id, const event_t *ev,
                           const char *weather_source, const char *detail,
                           const char *observed_source, char *err, size_t err_len)
{
    static const char *const wsrc[] = {"grib2", "csv", "synthetic", NULL};
    static const char *const osrc[] = {"curated", "csv", "synthetic", NULL};
    if (!conn || !ev || !ev->name[0]) {
        err_set (err, err_len, "catalogue_store_event: missing connection, event or name");
        return -1;
    }
    if (!ev->gust && ev->n_observed == 0) {
        err_set (err, err_len, "event %s: neither gusts nor an observed series to store",
                 ev->name);
        return -1;
    }
    if (ev->gust && (ev->n_hours == 0 || ev->n_patches == 0 || !s_one_of (weather_source, wsrc))) {
        err_set (err, err_len, "event %s: weather needs hours, patches and a source "
                 "(grib2, csv, synthetic)", ev->name);
        return -1;
    }
    if (ev->n_observed > 0 && (!ev->observed || !s_one_of (observed_source, osrc))) {
        err_set (err, err_len, "event %s: an observed series needs values and a source "
                 "(curated, csv, synthetic)", ev->name);
        return -1;
    }
    int own = PQtransactionStatus (conn) == PQTRANS_IDLE;
    if (own && db_exec_cmd (conn, "BEGIN", "catalogue: BEGIN", err, err_len) != 0)
        return -1;
    int rc = s_store_rows (conn, area_id, ev, weather_source, detail, observed_source, err,
                         err_len);
    if (own) {
        if (rc == 0)
            rc = db_exec_cmd (conn, "COMMIT", "catalogue: COMMIT", err, err_len);
        if (rc != 0)
            db_rollback (conn);
    }
    return rc;
}

int catalogue_list (PGconn *conn, int32_t area_id, bool weather_only, char (**names_p)[64],
                    uint32_t *n_p, char *err, size_t err_len)
{
    char aid[16];
    snprintf (aid, sizeof aid, "%d", (int) area_id);
    const char *p[2] = {aid, weather_only ? "t" : "f"};
    *names_p = NULL;
    *n_p = 0;
    PGresult *r = db_exec_params (
        conn,
        "SELECT name FROM resil.catalogue_events WHERE area_id = $1 "
        "AND (NOT $2::boolean OR gust IS NOT NULL) ORDER BY name COLLATE \"C\"",
        2, p, "catalogue: listing events", err, err_len);
    if (!r)
        return -1;
    uint32_t n = (uint32_t) PQntuples (r);
    char (*names)[64] = calloc (n ? n : 1, sizeof *names);
    if (!names) {
        PQclear (r);
        err_set (err, err_len, "catalogue: out of memory");
        return -1;
    }
    for (uint32_t i = 0; i < n; i++)
        snprintf (names[i], sizeof names[i], "%s", PQgetvalue (r, (int) i, 0));
    PQclear (r);
    *names_p = names;
    *n_p = n;
    return 0;
}

/* Parses a PostgreSQL array literal of numbers into want values with
 * strtod; -1 unless it holds exactly want finite numbers. */
static int s_parse_array (const char *s, size_t want, double *out)
{
    if (*s != '{')
        return -1;
    s++;
    size_t n = 0;
    while (*s && *s != '}') {
        char *end;
        errno = 0;
        double v = strtod (s, &end);
        if (end == s || errno == ERANGE || !isfinite (v) || n >= want)
            return -1;
        out[n++] = v;
        s = end;
        if (*s == ',')
            s++;
    }
    return *s == '}' && n == want ? 0 : -1;
}

/* The error for a name the area's catalogue does not hold, listing the
 * names it does hold. */
static int s_unknown_event (PGconn *conn, int32_t area_id, const char *name, char *err,
                            size_t err_len)
{
    char (*names)[64] = NULL;
    uint32_t n = 0;
    char known[1024] = "";
    if (catalogue_list (conn, area_id, false, &names, &n, known, sizeof known) == 0) {
        for (uint32_t i = 0; i < n; i++) {
            if (i)
                strncat (known, ", ", sizeof known - strlen (known) - 1);
            strncat (known, names[i], sizeof known - strlen (known) - 1);
        }
        if (n == 0)
            snprintf (known, sizeof known, "none: run resil import weather or outages");
    }
    free (names);
    return err_fail (err, err_len, "event \"%s\" is not in the area's catalogue (known: %s)",
                     name, known);
}

/* The arrays of a catalogue_events row (the columns of catalogue_load_event's
 * query) into out: the gusts when it has weather, the observed series as
 * stored. 0 / -1 (a malformed array or no memory; out then holds what was
 * allocated). */
static int s_parse_row (const PGresult *r, bool weather, event_t *out)
{
    int rc = 0;
    if (weather) {
        uint32_t nh = (uint32_t) strtoul (PQgetvalue (r, 0, 1), NULL, 10);
        uint32_t np = (uint32_t) strtoul (PQgetvalue (r, 0, 2), NULL, 10);
        size_t n = (size_t) nh * np;
        out->gust = malloc ((n ? n : 1) * sizeof *out->gust);
        double *tmp = malloc ((n ? n : 1) * sizeof *tmp);
        if (!out->gust || !tmp || s_parse_array (PQgetvalue (r, 0, 3), n, tmp) != 0)
            rc = -1;
        for (size_t i = 0; rc == 0 && i < n; i++)
            out->gust[i] = (float) tmp[i];
        out->n_hours = nh;
        out->n_patches = np;
        free (tmp);
    }
    if (rc == 0 && !PQgetisnull (r, 0, 5)) {
        uint32_t no = (uint32_t) strtoul (PQgetvalue (r, 0, 6), NULL, 10);
        out->observed = malloc ((no ? no : 1) * sizeof *out->observed);
        double *tmp = malloc ((no ? no : 1) * sizeof *tmp);
        if (!out->observed || !tmp || s_parse_array (PQgetvalue (r, 0, 5), no, tmp) != 0)
            rc = -1;
        for (uint32_t i = 0; rc == 0 && i < no; i++)
            out->observed[i] = (uint32_t) tmp[i];
        out->n_observed = no;
        if (!weather) {
            out->start_unix = strtoll (PQgetvalue (r, 0, 4), NULL, 10);
            out->n_hours = no;
        }
        free (tmp);
    }
    return rc;
}

/* Both halves: the observed series (from obs_start) moves onto the weather
 * clock, so that hour h is the same time in the gusts and in the
 * observation. 0 / -1 (the alignment rule broken, or no memory). */
static int s_place_observed (const char *name, event_t *out, int64_t obs_start, char *err,
                             size_t err_len)
{
    uint32_t off = 0;
    if (s_align_windows (name, out->start_unix, out->n_hours, obs_start, out->observed,
                         out->n_observed, &off, err, err_len) != 0)
        return -1;
    uint64_t len = (uint64_t) off + out->n_observed;
    if (len < out->n_hours)
        len = out->n_hours;
    uint32_t *placed = len <= UINT32_MAX ? calloc ((size_t) len, sizeof *placed) : NULL;
    if (!placed)
        return err_fail (err, err_len, "event %s: out of memory", name);
    memcpy (placed + off, out->observed, (size_t) out->n_observed * sizeof *placed);
    free (out->observed);
    out->observed = placed;
    out->n_observed = (uint32_t) len;
    return 0;
}

int catalogue_load_event (PGconn *conn, int32_t area_id, const char *name, event_t *out,
                          bool *has_weather, char *err, size_t err_len)
{
    memset (out, 0, sizeof *out);
    char aid[16];
    snprintf (aid, sizeof aid, "%d", (int) area_id);
    const char *p[2] = {aid, name};
    PGresult *r = db_exec_params (
        conn,
        "SELECT extract (epoch FROM start_time)::bigint, n_hours, n_patches, "
        "gust, extract (epoch FROM obs_start_time)::bigint, observed, "
        "cardinality (observed) FROM resil.catalogue_events "
        "WHERE area_id = $1 AND name = $2",
        2, p, "catalogue: loading an event", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) == 0) {
        PQclear (r);
        return s_unknown_event (conn, area_id, name, err, err_len);
    }
    snprintf (out->name, sizeof out->name, "%s", name);
    out->start_unix = strtoll (PQgetvalue (r, 0, 0), NULL, 10);
    bool weather = !PQgetisnull (r, 0, 3);
    int rc = s_parse_row (r, weather, out);
    int64_t obs_start = PQgetisnull (r, 0, 4) ? 0 : strtoll (PQgetvalue (r, 0, 4), NULL, 10);
    PQclear (r);
    if (rc != 0) {
        event_free (out);
        return err_fail (err, err_len,
                         "event %s: its stored arrays do not parse (or out of memory)", name);
    }
    if (weather && out->n_observed > 0 && s_place_observed (name, out, obs_start, err, err_len) != 0) {
        event_free (out);
        return -1;
    }
    if (has_weather)
        *has_weather = weather;
    return 0;
}
