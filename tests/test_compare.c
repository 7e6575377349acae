/*
 * test_compare.c - the survey comparison statistics (common/compare.c)
 * against values worked out by hand in the comments.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "compare.h"

#include <math.h>
#include <string.h>

/* x = 1..5, y = 2 4 5 4 5: means 3 and 4, deviations -2 -1 0 1 2 and
 * -2 0 1 0 1, so Sxy = 6, Sxx = 10, Syy = 6 and r = 6 / sqrt (60). */
static void test_pearson_hand (void **state)
{
    (void) state;
    const double x[] = {1, 2, 3, 4, 5}, y[] = {2, 4, 5, 4, 5};
    double r;
    char err[256];
    assert_int_equal (compare_pearson (x, y, NULL, 5, &r, err, sizeof err), 0);
    assert_true (fabs (r - 6.0 / sqrt (60.0)) < 1e-15);
    /* Symmetric in its arguments, and unchanged by affine maps of x. */
    double r2, x2[5];
    for (int i = 0; i < 5; i++)
        x2[i] = 3.0 * x[i] - 7.0;
    assert_int_equal (compare_pearson (y, x2, NULL, 5, &r2, err, sizeof err), 0);
    assert_true (fabs (r2 - r) < 1e-15);
    for (int i = 0; i < 5; i++)
        x2[i] = -x[i];
    assert_int_equal (compare_pearson (x2, y, NULL, 5, &r2, err, sizeof err), 0);
    assert_true (fabs (r2 + r) < 1e-15);
}

/* x = 0 1 2, y = 0 2 1, w = 1 2 1: weighted means 1 and 1.25; deviations
 * -1 0 1 and -1.25 0.75 -0.25; Sxy = 1.25 - 0.25 = 1, Sxx = 2,
 * Syy = 1.5625 + 2 * 0.5625 + 0.0625 = 2.75, r = 1 / sqrt (5.5). An integer
 * weight is the same as repeating the point, and weight 0 drops it. */
static void test_weighted_hand (void **state)
{
    (void) state;
    const double x[] = {0, 1, 2}, y[] = {0, 2, 1}, w[] = {1, 2, 1};
    double r, rep;
    char err[256];
    assert_int_equal (compare_pearson (x, y, w, 3, &r, err, sizeof err), 0);
    assert_true (fabs (r - 1.0 / sqrt (5.5)) < 1e-15);
    const double xr[] = {0, 1, 1, 2}, yr[] = {0, 2, 2, 1};
    assert_int_equal (compare_pearson (xr, yr, NULL, 4, &rep, err, sizeof err), 0);
    assert_true (fabs (rep - r) < 1e-15);
    const double x0[] = {0, 1, 2, 50}, y0[] = {0, 2, 1, -40}, w0[] = {1, 2, 1, 0};
    assert_int_equal (compare_pearson (x0, y0, w0, 4, &rep, err, sizeof err), 0);
    assert_true (fabs (rep - r) < 1e-15);
    /* Unweighted r of the same three points: Sxy = 1, Sxx = 2, Syy = 2. */
    assert_int_equal (compare_pearson (x, y, NULL, 3, &r, err, sizeof err), 0);
    assert_true (fabs (r - 0.5) < 1e-15);
}

static void test_undefined_and_errors (void **state)
{
    (void) state;
    double r = 0;
    char err[256];
    const double c[] = {2, 2, 2}, y[] = {1, 2, 3};
    assert_int_equal (compare_pearson (c, y, NULL, 3, &r, err, sizeof err), 0);
    assert_true (isnan (r));
    assert_int_equal (compare_pearson (y, y, NULL, 1, &r, err, sizeof err), 0);
    assert_true (isnan (r));
    const double w1[] = {0, 5, 0};
    assert_int_equal (compare_pearson (y, y, w1, 3, &r, err, sizeof err), 0);
    assert_true (isnan (r));
    assert_int_equal (compare_spearman (c, y, 3, &r, err, sizeof err), 0);
    assert_true (isnan (r));
    assert_int_equal (compare_spearman (y, y, 0, &r, err, sizeof err), 0);
    assert_true (isnan (r));

    const double wneg[] = {1, -1, 1};
    assert_int_equal (compare_pearson (y, y, wneg, 3, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "weight 1"));
    const double bad[] = {1, NAN, 3};
    assert_int_equal (compare_pearson (bad, y, NULL, 3, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "point 1"));
    assert_int_equal (compare_spearman (y, bad, 3, &r, err, sizeof err), -1);
    const double inf[] = {INFINITY};
    assert_int_equal (compare_spearman (inf, y, 1, &r, err, sizeof err), -1);
}

/* 10 20 20 5: 5 is rank 1, 10 rank 2, the two 20s share ranks 3 and 4. */
static void test_ranks_ties (void **state)
{
    (void) state;
    const double x[] = {10, 20, 20, 5};
    double rk[4];
    char err[256];
    assert_int_equal (compare_ranks (x, 4, rk, err, sizeof err), 0);
    assert_true (rk[0] == 2.0 && rk[1] == 3.5 && rk[2] == 3.5 && rk[3] == 1.0);
    const double all[] = {7, 7, 7};
    assert_int_equal (compare_ranks (all, 3, rk, err, sizeof err), 0);
    assert_true (rk[0] == 2.0 && rk[1] == 2.0 && rk[2] == 2.0);
}

/* y = 2 4 5 4 5 ranks 1 2.5 4.5 2.5 4.5 (mean 3, deviations -2 -0.5 1.5
 * -0.5 1.5) against x ranks 1..5: Sxy = 4 + 0.5 + 0 - 0.5 + 3 = 7,
 * Sxx = 10, Syy = 4 + 0.25 + 2.25 + 0.25 + 2.25 = 9, rho = 7 / sqrt (90). */
static void test_spearman_hand (void **state)
{
    (void) state;
    const double x[] = {1, 2, 3, 4, 5}, y[] = {2, 4, 5, 4, 5};
    double rho;
    char err[256];
    assert_int_equal (compare_spearman (x, y, 5, &rho, err, sizeof err), 0);
    assert_true (fabs (rho - 7.0 / sqrt (90.0)) < 1e-15);
    /* Any strictly increasing map gives 1, a decreasing one -1, where
     * Pearson is below 1 for the convex map. */
    const double a[] = {1, 2, 3, 4}, cube[] = {1, 8, 27, 64}, down[] = {9, 4, 1, 0};
    double p;
    assert_int_equal (compare_spearman (a, cube, 4, &rho, err, sizeof err), 0);
    assert_true (rho == 1.0);
    assert_int_equal (compare_pearson (a, cube, NULL, 4, &p, err, sizeof err), 0);
    assert_true (p < 0.99);
    assert_int_equal (compare_spearman (a, down, 4, &rho, err, sizeof err), 0);
    assert_true (rho == -1.0);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_pearson_hand),
        cmocka_unit_test (test_weighted_hand),
        cmocka_unit_test (test_undefined_and_errors),
        cmocka_unit_test (test_ranks_ties),
        cmocka_unit_test (test_spearman_hand),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
