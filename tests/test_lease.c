/*
 * test_lease.c - the broker's lease book, driven with explicit clock values
 * (no sleeping): issue, ack, expiry and reissue, dead-worker requeue,
 * duplicate and unknown acks, worker-reported failures, units derived from
 * the study's shape and skipped where the database holds their episodes,
 * and a 10^7-unit book that stays small.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "lease.h"

/* A book of n units of 10 episodes: one event, one configuration, unit id
 * i + 1 holding episodes 10 i .. 10 i + 9. */
static lease_t *book_with (int64_t lease_ms, size_t n)
{
    lease_t *b = lease_new (lease_ms, 1, 1, (uint32_t) (10 * n), 10);
    assert_non_null (b);
    return b;
}

static void test_issue_in_order_and_ack (void **state)
{
    (void) state;
    lease_t *b = book_with (1000, 3);
    assert_int_equal (lease_total (b), 3);
    assert_int_equal (lease_queued (b), 3);

    const lease_unit_t *u = lease_next (b, "w1", -1, 0);
    assert_non_null (u);
    assert_int_equal (u->id, 1);
    assert_int_equal (u->attempt, 1);
    assert_int_equal (u->deadline_ms, 1000);
    assert_string_equal (u->holder, "w1");
    assert_int_equal (u->state, LEASE_ISSUED);
    u = lease_next (b, "w2", -1, 5);
    assert_int_equal (u->id, 2);
    assert_int_equal (u->episode_start, 10);
    assert_int_equal (lease_issued (b), 2);
    assert_int_equal (lease_queued (b), 1);

    assert_int_equal (lease_ack (b, 2), 1);
    assert_int_equal (lease_done (b), 1);
    assert_int_equal (lease_done_episodes (b), 10);
    assert_int_equal (lease_get (b, 2)->state, LEASE_DONE);

    u = lease_next (b, "w2", -1, 10);
    assert_int_equal (u->id, 3);
    assert_null (lease_next (b, "w2", -1, 10));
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
    lease_next (b, "w1", -1, 0);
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
    const lease_unit_t *u1 = lease_next (b, "w1", -1, 0);
    assert_int_equal (u1->id, 1);
    /* Deadline is 1000: not expired one millisecond before, expired at it. */
    assert_int_equal (lease_expire (b, 999), 0);
    assert_int_equal (lease_expire (b, 1000), 1);
    assert_int_equal (lease_get (b, 1)->state, LEASE_QUEUED);
    assert_int_equal (lease_issued (b), 0);

    /* w1 asks again: the reissue should go to another worker, so w1 gets
     * the fresh unit 2 instead. */
    const lease_unit_t *u = lease_next (b, "w1", -1, 1100);
    assert_int_equal (u->id, 2);
    u = lease_next (b, "w2", -1, 1200);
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
    lease_next (b, "w1", -1, 0); /* unit 1 */
    lease_expire (b, 100);
    /* Another worker gets the expired unit before fresh unit 2. */
    const lease_unit_t *u = lease_next (b, "w2", -1, 150);
    assert_int_equal (u->id, 1);
    assert_int_equal (u->attempt, 2);
    u = lease_next (b, "w2", -1, 150);
    assert_int_equal (u->id, 2);
    lease_destroy (&b);
}

static void test_same_worker_when_nothing_else (void **state)
{
    (void) state;
    lease_t *b = book_with (100, 1);
    lease_next (b, "w1", -1, 0);
    assert_int_equal (lease_expire (b, 500), 1);
    /* Only w1 is left and no fresh work: it gets the unit back. */
    const lease_unit_t *u = lease_next (b, "w1", -1, 500);
    assert_non_null (u);
    assert_int_equal (u->id, 1);
    assert_int_equal (u->attempt, 2);
    assert_null (lease_next (b, "w1", -1, 500));
    lease_destroy (&b);
}

static void test_late_ack_of_requeued_unit (void **state)
{
    (void) state;
    lease_t *b = book_with (100, 2);
    lease_next (b, "w1", -1, 0);
    lease_expire (b, 100);
    /* The slow worker's results reach the collector after the expiry. */
    assert_int_equal (lease_ack (b, 1), 1);
    assert_int_equal (lease_done (b), 1);
    /* The acknowledged unit is not issued again. */
    const lease_unit_t *u = lease_next (b, "w2", -1, 200);
    assert_int_equal (u->id, 2);
    assert_null (lease_next (b, "w2", -1, 200));
    assert_int_equal (lease_get (b, 1)->attempt, 1);
    lease_destroy (&b);
}

static void test_ack_after_reissue (void **state)
{
    (void) state;
    lease_t *b = book_with (100, 1);
    lease_next (b, "w1", -1, 0);
    lease_expire (b, 100);
    lease_next (b, "w2", -1, 100);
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
    lease_next (b, "w1", -1, 0); /* 1 */
    lease_next (b, "w2", -1, 0); /* 2 */
    lease_next (b, "w1", -1, 0); /* 3 */
    assert_int_equal (lease_ack (b, 3), 1);
    lease_next (b, "w1", -1, 0); /* 4 */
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
    const lease_unit_t *u = lease_next (b, "w2", -1, 10);
    assert_int_equal (u->id, 1);
    assert_int_equal (u->attempt, 2);
    u = lease_next (b, "w2", -1, 10);
    assert_int_equal (u->id, 4);
    u = lease_next (b, "w2", -1, 10);
    assert_int_equal (u->id, 5);
    assert_null (lease_next (b, "w2", -1, 10));
    lease_destroy (&b);
}

static void test_fail_requeues_and_counts (void **state)
{
    (void) state;
    lease_t *b = book_with (10000, 1);
    lease_next (b, "w1", -1, 0);
    assert_int_equal (lease_fail (b, 1), 1);
    assert_int_equal (lease_get (b, 1)->state, LEASE_QUEUED);
    assert_int_equal (lease_fail (b, 1), 0);   /* not issued any more */
    assert_int_equal (lease_fail (b, 42), -1);
    lease_next (b, "w2", -1, 5);
    assert_int_equal (lease_fail (b, 1), 2);
    lease_next (b, "w2", -1, 6);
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
    lease_t *b = lease_new (50, 1, 1, (uint32_t) n, 1);
    assert_non_null (b);
    for (size_t i = 0; i < n; i++)
        assert_non_null (lease_next (b, "w1", -1, 0));
    assert_int_equal (lease_expire (b, 50), n);
    size_t got = 0;
    const lease_unit_t *u;
    while ((u = lease_next (b, "w2", -1, 60)) != NULL) {
        assert_int_equal (u->attempt, 2);
        assert_int_equal (lease_ack (b, u->id), 1);
        got++;
    }
    assert_int_equal (got, n);
    assert_int_equal (lease_done (b), n);
    assert_int_equal (lease_done_episodes (b), n);
    lease_destroy (&b);
}

/* Units follow from the shape: 3 events x 2 configurations x 10 episodes
 * in units of 4 are three units per pair (0-3, 4-7 and the short 8-9),
 * unit k of pair p having id 3 p + k + 1. Stored runs skip the units they
 * cover wholly and no others. */
static void test_shape_and_skip_stored (void **state)
{
    (void) state;
    assert_null (lease_new (100, 0, 2, 10, 4));
    assert_null (lease_new (100, 3, 2, 10, 0));
    lease_t *b = lease_new (100, 3, 2, 10, 4);
    assert_non_null (b);
    assert_int_equal (lease_total (b), 18);
    assert_int_equal (lease_total_episodes (b), 60);
    const lease_unit_t *g = lease_get (b, 12);
    assert_int_equal (g->event, 1);
    assert_int_equal (g->config, 1);
    assert_int_equal (g->episode_start, 8);
    assert_int_equal (g->episode_count, 2);
    assert_int_equal (g->state, LEASE_QUEUED);
    assert_null (lease_get (b, 0));
    assert_null (lease_get (b, 19));

    assert_int_equal (lease_skip_stored (b, 0, 0, 0, 9), 3);  /* the whole pair */
    assert_int_equal (lease_skip_stored (b, 0, 0, 0, 9), 0);  /* already skipped */
    assert_int_equal (lease_skip_stored (b, 1, 1, 3, 9), 2);  /* 0-3 lacks episode 0 */
    assert_int_equal (lease_skip_stored (b, 2, 0, 0, 6), 1);  /* 4-7 lacks episode 7 */
    assert_int_equal (lease_skip_stored (b, 2, 1, 5, 7), 0);  /* inside one unit */
    assert_int_equal (lease_skip_stored (b, 2, 1, 8, 50), 1); /* clipped: the short unit */
    assert_int_equal (lease_skip_stored (b, 3, 0, 0, 9), 0);  /* no such event */
    assert_int_equal (lease_skip_stored (b, 0, 2, 0, 9), 0);  /* no such configuration */
    assert_int_equal (lease_total (b), 11);
    assert_int_equal (lease_total_episodes (b), 60 - 10 - 6 - 4 - 2);
    assert_int_equal (lease_get (b, 13)->state, LEASE_DONE);

    /* A skipped unit's Ack is a duplicate; a late Ack for a unit not yet
     * issued makes it done, and it is never issued. */
    assert_int_equal (lease_ack (b, 1), 0);
    assert_int_equal (lease_ack (b, 0), -1);
    assert_int_equal (lease_ack (b, 19), -1);
    assert_int_equal (lease_ack (b, 8), 1);
    static const uint64_t order[] = {4, 5, 6, 7, 9, 10, 14, 15, 16, 17};
    for (size_t i = 0; i < sizeof order / sizeof order[0]; i++) {
        const lease_unit_t *u = lease_next (b, "w", -1, 0);
        assert_non_null (u);
        assert_int_equal (u->id, order[i]);
    }
    assert_null (lease_next (b, "w", -1, 0));
    assert_int_equal (lease_issued (b), 10);
    assert_int_equal (lease_done (b), 1);
    assert_int_equal (lease_done_episodes (b), 4);
    lease_destroy (&b);
}

/* Adaptive stopping: held units are neither issued nor counted; released
 * ones go out again, lower ids among higher ones already active, and the
 * book keeps finding every record (ids stay sorted). */
static void test_hold_and_release (void **state)
{
    (void) state;
    /* 2 events x 1 config x 16 episodes in units of 4: ids 1-4 and 5-8. */
    lease_t *b = lease_new (100, 2, 1, 16, 4);
    assert_non_null (b);
    assert_int_equal (lease_hold (b, 0, 0, 8), 2);  /* units 3, 4 */
    assert_int_equal (lease_hold (b, 1, 0, 4), 3);  /* units 6, 7, 8 */
    assert_int_equal (lease_hold (b, 1, 0, 4), 0);  /* already held */
    assert_int_equal (lease_hold (b, 2, 0, 0), 0);  /* no such event */
    assert_int_equal (lease_total (b), 3);
    assert_int_equal (lease_total_episodes (b), 12);
    static const uint64_t first[] = {1, 2, 5};
    for (size_t i = 0; i < 3; i++)
        assert_int_equal (lease_next (b, "w", -1, 0)->id, first[i]);
    assert_null (lease_next (b, "w", -1, 0));
    assert_int_equal (lease_get (b, 3)->state, LEASE_DONE); /* held reads as not to run */
    /* Release pair 0 up to episode 12: unit 3 only; then pair 1 whole. */
    assert_int_equal (lease_release (b, 0, 0, 12), 1);
    assert_int_equal (lease_total (b), 4);
    assert_int_equal (lease_next (b, "w", -1, 0)->id, 3);
    assert_int_equal (lease_release (b, 1, 0, 16), 3);
    assert_int_equal (lease_release (b, 1, 0, 16), 0);
    static const uint64_t then[] = {6, 7, 8};
    for (size_t i = 0; i < 3; i++)
        assert_int_equal (lease_next (b, "w", -1, 0)->id, then[i]);
    assert_null (lease_next (b, "w", -1, 0)); /* unit 4 stays held */
    /* Every active unit is found: acks of all of them count. */
    static const uint64_t acked[] = {5, 3, 1, 8, 2, 6, 7};
    for (size_t i = 0; i < 7; i++)
        assert_int_equal (lease_ack (b, acked[i]), 1);
    assert_int_equal (lease_done (b), lease_total (b));
    assert_int_equal (lease_total (b), 7);
    assert_int_equal (lease_done_episodes (b), 28);
    /* A stored unit is not held (it is done), and release leaves it done. */
    lease_t *c = lease_new (100, 1, 1, 8, 4);
    assert_int_equal (lease_skip_stored (c, 0, 0, 4, 7), 1);
    assert_int_equal (lease_hold (c, 0, 0, 4), 0);
    assert_int_equal (lease_release (c, 0, 0, 8), 0);
    assert_int_equal (lease_get (c, 2)->state, LEASE_DONE);
    lease_destroy (&c);
    lease_destroy (&b);
}

/* 10^7 units (10 events of 10^6 one-episode units) are a bit each: the
 * book is made, planned and drained near its end without listing them. */
static void test_large_study_is_lazy (void **state)
{
    (void) state;
    lease_t *b = lease_new (1000, 10, 1, 1000000, 1);
    assert_non_null (b);
    assert_int_equal (lease_total (b), 10000000);
    for (uint32_t e = 0; e < 9; e++)
        assert_int_equal (lease_skip_stored (b, e, 0, 0, 999999), 1000000);
    assert_int_equal (lease_skip_stored (b, 9, 0, 0, 999989), 999990);
    assert_int_equal (lease_total (b), 10);
    for (uint64_t id = 9999991; id <= 10000000; id++) {
        const lease_unit_t *u = lease_next (b, "w", -1, 0);
        assert_non_null (u);
        assert_int_equal (u->id, id);
        assert_int_equal (u->event, 9);
        assert_int_equal (u->episode_start, id - 9000001);
        assert_int_equal (lease_ack (b, id), 1);
    }
    assert_null (lease_next (b, "w", -1, 0));
    assert_int_equal (lease_done (b), lease_total (b));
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
        assert_non_null (lease_next (b, "w1", -1, 0));
    uint64_t fifo[N];
    size_t head = 0, tail = 0;
    for (uint64_t id = 1; id <= N; id++) {
        assert_int_equal (lease_fail (b, id), 1);
        fifo[tail++] = id;
        if (id % 3 == 0) {
            const lease_unit_t *u = lease_next (b, "w2", -1, 1);
            assert_non_null (u);
            assert_int_equal (u->id, fifo[head++]);
        }
    }
    while (head < tail) {
        const lease_unit_t *u = lease_next (b, "w2", -1, 1);
        assert_non_null (u);
        assert_int_equal (u->id, fifo[head++]);
    }
    assert_null (lease_next (b, "w2", -1, 1));
    lease_destroy (&b);
}

/* The per-sink counts follow every way a unit stops being issued (Ack,
 * expiry, worker error, dead holder), and a lost sink's units go back on
 * the queue and are issued to another. */
static void test_sink_counts_and_requeue (void **state)
{
    (void) state;
    lease_t *b = lease_new (100, 1, 1, 80, 10); /* 8 units */
    for (int i = 0; i < 6; i++)
        assert_non_null (lease_next (b, i < 3 ? "w1" : "w2", i % 2, 0));
    assert_int_equal (lease_sink_issued (b, 0), 3);
    assert_int_equal (lease_sink_issued (b, 1), 3);
    assert_int_equal (lease_sink_issued (b, 2), 0);
    assert_int_equal (lease_sink_issued (b, -1), 0);
    assert_int_equal (lease_sink_issued (b, LEASE_MAX_SINKS), 0);
    assert_int_equal (lease_ack (b, 1), 1);          /* sink 0 */
    assert_int_equal (lease_ack (b, 1), 0);          /* duplicate: no change */
    assert_int_equal (lease_sink_issued (b, 0), 2);
    assert_int_equal (lease_fail (b, 2), 1);         /* sink 1 */
    assert_int_equal (lease_sink_issued (b, 1), 2);
    assert_int_equal (lease_requeue_holder (b, "w2"), 3); /* units 4 (1), 5 (0), 6 (1) */
    assert_int_equal (lease_sink_issued (b, 0), 1);
    assert_int_equal (lease_sink_issued (b, 1), 0);
    assert_int_equal (lease_requeue_sink (b, 0), 1); /* unit 3 */
    assert_int_equal (lease_sink_issued (b, 0), 0);
    assert_int_equal (lease_issued (b), 0);
    /* Reissued to sink 1, in FIFO order: 2, then 4, 5, 6, 3. */
    uint64_t want[] = {2, 4, 5, 6, 3, 7, 8};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        const lease_unit_t *u = lease_next (b, "w3", 1, 10);
        assert_non_null (u);
        assert_int_equal (u->id, want[i]);
        assert_int_equal (u->sink, 1);
    }
    assert_int_equal (lease_sink_issued (b, 1), 7);
    assert_int_equal (lease_expire (b, 110), 7);
    assert_int_equal (lease_sink_issued (b, 1), 0);
    /* An unknown sink issues but is counted nowhere. */
    const lease_unit_t *u = lease_next (b, "w3", 99, 200);
    assert_non_null (u);
    assert_int_equal (u->sink, -1);
    assert_int_equal (lease_requeue_sink (b, 99), 0);
    lease_destroy (&b);
}

/* A NULL book is an empty one (a broker between studies serving its
 * queue): nothing to issue, ack, fail or requeue, every count 0. */
static void test_null_book (void **state)
{
    (void) state;
    assert_null (lease_next (NULL, "w", 0, 0));
    assert_int_equal (lease_ack (NULL, 1), -1);
    assert_int_equal (lease_fail (NULL, 1), -1);
    assert_null (lease_get (NULL, 1));
    assert_int_equal (lease_expire (NULL, 1000), 0);
    assert_int_equal (lease_requeue_holder (NULL, "w"), 0);
    assert_int_equal (lease_requeue_sink (NULL, 0), 0);
    assert_int_equal (lease_sink_issued (NULL, 0), 0);
    assert_int_equal (lease_skip_stored (NULL, 0, 0, 0, 9), 0);
    assert_int_equal (lease_total (NULL), 0);
    assert_int_equal (lease_done (NULL), 0);
    assert_int_equal (lease_queued (NULL), 0);
    assert_int_equal (lease_issued (NULL), 0);
    assert_int_equal (lease_total_episodes (NULL), 0);
    assert_int_equal (lease_done_episodes (NULL), 0);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_null_book),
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
        cmocka_unit_test (test_shape_and_skip_stored),
        cmocka_unit_test (test_large_study_is_lazy),
        cmocka_unit_test (test_sink_counts_and_requeue),
        cmocka_unit_test (test_hold_and_release),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
