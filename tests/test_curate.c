/*
 * test_curate.c - the curation rules of MODEL.md section 9 (common/curate.c)
 * on hand-made hourly per-feeder counts whose answers follow from the rules
 * alone: gap merging at 3 and splitting at 4 non-candidate hours, the 6 hour
 * minimum span, the strict 5 % feeder threshold, the two-feeder minimum,
 * artifact hours (excluded, never an event start, interpolated inside an
 * event, counted as gap hours), the observed metrics, and the refusals.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "curate.h"

/* Four feeders of 100 customers each: shares are counts in percent. */
#define NF 4
static const uint32_t CUST[NF] = {100, 100, 100, 100};

/* Sets hour h of out to the four given counts. */
static void row (uint32_t *out, uint32_t h, uint32_t a, uint32_t b, uint32_t c, uint32_t d)
{
    out[h * NF + 0] = a;
    out[h * NF + 1] = b;
    out[h * NF + 2] = c;
    out[h * NF + 3] = d;
}

/* A candidate hour: two feeders at 10 % out, total 20. */
static void cand (uint32_t *out, uint32_t h) { row (out, h, 10, 10, 0, 0); }

static curate_result_t *run (const uint32_t *out, uint32_t n_hours)
{
    curate_params_t p;
    curate_params_defaults (&p);
    curate_result_t *r = NULL;
    char err[256] = "";
    int rc = curate_run (out, n_hours, NF, CUST, &p, &r, err, sizeof err);
    if (rc != 0)
        fprintf (stderr, "curate_run: %s\n", err);
    assert_int_equal (rc, 0);
    assert_non_null (r);
    return r;
}

static void test_defaults (void **state)
{
    curate_params_t p;
    curate_params_defaults (&p);
    assert_true (p.artifact_share == 0.90);
    assert_true (p.feeder_share == 0.05);
    assert_int_equal (p.min_feeders, 2);
    assert_int_equal (p.max_gap, 3);
    assert_int_equal (p.min_span, 6);
}

/* Candidates 10..12 and 16..18: hours 13, 14, 15 between them, 3 hours. */
static void test_gap_of_three_merges (void **state)
{
    uint32_t out[30 * NF] = {0};
    for (uint32_t h = 10; h <= 12; h++)
        cand (out, h);
    for (uint32_t h = 16; h <= 18; h++)
        cand (out, h);
    row (out, 14, 3, 0, 0, 0); /* some customers out in the gap, one feeder */
    curate_result_t *r = run (out, 30);
    assert_int_equal (r->n_candidate_hours, 6);
    assert_int_equal (r->n_events, 1);
    curate_event_t *e = &r->events[0];
    assert_int_equal (e->first_hour, 10);
    assert_int_equal (e->last_hour, 18);
    assert_int_equal (e->n_hours, 9);
    assert_int_equal (e->n_candidate, 6);
    uint32_t want[9] = {20, 20, 20, 0, 3, 0, 20, 20, 20};
    assert_memory_equal (e->observed, want, sizeof want);
    assert_true (e->peak == 20);
    assert_true (e->auc == 123);
    assert_true (e->duration == 9);
    assert_int_equal (e->peak_hour, 0);
    curate_result_destroy (&r);
    assert_null (r);
}

/* Candidates 10 and 14 merge (the MODEL.md example), 10 and 15 do not. */
static void test_model_example_hours (void **state)
{
    curate_params_t p;
    curate_params_defaults (&p);
    p.min_span = 1;
    uint32_t out[20 * NF] = {0};
    cand (out, 10);
    cand (out, 14);
    curate_result_t *r = NULL;
    assert_int_equal (curate_run (out, 20, NF, CUST, &p, &r, NULL, 0), 0);
    assert_int_equal (r->n_events, 1);
    assert_int_equal (r->events[0].first_hour, 10);
    assert_int_equal (r->events[0].last_hour, 14);
    curate_result_destroy (&r);

    memset (out, 0, sizeof out);
    cand (out, 10);
    cand (out, 15);
    assert_int_equal (curate_run (out, 20, NF, CUST, &p, &r, NULL, 0), 0);
    assert_int_equal (r->n_events, 2);
    assert_int_equal (r->events[0].first_hour, 10);
    assert_int_equal (r->events[0].last_hour, 10);
    assert_int_equal (r->events[1].first_hour, 15);
    assert_int_equal (r->events[1].last_hour, 15);
    curate_result_destroy (&r);
}

/* Candidates 0..5 and 10..15: hours 6..9 between them, 4 hours. */
static void test_gap_of_four_splits (void **state)
{
    uint32_t out[16 * NF] = {0};
    for (uint32_t h = 0; h <= 5; h++)
        cand (out, h);
    for (uint32_t h = 10; h <= 15; h++)
        cand (out, h);
    curate_result_t *r = run (out, 16);
    assert_int_equal (r->n_events, 2);
    assert_int_equal (r->events[0].first_hour, 0);
    assert_int_equal (r->events[0].last_hour, 5);
    assert_int_equal (r->events[1].first_hour, 10);
    assert_int_equal (r->events[1].last_hour, 15);
    assert_int_equal (r->n_dropped, 0);
    curate_result_destroy (&r);
}

/* A 5 hour run is dropped, a 6 hour run is kept; the span counts from the
 * first to the last candidate hour, so 2 + gap 2 + 1 = 5 hours drops too. */
static void test_min_span (void **state)
{
    uint32_t out[40 * NF] = {0};
    for (uint32_t h = 2; h <= 6; h++) /* 5 h */
        cand (out, h);
    for (uint32_t h = 12; h <= 17; h++) /* 6 h */
        cand (out, h);
    cand (out, 25); /* 25, 26, gap 27-28, 29: spans 5 h */
    cand (out, 26);
    cand (out, 29);
    curate_result_t *r = run (out, 40);
    assert_int_equal (r->n_events, 1);
    assert_int_equal (r->n_dropped, 2);
    assert_int_equal (r->events[0].first_hour, 12);
    assert_int_equal (r->events[0].n_hours, 6);
    assert_true (r->events[0].auc == 120);
    curate_result_destroy (&r);
}

/* Exactly 5 % on two feeders is not a candidate; 6 % is. */
static void test_exactly_five_percent (void **state)
{
    uint32_t out[12 * NF] = {0};
    for (uint32_t h = 0; h < 6; h++)
        row (out, h, 5, 5, 5, 5);
    for (uint32_t h = 6; h < 12; h++)
        row (out, h, 6, 6, 0, 0);
    curate_result_t *r = run (out, 12);
    for (uint32_t h = 0; h < 6; h++) {
        assert_int_equal (r->feeders_over[h], 0);
        assert_int_equal (r->candidate[h], 0);
    }
    for (uint32_t h = 6; h < 12; h++)
        assert_int_equal (r->candidate[h], 1);
    assert_int_equal (r->n_events, 1);
    assert_int_equal (r->events[0].first_hour, 6);
    curate_result_destroy (&r);

    /* The same boundary on feeders whose size makes 5 % inexact in binary:
     * 3 of 60 is exactly 5 %, 4 of 60 is more. */
    const uint32_t c60[2] = {60, 60};
    uint32_t o2[2] = {3, 3};
    curate_params_t p;
    curate_params_defaults (&p);
    assert_int_equal (curate_run (o2, 1, 2, c60, &p, &r, NULL, 0), 0);
    assert_int_equal (r->candidate[0], 0);
    curate_result_destroy (&r);
    o2[0] = o2[1] = 4;
    assert_int_equal (curate_run (o2, 1, 2, c60, &p, &r, NULL, 0), 0);
    assert_int_equal (r->candidate[0], 1);
    curate_result_destroy (&r);
}

/* One feeder far over the threshold is not enough. */
static void test_one_feeder_not_candidate (void **state)
{
    uint32_t out[10 * NF] = {0};
    for (uint32_t h = 0; h < 10; h++)
        row (out, h, 90, 4, 5, 0);
    curate_result_t *r = run (out, 10);
    assert_int_equal (r->n_candidate_hours, 0);
    assert_int_equal (r->n_events, 0);
    for (uint32_t h = 0; h < 10; h++) {
        assert_int_equal (r->feeders_over[h], 1);
        assert_int_equal (r->total_out[h], 99);
    }
    curate_result_destroy (&r);
}

/* Hour 0 is near-systemwide (95 %): an artifact, not a candidate, and not
 * the start of the event that follows; exactly 90 % is not an artifact. */
static void test_artifact_excluded (void **state)
{
    uint32_t out[9 * NF] = {0};
    row (out, 0, 95, 95, 95, 95);
    for (uint32_t h = 1; h <= 6; h++)
        cand (out, h);
    row (out, 8, 90, 90, 90, 90); /* 360 of 400: exactly 90 % */
    curate_result_t *r = run (out, 9);
    assert_int_equal (r->artifact[0], 1);
    assert_int_equal (r->candidate[0], 0);
    assert_int_equal (r->feeders_over[0], 4);
    assert_int_equal (r->artifact[8], 0);
    assert_int_equal (r->candidate[8], 1);
    assert_int_equal (r->n_artifact_hours, 1);
    /* 1..6, then 8 is a candidate one hour later: merged, 1..8. */
    assert_int_equal (r->n_events, 1);
    assert_int_equal (r->events[0].first_hour, 1);
    assert_int_equal (r->events[0].last_hour, 8);
    assert_int_equal (r->events[0].n_artifact, 0);
    assert_true (r->events[0].peak == 360);
    curate_result_destroy (&r);
}

/* An artifact inside an event gets the line between its neighbours: hours
 * 3 and 4 are artifacts between 30 (hour 2) and 60 (hour 5), so they read
 * 40 and 50, and the peak is the genuine 60, not the glitch's 380. */
static void test_artifact_inside_interpolated (void **state)
{
    uint32_t out[8 * NF] = {0};
    for (uint32_t h = 0; h < 8; h++)
        cand (out, h);
    row (out, 2, 15, 15, 0, 0);
    row (out, 3, 95, 95, 95, 95);
    row (out, 4, 100, 100, 90, 90);
    row (out, 5, 30, 30, 0, 0);
    curate_result_t *r = run (out, 8);
    assert_int_equal (r->n_events, 1);
    curate_event_t *e = &r->events[0];
    assert_int_equal (e->first_hour, 0);
    assert_int_equal (e->last_hour, 7);
    assert_int_equal (e->n_artifact, 2);
    assert_int_equal (e->n_candidate, 6);
    uint32_t want[8] = {20, 20, 30, 40, 50, 60, 20, 20};
    assert_memory_equal (e->observed, want, sizeof want);
    assert_true (e->peak == 60);
    assert_int_equal (e->peak_hour, 5);
    assert_true (e->auc == 260);
    assert_true (e->duration == 8);
    /* The raw totals are kept. */
    assert_int_equal (r->total_out[3], 380);
    assert_int_equal (r->total_out[4], 380);
    curate_result_destroy (&r);
}

/* Interpolation rounds halves up: between 20 and 25 over two steps the
 * middle hour reads 22.5 -> 23. */
static void test_artifact_rounding (void **state)
{
    uint32_t out[7 * NF] = {0};
    for (uint32_t h = 0; h < 7; h++)
        cand (out, h);
    row (out, 4, 15, 10, 0, 0);
    row (out, 3, 100, 100, 100, 100);
    curate_result_t *r = run (out, 7);
    assert_int_equal (r->n_events, 1);
    assert_int_equal (r->events[0].observed[3], 23);
    curate_result_destroy (&r);
}

/* Artifact hours count as gap hours: candidates 0..5 and 10..15 with
 * artifacts at 6..9 stay two events, even though the artifacts have every
 * feeder over the threshold. */
static void test_artifact_counts_as_gap (void **state)
{
    uint32_t out[16 * NF] = {0};
    for (uint32_t h = 0; h < 16; h++)
        cand (out, h);
    for (uint32_t h = 6; h <= 9; h++)
        row (out, h, 100, 100, 100, 100);
    curate_result_t *r = run (out, 16);
    assert_int_equal (r->n_artifact_hours, 4);
    assert_int_equal (r->n_events, 2);
    assert_int_equal (r->events[0].last_hour, 5);
    assert_int_equal (r->events[1].first_hour, 10);
    curate_result_destroy (&r);
}

/* Feeders of different sizes: the threshold is per feeder. 4 of 50 (8 %) is
 * over, 4 of 100 is not. */
static void test_per_feeder_share (void **state)
{
    const uint32_t cust[3] = {50, 50, 100};
    uint32_t out[6 * 3];
    for (uint32_t h = 0; h < 6; h++) {
        out[h * 3 + 0] = 4;
        out[h * 3 + 1] = h < 3 ? 4 : 0;
        out[h * 3 + 2] = 4;
    }
    curate_params_t p;
    curate_params_defaults (&p);
    curate_result_t *r = NULL;
    assert_int_equal (curate_run (out, 6, 3, cust, &p, &r, NULL, 0), 0);
    assert_int_equal (r->feeders_over[0], 2);
    assert_int_equal (r->feeders_over[5], 1);
    assert_int_equal (r->n_candidate_hours, 3);
    assert_int_equal (r->n_events, 0);
    assert_int_equal (r->n_dropped, 1);
    curate_result_destroy (&r);
}

static void test_empty_and_refusals (void **state)
{
    curate_params_t p;
    curate_params_defaults (&p);
    curate_result_t *r = NULL;
    char err[256];

    assert_int_equal (curate_run (NULL, 0, NF, CUST, &p, &r, err, sizeof err), 0);
    assert_int_equal (r->n_events, 0);
    assert_int_equal (r->n_hours, 0);
    curate_result_destroy (&r);

    uint32_t out[NF] = {0, 101, 0, 0};
    assert_int_equal (curate_run (out, 1, NF, CUST, &p, &r, err, sizeof err), -1);
    assert_null (r);
    assert_non_null (strstr (err, "hour 0 feeder 1 has 101 customers out of 100"));

    const uint32_t none[2] = {0, 0};
    uint32_t zero[2] = {0, 0};
    assert_int_equal (curate_run (zero, 1, 2, none, &p, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "no customers"));

    assert_int_equal (curate_run (zero, 1, 0, CUST, &p, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "no feeders"));

    assert_int_equal (curate_run (NULL, 3, NF, CUST, &p, &r, err, sizeof err), -1);

    p.feeder_share = 1.5;
    assert_int_equal (curate_run (zero, 1, 2, CUST, &p, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "feeder_share"));
    curate_params_defaults (&p);
    p.min_span = 0;
    assert_int_equal (curate_run (zero, 1, 2, CUST, &p, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "min_span"));
    curate_params_defaults (&p);
    p.artifact_share = -0.1;
    assert_int_equal (curate_params_check (&p, err, sizeof err), -1);
    assert_non_null (strstr (err, "artifact_share"));

    curate_result_destroy (&r); /* NULL is fine */
    curate_result_destroy (NULL);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_defaults),
        cmocka_unit_test (test_gap_of_three_merges),
        cmocka_unit_test (test_model_example_hours),
        cmocka_unit_test (test_gap_of_four_splits),
        cmocka_unit_test (test_min_span),
        cmocka_unit_test (test_exactly_five_percent),
        cmocka_unit_test (test_one_feeder_not_candidate),
        cmocka_unit_test (test_artifact_excluded),
        cmocka_unit_test (test_artifact_inside_interpolated),
        cmocka_unit_test (test_artifact_rounding),
        cmocka_unit_test (test_artifact_counts_as_gap),
        cmocka_unit_test (test_per_feeder_share),
        cmocka_unit_test (test_empty_and_refusals),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
