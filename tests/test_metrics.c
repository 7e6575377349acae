/*
 * test_metrics.c - episode metrics on step functions whose peak, duration,
 * integral and hour marks are worked out by hand in the comments.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "metrics.h"

#include <string.h>

static char err[256];

static void check_traj (const episode_result_t *r, const uint32_t *want, uint32_t n)
{
    assert_int_equal (r->n_traj, n);
    for (uint32_t i = 0; i < n; i++)
        assert_int_equal (r->traj[i], want[i]);
}

/* Nothing failed: the trajectory is the single mark 0. */
static void test_empty (void **state)
{
    (void) state;
    episode_result_t r = {0};
    assert_int_equal (metrics_compute (NULL, 0, &r, err, sizeof err), 0);
    assert_true (r.peak == 0.0 && r.duration == 0.0 && r.auc == 0.0);
    uint32_t want[] = {0};
    check_traj (&r, want, 1);
    episode_result_free (&r);
}

/* 10 out on [0, 2.5), 4 on [2.5, 3): AUC = 25 + 2 = 27 customer-hours,
 * duration 3 h, marks 0..3 = 10, 10, 10, 0 (mark 3 sees the restoration). */
static void test_simple (void **state)
{
    (void) state;
    step_t s[] = {{0.0, 10}, {2.5, 4}, {3.0, 0}};
    episode_result_t r = {0};
    assert_int_equal (metrics_compute (s, 3, &r, err, sizeof err), 0);
    assert_true (r.peak == 10.0);
    assert_true (r.duration == 3.0);
    assert_true (r.auc == 27.0);
    uint32_t want[] = {10, 10, 10, 0};
    check_traj (&r, want, 4);
    episode_result_free (&r);
}

/* A value that holds for zero time (100 at t = 1, replaced at t = 1) is
 * not a peak. 5 on [1, 4.5): AUC 17.5, duration 3.5, marks 0..5. */
static void test_same_time (void **state)
{
    (void) state;
    step_t s[] = {{1.0, 100}, {1.0, 5}, {4.5, 0}};
    episode_result_t r = {0};
    assert_int_equal (metrics_compute (s, 3, &r, err, sizeof err), 0);
    assert_true (r.peak == 5.0);
    assert_true (r.duration == 3.5);
    assert_true (r.auc == 17.5);
    uint32_t want[] = {0, 5, 5, 5, 5, 0};
    check_traj (&r, want, 6);
    episode_result_free (&r);
}

/* Two separate interruptions: duration spans the gap, first out at 1, last
 * restoration at 6.25: 5.25 h. AUC 5*1 + 7*1.25 = 13.75. Marks 0..7. The
 * result buffer is reused from a previous, longer call. */
static void test_gap_and_reuse (void **state)
{
    (void) state;
    episode_result_t r = {0};
    step_t longer[] = {{0.0, 1}, {30.2, 0}};
    assert_int_equal (metrics_compute (longer, 2, &r, err, sizeof err), 0);
    assert_int_equal (r.n_traj, 32);
    step_t s[] = {{1.0, 5}, {2.0, 0}, {5.0, 7}, {6.25, 0}};
    assert_int_equal (metrics_compute (s, 4, &r, err, sizeof err), 0);
    assert_true (r.peak == 7.0);
    assert_true (r.duration == 5.25);
    assert_true (r.auc == 13.75);
    uint32_t want[] = {0, 5, 0, 0, 0, 7, 7, 0};
    check_traj (&r, want, 8);
    episode_result_free (&r);
}

/* Out of order points, and a function that never returns to 0, are errors
 * with a message, not crashes. */
static void test_errors (void **state)
{
    (void) state;
    episode_result_t r = {0};
    step_t bad_order[] = {{2.0, 5}, {1.0, 0}};
    err[0] = '\0';
    assert_int_equal (metrics_compute (bad_order, 2, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "out of order"));
    step_t no_end[] = {{2.0, 5}};
    err[0] = '\0';
    assert_int_equal (metrics_compute (no_end, 1, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "ends with 5"));
    episode_result_free (&r);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_empty),
        cmocka_unit_test (test_simple),
        cmocka_unit_test (test_same_time),
        cmocka_unit_test (test_gap_and_reuse),
        cmocka_unit_test (test_errors),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
