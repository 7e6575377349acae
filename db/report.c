/*
 * report.c - the deterministic summary table of a finalized study (see
 * report.h). Everything printed comes from the resil.* tables, so resil run
 * and resil report on the same database print the same bytes.
 */
#include "report.h"
#include "db_compare.h"
#include "db_int.h"
#include "errmsg.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define METRIC_ORDER "array_position (ARRAY['peak', 'duration', 'auc'], metric)"

/* Runs a query on the study's rows ($1 = study_id); the result (caller
 * clears it), or NULL with err = "report: <step>: <server's reason>". */
static PGresult *s_query (PGconn *conn, const char *sql, const char *study_id, const char *step,
                        char *err, size_t err_len)
{
    const char *p[1] = {study_id};
    char what[128];
    snprintf (what, sizeof what, "report: %s", step);
    return db_exec_params (conn, sql, 1, p, what, err, err_len);
}

/* Widest value of column col, at least min. */
static int s_width (const PGresult *r, int col, int min)
{
    int w = min;
    for (int i = 0; i < PQntuples (r); i++) {
        int l = (int) strlen (PQgetvalue (r, i, col));
        if (l > w)
            w = l;
    }
    return w;
}

/* Decimals per metric: counts of customers and customer-hours to 0.1,
 * hours to 0.01. */
static int s_decimals (const char *metric)
{
    return strcmp (metric, "duration") == 0 ? 2 : 1;
}

/* Column col of row as a number at dec decimals; a value that rounds to 0
 * prints as 0, not -0. */
static double s_num (const PGresult *r, int row, int col, int dec)
{
    double v = strtod (PQgetvalue (r, row, col), NULL);
    return fabs (v) < 0.5 * pow (10.0, -dec) ? 0.0 : v;
}

static void s_print_num (FILE *out, const PGresult *r, int row, int col, int w, int dec)
{
    if (PQgetisnull (r, row, col))
        fprintf (out, " %*s", w, "-");
    else
        fprintf (out, " %*.*f", w, dec, s_num (r, row, col, dec));
}

static const char *s_yes_no (const PGresult *r, int row, int col)
{
    if (PQgetisnull (r, row, col))
        return "-";
    return PQgetvalue (r, row, col)[0] == 't' ? "yes" : "no";
}

/* "[lo, hi]" of columns lo and hi at dec decimals, "-" for an unbounded side. */
static void s_print_interval (FILE *out, const PGresult *r, int row, int lo, int hi, int w,
                              int dec)
{
    char a[40], b[40], t[96];
    if (PQgetisnull (r, row, lo))
        snprintf (a, sizeof a, "-");
    else
        snprintf (a, sizeof a, "%.*f", dec, s_num (r, row, lo, dec));
    if (PQgetisnull (r, row, hi))
        snprintf (b, sizeof b, "-");
    else
        snprintf (b, sizeof b, "%.*f", dec, s_num (r, row, hi, dec));
    snprintf (t, sizeof t, "[%s, %s]", a, b);
    fprintf (out, " %*s", w, t);
}

/* A hit decision with the share of bootstrap resamples that make it:
 * "yes 0.97"; "-" without an observation. */
static void s_print_hit (FILE *out, const PGresult *r, int row, int hit, int share, int w)
{
    char t[32];
    if (PQgetisnull (r, row, hit))
        snprintf (t, sizeof t, "-");
    else if (PQgetisnull (r, row, share))
        snprintf (t, sizeof t, "%s", s_yes_no (r, row, hit));
    else
        snprintf (t, sizeof t, "%s %.2f", s_yes_no (r, row, hit),
                  strtod (PQgetvalue (r, row, share), NULL));
    fprintf (out, " %*s", w, t);
}

static int s_print_summaries (PGconn *conn, const char *study_id, FILE *out, char *err,
                            size_t err_len)
{
    PGresult *r = s_query (conn,
                         "SELECT event, config, metric, n, mean, mean_lo, mean_hi, p05, p95, "
                         "observed, ratio, ratio_lo, ratio_hi, strict_hit, strict_share, "
                         "pragmatic_hit, pragmatic_share FROM resil.v_summaries "
                         "WHERE study_id = $1 ORDER BY event_idx, config_idx, " METRIC_ORDER,
                         study_id, "reading summaries", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) == 0) {
        PQclear (r);
        err_set (err, err_len, "report: study %s has no summaries (not finalized yet?)",
                 study_id);
        return -1;
    }
    int we = s_width (r, 0, 5), wc = s_width (r, 1, 13);
    fprintf (out, "intervals are 95 %%: the mean's (t), the ratio's (the mean's over the "
                  "observed); hits with the share\nof 1000 bootstrap resamples that hit "
                  "(docs/statistics.md)\n");
    fprintf (out, "%-*s  %-*s  %-8s %6s %14s %29s %14s %14s %14s %8s %15s %8s %9s\n", we,
             "event", wc, "configuration", "metric", "n", "mean", "mean 95% CI", "p05", "p95",
             "observed", "ratio", "ratio 95% CI", "strict", "pragmatic");
    for (int i = 0; i < PQntuples (r); i++) {
        const char *metric = PQgetvalue (r, i, 2);
        int dec = s_decimals (metric);
        fprintf (out, "%-*s  %-*s  %-8s %6s", we, PQgetvalue (r, i, 0), wc, PQgetvalue (r, i, 1),
                 metric, PQgetvalue (r, i, 3));
        s_print_num (out, r, i, 4, 14, dec);
        s_print_interval (out, r, i, 5, 6, 29, dec);
        for (int c = 7; c <= 9; c++)
            s_print_num (out, r, i, c, 14, dec);
        s_print_num (out, r, i, 10, 8, 3);
        if (PQgetisnull (r, i, 10))
            fprintf (out, " %15s", "-");
        else
            s_print_interval (out, r, i, 11, 12, 15, 3);
        s_print_hit (out, r, i, 13, 14, 8);
        s_print_hit (out, r, i, 15, 16, 9);
        fprintf (out, "\n");
    }
    PQclear (r);
    return 0;
}

/* Paired differences against the baseline, per event and metric, the
 * configurations ranked by their mean difference; "*" marks an interval
 * that excludes 0. */
static int s_print_paired (PGconn *conn, const char *study_id, FILE *out, char *err,
                           size_t err_len)
{
    PGresult *r = s_query (conn,
                         "SELECT event, config, baseline, metric, n, mean_diff, ci_lo, ci_hi, "
                         "unpaired_ci_lo, unpaired_ci_hi, excludes_zero "
                         "FROM resil.v_paired_differences WHERE study_id = $1 "
                         "ORDER BY event_idx, " METRIC_ORDER ", mean_diff, config_idx",
                         study_id, "reading paired differences", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) > 0) {
        int we = s_width (r, 0, 5), wc = s_width (r, 1, 13);
        fprintf (out, "\npaired differences against the baseline '%s' over common episodes "
                      "(configuration - baseline, ranked;\n* the paired 95 %% interval "
                      "excludes 0; the unpaired one is the same samples taken as independent)\n",
                 PQgetvalue (r, 0, 2));
        fprintf (out, "%-*s  %-8s %-*s %6s %14s %29s %29s %4s\n", we, "event", "metric", wc,
                 "configuration", "n", "mean diff", "paired 95% CI", "unpaired 95% CI", "");
        for (int i = 0; i < PQntuples (r); i++) {
            int dec = s_decimals (PQgetvalue (r, i, 3));
            fprintf (out, "%-*s  %-8s %-*s %6s", we, PQgetvalue (r, i, 0), PQgetvalue (r, i, 3),
                     wc, PQgetvalue (r, i, 1), PQgetvalue (r, i, 4));
            s_print_num (out, r, i, 5, 14, dec);
            s_print_interval (out, r, i, 6, 7, 29, dec);
            s_print_interval (out, r, i, 8, 9, 29, dec);
            fprintf (out, " %4s\n", !PQgetisnull (r, i, 10) && PQgetvalue (r, i, 10)[0] == 't'
                                        ? "*" : "");
        }
    }
    PQclear (r);
    return 0;
}

/* The four rates of a decile row, columns c..c+3 of r: P(any flooded
 * customer), P(any flooded area), mean flooded-customer AUC and peak. */
static void s_print_decile_rates (FILE *out, const PGresult *r, int row, int c)
{
    s_print_num (out, r, row, c, 12, 4);
    s_print_num (out, r, row, c + 1, 12, 4);
    s_print_num (out, r, row, c + 2, 14, 1);
    s_print_num (out, r, row, c + 3, 14, 1);
    fprintf (out, "\n");
}

/* The rest of an overall line from columns c..c+8 of r (n, n_any_cust,
 * share_any_cust, n_any_area, share_any_area, mean_cust_auc and the three
 * flood-positive peak statistics, NULL when nothing flooded a customer). */
static void s_print_overall (FILE *out, const PGresult *r, int row, int c)
{
    fprintf (out, "overall: n %s, any flooded customer %s (%.4f), any flooded area %s (%.4f), "
                  "mean cust AUC %.1f, flood-positive peak ",
             PQgetvalue (r, row, c), PQgetvalue (r, row, c + 1),
             strtod (PQgetvalue (r, row, c + 2), NULL), PQgetvalue (r, row, c + 3),
             strtod (PQgetvalue (r, row, c + 4), NULL), strtod (PQgetvalue (r, row, c + 5), NULL));
    if (PQgetisnull (r, row, c + 6))
        fprintf (out, "- (none)\n");
    else
        fprintf (out, "mean %.1f median %.1f p95 %.1f\n", strtod (PQgetvalue (r, row, c + 6), NULL),
                 strtod (PQgetvalue (r, row, c + 7), NULL),
                 strtod (PQgetvalue (r, row, c + 8), NULL));
}

/* The flood layer of coupled configurations (MODEL.md 8): per event and
 * configuration the ten power-AUC deciles, then one overall line. Studies
 * without coupled configurations print nothing here. */
static int s_print_flood (PGconn *conn, const char *study_id, FILE *out, char *err, size_t err_len)
{
    PGresult *d = s_query (conn,
                         "SELECT event, config, decile, n, p_any_cust, p_any_area, mean_cust_auc,"
                         " mean_cust_peak, event_idx, config_idx FROM resil.v_flood_deciles"
                         " WHERE study_id = $1 ORDER BY event_idx, config_idx, decile",
                         study_id, "reading flood deciles", err, err_len);
    if (!d)
        return -1;
    PGresult *o = s_query (conn,
                         "SELECT event, config, n, n_any_cust, share_any_cust, n_any_area,"
                         " share_any_area, mean_cust_auc, pos_mean_cust_peak,"
                         " pos_median_cust_peak, pos_p95_cust_peak, event_idx, config_idx"
                         " FROM resil.v_flood_overall WHERE study_id = $1"
                         " ORDER BY event_idx, config_idx",
                         study_id, "reading flood overall rates", err, err_len);
    if (!o) {
        PQclear (d);
        return -1;
    }
    if (PQntuples (o) > 0) {
        int we = s_width (d, 0, 5), wc = s_width (d, 1, 13);
        fprintf (out, "\nflood by power-AUC decile, coupled configurations (ntile(10) over "
                      "episodes ranked by power AUC, ties by episode)\n");
        fprintf (out, "%-*s  %-*s  %6s %6s %12s %12s %14s %14s\n", we, "event", wc,
                 "configuration", "decile", "n", "P(any cust)", "P(any area)", "mean cust AUC",
                 "mean cust peak");
        int di = 0;
        for (int i = 0; i < PQntuples (o); i++) {
            const char *e = PQgetvalue (o, i, 11), *c = PQgetvalue (o, i, 12);
            for (; di < PQntuples (d) && strcmp (PQgetvalue (d, di, 8), e) == 0 &&
                   strcmp (PQgetvalue (d, di, 9), c) == 0;
                 di++) {
                fprintf (out, "%-*s  %-*s  %6s %6s", we, PQgetvalue (d, di, 0), wc,
                         PQgetvalue (d, di, 1), PQgetvalue (d, di, 2), PQgetvalue (d, di, 3));
                s_print_decile_rates (out, d, di, 4);
            }
            fprintf (out, "%-*s  %-*s  ", we, PQgetvalue (o, i, 0), wc, PQgetvalue (o, i, 1));
            s_print_overall (out, o, i, 2);
        }
    }
    PQclear (d);
    PQclear (o);
    return 0;
}

/* The same flood layer with the episodes of all events of a coupled
 * configuration ranked together (schemas/007_flood_pooled.sql): the
 * per-event deciles of a strong event are nearly flat, while this ranking
 * shows whether floods sit in the study's severe-outage tail. One decile
 * block and one overall line per coupled configuration; nothing for a
 * study without one. */
static int s_print_flood_pooled (PGconn *conn, const char *study_id, FILE *out, char *err,
                               size_t err_len)
{
    PGresult *d = s_query (conn,
                         "SELECT config, decile, n, p_any_cust, p_any_area, mean_cust_auc,"
                         " mean_cust_peak, config_idx FROM resil.v_flood_deciles_pooled"
                         " WHERE study_id = $1 ORDER BY config_idx, decile",
                         study_id, "reading pooled flood deciles", err, err_len);
    if (!d)
        return -1;
    PGresult *o = s_query (conn,
                         "SELECT config, n, n_any_cust, share_any_cust, n_any_area,"
                         " share_any_area, mean_cust_auc, pos_mean_cust_peak,"
                         " pos_median_cust_peak, pos_p95_cust_peak, config_idx"
                         " FROM resil.v_flood_overall_pooled WHERE study_id = $1"
                         " ORDER BY config_idx",
                         study_id, "reading pooled flood overall rates", err, err_len);
    if (!o) {
        PQclear (d);
        return -1;
    }
    if (PQntuples (o) > 0) {
        int wc = s_width (o, 0, 13);
        fprintf (out, "\nflood by power-AUC decile, all events pooled per coupled configuration "
                      "(ntile(10) over episodes ranked by power AUC, ties by event then "
                      "episode)\n");
        fprintf (out, "%-*s  %6s %6s %12s %12s %14s %14s\n", wc, "configuration", "decile", "n",
                 "P(any cust)", "P(any area)", "mean cust AUC", "mean cust peak");
        int di = 0;
        for (int i = 0; i < PQntuples (o); i++) {
            const char *c = PQgetvalue (o, i, 10);
            for (; di < PQntuples (d) && strcmp (PQgetvalue (d, di, 7), c) == 0; di++) {
                fprintf (out, "%-*s  %6s %6s", wc, PQgetvalue (d, di, 0), PQgetvalue (d, di, 1),
                         PQgetvalue (d, di, 2));
                s_print_decile_rates (out, d, di, 3);
            }
            fprintf (out, "%-*s  ", wc, PQgetvalue (o, i, 0));
            s_print_overall (out, o, i, 1);
        }
    }
    PQclear (d);
    PQclear (o);
    return 0;
}

static int s_print_hits (PGconn *conn, const char *study_id, FILE *out, char *err, size_t err_len)
{
    PGresult *r = s_query (conn,
                         "SELECT config, metric, strict_hits, pragmatic_hits, n_events "
                         "FROM resil.v_hit_counts WHERE study_id = $1 "
                         "ORDER BY config_idx, " METRIC_ORDER,
                         study_id, "reading hit counts", err, err_len);
    if (!r)
        return -1;
    int wc = s_width (r, 0, 13);
    fprintf (out, "\nhit counts over events with an observation\n");
    fprintf (out, "%-*s  %-8s %11s %14s %7s\n", wc, "configuration", "metric", "strict_hits",
             "pragmatic_hits", "events");
    for (int i = 0; i < PQntuples (r); i++)
        fprintf (out, "%-*s  %-8s %11s %14s %7s\n", wc, PQgetvalue (r, i, 0),
                 PQgetvalue (r, i, 1), PQgetvalue (r, i, 2), PQgetvalue (r, i, 3),
                 PQgetvalue (r, i, 4));
    PQclear (r);
    return 0;
}

static int s_print_stabilisation (PGconn *conn, const char *study_id, FILE *out, char *err,
                                size_t err_len)
{
    PGresult *r = s_query (conn,
                         "SELECT s.event, s.config, s.stable_from_n, s.tolerance, "
                         " (SELECT n FROM resil.summaries x WHERE x.study_id = s.study_id "
                         "  AND x.event_idx = s.event_idx AND x.config_idx = s.config_idx "
                         "  AND x.metric = 'peak') "
                         "FROM resil.v_stabilisation s WHERE s.study_id = $1 "
                         "ORDER BY s.event_idx, s.config_idx",
                         study_id, "reading stabilisation points", err, err_len);
    if (!r)
        return -1;
    int we = s_width (r, 0, 5), wc = s_width (r, 1, 13);
    double tol = PQntuples (r) ? strtod (PQgetvalue (r, 0, 3), NULL) : 0.05;
    fprintf (out, "\nstabilisation: smallest ladder rung from which mean, p05 and p95 of every "
                  "metric stay within %.3g of the full count\n",
             tol);
    fprintf (out, "%-*s  %-*s  %13s %8s\n", we, "event", wc, "configuration", "stable_from_n",
             "episodes");
    for (int i = 0; i < PQntuples (r); i++)
        fprintf (out, "%-*s  %-*s  %13s %8s\n", we, PQgetvalue (r, i, 0), wc,
                 PQgetvalue (r, i, 1), PQgetisnull (r, i, 2) ? "-" : PQgetvalue (r, i, 2),
                 PQgetvalue (r, i, 4));
    PQclear (r);
    return 0;
}

static int s_print_sensitivity (PGconn *conn, const char *study_id, FILE *out, char *err,
                              size_t err_len)
{
    PGresult *r = s_query (conn,
                         "SELECT family_config, fragility_factor, config, metric, mean_ratio, "
                         " n_events, monotone, direction "
                         "FROM resil.v_sensitivity WHERE study_id = $1 "
                         "ORDER BY family, " METRIC_ORDER ", fragility_factor",
                         study_id, "reading sensitivity", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) > 0) {
        int wf = s_width (r, 0, 6), wc = s_width (r, 2, 13);
        fprintf (out, "\nsensitivity: mean over events of the ratio to observed, by fragility "
                      "factor F\n");
        fprintf (out, "%-*s  %-8s %8s  %-*s %10s %7s  %s\n", wf, "family", "metric", "F", wc,
                 "configuration", "mean_ratio", "events", "monotone in F");
        for (int i = 0; i < PQntuples (r); i++) {
            const char *dir = PQgetisnull (r, i, 7) ? "undefined" : PQgetvalue (r, i, 7);
            fprintf (out, "%-*s  %-8s %8.3f  %-*s", wf, PQgetvalue (r, i, 0),
                     PQgetvalue (r, i, 3), strtod (PQgetvalue (r, i, 1), NULL), wc,
                     PQgetvalue (r, i, 2));
            s_print_num (out, r, i, 4, 10, 3);
            if (PQgetisnull (r, i, 6))
                fprintf (out, " %7s  %s\n", PQgetvalue (r, i, 5), dir);
            else
                fprintf (out, " %7s  %s (%s)\n", PQgetvalue (r, i, 5), s_yes_no (r, i, 6), dir);
        }
    }
    PQclear (r);
    return 0;
}

/* Adaptive stopping: per cell the episodes used and why it stopped. */
static int s_print_stopping (PGconn *conn, const char *study_id, FILE *out, char *err,
                             size_t err_len)
{
    PGresult *r = s_query (conn,
                         "SELECT event, config, n, reason, rel_half_width, target "
                         "FROM resil.v_stopping WHERE study_id = $1 "
                         "ORDER BY event_idx, config_idx",
                         study_id, "reading adaptive stopping", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) > 0) {
        int we = s_width (r, 0, 5), wc = s_width (r, 1, 13);
        fprintf (out, "\nadaptive stopping: episodes each cell used and why it stopped (target: "
                      "95 %% interval half-width <= %.3f of the mean)\n",
                 strtod (PQgetvalue (r, 0, 5), NULL));
        fprintf (out, "%-*s  %-*s  %8s %-10s %14s\n", we, "event", wc, "configuration",
                 "episodes", "reason", "rel_half_width");
        for (int i = 0; i < PQntuples (r); i++) {
            fprintf (out, "%-*s  %-*s  %8s %-10s", we, PQgetvalue (r, i, 0), wc,
                     PQgetvalue (r, i, 1), PQgetvalue (r, i, 2), PQgetvalue (r, i, 3));
            s_print_num (out, r, i, 4, 14, 4);
            fprintf (out, "\n");
        }
    }
    PQclear (r);
    return 0;
}

int report_summary (PGconn *conn, const char *study_id, FILE *out, char *err, size_t err_len)
{
    if (!conn || !study_id || !out) {
        err_set (err, err_len, "report: missing connection, study id or output");
        return -1;
    }
    PGresult *r = s_query (conn,
                         "SELECT name, episodes, "
                         " (SELECT count (*) FROM resil.events e WHERE e.study_id = s.study_id), "
                         " (SELECT count (*) FROM resil.configs c WHERE c.study_id = s.study_id) "
                         "FROM resil.studies s WHERE study_id = $1",
                         study_id, "reading the study", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) == 0) {
        PQclear (r);
        err_set (err, err_len, "report: study %s is not stored", study_id);
        return -1;
    }
    fprintf (out, "study %s (%s): %s events x %s configurations, %s episodes each\n\n", study_id,
             PQgetvalue (r, 0, 0), PQgetvalue (r, 0, 2), PQgetvalue (r, 0, 3),
             PQgetvalue (r, 0, 1));
    PQclear (r);
    if (s_print_summaries (conn, study_id, out, err, err_len) != 0 ||
        s_print_paired (conn, study_id, out, err, err_len) != 0 ||
        s_print_stopping (conn, study_id, out, err, err_len) != 0 ||
        s_print_flood (conn, study_id, out, err, err_len) != 0 ||
        s_print_flood_pooled (conn, study_id, out, err, err_len) != 0 ||
        s_print_hits (conn, study_id, out, err, err_len) != 0 ||
        s_print_stabilisation (conn, study_id, out, err, err_len) != 0 ||
        s_print_sensitivity (conn, study_id, out, err, err_len) != 0 ||
        db_compare_print (conn, study_id, out, err, err_len) != 0)
        return -1;
    if (fflush (out) != 0 || ferror (out)) {
        err_set (err, err_len, "report: writing the table failed");
        return -1;
    }
    return 0;
}
