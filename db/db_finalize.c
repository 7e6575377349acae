/*
 * db_finalize.c - a study's summaries (db_finalize in db.h): reads its
 * stored episodes, summarises each (event, configuration) group with
 * stats.c (mean, sd, quantiles, comparison with the observed event, the
 * convergence ladder and where it stabilises), counts hits per
 * configuration, traces sensitivity to the fragility factor within each
 * family of configurations, and replaces the study's summary rows in one
 * transaction together with the flood summaries (db_flood.c).
 */
#include "db.h"
#include "db_compare.h"
#include "db_int.h"
#include "errmsg.h"

#include "intervals.h"
#include "rng.h"
#include "stats.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Resamples behind the hit shares (docs/statistics.md: their own
 * standard error is at most 0.016). */
#define FIN_BOOTSTRAP 1000

/* The 95 % intervals of one metric's summary, and the hit shares. */
typedef struct {
    double mean_lo, mean_hi, p05_lo, p05_hi, p95_lo, p95_hi;
    double strict_share, pragmatic_share; /* NAN without an observation */
} fin_ci_t;

typedef struct {
    int present;                          /* has episodes */
    uint32_t n;
    size_t off;                           /* first of its rows in the episode arrays */
    stats_summary_t all[STATS_N_METRICS];
    stats_compare_t cmp[STATS_N_METRICS];
    fin_ci_t ci[STATS_N_METRICS];
    size_t n_rungs;
    uint32_t rungs[STATS_LADDER_MAX];
    stats_summary_t ladder[STATS_LADDER_MAX][STATS_N_METRICS];
    int stable;                           /* rung index or -1 */
} group_t;

typedef struct {
    int idx;
    int has_obs;
    double obs[STATS_N_METRICS];
} fin_event_t;

typedef struct {
    int idx;
    double f;
    int family;
} fin_config_t;

static int s_cmp_config_f (const void *a, const void *b)
{
    const fin_config_t *x = *(fin_config_t *const *) a, *y = *(fin_config_t *const *) b;
    if (x->f != y->f)
        return (x->f > y->f) - (x->f < y->f);
    return (x->idx > y->idx) - (x->idx < y->idx);
}

/* The bootstrap stream of a group's metric: the study's seed and the
 * group's place, so that finalize is a function of the stored episodes. */
static uint64_t s_boot_seed (uint64_t study_seed, int event_idx, int config_idx, int metric)
{
    char key[96];
    snprintf (key, sizeof key, "bootstrap/%d/%d/%d", event_idx, config_idx, metric);
    return study_seed ^ rng_hash_str (key);
}

/* Summarises one (event, configuration) group; vals[m] hold its episodes'
 * metric m in episode order. scratch holds 2 n doubles. */
static int s_summarise_group (group_t *g, double *const vals[STATS_N_METRICS], size_t n,
                            const fin_event_t *ev, int config_idx, uint64_t seed, double tol,
                            double *scratch)
{
    memset (g, 0, sizeof *g);
    g->present = 1;
    g->n = (uint32_t) n;
    for (int m = 0; m < STATS_N_METRICS; m++) {
        if (stats_summarise (vals[m], n, scratch, &g->all[m]) != 0)
            return -1;
        /* stats_summarise leaves the sorted copy in scratch. */
        fin_ci_t *ci = &g->ci[m];
        ci_mean (&g->all[m], &ci->mean_lo, &ci->mean_hi);
        ci_quantile (scratch, n, 0.05, &ci->p05_lo, &ci->p05_hi);
        ci_quantile (scratch, n, 0.95, &ci->p95_lo, &ci->p95_hi);
        ci->strict_share = ci->pragmatic_share = NAN;
        if (ev->has_obs) {
            stats_compare (&g->all[m], ev->obs[m], &g->cmp[m]);
            if (ci_hit_shares (vals[m], n, ev->obs[m], s_boot_seed (seed, ev->idx, config_idx, m),
                               FIN_BOOTSTRAP, scratch + n, &ci->strict_share,
                               &ci->pragmatic_share) != 0)
                return -1;
        }
    }
    g->n_rungs = stats_ladder_rungs ((uint32_t) n, g->rungs);
    for (size_t i = 0; i < g->n_rungs; i++)
        for (int m = 0; m < STATS_N_METRICS; m++)
            if (stats_summarise (vals[m], g->rungs[i], scratch, &g->ladder[i][m]) != 0)
                return -1;
    g->stable = stats_stable_from ((const stats_summary_t (*)[STATS_N_METRICS]) g->ladder,
                                   g->n_rungs, tol);
    return 0;
}

static double s_field_double (const PGresult *r, int row, int col)
{
    return PQgetisnull (r, row, col) ? NAN : strtod (PQgetvalue (r, row, col), NULL);
}

static void s_sbuf_summary_cols (sbuf_t *b, const stats_summary_t *s)
{
    sbuf_printf (b, "\t");
    sbuf_double (b, s->mean);
    sbuf_printf (b, "\t");
    sbuf_double (b, s->sd);
    sbuf_printf (b, "\t");
    sbuf_double (b, s->p05);
    sbuf_printf (b, "\t");
    sbuf_double (b, s->p50);
    sbuf_printf (b, "\t");
    sbuf_double (b, s->p95);
}

/* What finalize computes and the summary writers share: the study's events
 * and configurations in index order and one group per (event,
 * configuration), event-major: groups[e * nc + k]. */
typedef struct {
    PGconn *conn;
    const char *study_id;
    double tol;
    uint64_t seed;        /* the study's, for the bootstrap streams */
    char baseline[96];    /* the spec's "baseline" configuration name, "" for the default */
    double stop_target;   /* the spec's stopping.rel_half_width; 0 without stopping */
    unsigned stop_mask;   /* its metrics, bit per metric */
    uint32_t stop_max;
    int base;             /* position of the baseline configuration in cfs */
    fin_event_t *evs;
    int ne;
    fin_config_t *cfs;
    int nc;
    group_t *groups;
    /* Every episode of the study, event, configuration and episode order:
     * its index and metrics (paired differences join groups on the index). */
    size_t n_rows;
    int64_t *episode;
    double *vals[STATS_N_METRICS];
} fin_t;

static void s_fin_free (fin_t *f)
{
    free (f->groups);
    free (f->evs);
    free (f->cfs);
    free (f->episode);
    for (int m = 0; m < STATS_N_METRICS; m++)
        free (f->vals[m]), f->vals[m] = NULL;
    f->groups = NULL, f->evs = NULL, f->cfs = NULL, f->episode = NULL;
}

static const group_t *s_group (const fin_t *f, int e, int k)
{
    return &f->groups[(size_t) e * f->nc + k];
}

/* resil.summaries: one row per group and metric, with the comparison
 * columns when the event has an observation. */
static int s_write_summary_rows (const fin_t *f, char *err, size_t err_len)
{
    db_copy_t c;
    int rc = db_copy_begin (&c, f->conn,
                            "COPY resil.summaries (study_id, event_idx, config_idx, metric, n, "
                            "mean, sd, p05, p50, p95, observed, ratio, strict_hit, "
                            "pragmatic_hit, mean_lo, mean_hi, p05_lo, p05_hi, p95_lo, p95_hi, "
                            "ratio_lo, ratio_hi, strict_share, pragmatic_share, bootstrap_n) "
                            "FROM STDIN",
                            "finalize: resil.summaries", err, err_len);
    if (rc != 0)
        return -1;
    for (int e = 0; e < f->ne; e++)
        for (int k = 0; k < f->nc; k++) {
            const group_t *g = s_group (f, e, k);
            const fin_event_t *ev = &f->evs[e];
            if (!g->present)
                continue;
            for (int m = 0; m < STATS_N_METRICS; m++) {
                sbuf_copy_text (&c.buf, f->study_id);
                sbuf_printf (&c.buf, "\t%d\t%d\t%s\t%u", ev->idx, f->cfs[k].idx,
                             stats_metric_name (m), g->n);
                s_sbuf_summary_cols (&c.buf, &g->all[m]);
                const fin_ci_t *ci = &g->ci[m];
                const stats_compare_t *cm = &g->cmp[m];
                if (ev->has_obs) {
                    sbuf_printf (&c.buf, "\t");
                    sbuf_double (&c.buf, ev->obs[m]);
                    sbuf_printf (&c.buf, "\t");
                    sbuf_double (&c.buf, cm->has_ratio ? cm->ratio : NAN);
                    sbuf_printf (&c.buf, "\t%s\t%s", db_bool_text (cm->strict_hit),
                                 cm->has_ratio ? db_bool_text (cm->pragmatic_hit) : "\\N");
                } else
                    sbuf_printf (&c.buf, "\t\\N\t\\N\t\\N\t\\N");
                double obs = ev->has_obs && cm->has_ratio ? ev->obs[m] : NAN;
                const double cols[10] = {ci->mean_lo, ci->mean_hi, ci->p05_lo, ci->p05_hi,
                                         ci->p95_lo, ci->p95_hi, ci->mean_lo / obs,
                                         ci->mean_hi / obs, ci->strict_share,
                                         ci->pragmatic_share};
                for (int j = 0; j < 10; j++) {
                    sbuf_printf (&c.buf, "\t");
                    sbuf_double (&c.buf, cols[j]);
                }
                if (ev->has_obs)
                    sbuf_printf (&c.buf, "\t%d\n", FIN_BOOTSTRAP);
                else
                    sbuf_printf (&c.buf, "\t\\N\n");
            }
            rc = db_copy_row_done (&c, err, err_len);
            if (rc != 0)
                break;
        }
    if (db_copy_end (&c, rc == 0, err, err_len) != 0 || rc != 0)
        return -1;
    return 0;
}

/* resil.ladders: each group's summaries at every rung of its ladder. */
static int s_write_ladders (const fin_t *f, char *err, size_t err_len)
{
    db_copy_t c;
    int rc = db_copy_begin (&c, f->conn,
                            "COPY resil.ladders (study_id, event_idx, config_idx, n, metric, "
                            "mean, sd, p05, p50, p95) FROM STDIN",
                            "finalize: resil.ladders", err, err_len);
    if (rc != 0)
        return -1;
    for (int e = 0; e < f->ne; e++)
        for (int k = 0; k < f->nc; k++) {
            const group_t *g = s_group (f, e, k);
            for (size_t i = 0; g->present && i < g->n_rungs; i++)
                for (int m = 0; m < STATS_N_METRICS; m++) {
                    sbuf_copy_text (&c.buf, f->study_id);
                    sbuf_printf (&c.buf, "\t%d\t%d\t%u\t%s", f->evs[e].idx, f->cfs[k].idx,
                                 g->rungs[i], stats_metric_name (m));
                    s_sbuf_summary_cols (&c.buf, &g->ladder[i][m]);
                    sbuf_printf (&c.buf, "\n");
                }
            if ((rc = db_copy_row_done (&c, err, err_len)) != 0)
                break;
        }
    if (db_copy_end (&c, rc == 0, err, err_len) != 0 || rc != 0)
        return -1;
    return 0;
}

/* resil.stabilisation: the rung from which each group is stable (NULL when
 * it never is) at the study's tolerance. */
static int s_write_stabilisation (const fin_t *f, char *err, size_t err_len)
{
    db_copy_t c;
    if (db_copy_begin (&c, f->conn,
                       "COPY resil.stabilisation (study_id, event_idx, config_idx, tolerance, "
                       "stable_from_n) FROM STDIN",
                       "finalize: resil.stabilisation", err, err_len) != 0)
        return -1;
    for (int e = 0; e < f->ne; e++)
        for (int k = 0; k < f->nc; k++) {
            const group_t *g = s_group (f, e, k);
            if (!g->present)
                continue;
            sbuf_copy_text (&c.buf, f->study_id);
            sbuf_printf (&c.buf, "\t%d\t%d\t%.17g\t", f->evs[e].idx, f->cfs[k].idx, f->tol);
            if (g->stable >= 0)
                sbuf_printf (&c.buf, "%u\n", g->rungs[g->stable]);
            else
                sbuf_printf (&c.buf, "\\N\n");
        }
    return db_copy_end (&c, 1, err, err_len);
}

/* resil.hit_counts: events with an observation and episodes count; a
 * pragmatic hit needs a defined ratio (observed > 0). */
static int s_write_hit_counts (const fin_t *f, char *err, size_t err_len)
{
    db_copy_t c;
    if (db_copy_begin (&c, f->conn,
                       "COPY resil.hit_counts (study_id, config_idx, metric, n_events, "
                       "strict_hits, pragmatic_hits) FROM STDIN",
                       "finalize: resil.hit_counts", err, err_len) != 0)
        return -1;
    for (int k = 0; k < f->nc; k++)
        for (int m = 0; m < STATS_N_METRICS; m++) {
            int n_ev = 0, strict = 0, prag = 0;
            for (int e = 0; e < f->ne; e++) {
                const group_t *g = s_group (f, e, k);
                if (!g->present || !f->evs[e].has_obs)
                    continue;
                n_ev++;
                strict += g->cmp[m].strict_hit;
                prag += g->cmp[m].has_ratio && g->cmp[m].pragmatic_hit;
            }
            sbuf_copy_text (&c.buf, f->study_id);
            sbuf_printf (&c.buf, "\t%d\t%s\t%d\t%d\t%d\n", f->cfs[k].idx, stats_metric_name (m),
                         n_ev, strict, prag);
        }
    return db_copy_end (&c, 1, err, err_len);
}

/* The points of the family whose head is configuration position k: its
 * configurations sorted by fragility factor, one per distinct factor (the
 * lowest-index one), into pts. Returns their count. */
static int s_family_points (const fin_t *f, int k, const fin_config_t **pts)
{
    int n_f = 0;
    for (int j = 0; j < f->nc; j++)
        if (f->cfs[j].family == f->cfs[k].idx)
            pts[n_f++] = &f->cfs[j];
    qsort (pts, (size_t) n_f, sizeof *pts, s_cmp_config_f);
    int n_pts = 0;
    for (int j = 0; j < n_f; j++)
        if (n_pts == 0 || pts[n_pts - 1]->f != pts[j]->f)
            pts[n_pts++] = pts[j];
    return n_pts;
}

/* One family's rows: per point and metric the mean ratio over the events
 * (series[m][j], into sens), and per metric whether the series is monotone
 * (into mono; NULL when a point has no defined ratio). */
static void s_family_rows (const fin_t *f, int k, const fin_config_t *const *pts, int n_pts,
                           double *const series[STATS_N_METRICS], sbuf_t *sens, sbuf_t *mono)
{
    for (int j = 0; j < n_pts; j++) {
        int pos = (int) (pts[j] - f->cfs);
        for (int m = 0; m < STATS_N_METRICS; m++) {
            double sum = 0;
            int n_ev = 0;
            for (int e = 0; e < f->ne; e++) {
                const group_t *g = s_group (f, e, pos);
                if (g->present && f->evs[e].has_obs && g->cmp[m].has_ratio) {
                    sum += g->cmp[m].ratio;
                    n_ev++;
                }
            }
            series[m][j] = n_ev ? sum / n_ev : NAN;
            sbuf_copy_text (sens, f->study_id);
            sbuf_printf (sens, "\t%d\t%.17g\t%d\t%s\t", f->cfs[k].idx, pts[j]->f, pts[j]->idx,
                         stats_metric_name (m));
            sbuf_double (sens, series[m][j]);
            sbuf_printf (sens, "\t%d\n", n_ev);
        }
    }
    for (int m = 0; m < STATS_N_METRICS; m++) {
        int dir = stats_direction (series[m], (size_t) n_pts);
        int undefined = 0;
        for (int j = 0; j < n_pts; j++)
            undefined |= isnan (series[m][j]);
        sbuf_copy_text (mono, f->study_id);
        if (undefined)
            sbuf_printf (mono, "\t%d\t%s\t\\N\t\\N\n", f->cfs[k].idx, stats_metric_name (m));
        else
            sbuf_printf (mono, "\t%d\t%s\t%s\t%s\n", f->cfs[k].idx, stats_metric_name (m),
                         db_bool_text (dir != 2),
                         dir == 1 ? "increasing" : dir == -1 ? "decreasing"
                                                 : dir == 0 ? "constant" : "none");
    }
}

/* resil.sensitivity and sensitivity_monotone: families with at least two
 * distinct fragility factors. */
static int s_write_sensitivity (const fin_t *f, char *err, size_t err_len)
{
    int nc = f->nc;
    const fin_config_t **pts = malloc ((size_t) (nc ? nc : 1) * sizeof *pts);
    double *series[STATS_N_METRICS];
    for (int m = 0; m < STATS_N_METRICS; m++)
        series[m] = malloc ((size_t) (nc ? nc : 1) * sizeof (double));
    if (!pts || !series[0] || !series[1] || !series[2]) {
        free (pts);
        for (int m = 0; m < STATS_N_METRICS; m++)
            free (series[m]);
        return err_fail (err, err_len, "finalize: out of memory");
    }
    db_copy_t cs;
    int rc = db_copy_begin (&cs, f->conn,
                            "COPY resil.sensitivity (study_id, family, fragility_factor, "
                            "config_idx, metric, mean_ratio, n_events) FROM STDIN",
                            "finalize: resil.sensitivity", err, err_len);
    sbuf_t mono = {0};
    for (int k = 0; rc == 0 && k < nc; k++) {
        if (f->cfs[k].family != f->cfs[k].idx)
            continue;
        int n_pts = s_family_points (f, k, pts);
        if (n_pts >= 2)
            s_family_rows (f, k, pts, n_pts, series, &cs.buf, &mono);
    }
    if (rc == 0)
        rc = db_copy_end (&cs, 1, err, err_len);
    free (pts);
    for (int m = 0; m < STATS_N_METRICS; m++)
        free (series[m]);
    if (rc == 0)
        rc = db_copy_buffer (f->conn,
                             "COPY resil.sensitivity_monotone (study_id, family, metric, "
                             "monotone, direction) FROM STDIN",
                             &mono, "finalize: resil.sensitivity_monotone", err, err_len);
    sbuf_free (&mono);
    return rc;
}

static int s_write_paired (const fin_t *f, char *err, size_t err_len);

/* resil.stopping: for a study that stops adaptively, each cell's episodes
 * and why it stopped, by the broker's rule (ci_precise_enough). */
static int s_write_stopping (const fin_t *f, char *err, size_t err_len)
{
    if (!(f->stop_target > 0))
        return 0;
    db_copy_t c;
    if (db_copy_begin (&c, f->conn,
                       "COPY resil.stopping (study_id, event_idx, config_idx, n, reason, "
                       "rel_half_width, target) FROM STDIN",
                       "finalize: resil.stopping", err, err_len) != 0)
        return -1;
    for (int e = 0; e < f->ne; e++)
        for (int k = 0; k < f->nc; k++) {
            const group_t *g = s_group (f, e, k);
            if (!g->present)
                continue;
            double worst = 0;
            for (int m = 0; m < STATS_N_METRICS; m++)
                if (f->stop_mask & (1u << m)) {
                    double h = ci_rel_half_width (&g->all[m]);
                    worst = h > worst ? h : worst;
                }
            bool met = ci_precise_enough (g->all, f->stop_mask, f->stop_target);
            const char *why = met ? "precision" : g->n >= f->stop_max ? "max" : "incomplete";
            sbuf_copy_text (&c.buf, f->study_id);
            sbuf_printf (&c.buf, "\t%d\t%d\t%u\t%s\t", f->evs[e].idx, f->cfs[k].idx, g->n, why);
            sbuf_double (&c.buf, isfinite (worst) ? worst : NAN);
            sbuf_printf (&c.buf, "\t%.17g\n", f->stop_target);
        }
    return db_copy_end (&c, 1, err, err_len);
}

/* Writes every computed row; the old ones were deleted by the caller. */
static int s_write_summaries (const fin_t *f, char *err, size_t err_len)
{
    if (s_write_summary_rows (f, err, err_len) != 0 || s_write_ladders (f, err, err_len) != 0 ||
        s_write_stabilisation (f, err, err_len) != 0 || s_write_hit_counts (f, err, err_len) != 0
        || s_write_paired (f, err, err_len) != 0 || s_write_stopping (f, err, err_len) != 0)
        return -1;
    return s_write_sensitivity (f, err, err_len);
}

/* The study's events (with their observed metrics) and configurations
 * (with their fragility factor and family), and room for their groups.
 * A family is the lowest config_idx among configurations whose parameters
 * are equal once name and fragility_factor are removed. */
static int s_read_events_configs (fin_t *f, char *err, size_t err_len)
{
    const char *p1[1] = {f->study_id};
    PGresult *rcf = NULL;
    PGresult *re = db_exec_params (f->conn,
                                   "SELECT event_idx, obs_peak, obs_duration, obs_auc "
                                   "FROM resil.events WHERE study_id = $1 ORDER BY event_idx",
                                   1, p1, "finalize: reading events", err, err_len);
    if (re)
        rcf = db_exec_params (f->conn,
                              "SELECT config_idx, (params->>'fragility_factor')::float8, "
                              " min (config_idx) OVER (PARTITION BY params - 'name' - "
                              "'fragility_factor'), name "
                              "FROM resil.configs WHERE study_id = $1 ORDER BY config_idx",
                              1, p1, "finalize: reading configurations", err, err_len);
    int rc = -1;
    if (!rcf)
        goto done;
    int ne = PQntuples (re), nc = PQntuples (rcf);
    f->evs = calloc ((size_t) (ne ? ne : 1), sizeof *f->evs);
    f->cfs = calloc ((size_t) (nc ? nc : 1), sizeof *f->cfs);
    f->groups = calloc ((size_t) (ne ? ne : 1) * (size_t) (nc ? nc : 1), sizeof *f->groups);
    if (!f->evs || !f->cfs || !f->groups) {
        err_set (err, err_len, "finalize: out of memory");
        goto done;
    }
    f->ne = ne, f->nc = nc;
    for (int e = 0; e < ne; e++) {
        f->evs[e].idx = atoi (PQgetvalue (re, e, 0));
        f->evs[e].has_obs = !PQgetisnull (re, e, 1);
        for (int m = 0; m < STATS_N_METRICS; m++)
            f->evs[e].obs[m] = s_field_double (re, e, 1 + m);
    }
    /* The baseline: the spec's, else "reference", else the first. */
    f->base = 0;
    int named = -1, reference = -1;
    for (int k = 0; k < nc; k++) {
        f->cfs[k].idx = atoi (PQgetvalue (rcf, k, 0));
        f->cfs[k].f = s_field_double (rcf, k, 1);
        f->cfs[k].family = atoi (PQgetvalue (rcf, k, 2));
        const char *name = PQgetvalue (rcf, k, 3);
        if (f->baseline[0] && strcmp (name, f->baseline) == 0)
            named = k;
        if (strcmp (name, "reference") == 0 && reference < 0)
            reference = k;
    }
    if (f->baseline[0] && named < 0) {
        err_set (err, err_len, "finalize: the baseline configuration '%s' is not in the study",
                 f->baseline);
        goto done;
    }
    f->base = named >= 0 ? named : reference >= 0 ? reference : 0;
    rc = 0;
done:
    PQclear (re);
    PQclear (rcf);
    return rc;
}

/* Summarises each (event, configuration) run of the episodes r holds
 * (ordered by event, configuration, episode; metrics from column 2) into
 * its group. Indexes are positions in the ordered event and config lists,
 * found by a walk that advances with the ordered rows. */
static int s_summarise_runs (fin_t *f, const PGresult *r, double *const vals[STATS_N_METRICS],
                             double *scratch, char *err, size_t err_len)
{
    int n = PQntuples (r);
    int i = 0, ei = 0, ci = 0;
    while (i < n) {
        int e_idx = atoi (PQgetvalue (r, i, 0)), c_idx = atoi (PQgetvalue (r, i, 1));
        int j = i + 1;
        while (j < n && atoi (PQgetvalue (r, j, 0)) == e_idx &&
               atoi (PQgetvalue (r, j, 1)) == c_idx)
            j++;
        while (ei < f->ne && f->evs[ei].idx < e_idx)
            ei++, ci = 0;
        while (ci < f->nc && f->cfs[ci].idx < c_idx)
            ci++;
        if (ei < f->ne && f->evs[ei].idx == e_idx && ci < f->nc && f->cfs[ci].idx == c_idx) {
            double *gv[STATS_N_METRICS] = {vals[0] + i, vals[1] + i, vals[2] + i};
            group_t *g = &f->groups[(size_t) ei * f->nc + ci];
            if (s_summarise_group (g, gv, (size_t) (j - i), &f->evs[ei], c_idx, f->seed, f->tol,
                                   scratch) != 0)
                return err_fail (err, err_len, "finalize: summarising event %d configuration %d",
                                 e_idx, c_idx);
            g->off = (size_t) i;
        }
        i = j;
    }
    return 0;
}

/* Reads everything finalize needs and computes the groups. On -1 f holds
 * nothing. */
static int s_finalize_compute (fin_t *f, char *err, size_t err_len)
{
    const char *p1[1] = {f->study_id};
    double *vals[STATS_N_METRICS] = {NULL, NULL, NULL};
    double *scratch = NULL;
    PGresult *rep = NULL;
    int rc = -1;
    if (s_read_events_configs (f, err, err_len) != 0)
        goto done;
    rep = db_exec_params (f->conn,
                          "SELECT event_idx, config_idx, peak, duration, auc, episode "
                          "FROM resil.episodes "
                          "WHERE study_id = $1 ORDER BY event_idx, config_idx, episode",
                          1, p1, "finalize: reading episodes", err, err_len);
    if (!rep)
        goto done;
    int n = PQntuples (rep);
    for (int m = 0; m < STATS_N_METRICS; m++)
        vals[m] = f->vals[m] = malloc ((size_t) (n ? n : 1) * sizeof (double));
    f->episode = malloc ((size_t) (n ? n : 1) * sizeof *f->episode);
    f->n_rows = (size_t) n;
    scratch = malloc (2 * (size_t) (n ? n : 1) * sizeof (double));
    if (!vals[0] || !vals[1] || !vals[2] || !scratch || !f->episode) {
        err_set (err, err_len, "finalize: out of memory for %d episodes", n);
        goto done;
    }
    for (int i = 0; i < n; i++) {
        for (int m = 0; m < STATS_N_METRICS; m++)
            vals[m][i] = s_field_double (rep, i, 2 + m);
        f->episode[i] = strtoll (PQgetvalue (rep, i, 5), NULL, 10);
    }
    rc = s_summarise_runs (f, rep, vals, scratch, err, err_len);
done:
    PQclear (rep);
    free (scratch);
    if (rc != 0)
        s_fin_free (f);
    return rc;
}

/* resil.paired_differences: each configuration against the baseline, per
 * event and metric, over the episode indexes both groups have. */
static int s_write_paired (const fin_t *f, char *err, size_t err_len)
{
    size_t cap = 0;
    for (int e = 0; e < f->ne; e++)
        for (int k = 0; k < f->nc; k++)
            if (s_group (f, e, k)->n > cap)
                cap = s_group (f, e, k)->n;
    double *x = malloc ((cap ? cap : 1) * sizeof *x), *y = malloc ((cap ? cap : 1) * sizeof *y);
    if (!x || !y) {
        free (x);
        free (y);
        return err_fail (err, err_len, "finalize: out of memory for paired differences");
    }
    db_copy_t c;
    int rc = db_copy_begin (&c, f->conn,
                            "COPY resil.paired_differences (study_id, event_idx, config_idx, "
                            "baseline_idx, metric, n, mean_diff, sd_diff, ci_lo, ci_hi, "
                            "unpaired_ci_lo, unpaired_ci_hi, excludes_zero) FROM STDIN",
                            "finalize: resil.paired_differences", err, err_len);
    for (int e = 0; rc == 0 && e < f->ne; e++) {
        const group_t *gb = s_group (f, e, f->base);
        if (!gb->present)
            continue;
        for (int k = 0; rc == 0 && k < f->nc; k++) {
            const group_t *g = s_group (f, e, k);
            if (k == f->base || !g->present)
                continue;
            for (int m = 0; m < STATS_N_METRICS; m++) {
                /* Merge join on the episode index (both runs ascending). */
                size_t i = g->off, j = gb->off, ie = g->off + g->n, je = gb->off + gb->n, np = 0;
                while (i < ie && j < je) {
                    if (f->episode[i] < f->episode[j])
                        i++;
                    else if (f->episode[i] > f->episode[j])
                        j++;
                    else {
                        x[np] = f->vals[m][i++];
                        y[np++] = f->vals[m][j++];
                    }
                }
                if (np == 0)
                    continue;
                ci_paired_t p;
                ci_paired (x, y, np, &p);
                sbuf_copy_text (&c.buf, f->study_id);
                sbuf_printf (&c.buf, "\t%d\t%d\t%d\t%s\t%u\t", f->evs[e].idx, f->cfs[k].idx,
                             f->cfs[f->base].idx, stats_metric_name (m), p.n);
                const double cols[6] = {p.mean, p.sd, p.lo, p.hi, p.unpaired_lo, p.unpaired_hi};
                for (int q = 0; q < 6; q++) {
                    sbuf_double (&c.buf, cols[q]);
                    sbuf_printf (&c.buf, "\t");
                }
                if (isnan (p.lo))
                    sbuf_printf (&c.buf, "\\N\n");
                else
                    sbuf_printf (&c.buf, "%s\n", db_bool_text (p.lo > 0 || p.hi < 0));
            }
            rc = db_copy_row_done (&c, err, err_len);
        }
    }
    free (x);
    free (y);
    if (db_copy_end (&c, rc == 0, err, err_len) != 0 || rc != 0)
        return -1;
    return 0;
}

int db_finalize (PGconn *conn, const char *study_id, char *err, size_t err_len)
{
    if (!conn || !study_id || !study_id[0]) {
        err_set (err, err_len, "db_finalize: missing connection or study id");
        return -1;
    }
    const char *p1[1] = {study_id};
    /* Fresh statistics first: the study's rows arrived moments ago, faster
     * than autovacuum analyzes, and with the statistics of an earlier, small
     * study the planner joined the default study's 5,000 flood episodes to
     * its 35,000 episodes by a plan that took 56 s instead of 30 ms. ANALYZE
     * samples a bounded number of rows whatever the table's size; it is the
     * tables' owner's right, so the owner's function does it for a writer. */
    if (db_exec_cmd (conn, "SELECT resil.analyze_results ()",
                     "finalize: ANALYZE", err, err_len) != 0)
        return -1;
    if (db_exec_cmd (conn, "BEGIN", "finalize: BEGIN", err, err_len) != 0)
        return -1;
    /* Locking the study row serialises two finalizers of the same study. */
    PGresult *r = db_exec_params (conn,
                                  "SELECT coalesce ((spec->>'ladder_tolerance')::float8, 0.05), "
                                  " seed::text, coalesce (spec->>'baseline', ''), "
                                  " coalesce ((spec->'stopping'->>'rel_half_width')::float8, 0), "
                                  " coalesce ((SELECT sum (CASE m WHEN 'peak' THEN 1 WHEN "
                                  "  'duration' THEN 2 ELSE 4 END) FROM jsonb_array_elements_text "
                                  "  (spec->'stopping'->'metrics') m), 0), "
                                  " coalesce ((spec->'stopping'->>'max')::int, 0) "
                                  "FROM resil.studies WHERE study_id = $1 FOR UPDATE",
                                  1, p1, "finalize: reading the study", err, err_len);
    if (!r) {
        db_rollback (conn);
        return -1;
    }
    if (PQntuples (r) == 0) {
        PQclear (r);
        db_rollback (conn);
        err_set (err, err_len, "finalize: study %s is not stored", study_id);
        return -1;
    }
    double tol = strtod (PQgetvalue (r, 0, 0), NULL);
    fin_t f = {.conn = conn, .study_id = study_id, .tol = tol > 0 ? tol : 0.05,
               .seed = strtoull (PQgetvalue (r, 0, 1), NULL, 10)};
    snprintf (f.baseline, sizeof f.baseline, "%s", PQgetvalue (r, 0, 2));
    f.stop_target = strtod (PQgetvalue (r, 0, 3), NULL);
    f.stop_mask = (unsigned) atoi (PQgetvalue (r, 0, 4));
    f.stop_max = (uint32_t) strtoul (PQgetvalue (r, 0, 5), NULL, 10);
    PQclear (r);
    int rc = s_finalize_compute (&f, err, err_len);
    static const char *deletes[] = {
        "DELETE FROM resil.summaries WHERE study_id = $1",
        "DELETE FROM resil.ladders WHERE study_id = $1",
        "DELETE FROM resil.stabilisation WHERE study_id = $1",
        "DELETE FROM resil.hit_counts WHERE study_id = $1",
        "DELETE FROM resil.sensitivity WHERE study_id = $1",
        "DELETE FROM resil.sensitivity_monotone WHERE study_id = $1",
        "DELETE FROM resil.paired_differences WHERE study_id = $1",
        "DELETE FROM resil.stopping WHERE study_id = $1",
    };
    for (size_t d = 0; rc == 0 && d < sizeof deletes / sizeof deletes[0]; d++)
        rc = db_exec_params_cmd (conn, deletes[d], 1, p1, "finalize: clearing old summaries", err,
                                 err_len);
    if (rc == 0)
        rc = s_write_summaries (&f, err, err_len);
    if (rc == 0)
        rc = db_flood_finalize (conn, study_id, err, err_len);
    /* After the flood tables: the survey comparison reads flood_frequency. */
    if (rc == 0)
        rc = db_compare_finalize (conn, study_id, err, err_len);
    if (rc == 0)
        rc = db_exec_cmd (conn, "COMMIT", "finalize: COMMIT", err, err_len);
    if (rc != 0)
        db_rollback (conn);
    s_fin_free (&f);
    return rc;
}
