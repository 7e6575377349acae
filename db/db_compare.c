/*
 * db_compare.c - the survey comparison in the database (db_compare.h,
 * schemas/006_survey.sql, MODEL.md section 8).
 *
 * Storing: the units' per-feeder customer-hours are COPYed into a session
 * staging table and folded into resil.feeder_hours by one statement whose
 * first step records the episodes in resil.feeder_hours_episodes with ON
 * CONFLICT DO NOTHING: only the episodes that statement really inserted
 * are added, so a unit stored twice adds nothing the second time. Sums are
 * numeric, exact and therefore independent of the order units arrive in.
 *
 * Finalizing: the vulnerability and the per-feeder survey table are SQL
 * over those sums; the correlations are computed here by compare.c over the
 * per-feeder rows read back in feeder order, so they are a pure function of
 * the stored rows.
 */
#include "db_compare.h"
#include "compare.h"
#include "db_int.h"
#include "errmsg.h"
#include "vec.h"

#include <inttypes.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- Storing --------------------------------------------------------------- */

int db_compare_check_units (const Resil__UnitResult *const *units, size_t n_units,
                            char *err, size_t err_len)
{
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        for (size_t i = 0; i < ur->n_episodes; i++) {
            const Resil__EpisodeResult *ep = ur->episodes[i];
            if (ep->n_feeder_ids != ep->n_feeder_cust_hours)
                return err_fail (err, err_len,
                                 "unit %" PRIu64 " episode %u: %zu feeder ids but %zu feeder "
                                 "customer-hours",
                                 ur->unit_id, ep->episode, ep->n_feeder_ids,
                                 ep->n_feeder_cust_hours);
            double sum = 0.0;
            for (size_t k = 0; k < ep->n_feeder_ids; k++) {
                if (ep->feeder_ids[k] > INT32_MAX || (k > 0 && ep->feeder_ids[k] <= ep->feeder_ids[k - 1]))
                    return err_fail (err, err_len,
                                     "unit %" PRIu64 " episode %u: feeder ids must be strictly "
                                     "ascending integers, got %u at position %zu",
                                     ur->unit_id, ep->episode, ep->feeder_ids[k], k);
                double h = ep->feeder_cust_hours[k];
                if (!isfinite (h) || !(h > 0.0))
                    return err_fail (err, err_len,
                                     "unit %" PRIu64 " episode %u: feeder %u customer-hours must "
                                     "be finite and positive, got %g",
                                     ur->unit_id, ep->episode, ep->feeder_ids[k], h);
                sum += h;
            }
            double scale = ep->auc > 1.0 ? ep->auc : 1.0;
            if (ep->n_feeder_ids > 0 && !(fabs (sum - ep->auc) <= 1e-6 * scale))
                return err_fail (err, err_len,
                                 "unit %" PRIu64 " episode %u: feeder customer-hours sum to %.17g, "
                                 "the episode's auc is %.17g",
                                 ur->unit_id, ep->episode, sum, ep->auc);
        }
    }
    return 0;
}

int db_compare_store_units (PGconn *conn, const Resil__UnitResult *const *units,
                            size_t n_units, char *err, size_t err_len)
{
    sbuf_t b = {0};
    size_t n_rows = 0;
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        for (size_t i = 0; i < ur->n_episodes; i++) {
            const Resil__EpisodeResult *ep = ur->episodes[i];
            /* Nothing out: every feeder's value is known to be 0. Customers
             * out but no values: a worker that does not fill them. */
            if (ep->n_feeder_ids == 0 && ep->auc != 0.0)
                continue;
            sbuf_copy_text (&b, ur->study_id);
            sbuf_printf (&b, "\t%u\t%u\t%u\t", ur->event, ur->config, ep->episode);
            sbuf_uint_array (&b, ep->feeder_ids, ep->n_feeder_ids);
            sbuf_printf (&b, "\t{");
            for (size_t k = 0; k < ep->n_feeder_ids; k++)
                sbuf_printf (&b, k ? ",%.17g" : "%.17g", ep->feeder_cust_hours[k]);
            sbuf_printf (&b, "}\n");
            n_rows++;
        }
    }
    if (b.failed) {
        sbuf_free (&b);
        return err_fail (err, err_len, "storing feeder customer-hours: out of memory");
    }
    if (n_rows == 0) {
        sbuf_free (&b);
        return 0;
    }
    int rc = db_exec_params_cmd (
        conn,
        "CREATE TEMP TABLE IF NOT EXISTS resil_stage_feeder_hours ("
        " study_id text, event_idx integer, config_idx integer, episode integer,"
        " feeders integer[], cust_hours float8[]) ON COMMIT DELETE ROWS",
        0, NULL, "storing feeder customer-hours: staging table", err, err_len);
    if (rc == 0)
        rc = db_copy_buffer (
            conn,
            "COPY resil_stage_feeder_hours (study_id, event_idx, config_idx, episode,"
            " feeders, cust_hours) FROM STDIN",
            &b, "storing feeder customer-hours", err, err_len);
    sbuf_free (&b);
    if (rc != 0)
        return -1;
    /* The same episode twice in one batch counts once (DISTINCT ON), and
     * only the episodes the marker insert really added are summed. Rows
     * are upserted in key order so that two collectors lock them alike. */
    return db_exec_params_cmd (
        conn,
        "WITH st AS (SELECT DISTINCT ON (study_id, event_idx, config_idx, episode) *"
        "  FROM resil_stage_feeder_hours"
        "  ORDER BY study_id, event_idx, config_idx, episode),"
        " new AS (INSERT INTO resil.feeder_hours_episodes"
        "  (study_id, event_idx, config_idx, episode)"
        "  SELECT study_id, event_idx, config_idx, episode FROM st"
        "  ON CONFLICT DO NOTHING"
        "  RETURNING study_id, event_idx, config_idx, episode)"
        " INSERT INTO resil.feeder_hours AS h (study_id, event_idx, config_idx, feeder,"
        "  sum_cust_hours, sum_sq_cust_hours)"
        " SELECT st.study_id, st.event_idx, st.config_idx, u.feeder,"
        "  sum (u.h::numeric), sum (u.h::numeric * u.h::numeric)"
        " FROM st JOIN new USING (study_id, event_idx, config_idx, episode)"
        " CROSS JOIN LATERAL unnest (st.feeders, st.cust_hours) AS u (feeder, h)"
        " GROUP BY 1, 2, 3, 4 ORDER BY 1, 2, 3, 4"
        " ON CONFLICT (study_id, event_idx, config_idx, feeder) DO UPDATE"
        " SET sum_cust_hours = h.sum_cust_hours + EXCLUDED.sum_cust_hours,"
        "  sum_sq_cust_hours = h.sum_sq_cust_hours + EXCLUDED.sum_sq_cust_hours",
        0, NULL, "storing resil.feeder_hours", err, err_len);
}

/* ---- Finalizing ------------------------------------------------------------ */

/* Per (event, configuration) with recorded episodes, every feeder of the
 * area. Means and the sd come from the exact numeric sums; the flood
 * probability of a feeder is its customers' flooded customer-episodes
 * (resil.flood_frequency) over coupled episodes x its customers. */
static const char *s_SQL_VULNERABILITY =
    "WITH n AS (SELECT event_idx, config_idx, count (*) AS n"
    "  FROM resil.feeder_hours_episodes WHERE study_id = $1 GROUP BY 1, 2),"
    " fl AS (SELECT event_idx, config_idx, count (*) AS n"
    "  FROM resil.flood_episodes WHERE study_id = $1 GROUP BY 1, 2),"
    " ff AS (SELECT q.event_idx, q.config_idx, c.feeder,"
    "  sum (q.n_flooded::numeric * q.customers) AS cust_eps"
    "  FROM resil.flood_frequency q"
    "  JOIN resil.studies st ON st.study_id = q.study_id"
    "  JOIN resil.customers c ON c.area_id = st.area_id AND c.cust_id = q.cust_id"
    "  WHERE q.study_id = $1 GROUP BY 1, 2, 3)"
    " INSERT INTO resil.feeder_vulnerability (study_id, event_idx, config_idx, feeder,"
    "  customers, n_episodes, mean_cust_hours, sd_cust_hours, outage_hours_per_customer,"
    "  flood_episodes, flood_probability)"
    " SELECT $1, n.event_idx, n.config_idx, f.feeder_id, f.n_customers, n.n,"
    "  (coalesce (h.sum_cust_hours, 0) / n.n)::float8,"
    "  CASE WHEN n.n > 1 THEN sqrt (greatest (0, (coalesce (h.sum_sq_cust_hours, 0)"
    "   - coalesce (h.sum_cust_hours, 0) ^ 2 / n.n) / (n.n - 1)))::float8 END,"
    "  CASE WHEN f.n_customers > 0"
    "   THEN (coalesce (h.sum_cust_hours, 0) / (n.n * f.n_customers))::float8 END,"
    "  fl.n,"
    "  CASE WHEN fl.n IS NOT NULL AND f.n_customers > 0"
    "   THEN (coalesce (ff.cust_eps, 0) / (fl.n * f.n_customers))::float8 END"
    " FROM n JOIN resil.studies st ON st.study_id = $1"
    " JOIN resil.feeders f ON f.area_id = st.area_id"
    " LEFT JOIN resil.feeder_hours h ON h.study_id = $1 AND h.event_idx = n.event_idx"
    "  AND h.config_idx = n.config_idx AND h.feeder = f.feeder_id"
    " LEFT JOIN fl ON fl.event_idx = n.event_idx AND fl.config_idx = n.config_idx"
    " LEFT JOIN ff ON ff.event_idx = n.event_idx AND ff.config_idx = n.config_idx"
    "  AND ff.feeder = f.feeder_id"
    " ORDER BY 2, 3, 4";

/* The per-feeder survey table, episodes of all events pooled per
 * configuration: outage hours per customer for every configuration with
 * recorded episodes, flood probability per customer for the coupled ones.
 * A point counts on its feeder when that feeder has customers (so that a
 * per-customer value exists). */
static const char *s_SQL_SURVEY_FEEDERS =
    "WITH st AS (SELECT area_id FROM resil.studies WHERE study_id = $1),"
    " pts AS (SELECT p.feeder, count (*) AS n, avg (p.response::numeric)::float8 AS rate"
    "  FROM resil.survey_points p JOIN st USING (area_id)"
    "  JOIN resil.feeders f ON f.area_id = p.area_id AND f.feeder_id = p.feeder"
    "  WHERE f.n_customers > 0 GROUP BY 1),"
    " cust AS (SELECT f.feeder_id AS feeder, f.n_customers FROM resil.feeders f JOIN st USING (area_id)),"
    " ne AS (SELECT config_idx, count (*) AS n FROM resil.feeder_hours_episodes"
    "  WHERE study_id = $1 GROUP BY 1),"
    " hs AS (SELECT config_idx, feeder, sum (sum_cust_hours) AS s FROM resil.feeder_hours"
    "  WHERE study_id = $1 GROUP BY 1, 2),"
    " nf AS (SELECT config_idx, count (*) AS n FROM resil.flood_episodes"
    "  WHERE study_id = $1 GROUP BY 1),"
    " fs AS (SELECT q.config_idx, c.feeder, sum (q.n_flooded::numeric * q.customers) AS s"
    "  FROM resil.flood_frequency q JOIN st ON true"
    "  JOIN resil.customers c ON c.area_id = st.area_id AND c.cust_id = q.cust_id"
    "  WHERE q.study_id = $1 GROUP BY 1, 2)"
    " INSERT INTO resil.survey_feeders (study_id, config_idx, kind, feeder, n_points,"
    "  survey_rate, simulated)"
    " SELECT $1, ne.config_idx, 'outage', p.feeder, p.n, p.rate,"
    "  (coalesce (hs.s, 0) / (ne.n * c.n_customers))::float8"
    " FROM ne CROSS JOIN pts p JOIN cust c USING (feeder)"
    " LEFT JOIN hs ON hs.config_idx = ne.config_idx AND hs.feeder = p.feeder"
    " UNION ALL"
    " SELECT $1, nf.config_idx, 'flood', p.feeder, p.n, p.rate,"
    "  (coalesce (fs.s, 0) / (nf.n * c.n_customers))::float8"
    " FROM nf CROSS JOIN pts p JOIN cust c USING (feeder)"
    " LEFT JOIN fs ON fs.config_idx = nf.config_idx AND fs.feeder = p.feeder";

/* One (config, kind) group of survey_feeders rows: parallel arrays, each
 * grown with its own capacity. */
typedef struct {
    double *x, *y, *w;
    size_t n, cap_x, cap_y, cap_w;
    double joined;
} group_t;

static int s_group_push (group_t *g, double rate, double sim, double n)
{
    if (VEC_RESERVE (g->x, g->cap_x, g->n + 1) != 0 ||
        VEC_RESERVE (g->y, g->cap_y, g->n + 1) != 0 ||
        VEC_RESERVE (g->w, g->cap_w, g->n + 1) != 0)
        return -1;
    g->x[g->n] = rate;
    g->y[g->n] = sim;
    g->w[g->n] = n;
    g->n++;
    g->joined += n;
    return 0;
}

static void s_fmt_double (char *buf, size_t len, double v, const char **param)
{
    if (isnan (v)) {
        *param = NULL;
        return;
    }
    snprintf (buf, len, "%.17g", v);
    *param = buf;
}

/* Statistics of one group into resil.survey_comparison. */
static int s_write_group (PGconn *conn, const char *study_id, const char *config,
                        const char *kind, const group_t *g, long n_points, char *err,
                        size_t err_len)
{
    double wp, p, s;
    if (compare_pearson (g->x, g->y, g->w, g->n, &wp, err, err_len) != 0
        || compare_pearson (g->x, g->y, NULL, g->n, &p, err, err_len) != 0
        || compare_spearman (g->x, g->y, g->n, &s, err, err_len) != 0)
        return -1;
    char b_pts[32], b_join[32], b_cov[32], b_nf[32], b_wp[32], b_p[32], b_s[32];
    const char *vals[10] = {study_id, config, kind, b_pts, b_join, NULL, b_nf, NULL, NULL, NULL};
    snprintf (b_pts, sizeof b_pts, "%ld", n_points);
    snprintf (b_join, sizeof b_join, "%.0f", g->joined);
    snprintf (b_nf, sizeof b_nf, "%zu", g->n);
    s_fmt_double (b_cov, sizeof b_cov, n_points > 0 ? g->joined / (double) n_points : NAN,
                &vals[5]);
    s_fmt_double (b_wp, sizeof b_wp, wp, &vals[7]);
    s_fmt_double (b_p, sizeof b_p, p, &vals[8]);
    s_fmt_double (b_s, sizeof b_s, s, &vals[9]);
    return db_exec_params_cmd (
        conn,
        "INSERT INTO resil.survey_comparison (study_id, config_idx, kind, n_points,"
        " n_joined, coverage, n_feeders, weighted_pearson, pearson, spearman)"
        " VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10)",
        10, vals, "finalize: resil.survey_comparison", err, err_len);
}

int db_compare_finalize (PGconn *conn, const char *study_id, char *err, size_t err_len)
{
    if (!conn || !study_id || !study_id[0])
        return err_fail (err, err_len, "db_compare_finalize: missing connection or study id");
    const char *p1[1] = {study_id};
    PGresult *r = db_exec_params (
        conn,
        "SELECT (SELECT count (*) FROM resil.survey_points p"
        "  WHERE p.area_id = s.area_id) FROM resil.studies s"
        " WHERE s.study_id = $1",
        1, p1, "finalize: reading the study's survey points", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) == 0) {
        PQclear (r);
        return err_fail (err, err_len, "finalize: study %s is not stored", study_id);
    }
    long n_points = strtol (PQgetvalue (r, 0, 0), NULL, 10);
    PQclear (r);

    static const char *deletes[] = {
        "DELETE FROM resil.feeder_vulnerability WHERE study_id = $1",
        "DELETE FROM resil.survey_feeders WHERE study_id = $1",
        "DELETE FROM resil.survey_comparison WHERE study_id = $1",
    };
    for (size_t d = 0; d < sizeof deletes / sizeof deletes[0]; d++)
        if (db_exec_params_cmd (conn, deletes[d], 1, p1,
                                "finalize: clearing old survey comparison", err, err_len) != 0)
            return -1;
    if (db_exec_params_cmd (conn, s_SQL_VULNERABILITY, 1, p1,
                            "finalize: resil.feeder_vulnerability", err, err_len) != 0)
        return -1;
    if (n_points == 0)
        return 0;
    if (db_exec_params_cmd (conn, s_SQL_SURVEY_FEEDERS, 1, p1, "finalize: resil.survey_feeders",
                            err, err_len) != 0)
        return -1;

    /* Every (config, kind) with vulnerability gets a comparison row, even
     * when no point landed on a compared feeder (n_feeders 0). */
    r = db_exec_params (
        conn,
        "SELECT k.config_idx, k.kind, f.n_points, f.survey_rate, f.simulated"
        " FROM (SELECT DISTINCT config_idx, 'outage' AS kind"
        "   FROM resil.feeder_hours_episodes WHERE study_id = $1"
        "  UNION SELECT DISTINCT config_idx, 'flood' FROM resil.flood_episodes"
        "   WHERE study_id = $1) k"
        " LEFT JOIN resil.survey_feeders f ON f.study_id = $1"
        "  AND f.config_idx = k.config_idx AND f.kind = k.kind"
        " ORDER BY k.config_idx, k.kind, f.feeder",
        1, p1, "finalize: reading resil.survey_feeders", err, err_len);
    if (!r)
        return -1;
    int rc = 0, nr = PQntuples (r);
    group_t g = {0};
    for (int i = 0; rc == 0 && i < nr; i++) {
        if (!PQgetisnull (r, i, 2)
            && s_group_push (&g, strtod (PQgetvalue (r, i, 3), NULL),
                           strtod (PQgetvalue (r, i, 4), NULL),
                           strtod (PQgetvalue (r, i, 2), NULL)) != 0) {
            rc = err_fail (err, err_len, "finalize: out of memory for survey feeders");
            break;
        }
        int last = i + 1 == nr || strcmp (PQgetvalue (r, i, 0), PQgetvalue (r, i + 1, 0)) != 0
                   || strcmp (PQgetvalue (r, i, 1), PQgetvalue (r, i + 1, 1)) != 0;
        if (last) {
            rc = s_write_group (conn, study_id, PQgetvalue (r, i, 0), PQgetvalue (r, i, 1), &g,
                              n_points, err, err_len);
            g.n = 0;
            g.joined = 0;
        }
    }
    PQclear (r);
    free (g.x);
    free (g.y);
    free (g.w);
    return rc;
}
