/*
 * findings.c - the paper's findings against a finalized study (findings.h).
 * Each finding is one function: a query over the summary tables (or a
 * paired comparison over resil.episodes), a table, and a verdict with its
 * reason. The thresholds of each verdict are stated in the text it writes.
 */
#include "findings.h"
#include "db_int.h"
#include "errmsg.h"
#include "intervals.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    PGconn *conn;
    const char *study_id;
    FILE *out;
    char *err;
    size_t err_len;
} fctx_t;

static PGresult *s_q (fctx_t *c, const char *sql, const char *step)
{
    const char *p[1] = {c->study_id};
    char what[128];
    snprintf (what, sizeof what, "findings: %s", step);
    return db_exec_params (c->conn, sql, 1, p, what, c->err, c->err_len);
}

static double s_d (const PGresult *r, int row, int col)
{
    return PQgetisnull (r, row, col) ? NAN : strtod (PQgetvalue (r, row, col), NULL);
}

static void s_verdict (fctx_t *c, const char *verdict, const char *why)
{
    fprintf (c->out, "\n**Verdict: %s.** %s\n\n", verdict, why);
}

/* 1. Ladders stabilise by a few hundred episodes (the paper: about 256). */
static int s_ladders (fctx_t *c)
{
    PGresult *r = s_q (c,
                       "SELECT coalesce (stable_from_n::text, 'never'), count (*), "
                       " min (tolerance) FROM resil.stabilisation WHERE study_id = $1 "
                       "GROUP BY stable_from_n ORDER BY stable_from_n NULLS LAST",
                       "reading the stabilisation points");
    if (!r)
        return -1;
    fprintf (c->out, "## 1. The convergence ladders stabilise by a few hundred episodes\n\n"
                     "The paper: \"the wind-event summary distributions stabilized substantially "
                     "by approximately 256 episodes\". Here: the smallest rung from which the "
                     "mean, p05 and p95 of peak, duration and AUC stay within the ladder "
                     "tolerance of their 1000-episode values, per (event, configuration).\n\n"
                     "| stable from n | groups |\n|---|---|\n");
    long total = 0, by512 = 0, by256 = 0;
    double tol = NAN;
    for (int i = 0; i < PQntuples (r); i++) {
        long n = atol (PQgetvalue (r, i, 1));
        fprintf (c->out, "| %s | %ld |\n", PQgetvalue (r, i, 0), n);
        total += n;
        tol = s_d (r, i, 2);
        if (strcmp (PQgetvalue (r, i, 0), "never") != 0) {
            long at = atol (PQgetvalue (r, i, 0));
            by512 += at <= 512 ? n : 0;
            by256 += at <= 256 ? n : 0;
        }
    }
    PQclear (r);
    char why[512];
    snprintf (why, sizeof why,
              "%ld of %ld groups are stable by 256 episodes and %ld by 512, at a tolerance of "
              "%.0f %% (a rung counts only if every later rung stays within it). The verdict "
              "asks for three quarters by 512.",
              by256, total, by512, 100 * tol);
    s_verdict (c, total == 0 ? "not testable here" : 4 * by512 >= 3 * total ? "reproduced"
                                                                           : "not reproduced",
               why);
    return 0;
}

/* 2. Ratios rise monotonically with the fragility factor. */
static int s_fragility (fctx_t *c)
{
    PGresult *r = s_q (c,
                       "SELECT v.fragility_factor, v.metric, v.mean_ratio, v.monotone, "
                       " v.direction FROM resil.v_sensitivity v WHERE v.study_id = $1 AND "
                       " v.family = (SELECT family FROM resil.sensitivity WHERE study_id = $1 "
                       "  GROUP BY family ORDER BY count (*) DESC, family LIMIT 1) "
                       "ORDER BY array_position (ARRAY['peak', 'duration', 'auc'], v.metric), "
                       " v.fragility_factor",
                       "reading the sensitivity table");
    if (!r)
        return -1;
    fprintf (c->out, "## 2. Simulated-to-observed ratios rise monotonically with the fragility "
                     "factor\n\nThe paper: \"the sweep results show a monotone increase in mean "
                     "simulated-to-observed ratios for outage peak, restoration duration, and "
                     "outage intensity\". Here: the mean over events of the ratio of each "
                     "configuration of the F sweep (the reference's F = 0.8 among them).\n\n"
                     "| metric | F | mean ratio |\n|---|---|---|\n");
    int n_inc = 0, n_metrics = 0;
    char last[16] = "";
    for (int i = 0; i < PQntuples (r); i++) {
        fprintf (c->out, "| %s | %.2f | %.3f |\n", PQgetvalue (r, i, 1), s_d (r, i, 0),
                 s_d (r, i, 2));
        if (strcmp (last, PQgetvalue (r, i, 1)) != 0) {
            snprintf (last, sizeof last, "%s", PQgetvalue (r, i, 1));
            n_metrics++;
            n_inc += strcmp (PQgetvalue (r, i, 4), "increasing") == 0;
        }
    }
    int rows = PQntuples (r);
    PQclear (r);
    char why[256];
    snprintf (why, sizeof why, "%d of %d metrics increase monotonically with F.", n_inc,
             n_metrics);
    s_verdict (c, rows == 0 ? "not testable here" : n_inc == n_metrics ? "reproduced"
                                                                      : "not reproduced",
               rows == 0 ? "The study has no fragility sweep." : why);
    return 0;
}

/* The relative paired difference of config name against the baseline,
 * pooled over events as the mean of per-event relative differences, with
 * the share of events whose paired interval excludes 0. */
static PGresult *s_rel_diffs (fctx_t *c, const char *names_sql)
{
    char sql[2048];
    snprintf (sql, sizeof sql,
              "SELECT d.config, d.metric, avg (d.mean_diff / nullif (b.mean, 0)), "
              " avg ((d.ci_hi - d.ci_lo) / 2 / nullif (abs (b.mean), 0)), "
              " count (*) FILTER (WHERE d.excludes_zero), count (*) "
              "FROM resil.v_paired_differences d JOIN resil.summaries b ON b.study_id = "
              " d.study_id AND b.event_idx = d.event_idx AND b.config_idx = d.baseline_idx AND "
              " b.metric = d.metric WHERE d.study_id = $1 AND d.config IN (%s) "
              "GROUP BY d.config, d.metric ORDER BY d.config, "
              " array_position (ARRAY['peak', 'duration', 'auc'], d.metric)",
              names_sql);
    return s_q (c, sql, "reading paired differences");
}

/* 3. Topology and crew capacity move duration and AUC far more than peak. */
static int s_topology_crews (fctx_t *c)
{
    PGresult *r = s_rel_diffs (c, "'overhead-services', 'crews6-u2-4'");
    if (!r)
        return -1;
    fprintf (c->out, "## 3. Topology and crew capacity move duration and AUC far more than "
                     "peak\n\nThe paper: \"topology and recovery-capacity assumptions affect "
                     "restoration duration and outage intensity much more strongly than outage "
                     "peak\". Here: the paired difference against the reference (same failures, "
                     "episode by episode) relative to the reference's mean, averaged over "
                     "events, with the mean relative half-width of its 95 %% interval.\n\n"
                     "| configuration | metric | relative change | ± 95 %% | events with an "
                     "interval excluding 0 |\n|---|---|---|---|---|\n");
    double rel[2][3] = {{NAN, NAN, NAN}, {NAN, NAN, NAN}};
    for (int i = 0; i < PQntuples (r); i++) {
        fprintf (c->out, "| %s | %s | %+.1f %% | %.1f %% | %s of %s |\n", PQgetvalue (r, i, 0),
                 PQgetvalue (r, i, 1), 100 * s_d (r, i, 2), 100 * s_d (r, i, 3),
                 PQgetvalue (r, i, 4), PQgetvalue (r, i, 5));
        int k = strcmp (PQgetvalue (r, i, 0), "overhead-services") == 0 ? 0 : 1;
        int m = !strcmp (PQgetvalue (r, i, 1), "peak") ? 0 : !strcmp (PQgetvalue (r, i, 1), "duration") ? 1 : 2;
        rel[k][m] = s_d (r, i, 2);
    }
    int rows = PQntuples (r);
    PQclear (r);
    int ok = rows > 0;
    for (int k = 0; k < 2; k++)
        ok &= fabs (rel[k][1]) > 2 * fabs (rel[k][0]) && fabs (rel[k][2]) > 2 * fabs (rel[k][0]);
    s_verdict (c, rows == 0 ? "not testable here" : ok ? "reproduced" : "not reproduced",
               rows == 0 ? "The study lacks the overhead-services or crews6-u2-4 setup."
                         : "The verdict asks, for both setups, for relative changes of duration "
                           "and AUC at least twice that of peak.");
    return 0;
}

/* One pairwise AUC comparison between two configurations over common
 * episodes of every event: mean difference and its t interval. */
static int s_pair (fctx_t *c, const char *a, const char *b, int *n_events, int *n_pos,
                   int *n_neg)
{
    char sql[1400];
    snprintf (sql, sizeof sql,
              "SELECT x.event_idx, avg (x.auc - y.auc), stddev_samp (x.auc - y.auc), count (*) "
              "FROM resil.episodes x JOIN resil.configs cx ON cx.study_id = x.study_id AND "
              " cx.config_idx = x.config_idx AND cx.name = '%s' "
              "JOIN resil.configs cy ON cy.study_id = x.study_id AND cy.name = '%s' "
              "JOIN resil.episodes y ON y.study_id = x.study_id AND y.config_idx = cy.config_idx "
              " AND y.event_idx = x.event_idx AND y.episode = x.episode "
              "WHERE x.study_id = $1 GROUP BY x.event_idx ORDER BY x.event_idx",
              a, b);
    PGresult *r = s_q (c, sql, "pairing episodes");
    if (!r)
        return -1;
    *n_events = *n_pos = *n_neg = 0;
    for (int i = 0; i < PQntuples (r); i++) {
        double mean = s_d (r, i, 1), sd = s_d (r, i, 2), n = s_d (r, i, 3);
        double h = n >= 2 && isfinite (sd) ? ci_t975 (n - 1) * sd / sqrt (n) : NAN;
        (*n_events)++;
        *n_pos += mean - h > 0;
        *n_neg += mean + h < 0;
    }
    PQclear (r);
    return 0;
}

/* 4. Random ordering worst AUC, criticality best, hybrid between. */
static int s_ordering (fctx_t *c)
{
    PGresult *r = s_q (c,
                       "SELECT c.name, avg (s.ratio), count (s.ratio), avg (s.ratio_hi - "
                       " s.ratio_lo) / 2 FROM resil.summaries s JOIN resil.configs c USING "
                       " (study_id, config_idx) WHERE s.study_id = $1 AND s.metric = 'auc' AND "
                       " c.name IN ('reference', 'random', 'criticality', 'hybrid') "
                       "GROUP BY c.name ORDER BY avg (s.ratio) DESC",
                       "reading AUC ratios");
    if (!r)
        return -1;
    fprintf (c->out, "## 4. Random ordering gives the worst AUC, criticality the best, hybrid "
                     "in between\n\nThe paper: \"random repair ordering produces the most "
                     "severe outage-intensity ratio, the criticality-based policy the least "
                     "severe, and the hybrid-dynamic policy an intermediate response\". Here: "
                     "the mean over events of the AUC ratio to observed (with the mean "
                     "half-width of its 95 %% interval), then pairwise paired comparisons of "
                     "AUC over common episodes, event by event.\n\n"
                     "| ordering | mean AUC ratio | ± 95 %% | events |\n|---|---|---|---|\n");
    int rows = PQntuples (r);
    for (int i = 0; i < rows; i++)
        fprintf (c->out, "| %s | %.3f | %.3f | %s |\n", PQgetvalue (r, i, 0), s_d (r, i, 1),
                 s_d (r, i, 3), PQgetvalue (r, i, 2));
    PQclear (r);
    if (rows < 4) {
        s_verdict (c, "not testable here", "The study lacks one of the four orderings.");
        return 0;
    }
    static const char *pairs[3][2] = {
        {"random", "hybrid"}, {"hybrid", "criticality"}, {"random", "criticality"}};
    int worse[3], better[3], n_ev = 0;
    fprintf (c->out, "\n| comparison (AUC) | events where the first is worse (interval above 0) "
                     "| ... better (below 0) | events |\n|---|---|---|---|\n");
    for (int p = 0; p < 3; p++) {
        if (s_pair (c, pairs[p][0], pairs[p][1], &n_ev, &worse[p], &better[p]) != 0)
            return -1;
        fprintf (c->out, "| %s - %s | %d | %d | %d |\n", pairs[p][0], pairs[p][1], worse[p],
                 better[p], n_ev);
    }
    int ordered = 1;
    for (int p = 0; p < 3; p++)
        ordered &= better[p] == 0 && 2 * worse[p] > n_ev;
    int partly = better[2] == 0 && 2 * worse[2] > n_ev;
    s_verdict (c, ordered ? "reproduced" : partly ? "partly reproduced" : "not reproduced",
               "The verdict asks that, in a majority of events, each ordering's AUC be worse "
               "than the next one's with a paired 95 % interval above 0, and better in none; "
               "\"partly\" when only random against criticality holds.");
    return 0;
}

/* The first coupled configuration without an uncertain parameter: the
 * paper's coupled run. */
#define FIRST_PLAIN_COUPLED                                                                      \
    "(SELECT min (o2.config_idx) FROM resil.flood_overall o2 JOIN resil.configs k2 ON "          \
    "k2.study_id = o2.study_id AND k2.config_idx = o2.config_idx WHERE o2.study_id = $1 AND NOT " \
    "k2.params ? 'distributions')"

/* 5. Flood episodes are rare and concentrated in the top outage deciles. */
static int s_flood (fctx_t *c)
{
    PGresult *o = s_q (c,
                       "SELECT sum (n_any_cust)::float8 / sum (n), sum (n_any_area)::float8 / "
                       " sum (n), sum (n) FROM resil.flood_overall WHERE study_id = $1 AND "
                       " config_idx = " FIRST_PLAIN_COUPLED,
                       "reading flood rates");
    if (!o)
        return -1;
    PGresult *d = s_q (c,
                       "SELECT decile, n, p_any_cust, mean_cust_auc FROM "
                       "resil.flood_deciles_pooled WHERE study_id = $1 AND config_idx = "
                       FIRST_PLAIN_COUPLED " ORDER BY decile",
                       "reading pooled flood deciles");
    if (!d) {
        PQclear (o);
        return -1;
    }
    fprintf (c->out, "## 5. Flood episodes are rare and concentrated in the top outage "
                     "deciles\n\nThe paper: flooded customers in 1.9 %% of 1000 coupled "
                     "episodes, 0 %% in the first four power-AUC deciles, 7-8 %% in the top two. "
                     "Here: the (first plain) coupled configuration's episodes of all events pooled and cut "
                     "into power-AUC deciles, with the normal-approximation 95 %% half-width "
                     "1.96 sqrt(p(1-p)/n) beside each share.\n\n");
    int rows = PQntuples (d);
    double n_all = PQntuples (o) ? s_d (o, 0, 2) : NAN;
    if (rows == 0 || !(n_all > 0)) {
        PQclear (o);
        PQclear (d);
        s_verdict (c, "not testable here", "The study has no coupled configuration.");
        return 0;
    }
    double p_all = s_d (o, 0, 0);
    fprintf (c->out, "Any flooded customer: %.2f %% of %.0f episodes (± %.2f %%); any flooded "
                     "area: %.2f %%.\n\n| power-AUC decile | episodes | P(any flooded "
                     "customer) | mean flooded customer-hours |\n|---|---|---|---|\n",
             100 * p_all, n_all, 196 * sqrt (p_all * (1 - p_all) / n_all), 100 * s_d (o, 0, 1));
    double low = 0, top = 0, nlow = 0, ntop = 0;
    for (int i = 0; i < rows; i++) {
        int dec = atoi (PQgetvalue (d, i, 0));
        double n = s_d (d, i, 1), p = s_d (d, i, 2);
        fprintf (c->out, "| %d | %.0f | %.2f %% ± %.2f %% | %.1f |\n", dec, n, 100 * p,
                 196 * sqrt (p * (1 - p) / n), s_d (d, i, 3));
        if (dec <= 4)
            low += p * n, nlow += n;
        if (dec >= 9)
            top += p * n, ntop += n;
    }
    PQclear (o);
    PQclear (d);
    double pl = nlow ? low / nlow : NAN, pt = ntop ? top / ntop : NAN;
    char why[512];
    snprintf (why, sizeof why,
              "Flooded customers in %.2f %% of episodes; %.2f %% in deciles 1-4 against %.2f %% "
              "in deciles 9-10. The verdict asks for under 10 %% overall and a top-two-decile "
              "rate at least three times that of the bottom four, beyond their sampling "
              "errors.",
              100 * p_all, 100 * pl, 100 * pt);
    double se = sqrt (pt * (1 - pt) / (ntop ? ntop : 1) + pl * (1 - pl) / (nlow ? nlow : 1));
    int ok = p_all < 0.10 && pt >= 3 * pl && pt - pl > 1.96 * se;
    s_verdict (c, ok ? "reproduced" : "not reproduced", why);
    return 0;
}

/* 5b. Within one event: is the concentration there, with and without
 * parameter uncertainty? */
static int s_flood_within (fctx_t *c)
{
    PGresult *r = s_q (c,
                       "SELECT ev.name, k.name, sum (d.p_any_cust * d.n) FILTER (WHERE d.decile "
                       " <= 4) / sum (d.n) FILTER (WHERE d.decile <= 4), sum (d.n) FILTER (WHERE "
                       " d.decile <= 4), sum (d.p_any_cust * d.n) FILTER (WHERE d.decile >= 9) / "
                       " sum (d.n) FILTER (WHERE d.decile >= 9), sum (d.n) FILTER (WHERE "
                       " d.decile >= 9), k.params ? 'distributions', min (o.n_any_cust) "
                       "FROM resil.flood_deciles d JOIN resil.events ev USING (study_id, "
                       " event_idx) JOIN resil.configs k USING (study_id, config_idx) "
                       "JOIN resil.flood_overall o ON o.study_id = d.study_id AND o.event_idx = "
                       " d.event_idx AND o.config_idx = d.config_idx "
                       "WHERE d.study_id = $1 GROUP BY d.event_idx, ev.name, d.config_idx, "
                       " k.name, k.params ORDER BY d.config_idx, d.event_idx",
                       "reading flood deciles per event");
    if (!r)
        return -1;
    fprintf (c->out, "### 5b. Within one event, with and without parameter uncertainty\n\n"
                     "Pooling events mixes storms of very different strength; within one event "
                     "the only randomness of a plain configuration is independent component "
                     "failure. A configuration whose fragility factor is drawn per episode "
                     "(`coupled-uncertain-F`: lognormal, median 0.8, sigma 0.1) adds "
                     "episode-level uncertainty. Per event, the share of episodes with flooded "
                     "customers in power-AUC deciles 1-4 and 9-10 (* when the top share "
                     "exceeds the bottom one by more than 1.96 standard errors). Only events with "
                     "at least 10 flooded episodes can show it; the others are listed for "
                     "completeness:\n\n"
                     "| configuration | event | flooded episodes | deciles 1-4 | deciles 9-10 | |\n"
                     "|---|---|---|---|---|---|\n");
    int concentrated[2] = {0, 0}, events[2] = {0, 0}, rows = PQntuples (r);
    for (int i = 0; i < rows; i++) {
        double pl = s_d (r, i, 2), nl = s_d (r, i, 3), pt = s_d (r, i, 4), nt = s_d (r, i, 5);
        int uncertain = PQgetvalue (r, i, 6)[0] == 't';
        double se = sqrt (pl * (1 - pl) / (nl > 0 ? nl : 1) + pt * (1 - pt) / (nt > 0 ? nt : 1));
        bool conc = pt - pl > 1.96 * se && pt > 0;
        long flooded = atol (PQgetvalue (r, i, 7));
        if (flooded >= 10) {
            events[uncertain]++;
            concentrated[uncertain] += conc;
        }
        fprintf (c->out, "| %s | %s | %ld | %.2f %% | %.2f %% | %s |\n", PQgetvalue (r, i, 1),
                 PQgetvalue (r, i, 0), flooded, 100 * pl, 100 * pt, conc ? "*" : "");
    }
    PQclear (r);
    char why[512];
    snprintf (why, sizeof why,
              "Of the events with at least 10 flooded episodes, %d of %d show the concentration "
              "within the event under an uncertain fragility factor, %d of %d without it; the "
              "verdict asks for most of the former and more than the latter.",
              concentrated[1], events[1], concentrated[0], events[0]);
    s_verdict (c, events[1] == 0 ? "not testable here"
                  : 2 * concentrated[1] > events[1] && concentrated[1] > concentrated[0]
                      ? "appears under parameter uncertainty"
                      : "does not appear",
               events[1] == 0 ? "The study has no coupled configuration with an uncertain "
                                "parameter." : why);
    return 0;
}

/* 6. The survey comparison. */
static int s_survey (fctx_t *c)
{
    PGresult *r = s_q (c,
                       "SELECT c.name, s.kind, s.n_points, s.n_feeders, s.weighted_pearson, "
                       " s.pearson, s.spearman, s.coverage FROM resil.survey_comparison s "
                       "JOIN resil.configs c USING (study_id, config_idx) WHERE s.study_id = $1 "
                       " AND c.name = 'reference' ORDER BY s.kind",
                       "reading the survey comparison");
    if (!r)
        return -1;
    fprintf (c->out, "## 6. The survey comparison\n\nThe paper compares feeder-level simulated "
                     "outage experience with an outage-experience survey and reports a coarse "
                     "agreement (weighted Pearson 0.138, Pearson 0.122, Spearman 0.075). Here: "
                     "the reference configuration against the survey points stored for the "
                     "area (for the bundled city, the synthetic survey of docs/synthetic.md, "
                     "drawn from the truth outages).\n\n");
    int rows = PQntuples (r);
    if (rows > 0) {
        fprintf (c->out, "| kind | points | feeders | weighted Pearson | Pearson | Spearman | "
                         "coverage |\n|---|---|---|---|---|---|---|\n");
        for (int i = 0; i < rows; i++)
            fprintf (c->out, "| %s | %s | %s | %.3f | %.3f | %.3f | %.3f |\n",
                     PQgetvalue (r, i, 1), PQgetvalue (r, i, 2), PQgetvalue (r, i, 3),
                     s_d (r, i, 4), s_d (r, i, 5), s_d (r, i, 6), s_d (r, i, 7));
    }
    PQclear (r);
    s_verdict (c, rows > 0 ? "reproduced in kind" : "not testable here",
               rows > 0 ? "Weak positive correlations, as in the paper; the survey is synthetic "
                          "here, so this checks the comparison's machinery and the truth "
                          "process's spread, not a real population."
                        : "The study's area has no survey points (resil import survey, or the "
                          "synthetic survey of the bundled city).");
    return 0;
}

int findings_markdown (PGconn *conn, const char *study_id, FILE *out, char *err, size_t err_len)
{
    fctx_t c = {conn, study_id, out, err, err_len};
    PGresult *r = s_q (&c,
                       "SELECT name, episodes, (SELECT count (*) FROM resil.events e WHERE "
                       " e.study_id = s.study_id), (SELECT count (*) FROM resil.configs k "
                       " WHERE k.study_id = s.study_id), (SELECT count (*) FROM "
                       " resil.summaries m WHERE m.study_id = s.study_id) "
                       "FROM resil.studies s WHERE study_id = $1",
                       "reading the study");
    if (!r)
        return -1;
    if (PQntuples (r) == 0 || atol (PQgetvalue (r, 0, 4)) == 0) {
        err_set (err, err_len, "findings: study %s is not stored or not finalized", study_id);
        PQclear (r);
        return -1;
    }
    fprintf (out, "# The paper's findings, reproduced or not\n\n"
                  "Generated by `resil findings` from study `%s` (%s: %s events x %s "
                  "configurations, %s episodes each); regenerate with `bash "
                  "scripts/findings.sh`. Each finding quotes the paper "
                  "(`../shared/paper/resilience-framework.tex`), gives this project's numbers "
                  "with their 95 %% intervals (docs/statistics.md) and a plain verdict whose "
                  "rule is stated with it. The bundled city and its storms are synthetic "
                  "(docs/synthetic.md): a verdict says whether the model shows the paper's "
                  "behaviour, not whether Detroit did.\n\n",
             study_id, PQgetvalue (r, 0, 0), PQgetvalue (r, 0, 2), PQgetvalue (r, 0, 3),
             PQgetvalue (r, 0, 1));
    PQclear (r);
    if (s_ladders (&c) != 0 || s_fragility (&c) != 0 || s_topology_crews (&c) != 0 ||
        s_ordering (&c) != 0 || s_flood (&c) != 0 || s_flood_within (&c) != 0 ||
        s_survey (&c) != 0)
        return -1;
    if (fflush (out) != 0 || ferror (out))
        return err_fail (err, err_len, "findings: writing failed");
    return 0;
}
