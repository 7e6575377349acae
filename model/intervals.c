/*
 * intervals.c - confidence intervals, bootstrap hit shares and paired
 * differences (intervals.h).
 */
#include "intervals.h"
#include "rng.h"

#include <math.h>
#include <string.h>

/* t_{0.975, df} for df = 1..30 (Abramowitz & Stegun table 26.10 / any
 * statistics library to six digits). */
static const double s_t975[31] = {
    NAN,       12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912, 2.364624,
    2.306004,  2.262157,  2.228139, 2.200985, 2.178813, 2.160369, 2.144787, 2.131450,
    2.119905,  2.109816,  2.100922, 2.093024, 2.085963, 2.079614, 2.073873, 2.068658,
    2.063899,  2.059539,  2.055529, 2.051831, 2.048407, 2.045230, 2.042272};

double ci_t975 (double df)
{
    if (!(df > 0))
        return NAN;
    if (df <= 30) {
        if (df <= 1)
            return s_t975[1]; /* never below 1 here: n >= 2, Welch's df >= n - 1 */
        int k = (int) floor (df);
        if ((double) k == df)
            return s_t975[k];
        /* Linear in 1/df between the neighbouring entries. */
        double a = 1.0 / k, b = 1.0 / (k + 1), t = (1.0 / df - b) / (a - b);
        return s_t975[k + 1] + t * (s_t975[k] - s_t975[k + 1]);
    }
    /* Cornish-Fisher expansion of the t quantile in powers of 1/df. */
    const double z = 1.959963984540054;
    double z2 = z * z, z3 = z2 * z, z5 = z3 * z2, z7 = z5 * z2, z9 = z7 * z2;
    double v = df;
    return z + (z3 + z) / (4 * v) + (5 * z5 + 16 * z3 + 3 * z) / (96 * v * v)
           + (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * v * v * v)
           + (79 * z9 + 776 * z7 + 1482 * z5 - 1920 * z3 - 945 * z) / (92160 * v * v * v * v);
}

void ci_mean (const stats_summary_t *s, double *lo, double *hi)
{
    *lo = *hi = NAN;
    if (!s || s->n < 2 || !isfinite (s->sd))
        return;
    double h = ci_t975 ((double) (s->n - 1)) * s->sd / sqrt ((double) s->n);
    *lo = s->mean - h;
    *hi = s->mean + h;
}

void ci_quantile (const double *sorted, size_t n, double q, double *lo, double *hi)
{
    *lo = *hi = NAN;
    if (!sorted || n == 0 || !(q > 0 && q < 1))
        return;
    /* P(B < j) for j = 0..n+1 accumulated from the binomial pmf in logs
     * (no underflow for large n): the largest j with P(B < j) <= 0.025 is
     * l, the smallest with P(B < j) >= 0.975 is u. */
    double lq = log (q), lp = log1p (-q), cdf = 0;
    double ln_nf = lgamma ((double) n + 1);
    size_t l = 0, u = 0;
    for (size_t j = 0; j <= n; j++) {
        /* cdf = P(B < j) here. */
        if (cdf <= 0.025)
            l = j;
        if (cdf >= 0.975) {
            u = j;
            break;
        }
        cdf += exp (ln_nf - lgamma ((double) j + 1) - lgamma ((double) (n - j) + 1)
                    + (double) j * lq + (double) (n - j) * lp);
    }
    if (u == 0 && cdf >= 0.975 - 1e-12)
        u = n + 1;
    if (l >= 1)
        *lo = sorted[l - 1];
    if (u >= 1 && u <= n)
        *hi = sorted[u - 1];
}

/* The k-th smallest (0-based) of a[0..n-1], reordering a (Hoare's
 * selection with the median of three as pivot). */
static double s_select (double *a, size_t n, size_t k)
{
    size_t lo = 0, hi = n - 1;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        double p = a[mid];
        if ((a[lo] <= p && p <= a[hi]) || (a[hi] <= p && p <= a[lo]))
            ;
        else if ((p <= a[lo] && a[lo] <= a[hi]) || (a[hi] <= a[lo] && a[lo] <= p))
            p = a[lo];
        else
            p = a[hi];
        size_t i = lo, j = hi;
        while (i <= j) {
            while (a[i] < p)
                i++;
            while (a[j] > p)
                j--;
            if (i <= j) {
                double t = a[i];
                a[i] = a[j];
                a[j] = t;
                i++;
                if (j == 0)
                    break;
                j--;
            }
        }
        if (k <= j)
            hi = j;
        else if (k >= i)
            lo = i;
        else
            return a[k];
    }
    return a[k];
}

/* stats_quantile_sorted's value (PostgreSQL percentile_cont) of a[0..n-1]
 * without sorting it all: the two order statistics around h. */
static double s_quantile_select (double *a, size_t n, double q)
{
    double h = q * (double) (n - 1), lo_f = floor (h);
    size_t lo = (size_t) lo_f;
    double v = s_select (a, n, lo);
    if (h == lo_f || lo + 1 >= n)
        return v;
    /* After selection everything above position lo is >= v: the next
     * order statistic is their minimum. */
    double next = a[lo + 1];
    for (size_t i = lo + 2; i < n; i++)
        if (a[i] < next)
            next = a[i];
    return v + (next - v) * (h - lo_f);
}

int ci_hit_shares (const double *x, size_t n, double observed, uint64_t seed, uint32_t B,
                   double *scratch, double *strict, double *pragmatic)
{
    if (!x || !scratch || !strict || !pragmatic || n == 0 || B == 0 || n > UINT32_MAX)
        return -1;
    rng_t r;
    rng_seed64 (&r, seed);
    uint32_t n_strict = 0, n_prag = 0;
    for (uint32_t b = 0; b < B; b++) {
        double sum = 0;
        for (size_t i = 0; i < n; i++) {
            double v = x[rng_below (&r, (uint32_t) n)];
            scratch[i] = v;
            sum += v;
        }
        double mean = sum / (double) n;
        double p05 = s_quantile_select (scratch, n, 0.05);
        double p95 = s_quantile_select (scratch, n, 0.95);
        n_strict += observed >= p05 && observed <= p95;
        if (observed != 0) {
            double ratio = mean / observed;
            n_prag += ratio >= 0.5 && ratio <= 2.0;
        }
    }
    *strict = (double) n_strict / B;
    *pragmatic = observed != 0 ? (double) n_prag / B : NAN;
    return 0;
}

/* Mean and sample sd of a[0..n-1], two passes. */
static void s_moments (const double *a, size_t n, double *mean, double *sd)
{
    double sum = 0, ss = 0;
    for (size_t i = 0; i < n; i++)
        sum += a[i];
    *mean = n ? sum / (double) n : NAN;
    for (size_t i = 0; i < n; i++)
        ss += (a[i] - *mean) * (a[i] - *mean);
    *sd = n >= 2 ? sqrt (ss / (double) (n - 1)) : NAN;
}

int ci_paired (const double *x, const double *base, size_t n, ci_paired_t *out)
{
    if (!x || !base || !out)
        return -1;
    memset (out, 0, sizeof *out);
    out->n = (uint32_t) n;
    out->lo = out->hi = out->unpaired_lo = out->unpaired_hi = NAN;
    double sum = 0;
    for (size_t i = 0; i < n; i++)
        sum += x[i] - base[i];
    out->mean = n ? sum / (double) n : NAN;
    double ss = 0;
    for (size_t i = 0; i < n; i++) {
        double d = x[i] - base[i] - out->mean;
        ss += d * d;
    }
    out->sd = n >= 2 ? sqrt (ss / (double) (n - 1)) : NAN;
    if (n < 2)
        return 0;
    double h = ci_t975 ((double) (n - 1)) * out->sd / sqrt ((double) n);
    out->lo = out->mean - h;
    out->hi = out->mean + h;
    /* Welch: the two samples as if independent. */
    double mx, sx, mb, sb;
    s_moments (x, n, &mx, &sx);
    s_moments (base, n, &mb, &sb);
    double vx = sx * sx / (double) n, vb = sb * sb / (double) n, v = vx + vb;
    if (v > 0) {
        double df = v * v / (vx * vx / (double) (n - 1) + vb * vb / (double) (n - 1));
        double hw = ci_t975 (df) * sqrt (v);
        out->unpaired_lo = (mx - mb) - hw;
        out->unpaired_hi = (mx - mb) + hw;
    } else
        out->unpaired_lo = out->unpaired_hi = mx - mb;
    return 0;
}

double ci_rel_half_width (const stats_summary_t *s)
{
    if (!s || s->n < 2 || !isfinite (s->sd))
        return INFINITY;
    if (s->sd == 0)
        return 0;
    if (s->mean == 0)
        return INFINITY;
    return ci_t975 ((double) (s->n - 1)) * s->sd / sqrt ((double) s->n) / fabs (s->mean);
}

bool ci_precise_enough (const stats_summary_t s[STATS_N_METRICS], unsigned mask, double target)
{
    for (int m = 0; m < STATS_N_METRICS; m++)
        if ((mask & (1u << m)) && !(ci_rel_half_width (&s[m]) <= target))
            return false;
    return true;
}

uint32_t ci_next_rung (uint32_t n, uint32_t min, uint32_t max)
{
    if (n < min)
        return min < max ? min : max;
    uint64_t next = 2 * (uint64_t) n;
    return next >= max ? max : (uint32_t) next;
}
