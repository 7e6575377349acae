/*
 * db_flood.c - the database side of coupled power-flooding runs (db.h,
 * "Flood"; schemas/003_flood.sql; MODEL.md 7 and 8): storing each coupled
 * episode's flood metrics and peak footprint together with its power row,
 * and computing the decile table, the overall rates and the per-customer
 * flood-frequency layer when a study is finalized. The deciles and overall
 * rates are computed twice: per (event, configuration), and per
 * configuration with all its events pooled (schemas/007_flood_pooled.sql),
 * with the same ntile(10) rule and flood-positive statistics.
 *
 * Both entry points run inside a transaction their caller (db_store_units,
 * db_finalize) opened, so flood rows commit or roll back with the episodes
 * and summaries they belong to.
 *
 * Footprints: a worker's WKB is first checked here for structure (byte
 * order, Polygon or MultiPolygon, closed rings of at least four finite
 * points, no trailing bytes); malformed bytes refuse the batch before
 * anything is sent, because PostGIS would fail the whole transaction on
 * them. A well-formed polygon that is not valid (self-intersecting, such as
 * a bow-tie) is repaired in SQL with ST_MakeValid, its polygons extracted
 * into a MultiPolygon, `repaired` set and a warning logged: the episode's
 * metrics stay usable and the table never holds an invalid geometry.
 */
#include "db.h"
#include "db_int.h"
#include "errmsg.h"

#include "log.h"
#include "stats.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- WKB structure check ---------------------------------------------- */

typedef struct {
    const uint8_t *p;
    size_t len, off;
    int le;
} wkb_t;

static int s_wkb_u32 (wkb_t *w, uint32_t *v)
{
    if (w->len - w->off < 4)
        return -1;
    const uint8_t *b = w->p + w->off;
    *v = w->le ? (uint32_t) b[0] | (uint32_t) b[1] << 8 | (uint32_t) b[2] << 16 |
                     (uint32_t) b[3] << 24
               : (uint32_t) b[3] | (uint32_t) b[2] << 8 | (uint32_t) b[1] << 16 |
                     (uint32_t) b[0] << 24;
    w->off += 4;
    return 0;
}

static int s_wkb_f64 (wkb_t *w, double *v)
{
    if (w->len - w->off < 8)
        return -1;
    uint64_t u = 0;
    for (int i = 0; i < 8; i++) {
        int k = w->le ? 7 - i : i;
        u = u << 8 | w->p[w->off + (size_t) k];
    }
    memcpy (v, &u, sizeof *v);
    w->off += 8;
    return 0;
}

/* Reads a geometry header: byte order and a 2D type code. */
static int s_wkb_header (wkb_t *w, uint32_t *type, const char **why)
{
    if (w->off >= w->len) {
        *why = "truncated";
        return -1;
    }
    uint8_t bo = w->p[w->off++];
    if (bo > 1) {
        *why = "bad byte-order mark";
        return -1;
    }
    w->le = bo == 1;
    if (s_wkb_u32 (w, type) != 0) {
        *why = "truncated";
        return -1;
    }
    return 0;
}

static int s_wkb_polygon_body (wkb_t *w, const char **why)
{
    uint32_t n_rings;
    if (s_wkb_u32 (w, &n_rings) != 0 || (size_t) n_rings > (w->len - w->off) / 4) {
        *why = "truncated polygon";
        return -1;
    }
    for (uint32_t r = 0; r < n_rings; r++) {
        uint32_t n_pts;
        if (s_wkb_u32 (w, &n_pts) != 0 || (size_t) n_pts > (w->len - w->off) / 16) {
            *why = "truncated ring";
            return -1;
        }
        if (n_pts < 4) {
            *why = "ring with fewer than 4 points";
            return -1;
        }
        double x0 = 0, y0 = 0, x = 0, y = 0;
        for (uint32_t i = 0; i < n_pts; i++) {
            s_wkb_f64 (w, &x);
            s_wkb_f64 (w, &y);
            if (!isfinite (x) || !isfinite (y)) {
                *why = "non-finite coordinate";
                return -1;
            }
            if (i == 0)
                x0 = x, y0 = y;
        }
        if (x != x0 || y != y0) {
            *why = "ring not closed";
            return -1;
        }
    }
    return 0;
}

/* 0 when data is a 2D WKB Polygon or MultiPolygon PostGIS will parse. */
static int s_wkb_check (const uint8_t *data, size_t len, const char **why)
{
    wkb_t w = {data, len, 0, 0};
    uint32_t type;
    if (s_wkb_header (&w, &type, why) != 0)
        return -1;
    if (type == 3) {
        if (s_wkb_polygon_body (&w, why) != 0)
            return -1;
    } else if (type == 6) {
        uint32_t n;
        if (s_wkb_u32 (&w, &n) != 0 || (size_t) n > (w.len - w.off) / 9) {
            *why = "truncated multipolygon";
            return -1;
        }
        for (uint32_t i = 0; i < n; i++) {
            uint32_t t;
            if (s_wkb_header (&w, &t, why) != 0)
                return -1;
            if (t != 3) {
                *why = "multipolygon member is not a 2D polygon";
                return -1;
            }
            if (s_wkb_polygon_body (&w, why) != 0)
                return -1;
        }
    } else {
        *why = "not a 2D Polygon or MultiPolygon";
        return -1;
    }
    if (w.off != w.len) {
        *why = "trailing bytes";
        return -1;
    }
    return 0;
}

/* ---- Storing coupled episodes ------------------------------------------ */

int db_flood_check_units (const Resil__UnitResult *const *units, size_t n_units, char *err,
                          size_t err_len)
{
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        for (size_t i = 0; ur && i < ur->n_episodes; i++) {
            const Resil__EpisodeResult *ep = ur->episodes[i];
            if (!ep || !ep->has_flood)
                continue;
            double v[5] = {ep->flood_cust_peak, ep->flood_persistence_h, ep->flood_cust_auc,
                           ep->flood_area_peak_m2, ep->flood_area_auc_m2h};
            for (int k = 0; k < 5; k++)
                if (!isfinite (v[k]) || v[k] < 0) {
                    err_set (err, err_len,
                          "unit %" PRIu64 " episode %u: a flood metric is negative or not "
                          "finite",
                          ur->unit_id, ep->episode);
                    return -1;
                }
            if (ep->flood_peak_hour > INT32_MAX) {
                err_set (err, err_len, "unit %" PRIu64 " episode %u: flood peak hour out of range",
                      ur->unit_id, ep->episode);
                return -1;
            }
            /* Strictly ascending ids: a customer counts once per episode in
             * the frequency layer. */
            for (size_t k = 0; k < ep->n_flooded_customers; k++)
                if (ep->flooded_customers[k] > INT32_MAX ||
                    (k > 0 && ep->flooded_customers[k] <= ep->flooded_customers[k - 1])) {
                    err_set (err, err_len,
                          "unit %" PRIu64 " episode %u: flooded customer ids out of range or "
                          "not strictly ascending",
                          ur->unit_id, ep->episode);
                    return -1;
                }
            if (ep->flood_area_peak_m2 > 0 && ep->flood_peak_wkb.len == 0) {
                err_set (err, err_len,
                      "unit %" PRIu64 " episode %u: flooded area %g m2 but no footprint",
                      ur->unit_id, ep->episode, ep->flood_area_peak_m2);
                return -1;
            }
            const char *why = NULL;
            if (ep->flood_peak_wkb.len > 0 &&
                s_wkb_check (ep->flood_peak_wkb.data, ep->flood_peak_wkb.len, &why) != 0) {
                err_set (err, err_len,
                      "unit %" PRIu64 " episode %u: flood footprint WKB is malformed (%s)",
                      ur->unit_id, ep->episode, why);
                return -1;
            }
        }
    }
    return 0;
}

static void s_row_flood (sbuf_t *b, const Resil__UnitResult *ur, const Resil__EpisodeResult *ep)
{
    sbuf_copy_text (b, ur->study_id);
    sbuf_printf (b, "\t%u\t%u\t%u\t", ur->event, ur->config, ep->episode);
    const double v[5] = {ep->flood_cust_peak, ep->flood_persistence_h, ep->flood_cust_auc,
                         ep->flood_area_peak_m2, ep->flood_area_auc_m2h};
    for (int k = 0; k < 5; k++) {
        sbuf_double (b, v[k]);
        sbuf_printf (b, "\t");
    }
    if (ep->flood_area_peak_m2 > 0)
        sbuf_printf (b, "%u\t", ep->flood_peak_hour);
    else
        sbuf_printf (b, "\\N\t");
    sbuf_uint_array (b, ep->flooded_customers, ep->n_flooded_customers);
    sbuf_printf (b, "\t");
    if (ep->flood_peak_wkb.len == 0)
        sbuf_printf (b, "\\N\n");
    else {
        /* bytea hex input; the backslash itself is escaped for COPY. */
        static const char hex[] = "0123456789abcdef";
        sbuf_reserve (b, 2 * ep->flood_peak_wkb.len + 8);
        if (b->failed)
            return;
        sbuf_printf (b, "\\\\x");
        for (size_t k = 0; k < ep->flood_peak_wkb.len; k++) {
            b->data[b->len++] = hex[ep->flood_peak_wkb.data[k] >> 4];
            b->data[b->len++] = hex[ep->flood_peak_wkb.data[k] & 15];
        }
        sbuf_printf (b, "\n");
    }
}

int db_flood_store_units (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                          char *err, size_t err_len)
{
    sbuf_t b = {0};
    size_t n_rows = 0;
    for (size_t u = 0; u < n_units; u++)
        for (size_t i = 0; i < units[u]->n_episodes; i++)
            if (units[u]->episodes[i]->has_flood) {
                s_row_flood (&b, units[u], units[u]->episodes[i]);
                n_rows++;
            }
    if (n_rows == 0) {
        sbuf_free (&b);
        return 0;
    }
    int rc = db_stage_copy (
        conn,
        "CREATE TEMP TABLE IF NOT EXISTS resil_stage_flood ("
        " study_id text, event_idx integer, config_idx integer, episode integer,"
        " cust_peak float8, persistence_h float8, cust_auc float8,"
        " area_peak_m2 float8, area_auc_m2h float8, peak_hour integer,"
        " flooded_customers integer[], wkb bytea) ON COMMIT DELETE ROWS",
        "COPY resil_stage_flood (study_id, event_idx, config_idx, episode, "
        "cust_peak, persistence_h, cust_auc, area_peak_m2, area_auc_m2h, "
        "peak_hour, flooded_customers, wkb) FROM STDIN",
        &b, "storing flood results", err, err_len);
    sbuf_free (&b);
    if (rc != 0)
        return -1;

    /* A flooded customer id must name a customer of the study's area: the
     * frequency layer joins on it, and a stray id would vanish there. */
    PGresult *r = db_exec_params (
        conn,
        "SELECT s.episode, u.id FROM resil_stage_flood s"
        " JOIN resil.studies st USING (study_id)"
        " CROSS JOIN LATERAL unnest (s.flooded_customers) AS u (id)"
        " WHERE NOT EXISTS (SELECT 1 FROM resil.customers c"
        "  WHERE c.area_id = st.area_id AND c.cust_id = u.id) LIMIT 1",
        0, NULL, "storing flood results: checking customer ids", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) > 0) {
        err_set (err, err_len,
              "storing flood results: episode %s lists flooded customer %s, which is not a "
              "customer of the study area",
              PQgetvalue (r, 0, 0), PQgetvalue (r, 0, 1));
        PQclear (r);
        return -1;
    }
    PQclear (r);

    rc = db_exec_params_cmd (
        conn,
        "INSERT INTO resil.flood_episodes (study_id, event_idx, config_idx, episode,"
        " cust_peak, persistence_h, cust_auc, area_peak_m2, area_auc_m2h, peak_hour,"
        " flooded_customers)"
        " SELECT study_id, event_idx, config_idx, episode, cust_peak, persistence_h,"
        " cust_auc, area_peak_m2, area_auc_m2h, peak_hour, flooded_customers"
        " FROM resil_stage_flood ON CONFLICT DO NOTHING",
        0, NULL, "storing resil.flood_episodes", err, err_len);
    if (rc != 0)
        return -1;
    /* Footprints of episodes not stored before, in the area's SRID; an
     * invalid polygon is repaired (see the file comment). */
    r = db_exec_params (
        conn,
        "WITH ins AS (INSERT INTO resil.flood_footprints (study_id, event_idx,"
        "  config_idx, episode, peak_hour, area_m2, repaired, geom)"
        " SELECT s.study_id, s.event_idx, s.config_idx, s.episode, s.peak_hour,"
        "  ST_Area (v.geom), NOT k.was_valid, v.geom"
        " FROM resil_stage_flood s"
        " JOIN resil.studies st USING (study_id)"
        " JOIN resil.areas a ON a.area_id = st.area_id"
        " CROSS JOIN LATERAL (SELECT ST_SetSRID (ST_GeomFromWKB (s.wkb), a.srid) AS g) w"
        " CROSS JOIN LATERAL (SELECT ST_IsValid (w.g) AS was_valid) k"
        " CROSS JOIN LATERAL (SELECT CASE WHEN k.was_valid THEN ST_Multi (w.g)"
        "  ELSE ST_Multi (ST_CollectionExtract (ST_MakeValid (w.g), 3)) END AS geom) v"
        " WHERE s.wkb IS NOT NULL AND s.peak_hour IS NOT NULL"
        "  AND NOT EXISTS (SELECT 1 FROM resil.flood_footprints f"
        "   WHERE f.study_id = s.study_id AND f.event_idx = s.event_idx"
        "   AND f.config_idx = s.config_idx AND f.episode = s.episode)"
        " ON CONFLICT DO NOTHING RETURNING repaired, event_idx, config_idx, episode)"
        " SELECT count (*) FILTER (WHERE repaired),"
        "  min (format ('%s/%s/%s', event_idx, config_idx, episode))"
        "   FILTER (WHERE repaired) FROM ins",
        0, NULL, "storing resil.flood_footprints", err, err_len);
    if (!r)
        return -1;
    long repaired = strtol (PQgetvalue (r, 0, 0), NULL, 10);
    if (repaired > 0)
        log_warn ("invalid flood footprints repaired with ST_MakeValid",
                  "count=%ld first=\"%s\" (event/config/episode)", repaired,
                  PQgetvalue (r, 0, 1));
    PQclear (r);
    return 0;
}

/* ---- Finalize: deciles, overall rates, frequency layer ----------------- */

static double s_fnum (const PGresult *r, int row, int col)
{
    return strtod (PQgetvalue (r, row, col), NULL);
}

/* The rows of the two finalize queries: event_idx, config_idx, episode,
 * power auc, cust_peak, area_peak_m2, cust_auc. */
enum { COL_EVENT, COL_CONFIG, COL_EPISODE, COL_AUC, COL_CUST_PEAK, COL_AREA_PEAK, COL_CUST_AUC };

/* One group of rows [lo, hi) of r, already in ranking order: the decile
 * rows and the overall row as COPY text, each starting with the study id
 * and key (the group's "event_idx\tconfig_idx", or "config_idx" when
 * events are pooled). Pooled decile rows have no power AUC range: their
 * table has none, because a decile of pooled episodes mixes events. */
static int s_flood_group (const PGresult *r, int lo, int hi, const char *study_id, const char *key,
                        int pooled, sbuf_t *dec, sbuf_t *ovl, double *scratch)
{
    const int n = hi - lo;
    /* ntile(10): the first n % 10 deciles hold one more episode. */
    int q = n / 10, rem = n % 10, start = lo;
    for (int d = 1; d <= 10; d++) {
        int size = q + (d <= rem ? 1 : 0);
        if (size == 0)
            break;
        int any_c = 0, any_a = 0;
        double s_auc = 0, s_peak = 0;
        for (int i = start; i < start + size; i++) {
            double cp = s_fnum (r, i, COL_CUST_PEAK), ap = s_fnum (r, i, COL_AREA_PEAK);
            any_c += cp > 0;
            any_a += ap > 0;
            s_peak += cp;
            s_auc += s_fnum (r, i, COL_CUST_AUC);
        }
        sbuf_copy_text (dec, study_id);
        sbuf_printf (dec, "\t%s\t%d\t%d\t", key, d, size);
        if (!pooled) {
            sbuf_double (dec, s_fnum (r, start, COL_AUC));
            sbuf_printf (dec, "\t");
            sbuf_double (dec, s_fnum (r, start + size - 1, COL_AUC));
            sbuf_printf (dec, "\t");
        }
        sbuf_printf (dec, "%.17g\t%.17g\t%.17g\t%.17g\n", (double) any_c / size,
                     (double) any_a / size, s_auc / size, s_peak / size);
        start += size;
    }
    int any_c = 0, any_a = 0, n_pos = 0;
    double s_auc = 0, s_pos = 0;
    for (int i = lo; i < hi; i++) {
        double cp = s_fnum (r, i, COL_CUST_PEAK);
        if (cp > 0) {
            any_c++;
            scratch[n_pos++] = cp;
            s_pos += cp;
        }
        any_a += s_fnum (r, i, COL_AREA_PEAK) > 0;
        s_auc += s_fnum (r, i, COL_CUST_AUC);
    }
    sbuf_copy_text (ovl, study_id);
    sbuf_printf (ovl, "\t%s\t%d\t%d\t%.17g\t%d\t%.17g\t%.17g\t", key, n, any_c,
                 (double) any_c / n, any_a, (double) any_a / n, s_auc / n);
    if (n_pos == 0)
        sbuf_printf (ovl, "\\N\t\\N\t\\N\n");
    else {
        /* Insertion sort: flood-positive episodes are a few per cent. */
        for (int i = 1; i < n_pos; i++) {
            double v = scratch[i];
            int j = i - 1;
            while (j >= 0 && scratch[j] > v) {
                scratch[j + 1] = scratch[j];
                j--;
            }
            scratch[j + 1] = v;
        }
        sbuf_printf (ovl, "%.17g\t%.17g\t%.17g\n", s_pos / n_pos,
                     stats_quantile_sorted (scratch, (size_t) n_pos, 0.5),
                     stats_quantile_sorted (scratch, (size_t) n_pos, 0.95));
    }
    return dec->failed || ovl->failed ? -1 : 0;
}

/* Rows i and j belong to the same group: same configuration, and same
 * event unless events are pooled. */
static int s_same_group (const PGresult *r, int i, int j, int pooled)
{
    if (strcmp (PQgetvalue (r, i, COL_CONFIG), PQgetvalue (r, j, COL_CONFIG)) != 0)
        return 0;
    return pooled || strcmp (PQgetvalue (r, i, COL_EVENT), PQgetvalue (r, j, COL_EVENT)) == 0;
}

/* One ranking of the study's coupled episodes: sql ($1 = study id) returns
 * the COL_* columns ordered by group and then by rank, a group being one
 * (event, configuration), or one configuration when pooled (see
 * same_group). The groups' deciles and overall rows are COPYed with the
 * statements dec_copy and ovl_copy. 0 / -1 with err naming step. */
static int s_flood_ranking (PGconn *conn, const char *study_id, const char *sql, int pooled,
                          const char *dec_copy, const char *ovl_copy, const char *step,
                          char *err, size_t err_len)
{
    const char *p1[1] = {study_id};
    PGresult *r = db_exec_params (conn, sql, 1, p1, step, err, err_len);
    if (!r)
        return -1;
    int n = PQntuples (r), rc = 0;
    if (n == 0) {
        PQclear (r);
        return 0; /* no coupled configuration: nothing to summarise */
    }
    double *scratch = malloc ((size_t) n * sizeof *scratch);
    sbuf_t dec = {0}, ovl = {0};
    if (!scratch) {
        PQclear (r);
        err_set (err, err_len, "%s: out of memory for %d flood episodes", step, n);
        return -1;
    }
    for (int i = 0; rc == 0 && i < n;) {
        int j = i + 1;
        while (j < n && s_same_group (r, i, j, pooled))
            j++;
        char key[48];
        if (pooled)
            snprintf (key, sizeof key, "%s", PQgetvalue (r, i, COL_CONFIG));
        else
            snprintf (key, sizeof key, "%s\t%s", PQgetvalue (r, i, COL_EVENT),
                      PQgetvalue (r, i, COL_CONFIG));
        rc = s_flood_group (r, i, j, study_id, key, pooled, &dec, &ovl, scratch);
        i = j;
    }
    PQclear (r);
    free (scratch);
    if (rc != 0)
        err_set (err, err_len, "%s: out of memory building flood summaries", step);
    if (rc == 0)
        rc = db_copy_buffer (conn, dec_copy, &dec, step, err, err_len);
    if (rc == 0)
        rc = db_copy_buffer (conn, ovl_copy, &ovl, step, err, err_len);
    sbuf_free (&dec);
    sbuf_free (&ovl);
    return rc;
}

int db_flood_finalize (PGconn *conn, const char *study_id, char *err, size_t err_len)
{
    if (!conn || !study_id || !study_id[0]) {
        err_set (err, err_len, "db_flood_finalize: missing connection or study id");
        return -1;
    }
    const char *p1[1] = {study_id};
    static const char *deletes[] = {
        "DELETE FROM resil.flood_deciles WHERE study_id = $1",
        "DELETE FROM resil.flood_overall WHERE study_id = $1",
        "DELETE FROM resil.flood_deciles_pooled WHERE study_id = $1",
        "DELETE FROM resil.flood_overall_pooled WHERE study_id = $1",
        "DELETE FROM resil.flood_frequency WHERE study_id = $1",
    };
    for (size_t d = 0; d < sizeof deletes / sizeof deletes[0]; d++)
        if (db_exec_params_cmd (
            conn, deletes[d], 1, p1, "finalize: clearing old flood summaries", err,
            err_len) != 0)
            return -1;

    /* Per (event, configuration): ranked by power AUC, ties by episode. */
    if (s_flood_ranking (
            conn, study_id,
            "SELECT e.event_idx, e.config_idx, e.episode, e.auc, f.cust_peak,"
            " f.area_peak_m2, f.cust_auc"
            " FROM resil.flood_episodes f"
            " JOIN resil.episodes e USING (study_id, event_idx, config_idx, episode)"
            " WHERE f.study_id = $1"
            " ORDER BY e.event_idx, e.config_idx, e.auc, e.episode",
            0,
            "COPY resil.flood_deciles (study_id, event_idx, config_idx, decile, n, "
            "power_auc_min, power_auc_max, p_any_cust, p_any_area, mean_cust_auc, "
            "mean_cust_peak) FROM STDIN",
            "COPY resil.flood_overall (study_id, event_idx, config_idx, n, n_any_cust,"
            " share_any_cust, n_any_area, share_any_area, mean_cust_auc,"
            " pos_mean_cust_peak, pos_median_cust_peak, pos_p95_cust_peak) FROM STDIN",
            "finalize: resil.flood_deciles and flood_overall", err, err_len) != 0)
        return -1;
    /* Per configuration over all its events: ranked by power AUC, ties by
     * (event, episode) so that the order is total and the same on every
     * run (see schemas/007_flood_pooled.sql for why both rankings exist). */
    if (s_flood_ranking (
            conn, study_id,
            "SELECT e.event_idx, e.config_idx, e.episode, e.auc, f.cust_peak,"
            " f.area_peak_m2, f.cust_auc"
            " FROM resil.flood_episodes f"
            " JOIN resil.episodes e USING (study_id, event_idx, config_idx, episode)"
            " WHERE f.study_id = $1"
            " ORDER BY e.config_idx, e.auc, e.event_idx, e.episode",
            1,
            "COPY resil.flood_deciles_pooled (study_id, config_idx, decile, n, p_any_cust,"
            " p_any_area, mean_cust_auc, mean_cust_peak) FROM STDIN",
            "COPY resil.flood_overall_pooled (study_id, config_idx, n, n_any_cust,"
            " share_any_cust, n_any_area, share_any_area, mean_cust_auc,"
            " pos_mean_cust_peak, pos_median_cust_peak, pos_p95_cust_peak) FROM STDIN",
            "finalize: resil.flood_deciles_pooled and flood_overall_pooled", err,
            err_len) != 0)
        return -1;
    /* The frequency layer, in key order so that fid follows (event,
     * config, customer) on every run. */
    return db_exec_params_cmd (
        conn,
        "INSERT INTO resil.flood_frequency (study_id, event_idx, config_idx, cust_id,"
        " customers, n_flooded, n_episodes, share, geom)"
        " SELECT $1, k.event_idx, k.config_idx, k.cust_id, c.customers, k.n_flooded,"
        "  g.n, k.n_flooded::float8 / g.n, c.geom"
        " FROM (SELECT event_idx, config_idx, u.cust_id, count (*) AS n_flooded"
        "  FROM resil.flood_episodes"
        "  CROSS JOIN LATERAL unnest (flooded_customers) AS u (cust_id)"
        "  WHERE study_id = $1 GROUP BY 1, 2, 3) k"
        " JOIN (SELECT event_idx, config_idx, count (*) AS n FROM resil.flood_episodes"
        "  WHERE study_id = $1 GROUP BY 1, 2) g USING (event_idx, config_idx)"
        " JOIN resil.studies s ON s.study_id = $1"
        " JOIN resil.customers c ON c.area_id = s.area_id AND c.cust_id = k.cust_id"
        " ORDER BY k.event_idx, k.config_idx, k.cust_id",
        1, p1, "finalize: resil.flood_frequency", err, err_len);
}
