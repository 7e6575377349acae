/*
 * test_lease.c - the broker's lease book, driven with explicit clock values
 * (no sleeping): issue, ack, expiry and reissue, dead-worker requeue,
 * duplicate and unknown acks, worker-reported failures.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "lease.h"

static lease_t *book_with (int64_t lease_ms, size_t n)
{
    lease_t *b = lease_new (lease_ms);
    assert_non_null (b);
    for (size_t i = 0; i < n; i++)
        assert_int_equal (lease_add (b, i + 1, (uint32_t) (i / 2), (uint32_t) (i % 2),
                                     (uint32_t) (i * 10), 10),
                          0);
    return b;
}

static void test_issue_in_order_and_ack (void **state)
{
    (void) state;
    lease_t *b = book_with (1000, 3);
    assert_int_equal (lease_total (b), 3);
    assert_int_equal (lease_queued (b), 3);

    const lease_unit_t *u = lease_next (b, "w1", 0);
    assert_non_null (u);
    assert_int_equal (u->id, 1);
    assert_int_equal (u->attempt, 1);
    assert_int_equal (u->deadline_ms, 1000);
    assert_string_equal (u->holder, "w1");
    assert_int_equal (u->state, LEASE_ISSUED);
    u = lease_next (b, "w2", 5);
    assert_int_equal (u->id, 2);
    assert_int_equal (u->episode_start, 10);
    assert_int_equal (lease_issued (b), 2);
    assert_int_equal (lease_queued (b), 1);

    assert_int_equal (lease_ack (b, 2), 1);
    assert_int_equal (lease_done (b), 1);
    assert_int_equal (lease_done_episodes (b), 10);
    assert_int_equal (lease_get (b, 2)->state, LEASE_DONE);

    u = lease_next (b, "w2", 10);
    assert_int_equal (u->id, 3);
    assert_null (lease_next (b, "w2", 10));
    assert_int_equal (lease_ack (b, 1), 1);
    assert_int_equal (lease_ack (b, 3), 1);
    assert_int_equal (lease_done (b), 3);
    assert_int_equal (lease_issued (b), 0);
    assert_int_equal (lease_queued (b), 0);
    lease_destroy (&b);
    assert_null (b);
}

static void test_duplicate_and_unknown_ack (void **state)
{
    (void) state;
    lease_t *b = book_with (1000, 2);
    lease_next (b, "w1", 0);
    assert_int_equal (lease_ack (b, 1), 1);
    assert_int_equal (lease_ack (b, 1), 0);      /* duplicate */
    assert_int_equal (lease_ack (b, 0), -1);     /* never a unit id */
    assert_int_equal (lease_ack (b, 3), -1);     /* beyond the book */
    assert_int_equal (lease_ack (b, 99), -1);
    assert_int_equal (lease_done (b), 1);
    assert_int_equal (lease_done_episodes (b), 10);
    lease_destroy (&b);
}

static void test_expire_reissues_to_another_worker (void **state)
{
    (void) state;
    lease_t *b = book_with (1000, 2);
    const lease_unit_t *u1 = lease_next (b, "w1", 0);
    assert_int_equal (u1->id, 1);
    /* Deadline is 1000: not expired one millisecond before, expired at it. */
    assert_int_equal (lease_expire (b, 999), 0);
    assert_int_equal (lease_expire (b, 1000), 1);
    assert_int_equal (lease_get (b, 1)->state, LEASE_QUEUED);
    assert_int_equal (lease_issued (b), 0);

    /* w1 asks again: the reissue should go to another worker, so w1 gets
     * the fresh unit 2 instead. */
    const lease_unit_t *u = lease_next (b, "w1", 1100);
    assert_int_equal (u->id, 2);
    u = lease_next (b, "w2", 1200);
    assert_int_equal (u->id, 1);
    assert_int_equal (u->attempt, 2);
    assert_int_equal (u->deadline_ms, 2200);
    assert_string_equal (u->holder, "w2");
    assert_int_equal (lease_ack (b, 1), 1);
    lease_destroy (&b);
}

static void test_reissued_before_fresh (void **state)
{
    (void) state;
    lease_t *b = book_with (100, 4);
    lease_next (b, "w1", 0); /* unit 1 */
    lease_expire (b, 100);
    /* Another worker gets the expired unit before fresh unit 2. */
    const lease_unit_t *u = lease_next (b, "w2", 150);
    assert_int_equal (u->id, 1);
    assert_int_equal (u->attempt, 2);
    u = lease_next (b, "w2", 150);
    assert_int_equal (u->id, 2);
    lease_destroy (&b);
}

static void test_same_worker_when_nothing_else (void **state)
{
    (void) state;
    lease_t *b = book_with (100, 1);
    lease_next (b, "w1", 0);
    assert_int_equal (lease_expire (b, 500), 1);
    /* Only w1 is left and no fresh work: it gets the unit back. */
    const lease_unit_t *u = lease_next (b, "w1", 500);
    assert_non_null (u);
    assert_int_equal (u->id, 1);
    assert_int_equal (u->attempt, 2);
    assert_null (lease_next (b, "w1", 500));
    lease_destroy (&b);
}

static void test_late_ack_of_requeued_unit (void **state)
{
    (void) state;
    lease_t *b = book_with (100, 2);
    lease_next (b, "w1", 0);
    lease_expire (b, 100);
    /* The slow worker's results reach the collector after the expiry. */
    assert_int_equal (lease_ack (b, 1), 1);
    assert_int_equal (lease_done (b), 1);
    /* The acknowledged unit is not issued again. */
    const lease_unit_t *u = lease_next (b, "w2", 200);
    assert_int_equal (u->id, 2);
    assert_null (lease_next (b, "w2", 200));
    assert_int_equal (lease_get (b, 1)->attempt, 1);
    lease_destroy (&b);
}

static void test_ack_after_reissue (void **state)
{
    (void) state;
    lease_t *b = book_with (100, 1);
    lease_next (b, "w1", 0);
    lease_expire (b, 100);
    lease_next (b, "w2", 100);
    /* Both copies finish: first Ack counts, the second is a duplicate. */
    assert_int_equal (lease_ack (b, 1), 1);
    assert_int_equal (lease_ack (b, 1), 0);
    assert_int_equal (lease_issued (b), 0);
    assert_int_equal (lease_done (b), 1);
    /* A done unit never expires. */
    assert_int_equal (lease_expire (b, 1000000), 0);
    lease_destroy (&b);
}

static void test_dead_worker_requeue (void **state)
{
    (void) state;
    lease_t *b = book_with (10000, 5);
    lease_next (b, "w1", 0); /* 1 */
    lease_next (b, "w2", 0); /* 2 */
    lease_next (b, "w1", 0); /* 3 */
    assert_int_equal (lease_ack (b, 3), 1);
    lease_next (b, "w1", 0); /* 4 */
    /* w1 dies long before its deadlines: 1 and 4 go back now, 3 stays done,
     * 2 stays with w2. */
    assert_int_equal (lease_requeue_holder (b, "w1"), 2);
    assert_int_equal (lease_get (b, 1)->state, LEASE_QUEUED);
    assert_int_equal (lease_get (b, 4)->state, LEASE_QUEUED);
    assert_int_equal (lease_get (b, 3)->state, LEASE_DONE);
    assert_int_equal (lease_get (b, 2)->state, LEASE_ISSUED);
    assert_int_equal (lease_requeue_holder (b, "w1"), 0);
    assert_int_equal (lease_requeue_holder (b, "nobody"), 0);

    /* Requeued units come back first, in the order they were requeued. */
    const lease_unit_t *u = lease_next (b, "w2", 10);
    assert_int_equal (u->id, 1);
    assert_int_equal (u->attempt, 2);
    u = lease_next (b, "w2", 10);
    assert_int_equal (u->id, 4);
    u = lease_next (b, "w2", 10);
    assert_int_equal (u->id, 5);
    assert_null (lease_next (b, "w2", 10));
    lease_destroy (&b);
}

static void test_fail_requeues_and_counts (void **state)
{
    (void) state;
    lease_t *b = book_with (10000, 1);
    lease_next (b, "w1", 0);
    assert_int_equal (lease_fail (b, 1), 1);
    assert_int_equal (lease_get (b, 1)->state, LEASE_QUEUED);
    assert_int_equal (lease_fail (b, 1), 0);   /* not issued any more */
    assert_int_equal (lease_fail (b, 42), -1);
    lease_next (b, "w2", 5);
    assert_int_equal (lease_fail (b, 1), 2);
    lease_next (b, "w2", 6);
    assert_int_equal (lease_get (b, 1)->attempt, 3);
    assert_int_equal (lease_ack (b, 1), 1);
    assert_int_equal (lease_fail (b, 1), 0);
    lease_destroy (&b);
}

static void test_many_units_drain (void **state)
{
    (void) state;
    /* A larger book exercises the growth of both arrays: every unit expires
     * once and is then acknowledged; the totals must add up. */
    const size_t n = 1000;
    lease_t *b = lease_new (50);
    for (size_t i = 0; i < n; i++)
        assert_int_equal (lease_add (b, i + 1, 0, 0, (uint32_t) i, 1), 0);
    for (size_t i = 0; i < n; i++)
        assert_non_null (lease_next (b, "w1", 0));
    assert_int_equal (lease_expire (b, 50), n);
    size_t got = 0;
    const lease_unit_t *u;
    while ((u = lease_next (b, "w2", 60)) != NULL) {
        assert_int_equal (u->attempt, 2);
        assert_int_equal (lease_ack (b, u->id), 1);
        got++;
    }
    assert_int_equal (got, n);
    assert_int_equal (lease_done (b), n);
    assert_int_equal (lease_done_episodes (b), n);
    lease_destroy (&b);
}

/* Ids are the broker's stable unit ids: gaps (units skipped because the
 * database already holds them) are fine, out-of-order or zero ids are not. */
static void test_caller_ids_with_gaps (void **state)
{
    (void) state;
    lease_t *b = lease_new (100);
    assert_int_equal (lease_add (b, 0, 0, 0, 0, 4), -1);
    assert_int_equal (lease_add (b, 3, 0, 0, 8, 4), 0);
    assert_int_equal (lease_add (b, 3, 0, 0, 8, 4), -1);
    assert_int_equal (lease_add (b, 2, 0, 0, 4, 4), -1);
    assert_int_equal (lease_add (b, 17, 1, 0, 0, 4), 0);
    assert_int_equal (lease_add (b, 40, 2, 1, 12, 4), 0);
    assert_int_equal (lease_total (b), 3);
    assert_null (lease_get (b, 1));
    assert_null (lease_get (b, 18));
    assert_int_equal (lease_get (b, 17)->event, 1);
    assert_int_equal (lease_get (b, 40)->episode_start, 12);
    /* An Ack for a unit this broker skipped is unknown. */
    assert_int_equal (lease_ack (b, 4), -1);
    const lease_unit_t *u = lease_next (b, "w", 0);
    assert_int_equal (u->id, 3);
    assert_int_equal (lease_ack (b, 40), 1);   /* a late Ack for a queued unit */
    u = lease_next (b, "w", 0);
    assert_int_equal (u->id, 17);
    assert_null (lease_next (b, "w", 0));
    assert_int_equal (lease_done_episodes (b), 4);
    lease_destroy (&b);
}

/* The reissue FIFO grows when full: with requeues interleaved with
 * reissues it grows several times while holding units, and they must
 * still come back in the order they were requeued. */
static void test_requeue_order_across_growth (void **state)
{
    (void) state;
    enum { N = 300 };
    lease_t *b = book_with (10000, N);
    for (size_t i = 0; i < N; i++)
        assert_non_null (lease_next (b, "w1", 0));
    uint64_t fifo[N];
    size_t head = 0, tail = 0;
    for (uint64_t id = 1; id <= N; id++) {
        assert_int_equal (lease_fail (b, id), 1);
        fifo[tail++] = id;
        if (id % 3 == 0) {
            const lease_unit_t *u = lease_next (b, "w2", 1);
            assert_non_null (u);
            assert_int_equal (u->id, fifo[head++]);
        }
    }
    while (head < tail) {
        const lease_unit_t *u = lease_next (b, "w2", 1);
        assert_non_null (u);
        assert_int_equal (u->id, fifo[head++]);
    }
    assert_null (lease_next (b, "w2", 1));
    lease_destroy (&b);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_issue_in_order_and_ack),
        cmocka_unit_test (test_duplicate_and_unknown_ack),
        cmocka_unit_test (test_expire_reissues_to_another_worker),
        cmocka_unit_test (test_reissued_before_fresh),
        cmocka_unit_test (test_same_worker_when_nothing_else),
        cmocka_unit_test (test_late_ack_of_requeued_unit),
        cmocka_unit_test (test_ack_after_reissue),
        cmocka_unit_test (test_dead_worker_requeue),
        cmocka_unit_test (test_fail_requeues_and_counts),
        cmocka_unit_test (test_requeue_order_across_growth),
        cmocka_unit_test (test_many_units_drain),
        cmocka_unit_test (test_caller_ids_with_gaps),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
