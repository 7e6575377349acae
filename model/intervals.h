/*
 * intervals.h - the uncertainty of a study's summaries (issue 13): 95 %
 * confidence intervals for a mean (Student t) and for a quantile
 * (distribution-free, from order statistics and the binomial law), the
 * bootstrap share of resamples in which a hit decision holds, and paired
 * differences between two configurations that share their episodes'
 * random numbers, beside the unpaired (Welch) interval they improve on.
 *
 * Everything is a pure function of its inputs: the bootstrap draws from a
 * stream seeded by the caller, so finalize gives the same bytes for any
 * number of workers. docs/statistics.md states each formula and why.
 */
#ifndef RESIL_INTERVALS_H
#define RESIL_INTERVALS_H

#include "stats.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* The 0.975 quantile of Student's t with df > 0 degrees of freedom
 * (exact table to df 30, linear in 1/df between its entries, a
 * Cornish-Fisher expansion above; within 1e-5 of the exact value). */
double ci_t975 (double df);

/* The 95 % t interval of the mean of summary s: mean -/+ t975(n - 1) sd /
 * sqrt(n). NAN bounds when n < 2. */
void ci_mean (const stats_summary_t *s, double *lo, double *hi);

/* The distribution-free 95 % interval of the q-quantile of n ascending
 * values: [x_(l), x_(u)] (1-based order statistics) with l the largest and
 * u the smallest index such that P(B < l) <= 0.025 and P(B < u) >= 0.975,
 * B ~ Binomial(n, q); its coverage is at least 95 % whatever the
 * distribution. A bound no order statistic gives at 95 % (too few values in
 * that tail: p05 of fewer than 72 values has no lower one) is NAN. */
void ci_quantile (const double *sorted, size_t n, double q, double *lo, double *hi);

/* Bootstrap shares of the hit decisions of MODEL.md section 8 for values
 * x[0..n-1] against observed: of B resamples (with replacement, n each,
 * drawn from a stream seeded with seed), the share whose p05..p95 holds
 * observed (*strict) and the share whose mean / observed lies in [0.5, 2]
 * (*pragmatic, NAN when observed is 0). scratch holds n doubles. 0, or -1
 * when n is 0 or an argument is NULL. */
int ci_hit_shares (const double *x, size_t n, double observed, uint64_t seed, uint32_t B,
                   double *scratch, double *strict, double *pragmatic);

/* A paired difference: d_i = x_i - base_i over n pairs of episodes with the
 * same index (common random numbers). */
typedef struct {
    uint32_t n;
    double mean, sd;            /* of d; mean equals mean(x) - mean(base) */
    double lo, hi;              /* 95 % t interval of the mean difference */
    double unpaired_lo, unpaired_hi; /* 95 % Welch interval from the two samples alone */
} ci_paired_t;

/* Fills out from the n pairs (x[i], base[i]); n >= 2 gives finite bounds
 * when the differences vary (a constant difference has lo == hi). 0, or -1
 * for NULL arguments. */
int ci_paired (const double *x, const double *base, size_t n, ci_paired_t *out);

/* Adaptive stopping (study.h stopping_t): the relative half-width of the
 * 95 % t interval of the mean of s, t(0.975, n-1) sd / sqrt(n) / |mean|: 0
 * when every value is equal, infinite when the mean is 0 but the values
 * vary, or n < 2. */
double ci_rel_half_width (const stats_summary_t *s);

/* Whether the cell whose first n episodes summarise to s[STATS_N_METRICS]
 * meets the target for every metric in mask (bit m for metric m). */
bool ci_precise_enough (const stats_summary_t s[STATS_N_METRICS], unsigned mask, double target);

/* The rung after n of a cell stopping from min up to max: 2 n, or max when
 * that reaches it; max when n is already max. */
uint32_t ci_next_rung (uint32_t n, uint32_t min, uint32_t max);

#endif
