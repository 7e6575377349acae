/*
 * test_stats.c - summary statistics (common/stats.c) against values worked
 * out by hand: percentiles with percentile_cont's definition including
 * n = 1, 2 and ties, the sample sd, observed-trajectory metrics, the
 * convergence ladder and its stabilisation point on constructed sequences,
 * and monotonicity detection for the sensitivity sweep.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>

#include <cmocka.h>

#include "stats.h"

/* cmocka's assert_float_equal works in float; these values need double. */
#define assert_near(a, b, eps)                                                              \
    do {                                                                                    \
        double a_ = (a), b_ = (b);                                                          \
        if (!(fabs (a_ - b_) <= (eps)))                                                     \
            fail_msg ("%s = %.17g, expected %.17g (+- %g)", #a, a_, b_, (double) (eps));    \
    } while (0)

static void test_quantiles_by_hand (void **state)
{
    (void) state;
    /* n = 1: every quantile is the value. */
    double one[1] = {7.0};
    assert_true (stats_quantile_sorted (one, 1, 0.05) == 7.0);
    assert_true (stats_quantile_sorted (one, 1, 0.95) == 7.0);
    /* n = 2: h = q, so p05 = 1 + 0.05 * (3 - 1) = 1.1, p50 = 2, p95 = 2.9. */
    double two[2] = {1.0, 3.0};
    assert_near (stats_quantile_sorted (two, 2, 0.05), 1.1, 1e-15);
    assert_near (stats_quantile_sorted (two, 2, 0.50), 2.0, 1e-15);
    assert_near (stats_quantile_sorted (two, 2, 0.95), 2.9, 1e-15);
    /* n = 5, 0..40 by 10: h = 4q -> p05 at h = 0.2 is 2, p95 at 3.8 is 38. */
    double five[5] = {0, 10, 20, 30, 40};
    assert_near (stats_quantile_sorted (five, 5, 0.05), 2.0, 1e-12);
    assert_near (stats_quantile_sorted (five, 5, 0.50), 20.0, 1e-12);
    assert_near (stats_quantile_sorted (five, 5, 0.95), 38.0, 1e-12);
    /* Ties: {1, 2, 2, 2, 9}; p50 at h = 2 is 2, p95 at h = 3.8 is 2 + 0.8 * 7. */
    double ties[5] = {1, 2, 2, 2, 9};
    assert_near (stats_quantile_sorted (ties, 5, 0.50), 2.0, 1e-12);
    assert_near (stats_quantile_sorted (ties, 5, 0.95), 7.6, 1e-12);
    assert_true (isnan (stats_quantile_sorted (NULL, 0, 0.5)));
}

static void test_summarise_unsorted_input (void **state)
{
    (void) state;
    /* Unsorted 4, 1, 3, 2: mean 2.5, sd sqrt(5/3), h = 3q. */
    double x[4] = {4, 1, 3, 2}, scratch[4];
    stats_summary_t s;
    assert_int_equal (stats_summarise (x, 4, scratch, &s), 0);
    assert_int_equal (s.n, 4);
    assert_near (s.mean, 2.5, 1e-15);
    assert_near (s.sd, sqrt (5.0 / 3.0), 1e-14);
    assert_near (s.p05, 1.15, 1e-14);
    assert_near (s.p50, 2.5, 1e-14);
    assert_near (s.p95, 3.85, 1e-14);
    /* The input is left as it was. */
    assert_true (x[0] == 4 && x[1] == 1 && x[2] == 3 && x[3] == 2);

    /* n = 1: no sample sd. */
    double y[1] = {5};
    assert_int_equal (stats_summarise (y, 1, scratch, &s), 0);
    assert_true (isnan (s.sd));
    assert_true (s.p05 == 5 && s.p95 == 5 && s.mean == 5);
    /* Large offset, small spread: the two-pass sd keeps its digits. */
    double z[3] = {1e9 + 1, 1e9 + 2, 1e9 + 3};
    assert_int_equal (stats_summarise (z, 3, scratch, &s), 0);
    assert_near (s.sd, 1.0, 1e-9);
    /* Bad input is an error, not a crash. */
    assert_int_equal (stats_summarise (NULL, 3, scratch, &s), -1);
    assert_int_equal (stats_summarise (z, 0, scratch, &s), 0);
    assert_int_equal (s.n, 0);
}

static void test_compare (void **state)
{
    (void) state;
    stats_summary_t s = {.n = 10, .mean = 100, .sd = 1, .p05 = 50, .p50 = 100, .p95 = 150};
    stats_compare_t c;
    stats_compare (&s, 200, &c);
    assert_true (c.has_ratio);
    assert_near (c.ratio, 0.5, 1e-15);
    assert_false (c.strict_hit);   /* 200 > p95 */
    assert_true (c.pragmatic_hit); /* 0.5 is inside [0.5, 2] */
    stats_compare (&s, 150, &c);
    assert_true (c.strict_hit); /* the bounds are inclusive */
    stats_compare (&s, 49.9, &c);
    assert_false (c.strict_hit);
    assert_false (c.pragmatic_hit); /* 100 / 49.9 > 2 */
    /* Observed 0: R undefined, strict hit still decided. */
    stats_summary_t zero = {.n = 10, .mean = 3, .p05 = 0, .p50 = 0, .p95 = 10};
    stats_compare (&zero, 0, &c);
    assert_false (c.has_ratio);
    assert_true (isnan (c.ratio));
    assert_true (c.strict_hit);
    assert_false (c.pragmatic_hit);
}

static void test_observed_metrics (void **state)
{
    (void) state;
    /* 0 0 5 0 7 3 0: peak 7, AUC 15, first nonzero hour 2, last 5 -> 4 h. */
    uint32_t o[7] = {0, 0, 5, 0, 7, 3, 0};
    double peak, dur, auc;
    stats_observed_metrics (o, 7, &peak, &dur, &auc);
    assert_true (peak == 7 && auc == 15 && dur == 4);
    uint32_t single[3] = {0, 9, 0};
    stats_observed_metrics (single, 3, &peak, &dur, &auc);
    assert_true (peak == 9 && auc == 9 && dur == 1);
    uint32_t none[3] = {0, 0, 0};
    stats_observed_metrics (none, 3, &peak, &dur, &auc);
    assert_true (peak == 0 && auc == 0 && dur == 0);
    stats_observed_metrics (NULL, 0, &peak, &dur, &auc);
    assert_true (peak == 0 && auc == 0 && dur == 0);
}

static void test_wind_typed (void **state)
{
    (void) state;
    double scratch[4];
    /* 4 patches: hour 0 max 23 (>= 22), hour 1 all 18 (p95 >= 17), hour 2 calm. */
    float g[12] = {5, 5, 5, 23, 18, 18, 18, 18, 3, 3, 3, 3};
    assert_true (stats_wind_typed (g, 3, 4, scratch));
    /* Only one strong hour: not wind-typed. */
    float g1[8] = {5, 5, 5, 23, 3, 3, 3, 3};
    assert_false (stats_wind_typed (g1, 2, 4, scratch));
    /* p95 of {10, 10, 10, 21} is 10 + 0.85 * 11 = 19.35 >= 17 in both hours. */
    float g2[8] = {10, 10, 10, 21, 10, 10, 10, 21};
    assert_true (stats_wind_typed (g2, 2, 4, scratch));
    /* p95 of {10, 10, 10, 17} is 16.55 < 17 and max 17 < 22. */
    float g3[8] = {10, 10, 10, 17, 10, 10, 10, 17};
    assert_false (stats_wind_typed (g3, 2, 4, scratch));
}

static void test_ladder_rungs (void **state)
{
    (void) state;
    uint32_t r[STATS_LADDER_MAX];
    assert_int_equal (stats_ladder_rungs (0, r), 0);
    assert_int_equal (stats_ladder_rungs (20, r), 1);
    assert_int_equal (r[0], 20);
    /* 64 is not < 64: rungs 32 and the full 64. */
    assert_int_equal (stats_ladder_rungs (64, r), 2);
    assert_true (r[0] == 32 && r[1] == 64);
    assert_int_equal (stats_ladder_rungs (1000, r), 6);
    assert_true (r[4] == 512 && r[5] == 1000);
    assert_int_equal (stats_ladder_rungs (5000, r), 7);
    assert_true (r[5] == 1000 && r[6] == 5000);
}

static void fill_rung (stats_summary_t *rung, double mean, double p05, double p95)
{
    for (int m = 0; m < STATS_N_METRICS; m++) {
        rung[m].n = 1;
        rung[m].mean = mean;
        rung[m].p05 = p05;
        rung[m].p95 = p95;
    }
}

static void test_stabilisation (void **state)
{
    (void) state;
    stats_summary_t ladder[4][STATS_N_METRICS];
    /* Full count: mean 100, p05 10, p95 200; tolerance 5 %. */
    fill_rung (ladder[0], 120, 10, 200); /* mean 20 % off */
    fill_rung (ladder[1], 104, 10.4, 195);
    fill_rung (ladder[2], 97, 9.6, 209);
    fill_rung (ladder[3], 100, 10, 200);
    assert_int_equal (stats_stable_from ((const stats_summary_t (*)[STATS_N_METRICS]) ladder, 4,
                                         0.05),
                      1);
    /* A later rung straying (p95 of one metric) moves the point past it,
     * although an earlier rung was close again. */
    ladder[2][STATS_AUC].p95 = 230;
    assert_int_equal (stats_stable_from ((const stats_summary_t (*)[STATS_N_METRICS]) ladder, 4,
                                         0.05),
                      3);
    /* Only the full count: it is its own stabilisation point. */
    assert_int_equal (stats_stable_from ((const stats_summary_t (*)[STATS_N_METRICS]) &ladder[3],
                                         1, 0.05),
                      0);
    assert_int_equal (stats_stable_from (NULL, 0, 0.05), -1);
}

static void test_within_zero_rule (void **state)
{
    (void) state;
    /* Relative rule. */
    assert_true (stats_within (104.9, 100, 100, 0.05));
    assert_false (stats_within (105.1, 100, 100, 0.05));
    /* A full-count value of 0 is judged against tol x the metric mean. */
    assert_true (stats_within (0.4, 0, 10, 0.05));
    assert_false (stats_within (0.6, 0, 10, 0.05));
    /* Mean 0 too: only exactly 0 is within. */
    assert_true (stats_within (0, 0, 0, 0.05));
    assert_false (stats_within (1e-9, 0, 0, 0.05));
}

static void test_direction (void **state)
{
    (void) state;
    double up[4] = {0.5, 0.8, 0.8, 1.4};
    double down[3] = {3, 2, 1};
    double flat[3] = {1, 1, 1};
    double zig[4] = {1, 2, 1.5, 3};
    double gap[3] = {1, NAN, 3};
    assert_int_equal (stats_direction (up, 4), 1);
    assert_int_equal (stats_direction (down, 3), -1);
    assert_int_equal (stats_direction (flat, 3), 0);
    assert_int_equal (stats_direction (zig, 4), 2);
    assert_int_equal (stats_direction (gap, 3), 2);
    assert_int_equal (stats_direction (up, 1), 0);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_quantiles_by_hand),
        cmocka_unit_test (test_summarise_unsorted_input),
        cmocka_unit_test (test_compare),
        cmocka_unit_test (test_observed_metrics),
        cmocka_unit_test (test_wind_typed),
        cmocka_unit_test (test_ladder_rungs),
        cmocka_unit_test (test_stabilisation),
        cmocka_unit_test (test_within_zero_rule),
        cmocka_unit_test (test_direction),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
