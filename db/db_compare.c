/*
 * db_compare.c - the survey comparison in the database (db_compare.h,
 * schemas/006_survey.sql, MODEL.md section 8).
 *
 * Storing: db_store_units inserts a batch's episodes with ON CONFLICT DO
 * NOTHING and hands over the keys it really inserted; only those episodes'
 * per-feeder customer-hours are added, so a unit stored twice (a reissue,
 * a restarted collector, a second collector) adds nothing the second time.
 * The batch's values are summed here as fixed-point integers, one row per
 * (event, configuration, feeder), and added to resil.feeder_hours in the
 * batch's transaction: exact, hence independent of arrival order. Each
 * database session adds into rows of its own (shard = its backend pid),
 * so two collectors storing the same (event, configuration) never wait
 * for each other's row locks; the summaries add the shards up.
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
#include <stdbool.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- Storing --------------------------------------------------------------- */

/* The per-feeder values are summed as integers of 2^-20 customer-hours
 * (about 3.4 ms of one customer out): integer sums are exact, so the order
 * in which units arrive, and the collector that stores them, cannot change
 * a bit of them, and one batch costs one row per (event, configuration,
 * feeder) it touches instead of one numeric addition per value. The
 * stored numeric sums are those integers times 2^-20 (and the sums of
 * squares times 2^-40), written as exact decimals. */
#define FH_FRAC_BITS 20
#define FH_MAX_VALUE 4398046511104.0 /* 2^42 customer-hours: q stays below 2^62 */
static const char *const s_FH_UNIT = "0.00000095367431640625";                     /* 2^-20 */
static const char *const s_FH_UNIT_SQ = "0.0000000000009094947017729282379150390625"; /* 2^-40 */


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
                if (!isfinite (h) || !(h > 0.0) || h > FH_MAX_VALUE)
                    return err_fail (err, err_len,
                                     "unit %" PRIu64 " episode %u: feeder %u customer-hours must "
                                     "be finite, positive and at most 2^42, got %g",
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

typedef unsigned __int128 u128_t;

/* (study, event, configuration, id): id is an episode for the keys of the
 * inserted episodes and a feeder for the cells of the sums; study indexes
 * the batch's distinct study ids. */
typedef struct {
    uint32_t study, event, config, id;
} fh_key_t;

static int s_key_cmp (const void *x, const void *y)
{
    const fh_key_t *a = x, *b = y;
    if (a->study != b->study)
        return a->study < b->study ? -1 : 1;
    if (a->event != b->event)
        return a->event < b->event ? -1 : 1;
    if (a->config != b->config)
        return a->config < b->config ? -1 : 1;
    return a->id < b->id ? -1 : a->id > b->id;
}

static bool s_key_eq (const fh_key_t *a, const fh_key_t *b)
{
    return a->id == b->id && a->event == b->event && a->config == b->config &&
           a->study == b->study;
}

/* One (study, event, configuration, feeder) sum of a batch. */
typedef struct {
    fh_key_t key;
    u128_t sum;    /* sum of q, q = value * 2^20 rounded */
    u128_t sum_sq; /* sum of q^2 */
    bool used;
} fh_cell_t;

/* The batch: its distinct study ids (borrowed from the units) with each
 * unit's index among them, the keys of the episodes the insert added
 * (sorted, each folded once: an episode twice in one batch counts once),
 * and the sums, an open-addressing table whose capacity is a power of two. */
typedef struct {
    const char **study;
    uint32_t *unit_study;
    size_t n_studies;
    fh_key_t *fresh;
    bool *taken;
    size_t n_fresh;
    fh_cell_t *cell;
    size_t cap, n_cells;
} fold_t;

static void s_fold_free (fold_t *f)
{
    free (f->study);
    free (f->unit_study);
    free (f->fresh);
    free (f->taken);
    free (f->cell);
}

static fh_cell_t *s_fh_slot (fh_cell_t *cell, size_t cap, const fh_key_t *k)
{
    uint64_t h = ((uint64_t) k->event << 32 | k->config) * 0x9e3779b97f4a7c15ULL;
    h ^= ((uint64_t) k->study << 32 | k->id) * 0xc2b2ae3d27d4eb4fULL;
    size_t i = (size_t) (h ^ (h >> 29)) & (cap - 1);
    while (cell[i].used && !s_key_eq (&cell[i].key, k))
        i = (i + 1) & (cap - 1);
    return &cell[i];
}

/* The cell of a key, created empty when new. NULL when out of memory. */
static fh_cell_t *s_fh_cell (fold_t *f, const fh_key_t *k)
{
    if (2 * (f->n_cells + 1) > f->cap) {
        size_t cap = f->cap ? 2 * f->cap : 1024;
        fh_cell_t *cell = calloc (cap, sizeof *cell);
        if (!cell)
            return NULL;
        for (size_t i = 0; i < f->cap; i++)
            if (f->cell[i].used)
                *s_fh_slot (cell, cap, &f->cell[i].key) = f->cell[i];
        free (f->cell);
        f->cell = cell;
        f->cap = cap;
    }
    fh_cell_t *x = s_fh_slot (f->cell, f->cap, k);
    if (!x->used) {
        *x = (fh_cell_t){.key = *k, .used = true};
        f->n_cells++;
    }
    return x;
}

/* The batch's studies and the inserted keys, from the RETURNING rows
 * (study_id, event_idx, config_idx, episode) of the episode insert, or
 * every episode of the units when inserted is NULL. */
static int s_fold_keys (fold_t *f, const Resil__UnitResult *const *units, size_t n_units,
                        const PGresult *inserted, char *err, size_t err_len)
{
    size_t n = 0;
    if (inserted)
        n = (size_t) PQntuples (inserted);
    else
        for (size_t u = 0; u < n_units; u++)
            n += units[u]->n_episodes;
    f->study = calloc (n_units, sizeof *f->study);
    f->unit_study = calloc (n_units, sizeof *f->unit_study);
    f->fresh = calloc (n ? n : 1, sizeof *f->fresh);
    f->taken = calloc (n ? n : 1, sizeof *f->taken);
    if (!f->study || !f->unit_study || !f->fresh || !f->taken)
        return err_fail (err, err_len, "storing feeder customer-hours: out of memory");
    for (size_t u = 0; u < n_units; u++) {
        size_t s = 0;
        while (s < f->n_studies && strcmp (f->study[s], units[u]->study_id) != 0)
            s++;
        if (s == f->n_studies)
            f->study[f->n_studies++] = units[u]->study_id;
        f->unit_study[u] = (uint32_t) s;
    }
    for (size_t u = 0, i = 0; !inserted && u < n_units; u++)
        for (size_t k = 0; k < units[u]->n_episodes; k++, i++)
            f->fresh[i] = (fh_key_t){f->unit_study[u], units[u]->event, units[u]->config,
                                     units[u]->episodes[k]->episode};
    for (size_t i = 0; inserted && i < n; i++) {
        const char *sid = PQgetvalue (inserted, (int) i, 0);
        uint32_t s = 0;
        while (s < f->n_studies && strcmp (f->study[s], sid) != 0)
            s++;
        if (s == f->n_studies)
            return err_fail (err, err_len, "storing feeder customer-hours: the insert returned "
                             "study %s, which is in no unit of the batch", sid);
        f->fresh[i] = (fh_key_t){
            s, (uint32_t) strtoul (PQgetvalue (inserted, (int) i, 1), NULL, 10),
            (uint32_t) strtoul (PQgetvalue (inserted, (int) i, 2), NULL, 10),
            (uint32_t) strtoul (PQgetvalue (inserted, (int) i, 3), NULL, 10)};
    }
    f->n_fresh = n;
    qsort (f->fresh, n, sizeof *f->fresh, s_key_cmp);
    return 0;
}

/* Adds the values of the inserted episodes into the cells. 0 / -1 (memory). */
static int s_fold_values (fold_t *f, const Resil__UnitResult *const *units, size_t n_units)
{
    for (size_t u = 0; u < n_units; u++) {
        const Resil__UnitResult *ur = units[u];
        for (size_t i = 0; i < ur->n_episodes; i++) {
            const Resil__EpisodeResult *ep = ur->episodes[i];
            fh_key_t k = {f->unit_study[u], ur->event, ur->config, ep->episode};
            fh_key_t *hit = bsearch (&k, f->fresh, f->n_fresh, sizeof k, s_key_cmp);
            if (!hit || f->taken[hit - f->fresh])
                continue;
            f->taken[hit - f->fresh] = true;
            for (size_t j = 0; j < ep->n_feeder_ids; j++) {
                k.id = ep->feeder_ids[j];
                fh_cell_t *x = s_fh_cell (f, &k);
                if (!x)
                    return -1;
                uint64_t q = (uint64_t) llround (ldexp (ep->feeder_cust_hours[j], FH_FRAC_BITS));
                x->sum += (u128_t) q;
                x->sum_sq += (u128_t) q * q;
            }
        }
    }
    return 0;
}

/* Appends v in decimal. */
static void s_sbuf_u128 (sbuf_t *b, u128_t v)
{
    char digits[48];
    char *p = digits + sizeof digits;
    *--p = '\0';
    do {
        *--p = (char) ('0' + (int) (v % 10));
        v /= 10;
    } while (v);
    sbuf_printf (b, "%s", p);
}

/* The COPY rows of the sums. Their order does not matter: every session
 * adds into rows of its own, so no two collectors wait on the same rows. */
static void s_sum_rows (const fold_t *f, sbuf_t *b)
{
    for (size_t i = 0; i < f->cap; i++) {
        const fh_cell_t *x = &f->cell[i];
        if (!x->used)
            continue;
        sbuf_copy_text (b, f->study[x->key.study]);
        sbuf_printf (b, "\t%u\t%u\t%u\t", x->key.event, x->key.config, x->key.id);
        s_sbuf_u128 (b, x->sum);
        sbuf_printf (b, "\t");
        s_sbuf_u128 (b, x->sum_sq);
        sbuf_printf (b, "\n");
    }
}

int db_compare_store_units (PGconn *conn, const Resil__UnitResult *const *units,
                            size_t n_units, const PGresult *inserted, char *err,
                            size_t err_len)
{
    if (inserted && PQntuples (inserted) == 0)
        return 0;
    fold_t f = {0};
    sbuf_t b = {0};
    int rc = s_fold_keys (&f, units, n_units, inserted, err, err_len);
    if (rc == 0 && s_fold_values (&f, units, n_units) != 0)
        rc = err_fail (err, err_len, "storing feeder customer-hours: out of memory");
    if (rc == 0)
        s_sum_rows (&f, &b);
    s_fold_free (&f);
    if (rc == 0 && b.failed)
        rc = err_fail (err, err_len, "storing feeder customer-hours: out of memory");
    if (rc != 0 || b.len == 0) {
        sbuf_free (&b);
        return rc;
    }
    rc = db_stage_copy (conn,
                        "CREATE TEMP TABLE IF NOT EXISTS resil_stage_feeder_sums ("
                        " study_id text, event_idx integer, config_idx integer, feeder integer,"
                        " q numeric, q_sq numeric) ON COMMIT DELETE ROWS",
                        "COPY resil_stage_feeder_sums (study_id, event_idx, config_idx,"
                        " feeder, q, q_sq) FROM STDIN",
                        &b, "storing feeder customer-hours", err, err_len);
    sbuf_free (&b);
    if (rc != 0)
        return -1;
    const char *units_p[2] = {s_FH_UNIT, s_FH_UNIT_SQ};
    return db_exec_params_cmd (
        conn,
        "INSERT INTO resil.feeder_hours AS h (study_id, event_idx, config_idx, feeder,"
        "  shard, sum_cust_hours, sum_sq_cust_hours)"
        " SELECT study_id, event_idx, config_idx, feeder, pg_backend_pid (),"
        "  trim_scale (q * $1::numeric), trim_scale (q_sq * $2::numeric)"
        " FROM resil_stage_feeder_sums"
        " ON CONFLICT (study_id, event_idx, config_idx, feeder, shard) DO UPDATE"
        " SET sum_cust_hours = trim_scale (h.sum_cust_hours + EXCLUDED.sum_cust_hours),"
        "  sum_sq_cust_hours = trim_scale (h.sum_sq_cust_hours + EXCLUDED.sum_sq_cust_hours)",
        2, units_p, "storing resil.feeder_hours", err, err_len);
}

/* ---- Finalizing ------------------------------------------------------------ */

/* Per (event, configuration) with recorded episodes, every feeder of the
 * area. Means and the sd come from the exact numeric sums; the flood
 * probability of a feeder is its customers' flooded customer-episodes
 * (resil.flood_frequency) over coupled episodes x its customers. */
static const char *s_SQL_VULNERABILITY =
    "WITH n AS (SELECT event_idx, config_idx, count (*) AS n"
    "  FROM resil.episodes WHERE study_id = $1 AND has_feeder_hours GROUP BY 1, 2),"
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
    " LEFT JOIN (SELECT event_idx, config_idx, feeder, sum (sum_cust_hours) AS sum_cust_hours,"
    "   sum (sum_sq_cust_hours) AS sum_sq_cust_hours FROM resil.feeder_hours"
    "   WHERE study_id = $1 GROUP BY 1, 2, 3) h ON h.event_idx = n.event_idx"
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
    " ne AS (SELECT config_idx, count (*) AS n FROM resil.episodes"
    "  WHERE study_id = $1 AND has_feeder_hours GROUP BY 1),"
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
        "   FROM resil.episodes WHERE study_id = $1 AND has_feeder_hours"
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

/* ---- Printing -------------------------------------------------------------- */

/* A statistic to three decimals, "-" when undefined (NULL). */
static void s_print_stat (FILE *out, const PGresult *r, int row, int col, int w)
{
    if (PQgetisnull (r, row, col))
        fprintf (out, " %*s", w, "-");
    else
        fprintf (out, " %*.3f", w, strtod (PQgetvalue (r, row, col), NULL));
}

int db_compare_print (PGconn *conn, const char *study_id, FILE *out, char *err, size_t err_len)
{
    if (!conn || !study_id || !out)
        return err_fail (err, err_len, "survey comparison: missing connection, study id or "
                         "output");
    const char *p1[1] = {study_id};
    PGresult *r = db_exec_params (
        conn,
        "SELECT config, kind, n_points, n_joined, coverage, n_feeders, weighted_pearson,"
        " pearson, spearman FROM resil.v_survey_comparison WHERE study_id = $1"
        " ORDER BY config_idx, kind DESC",
        1, p1, "survey comparison: reading resil.survey_comparison", err, err_len);
    if (!r)
        return -1;
    int n = PQntuples (r), wc = 13;
    for (int i = 0; i < n; i++) {
        int l = (int) strlen (PQgetvalue (r, i, 0));
        if (l > wc)
            wc = l;
    }
    if (n > 0) {
        fprintf (out, "\nsurvey comparison (MODEL.md 8): per feeder the mean survey response "
                      "against outage hours per customer (outage) or flood probability per "
                      "customer (flood), all events pooled\n");
        fprintf (out, "%-*s  %-6s %7s %7s %8s %8s %16s %8s %8s\n", wc, "configuration", "kind",
                 "points", "joined", "coverage", "feeders", "weighted_pearson", "pearson",
                 "spearman");
    }
    for (int i = 0; i < n; i++) {
        fprintf (out, "%-*s  %-6s %7s %7s", wc, PQgetvalue (r, i, 0), PQgetvalue (r, i, 1),
                 PQgetvalue (r, i, 2), PQgetvalue (r, i, 3));
        s_print_stat (out, r, i, 4, 8);
        fprintf (out, " %8s", PQgetvalue (r, i, 5));
        s_print_stat (out, r, i, 6, 16);
        s_print_stat (out, r, i, 7, 8);
        s_print_stat (out, r, i, 8, 8);
        fprintf (out, "\n");
    }
    PQclear (r);
    if (fflush (out) != 0 || ferror (out))
        return err_fail (err, err_len, "survey comparison: writing the table failed");
    return 0;
}
