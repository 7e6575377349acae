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

#include "stats.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int present;                          /* has episodes */
    uint32_t n;
    stats_summary_t all[STATS_N_METRICS];
    stats_compare_t cmp[STATS_N_METRICS];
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

/* Summarises one (event, configuration) group; vals[m] hold its episodes'
 * metric m in episode order. */
static int s_summarise_group (group_t *g, double *const vals[STATS_N_METRICS], size_t n,
                            const fin_event_t *ev, double tol, double *scratch)
{
    memset (g, 0, sizeof *g);
    g->present = 1;
    g->n = (uint32_t) n;
    for (int m = 0; m < STATS_N_METRICS; m++) {
        if (stats_summarise (vals[m], n, scratch, &g->all[m]) != 0)
            return -1;
        if (ev->has_obs)
            stats_compare (&g->all[m], ev->obs[m], &g->cmp[m]);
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

/* Writes every computed row; the old ones were deleted by the caller. */
static int s_write_summaries (PGconn *conn, const char *study_id, const group_t *groups,
                            const fin_event_t *evs, int ne, const fin_config_t *cfs, int nc,
                            double tol, char *err, size_t err_len)
{
    db_copy_t c;
    int rc = db_copy_begin (&c, conn,
                            "COPY resil.summaries (study_id, event_idx, config_idx, metric, n, "
                            "mean, sd, p05, p50, p95, observed, ratio, strict_hit, "
                            "pragmatic_hit) FROM STDIN",
                            "finalize: resil.summaries", err, err_len);
    if (rc != 0)
        return -1;
    for (int e = 0; e < ne; e++)
        for (int k = 0; k < nc; k++) {
            const group_t *g = &groups[(size_t) e * nc + k];
            if (!g->present)
                continue;
            for (int m = 0; m < STATS_N_METRICS; m++) {
                sbuf_copy_text (&c.buf, study_id);
                sbuf_printf (&c.buf, "\t%d\t%d\t%s\t%u", evs[e].idx, cfs[k].idx,
                             stats_metric_name (m), g->n);
                s_sbuf_summary_cols (&c.buf, &g->all[m]);
                if (evs[e].has_obs) {
                    const stats_compare_t *cm = &g->cmp[m];
                    sbuf_printf (&c.buf, "\t");
                    sbuf_double (&c.buf, evs[e].obs[m]);
                    sbuf_printf (&c.buf, "\t");
                    sbuf_double (&c.buf, cm->has_ratio ? cm->ratio : NAN);
                    sbuf_printf (&c.buf, "\t%s\t%s\n", db_bool_text (cm->strict_hit),
                                 cm->has_ratio ? db_bool_text (cm->pragmatic_hit) : "\\N");
                } else
                    sbuf_printf (&c.buf, "\t\\N\t\\N\t\\N\t\\N\n");
            }
            rc = db_copy_row_done (&c, err, err_len);
            if (rc != 0)
                break;
        }
    if (db_copy_end (&c, rc == 0, err, err_len) != 0 || rc != 0)
        return -1;

    rc = db_copy_begin (&c, conn,
                        "COPY resil.ladders (study_id, event_idx, config_idx, n, metric, mean, sd, "
                        "p05, p50, p95) FROM STDIN",
                        "finalize: resil.ladders", err, err_len);
    if (rc != 0)
        return -1;
    for (int e = 0; e < ne; e++)
        for (int k = 0; k < nc; k++) {
            const group_t *g = &groups[(size_t) e * nc + k];
            for (size_t i = 0; g->present && i < g->n_rungs; i++)
                for (int m = 0; m < STATS_N_METRICS; m++) {
                    sbuf_copy_text (&c.buf, study_id);
                    sbuf_printf (&c.buf, "\t%d\t%d\t%u\t%s", evs[e].idx, cfs[k].idx, g->rungs[i],
                                 stats_metric_name (m));
                    s_sbuf_summary_cols (&c.buf, &g->ladder[i][m]);
                    sbuf_printf (&c.buf, "\n");
                }
            if ((rc = db_copy_row_done (&c, err, err_len)) != 0)
                break;
        }
    if (db_copy_end (&c, rc == 0, err, err_len) != 0 || rc != 0)
        return -1;

    rc = db_copy_begin (&c, conn,
                        "COPY resil.stabilisation (study_id, event_idx, config_idx, tolerance, "
                        "stable_from_n) FROM STDIN",
                        "finalize: resil.stabilisation", err, err_len);
    if (rc != 0)
        return -1;
    for (int e = 0; e < ne; e++)
        for (int k = 0; k < nc; k++) {
            const group_t *g = &groups[(size_t) e * nc + k];
            if (!g->present)
                continue;
            sbuf_copy_text (&c.buf, study_id);
            sbuf_printf (&c.buf, "\t%d\t%d\t%.17g\t", evs[e].idx, cfs[k].idx, tol);
            if (g->stable >= 0)
                sbuf_printf (&c.buf, "%u\n", g->rungs[g->stable]);
            else
                sbuf_printf (&c.buf, "\\N\n");
        }
    if (db_copy_end (&c, 1, err, err_len) != 0)
        return -1;

    /* Hit counts: events with an observation and episodes count; a
     * pragmatic hit needs a defined ratio (observed > 0). */
    rc = db_copy_begin (&c, conn,
                        "COPY resil.hit_counts (study_id, config_idx, metric, n_events, "
                        "strict_hits, pragmatic_hits) FROM STDIN",
                        "finalize: resil.hit_counts", err, err_len);
    if (rc != 0)
        return -1;
    for (int k = 0; k < nc; k++)
        for (int m = 0; m < STATS_N_METRICS; m++) {
            int n_ev = 0, strict = 0, prag = 0;
            for (int e = 0; e < ne; e++) {
                const group_t *g = &groups[(size_t) e * nc + k];
                if (!g->present || !evs[e].has_obs)
                    continue;
                n_ev++;
                strict += g->cmp[m].strict_hit;
                prag += g->cmp[m].has_ratio && g->cmp[m].pragmatic_hit;
            }
            sbuf_copy_text (&c.buf, study_id);
            sbuf_printf (&c.buf, "\t%d\t%s\t%d\t%d\t%d\n", cfs[k].idx, stats_metric_name (m),
                         n_ev, strict, prag);
        }
    if (db_copy_end (&c, 1, err, err_len) != 0)
        return -1;

    /* Sensitivity: families with at least two distinct fragility factors. */
    const fin_config_t **sorted = malloc ((size_t) (nc ? nc : 1) * sizeof *sorted);
    double *series[STATS_N_METRICS];
    for (int m = 0; m < STATS_N_METRICS; m++)
        series[m] = malloc ((size_t) (nc ? nc : 1) * sizeof (double));
    if (!sorted || !series[0] || !series[1] || !series[2]) {
        free (sorted);
        for (int m = 0; m < STATS_N_METRICS; m++)
            free (series[m]);
        err_set (err, err_len, "finalize: out of memory");
        return -1;
    }
    db_copy_t cs;
    rc = db_copy_begin (&cs, conn,
                        "COPY resil.sensitivity (study_id, family, fragility_factor, config_idx, "
                        "metric, mean_ratio, n_events) FROM STDIN",
                        "finalize: resil.sensitivity", err, err_len);
    sbuf_t mono = {0};
    for (int k = 0; rc == 0 && k < nc; k++) {
        if (cfs[k].family != cfs[k].idx)
            continue;
        int n_f = 0;
        for (int j = 0; j < nc; j++)
            if (cfs[j].family == cfs[k].idx)
                sorted[n_f++] = &cfs[j];
        qsort (sorted, (size_t) n_f, sizeof *sorted, s_cmp_config_f);
        /* One point per distinct F: the lowest-index configuration. */
        int n_pts = 0;
        for (int j = 0; j < n_f; j++)
            if (n_pts == 0 || sorted[n_pts - 1]->f != sorted[j]->f)
                sorted[n_pts++] = sorted[j];
        if (n_pts < 2)
            continue;
        for (int j = 0; j < n_pts; j++) {
            int pos = (int) (sorted[j] - cfs);
            for (int m = 0; m < STATS_N_METRICS; m++) {
                double sum = 0;
                int n_ev = 0;
                for (int e = 0; e < ne; e++) {
                    const group_t *g = &groups[(size_t) e * nc + pos];
                    if (g->present && evs[e].has_obs && g->cmp[m].has_ratio) {
                        sum += g->cmp[m].ratio;
                        n_ev++;
                    }
                }
                series[m][j] = n_ev ? sum / n_ev : NAN;
                sbuf_copy_text (&cs.buf, study_id);
                sbuf_printf (&cs.buf, "\t%d\t%.17g\t%d\t%s\t", cfs[k].idx, sorted[j]->f,
                             sorted[j]->idx, stats_metric_name (m));
                sbuf_double (&cs.buf, series[m][j]);
                sbuf_printf (&cs.buf, "\t%d\n", n_ev);
            }
        }
        for (int m = 0; m < STATS_N_METRICS; m++) {
            int dir = stats_direction (series[m], (size_t) n_pts);
            int undefined = 0;
            for (int j = 0; j < n_pts; j++)
                undefined |= isnan (series[m][j]);
            sbuf_copy_text (&mono, study_id);
            if (undefined)
                sbuf_printf (&mono, "\t%d\t%s\t\\N\t\\N\n", cfs[k].idx, stats_metric_name (m));
            else
                sbuf_printf (&mono, "\t%d\t%s\t%s\t%s\n", cfs[k].idx, stats_metric_name (m),
                             db_bool_text (dir != 2),
                             dir == 1 ? "increasing" : dir == -1 ? "decreasing"
                                                     : dir == 0 ? "constant" : "none");
        }
    }
    if (rc == 0)
        rc = db_copy_end (&cs, 1, err, err_len);
    free (sorted);
    for (int m = 0; m < STATS_N_METRICS; m++)
        free (series[m]);
    if (rc == 0)
        rc = db_copy_buffer (conn,
                             "COPY resil.sensitivity_monotone (study_id, family, metric, "
                             "monotone, direction) FROM STDIN",
                             &mono, "finalize: resil.sensitivity_monotone", err, err_len);
    sbuf_free (&mono);
    return rc;
}

/* Reads everything finalize needs and computes the groups. */
static int s_finalize_compute (PGconn *conn, const char *study_id, double tol, group_t **groups_out,
                             fin_event_t **evs_out, int *ne_out, fin_config_t **cfs_out,
                             int *nc_out, char *err, size_t err_len)
{
    const char *p1[1] = {study_id};
    group_t *groups = NULL;
    fin_event_t *evs = NULL;
    fin_config_t *cfs = NULL;
    double *vals[STATS_N_METRICS] = {NULL, NULL, NULL};
    double *scratch = NULL;
    PGresult *re = NULL, *rcf = NULL, *rep = NULL;
    int rc = -1;

    re = db_exec_params (conn,
                         "SELECT event_idx, obs_peak, obs_duration, obs_auc FROM resil.events "
                         "WHERE study_id = $1 ORDER BY event_idx",
                         1, p1, "finalize: reading events", err, err_len);
    if (!re)
        goto done;
    /* A family is the lowest config_idx among configurations whose
     * parameters are equal once name and fragility_factor are removed. */
    rcf = db_exec_params (conn,
                          "SELECT config_idx, (params->>'fragility_factor')::float8, "
                          " min (config_idx) OVER (PARTITION BY params - 'name' - "
                          "'fragility_factor') "
                          "FROM resil.configs WHERE study_id = $1 ORDER BY config_idx",
                          1, p1, "finalize: reading configurations", err, err_len);
    if (!rcf)
        goto done;
    int ne = PQntuples (re), nc = PQntuples (rcf);
    evs = calloc ((size_t) (ne ? ne : 1), sizeof *evs);
    cfs = calloc ((size_t) (nc ? nc : 1), sizeof *cfs);
    groups = calloc ((size_t) (ne ? ne : 1) * (size_t) (nc ? nc : 1), sizeof *groups);
    if (!evs || !cfs || !groups) {
        err_set (err, err_len, "finalize: out of memory");
        goto done;
    }
    for (int e = 0; e < ne; e++) {
        evs[e].idx = atoi (PQgetvalue (re, e, 0));
        evs[e].has_obs = !PQgetisnull (re, e, 1);
        for (int m = 0; m < STATS_N_METRICS; m++)
            evs[e].obs[m] = s_field_double (re, e, 1 + m);
    }
    for (int k = 0; k < nc; k++) {
        cfs[k].idx = atoi (PQgetvalue (rcf, k, 0));
        cfs[k].f = s_field_double (rcf, k, 1);
        cfs[k].family = atoi (PQgetvalue (rcf, k, 2));
    }

    rep = db_exec_params (conn,
                          "SELECT event_idx, config_idx, peak, duration, auc FROM resil.episodes "
                          "WHERE study_id = $1 ORDER BY event_idx, config_idx, episode",
                          1, p1, "finalize: reading episodes", err, err_len);
    if (!rep)
        goto done;
    int n = PQntuples (rep);
    for (int m = 0; m < STATS_N_METRICS; m++)
        vals[m] = malloc ((size_t) (n ? n : 1) * sizeof (double));
    scratch = malloc ((size_t) (n ? n : 1) * sizeof (double));
    if (!vals[0] || !vals[1] || !vals[2] || !scratch) {
        err_set (err, err_len, "finalize: out of memory for %d episodes", n);
        goto done;
    }
    for (int i = 0; i < n; i++)
        for (int m = 0; m < STATS_N_METRICS; m++)
            vals[m][i] = s_field_double (rep, i, 2 + m);
    /* Episodes arrive grouped; map each run to its (event, config) slot.
     * Indexes are positions in the ordered event and config lists, found
     * by a walk that advances with the ordered rows. */
    int i = 0, ei = 0, ci = 0;
    while (i < n) {
        int e_idx = atoi (PQgetvalue (rep, i, 0)), c_idx = atoi (PQgetvalue (rep, i, 1));
        int j = i + 1;
        while (j < n && atoi (PQgetvalue (rep, j, 0)) == e_idx &&
               atoi (PQgetvalue (rep, j, 1)) == c_idx)
            j++;
        while (ei < ne && evs[ei].idx < e_idx)
            ei++, ci = 0;
        while (ci < nc && cfs[ci].idx < c_idx)
            ci++;
        if (ei < ne && evs[ei].idx == e_idx && ci < nc && cfs[ci].idx == c_idx) {
            double *gv[STATS_N_METRICS] = {vals[0] + i, vals[1] + i, vals[2] + i};
            if (s_summarise_group (&groups[(size_t) ei * nc + ci], gv, (size_t) (j - i), &evs[ei],
                                 tol, scratch) != 0) {
                err_set (err, err_len, "finalize: summarising event %d configuration %d", e_idx,
                         c_idx);
                goto done;
            }
        }
        i = j;
    }
    *groups_out = groups, *evs_out = evs, *cfs_out = cfs;
    *ne_out = ne, *nc_out = nc;
    groups = NULL, evs = NULL, cfs = NULL;
    rc = 0;
done:
    PQclear (re);
    PQclear (rcf);
    PQclear (rep);
    for (int m = 0; m < STATS_N_METRICS; m++)
        free (vals[m]);
    free (scratch);
    free (groups);
    free (evs);
    free (cfs);
    return rc;
}

int db_finalize (PGconn *conn, const char *study_id, char *err, size_t err_len)
{
    if (!conn || !study_id || !study_id[0]) {
        err_set (err, err_len, "db_finalize: missing connection or study id");
        return -1;
    }
    const char *p1[1] = {study_id};
    if (db_exec_cmd (conn, "BEGIN", "finalize: BEGIN", err, err_len) != 0)
        return -1;
    /* Locking the study row serialises two finalizers of the same study. */
    PGresult *r = db_exec_params (conn,
                                  "SELECT coalesce ((spec->>'ladder_tolerance')::float8, 0.05) "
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
    PQclear (r);
    if (!(tol > 0))
        tol = 0.05;

    group_t *groups = NULL;
    fin_event_t *evs = NULL;
    fin_config_t *cfs = NULL;
    int ne = 0, nc = 0;
    int rc = s_finalize_compute (conn, study_id, tol, &groups, &evs, &ne, &cfs, &nc, err, err_len);
    static const char *deletes[] = {
        "DELETE FROM resil.summaries WHERE study_id = $1",
        "DELETE FROM resil.ladders WHERE study_id = $1",
        "DELETE FROM resil.stabilisation WHERE study_id = $1",
        "DELETE FROM resil.hit_counts WHERE study_id = $1",
        "DELETE FROM resil.sensitivity WHERE study_id = $1",
        "DELETE FROM resil.sensitivity_monotone WHERE study_id = $1",
    };
    for (size_t d = 0; rc == 0 && d < sizeof deletes / sizeof deletes[0]; d++)
        rc = db_exec_params_cmd (conn, deletes[d], 1, p1, "finalize: clearing old summaries", err,
                                 err_len);
    if (rc == 0)
        rc = s_write_summaries (conn, study_id, groups, evs, ne, cfs, nc, tol, err, err_len);
    if (rc == 0)
        rc = db_flood_finalize (conn, study_id, err, err_len);
    /* After the flood tables: the survey comparison reads flood_frequency. */
    if (rc == 0)
        rc = db_compare_finalize (conn, study_id, err, err_len);
    if (rc == 0)
        rc = db_exec_cmd (conn, "COMMIT", "finalize: COMMIT", err, err_len);
    if (rc != 0)
        db_rollback (conn);
    free (groups);
    free (evs);
    free (cfs);
    return rc;
}
