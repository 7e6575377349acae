/*
 * test_intervals.c - model/intervals.c: the t quantile against published
 * values, the median interval against its tabulated order statistics, and
 * coverage by simulation on distributions with a known answer (normal and
 * exponential): about 95 % of intervals hold the true mean or quantile,
 * within three binomial standard errors of the number of replications.
 * Paired differences equal the difference of means and, on pairs sharing
 * their noise, are narrower than the unpaired interval.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "intervals.h"
#include "rng.h"

#include <math.h>
#include <stdlib.h>

static int s_cmp (const void *a, const void *b)
{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

static void test_t975 (void **state)
{
    (void) state;
    /* R: qt(0.975, df) */
    static const struct { double df, t; } ref[] = {
        {1, 12.706205}, {5, 2.570582}, {30, 2.042272}, {31, 2.039513}, {40, 2.021075},
        {60, 2.000298}, {120, 1.979930}, {999, 1.962341}, {1e6, 1.959966}};
    for (size_t i = 0; i < sizeof ref / sizeof ref[0]; i++)
        if (fabs (ci_t975 (ref[i].df) - ref[i].t) > 2e-5)
            fail_msg ("t975(%g) = %.7f, want %.6f", ref[i].df, ci_t975 (ref[i].df), ref[i].t);
    /* Between table entries: between its neighbours (qt(.975, 7.5) = 2.3338). */
    assert_true (fabs (ci_t975 (7.5) - 2.3338) < 2e-3);
    assert_true (isnan (ci_t975 (0)));
}

static void test_median_table (void **state)
{
    (void) state;
    /* n = 100: the 95 % interval of the median is [x_(40), x_(61)]. */
    double x[100];
    for (int i = 0; i < 100; i++)
        x[i] = i + 1; /* x_(k) = k */
    double lo, hi;
    ci_quantile (x, 100, 0.5, &lo, &hi);
    assert_true (lo == 40 && hi == 61);
    /* p05 of 50 values has no lower order statistic at 95 % (0.95^50 > 0.025). */
    ci_quantile (x, 50, 0.05, &lo, &hi);
    assert_true (isnan (lo) && isfinite (hi));
}

/* Coverage of the mean and quantile intervals over reps samples of n. */
static void s_coverage (int exponential, size_t n, int reps, double *c_mean, double *c_p05,
                        double *c_p95)
{
    double *x = malloc (n * sizeof *x), *s = malloc (n * sizeof *s);
    assert_non_null (x);
    assert_non_null (s);
    /* True values: normal(10, 2): mean 10, p05/p95 10 -/+ 1.644854 * 2;
     * exponential(1): mean 1, p05 = -ln 0.95, p95 = -ln 0.05. */
    double mu = exponential ? 1.0 : 10.0;
    double q05 = exponential ? -log (0.95) : 10.0 - 2 * 1.6448536269514722;
    double q95 = exponential ? -log (0.05) : 10.0 + 2 * 1.6448536269514722;
    int in_mean = 0, in_p05 = 0, in_p95 = 0;
    rng_t r;
    rng_seed64 (&r, 0xC0FFEEu + (uint64_t) n + (uint64_t) exponential);
    for (int k = 0; k < reps; k++) {
        for (size_t i = 0; i < n; i++)
            x[i] = exponential ? -log (rng_uniform (&r)) : 10.0 + 2.0 * rng_normal (&r);
        stats_summary_t sum;
        assert_int_equal (stats_summarise (x, n, s, &sum), 0);
        double lo, hi;
        ci_mean (&sum, &lo, &hi);
        in_mean += lo <= mu && mu <= hi;
        qsort (s, n, sizeof *s, s_cmp);
        ci_quantile (s, n, 0.05, &lo, &hi);
        in_p05 += lo <= q05 && q05 <= hi;
        ci_quantile (s, n, 0.95, &lo, &hi);
        in_p95 += lo <= q95 && q95 <= hi;
    }
    *c_mean = (double) in_mean / reps;
    *c_p05 = (double) in_p05 / reps;
    *c_p95 = (double) in_p95 / reps;
    free (x);
    free (s);
}

static void test_coverage (void **state)
{
    (void) state;
    const int reps = 4000;
    const double se = sqrt (0.95 * 0.05 / reps), tol = 3 * se; /* 0.0103 */
    double cm, c5, c95;
    /* Normal samples of 30: the t interval is exact. */
    s_coverage (0, 30, reps, &cm, &c5, &c95);
    print_message ("normal n=30: mean %.4f\n", cm);
    assert_true (fabs (cm - 0.95) <= tol);
    /* Exponential samples of 1000, as a study's cell: the mean interval by
     * the central limit theorem; the order-statistic intervals hold at
     * least 95 % (discrete, so up to about 96 %). */
    s_coverage (1, 1000, reps, &cm, &c5, &c95);
    print_message ("exponential n=1000: mean %.4f p05 %.4f p95 %.4f\n", cm, c5, c95);
    assert_true (fabs (cm - 0.95) <= tol);
    assert_true (c5 >= 0.95 - tol && c5 <= 0.975);
    assert_true (c95 >= 0.95 - tol && c95 <= 0.975);
}

static void test_hit_shares (void **state)
{
    (void) state;
    enum { N = 500 };
    double x[N], s[N];
    rng_t r;
    rng_seed64 (&r, 42);
    for (int i = 0; i < N; i++)
        x[i] = 100.0 * -log (rng_uniform (&r)); /* mean about 100 */
    double st1, pr1, st2, pr2;
    assert_int_equal (ci_hit_shares (x, N, 100.0, 7, 400, s, &st1, &pr1), 0);
    assert_int_equal (ci_hit_shares (x, N, 100.0, 7, 400, s, &st2, &pr2), 0);
    assert_true (st1 == st2 && pr1 == pr2); /* seeded: the same shares */
    assert_true (st1 == 1.0 && pr1 == 1.0); /* observed at the mean: always a hit */
    /* Observed at the ratio 0.5 boundary: about half the resamples hit. */
    double mean = 0;
    for (int i = 0; i < N; i++)
        mean += x[i] / N;
    assert_int_equal (ci_hit_shares (x, N, 2.0 * mean, 7, 2000, s, &st1, &pr1), 0);
    assert_true (fabs (pr1 - 0.5) < 0.05);
    assert_int_equal (ci_hit_shares (x, N, 0.0, 7, 10, s, &st1, &pr1), 0);
    assert_true (isnan (pr1));
    assert_int_equal (ci_hit_shares (x, 0, 1.0, 7, 10, s, &st1, &pr1), -1);
}

static void test_paired (void **state)
{
    (void) state;
    enum { N = 1000 };
    static double base[N], x[N];
    rng_t r;
    rng_seed64 (&r, 9);
    double mb = 0, mx = 0;
    for (int i = 0; i < N; i++) {
        double common = 50.0 * rng_normal (&r); /* the shared failures */
        base[i] = 200.0 + common;
        x[i] = 195.0 + common + 2.0 * rng_normal (&r);
        mb += base[i] / N;
        mx += x[i] / N;
    }
    ci_paired_t p;
    assert_int_equal (ci_paired (x, base, N, &p), 0);
    assert_true (fabs (p.mean - (mx - mb)) < 1e-9);
    /* True difference -5: within four half-widths (a 1-in-15,000 miss for
     * this seed's sample), excluding 0, and the paired interval far
     * narrower than the unpaired one (sd 2 per pair against 50 per sample). */
    assert_true (fabs (p.mean + 5.0) < 2.0 * (p.hi - p.lo));
    assert_true (p.hi < 0);
    assert_true ((p.hi - p.lo) * 10 < p.unpaired_hi - p.unpaired_lo);
    assert_true (p.unpaired_lo < p.mean && p.mean < p.unpaired_hi);
    assert_int_equal (ci_paired (x, base, 1, &p), 0);
    assert_true (isnan (p.lo));
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_t975),         cmocka_unit_test (test_median_table),
        cmocka_unit_test (test_coverage),     cmocka_unit_test (test_hit_shares),
        cmocka_unit_test (test_paired),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
