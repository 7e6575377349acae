/*
 * stats.c - summary statistics of MODEL.md section 8 (see stats.h).
 *
 * The percentile definition must match PostgreSQL percentile_cont exactly,
 * because analysts recompute summaries from resil.episodes in SQL and the
 * end-to-end tests compare the two; the interpolation is therefore written
 * in PostgreSQL's own form (lo + (hi - lo) * fraction).
 */
#include "stats.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *stats_metric_name (int metric)
{
    static const char *names[STATS_N_METRICS] = {"peak", "duration", "auc"};
    return metric >= 0 && metric < STATS_N_METRICS ? names[metric] : NULL;
}

double stats_quantile_sorted (const double *sorted, size_t n, double q)
{
    if (n == 0 || !sorted)
        return NAN;
    if (q <= 0)
        return sorted[0];
    if (q >= 1)
        return sorted[n - 1];
    double h = q * (double) (n - 1);
    double lo_f = floor (h);
    size_t lo = (size_t) lo_f;
    size_t hi = lo + 1 < n ? lo + 1 : lo;
    double frac = h - lo_f;
    if (frac == 0 || hi == lo)
        return sorted[lo];
    return sorted[lo] + (sorted[hi] - sorted[lo]) * frac;
}

static int s_cmp_double (const void *a, const void *b)
{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

int stats_summarise (const double *x, size_t n, double *scratch, stats_summary_t *out)
{
    if (!out)
        return -1;
    memset (out, 0, sizeof *out);
    if (n == 0) {
        out->mean = out->sd = out->p05 = out->p50 = out->p95 = NAN;
        return 0;
    }
    if (!x || !scratch)
        return -1;
    /* Two-pass mean and variance: the episode values can be large
     * (customer-hours) with a small spread, where a one-pass sum of squares
     * loses digits. */
    double sum = 0;
    for (size_t i = 0; i < n; i++)
        sum += x[i];
    double mean = sum / (double) n;
    double ss = 0, comp = 0;
    for (size_t i = 0; i < n; i++) {
        double d = x[i] - mean;
        ss += d * d;
        comp += d;
    }
    out->n = (uint32_t) n;
    out->mean = mean;
    out->sd = n >= 2 ? sqrt ((ss - comp * comp / (double) n) / (double) (n - 1)) : NAN;
    memcpy (scratch, x, n * sizeof *x);
    qsort (scratch, n, sizeof *scratch, s_cmp_double);
    out->p05 = stats_quantile_sorted (scratch, n, 0.05);
    out->p50 = stats_quantile_sorted (scratch, n, 0.50);
    out->p95 = stats_quantile_sorted (scratch, n, 0.95);
    return 0;
}

void stats_compare (const stats_summary_t *s, double observed, stats_compare_t *out)
{
    memset (out, 0, sizeof *out);
    out->ratio = NAN;
    if (!s || s->n == 0 || !isfinite (observed))
        return;
    out->strict_hit = observed >= s->p05 && observed <= s->p95;
    if (observed != 0) {
        out->has_ratio = true;
        out->ratio = s->mean / observed;
        out->pragmatic_hit = out->ratio >= 0.5 && out->ratio <= 2.0;
    }
}

void stats_observed_metrics (const uint32_t *o, size_t n,
                             double *peak, double *duration, double *auc)
{
    double pk = 0, sum = 0;
    size_t first = 0, last = 0;
    bool any = false;
    for (size_t h = 0; o && h < n; h++) {
        if (o[h] > pk)
            pk = o[h];
        sum += o[h];
        if (o[h] > 0) {
            if (!any)
                first = h;
            last = h;
            any = true;
        }
    }
    if (peak)
        *peak = pk;
    if (auc)
        *auc = sum;
    if (duration)
        *duration = any ? (double) (last + 1 - first) : 0.0;
}

bool stats_wind_typed (const float *gust, uint32_t n_hours, uint32_t n_patches,
                       double *scratch)
{
    if (!gust || !scratch || n_patches == 0)
        return false;
    uint32_t strong_hours = 0;
    for (uint32_t h = 0; h < n_hours; h++) {
        for (uint32_t p = 0; p < n_patches; p++)
            scratch[p] = gust[(size_t) h * n_patches + p];
        qsort (scratch, n_patches, sizeof *scratch, s_cmp_double);
        double p95 = stats_quantile_sorted (scratch, n_patches, 0.95);
        double mx = scratch[n_patches - 1];
        if (p95 >= 17.0 || mx >= 22.0)
            strong_hours++;
    }
    return strong_hours >= 2;
}

size_t stats_ladder_rungs (uint32_t total, uint32_t *rungs)
{
    static const uint32_t fixed[] = {32, 64, 128, 256, 512, 1000};
    size_t k = 0;
    if (total == 0)
        return 0;
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++)
        if (fixed[i] < total)
            rungs[k++] = fixed[i];
    rungs[k++] = total;
    return k;
}

bool stats_within (double v, double full, double scale, double tol)
{
    if (full != 0)
        return fabs (v - full) <= tol * fabs (full);
    return fabs (v) <= tol * fabs (scale);
}

int stats_stable_from (const stats_summary_t (*ladder)[STATS_N_METRICS], size_t n_rungs,
                       double tol)
{
    if (!ladder || n_rungs == 0)
        return -1;
    const stats_summary_t *full = ladder[n_rungs - 1];
    /* Walk back from the full count: the answer is the rung just after the
     * last one that strays outside the tolerance. */
    size_t from = n_rungs - 1;
    for (size_t i = n_rungs; i-- > 0;) {
        bool ok = true;
        for (int m = 0; m < STATS_N_METRICS && ok; m++) {
            const stats_summary_t *r = &ladder[i][m];
            double scale = full[m].mean;
            ok = stats_within (r->mean, full[m].mean, scale, tol) &&
                 stats_within (r->p05, full[m].p05, scale, tol) &&
                 stats_within (r->p95, full[m].p95, scale, tol);
        }
        if (!ok)
            break;
        from = i;
    }
    return (int) from;
}

int stats_direction (const double *y, size_t n)
{
    bool up = false, down = false;
    for (size_t i = 0; i < n; i++)
        if (isnan (y[i]))
            return 2;
    for (size_t i = 1; i < n; i++) {
        if (y[i] > y[i - 1])
            up = true;
        else if (y[i] < y[i - 1])
            down = true;
    }
    if (up && down)
        return 2;
    return up ? 1 : down ? -1 : 0;
}
