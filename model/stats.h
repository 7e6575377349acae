/*
 * stats.h - the summary statistics of MODEL.md section 8, in pure C so that
 * the collector computes them once and tests can check them by hand: sample
 * moments, percentiles with PostgreSQL percentile_cont's definition, the
 * comparison to an observed value, the convergence ladder with its
 * stabilisation point, monotonicity for the sensitivity sweep, and the
 * observed-trajectory metrics and wind typing of an event.
 *
 * Nothing here allocates except stats_summarise's caller-provided scratch;
 * no function keeps state.
 */
#ifndef RESIL_STATS_H
#define RESIL_STATS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* The three episode metrics, in the order used by every table. */
enum { STATS_PEAK = 0, STATS_DURATION = 1, STATS_AUC = 2, STATS_N_METRICS = 3 };

/* "peak", "duration", "auc"; NULL when out of range. */
const char *stats_metric_name (int metric);

typedef struct {
    uint32_t n;
    double mean;
    double sd;   /* sample sd (n - 1); NAN when n < 2, stored as SQL NULL */
    double p05, p50, p95;
} stats_summary_t;

/* Quantile q in [0, 1] of n >= 1 ascending values by linear interpolation
 * between order statistics at h = (n - 1) q, computed as
 * lo + (hi - lo) * (h - floor h): the definition of PostgreSQL
 * percentile_cont and numpy's default method. NAN when n == 0. */
double stats_quantile_sorted (const double *sorted, size_t n, double q);

/* Summarises x[0..n-1] (unchanged). scratch must hold n doubles; it is used
 * to sort a copy. n == 0 gives n = 0 and NAN everywhere; returns 0, or -1
 * when x or scratch is NULL with n > 0. */
int stats_summarise (const double *x, size_t n, double *scratch, stats_summary_t *out);

/* How a simulated summary compares to an observed value (MODEL.md 8).
 * ratio = mean / observed, NAN (stored as SQL NULL) when observed is 0
 * because R is undefined then; pragmatic_hit is only meaningful when
 * has_ratio is true. strict_hit: observed within [p05, p95], inclusive. */
typedef struct {
    bool has_ratio;
    double ratio;
    bool strict_hit;
    bool pragmatic_hit;   /* 0.5 <= ratio <= 2 */
} stats_compare_t;

void stats_compare (const stats_summary_t *s, double observed, stats_compare_t *out);

/* Metrics of an observed hourly series o[0..n-1], read as a step function
 * holding o[h] on [h, h + 1): peak = max o[h]; AUC = sum o[h] (customer-
 * hours, the exact integral of that step function); duration = (last hour
 * with o > 0) + 1 - (first hour with o > 0), that is the hours from the
 * start of the first interrupted hour to the end of the last one, and 0 when
 * every value is 0 or n == 0. The simulator's trajectory is sampled at hour
 * marks instead, so the two durations are comparable to within an hour. */
void stats_observed_metrics (const uint32_t *o, size_t n,
                             double *peak, double *duration, double *auc);

/* Wind typing of an event (MODEL.md 2): true when in at least 2 hours the
 * spatial p95 of the patch gusts is >= 17 m/s or their max is >= 22 m/s.
 * gust is [h * n_patches + p]. scratch holds n_patches doubles. */
bool stats_wind_typed (const float *gust, uint32_t n_hours, uint32_t n_patches,
                       double *scratch);

/* ---- Convergence ladder ---------------------------------------------- */

#define STATS_LADDER_MAX 7

/* The rungs for a total of n episodes: each of 32, 64, 128, 256, 512, 1000
 * that is < total, then total itself. Writes them ascending to rungs (room
 * for STATS_LADDER_MAX) and returns how many; 0 when total is 0. */
size_t stats_ladder_rungs (uint32_t total, uint32_t *rungs);

/* Whether a rung value v is within the relative tolerance tol of the
 * full-count value full: |v - full| <= tol * |full|. A full value of 0 has
 * no relative scale, so then the metric's full-count mean (scale) is used:
 * |v| <= tol * |scale|, which asks for exactly 0 when the mean is 0 too
 * (every episode was 0). */
bool stats_within (double v, double full, double scale, double tol);

/* Stabilisation point: the smallest rung r such that for every rung from r
 * on, the mean, p05 and p95 of every metric are within tol of the last
 * (full-count) rung's values, by stats_within with that metric's
 * full-count mean as the zero scale. ladder[i][m] is rung i, metric m.
 * Returns the rung index, or -1 when n_rungs is 0. The last rung always
 * qualifies, so a study with enough rungs to compare reports the earliest
 * one from which it stayed put. */
int stats_stable_from (const stats_summary_t (*ladder)[STATS_N_METRICS], size_t n_rungs,
                       double tol);

/* ---- Sensitivity ------------------------------------------------------ */

/* Direction of a sequence y[0..n-1] (ordered by ascending F): 1 when non-
 * decreasing and not constant, -1 when non-increasing and not constant, 0
 * when constant (including n < 2), 2 when neither (not monotone). NAN
 * values make it 2 too: a missing ratio cannot support a monotone claim. */
int stats_direction (const double *y, size_t n);

#endif
