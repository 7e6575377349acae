/*
 * test_storms.c - the bundled wind events (five, all wind-typed, finite
 * non-negative gusts of plausible size, deterministic) and the shared event
 * rules (wind typing, hazard-window end) on hand-built events whose answers
 * follow from MODEL.md section 2 directly.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "storms.h"
#include "synth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char err[256];

static float hour_max (const event_t *ev, uint32_t h)
{
    float m = 0;
    for (uint32_t p = 0; p < ev->n_patches; p++)
        m = fmaxf (m, ev->gust[(size_t) h * ev->n_patches + p]);
    return m;
}

static float event_max (const event_t *ev)
{
    float m = 0;
    for (uint32_t h = 0; h < ev->n_hours; h++)
        m = fmaxf (m, hour_max (ev, h));
    return m;
}

static void test_catalogue (void **state)
{
    (void) state;
    assert_int_equal (storms_count (), 5);
    for (uint32_t i = 0; i < storms_count (); i++) {
        const char *name = storms_name (i);
        assert_non_null (name);
        assert_int_equal (storms_find (name), (int) i);
        for (uint32_t j = 0; j < i; j++)
            assert_string_not_equal (name, storms_name (j));
    }
    assert_null (storms_name (5));
    assert_int_equal (storms_find ("1999-01-01-nothing"), -1);
    assert_true (storms_find (storms_strongest ()) >= 0);
}

/* Every event on both presets: shape, finite gusts, plausible range, wind
 * typing, and the spread of strengths the brief asks for. */
static void check_area (const char *preset)
{
    area_t *a = synth_area (preset, 7, err, sizeof err);
    assert_non_null (a);
    float peak[5];
    for (uint32_t i = 0; i < storms_count (); i++) {
        event_t ev;
        assert_int_equal (storms_event (storms_name (i), a, &ev, err, sizeof err), 0);
        assert_string_equal (ev.name, storms_name (i));
        assert_int_equal (ev.n_patches, a->n_patches);
        assert_true (ev.n_hours >= 12 && ev.n_hours <= 36);
        assert_int_equal (ev.n_observed, 0);
        /* Start between 2023-01-01 and 2025-01-01 UTC, on the hour. */
        assert_true (ev.start_unix >= 1672531200 && ev.start_unix < 1735689600);
        assert_int_equal (ev.start_unix % 3600, 0);
        for (size_t k = 0; k < (size_t) ev.n_hours * ev.n_patches; k++) {
            assert_true (isfinite (ev.gust[k]));
            assert_true (ev.gust[k] >= 0.0f && ev.gust[k] < 45.0f);
        }
        /* The first hour is before the front: background gusts. */
        float m0 = hour_max (&ev, 0);
        assert_true (m0 >= 5.0f && m0 <= 15.0f);
        if (!storms_wind_typed (&ev))
            fail_msg ("%s is not wind-typed on %s", ev.name, preset);
        peak[i] = event_max (&ev);
        fprintf (stderr, "%s on %s: %u h, peak %.1f m/s, hazard end (17 m/s) %d\n", ev.name,
                 preset, ev.n_hours, peak[i], storms_hazard_end (&ev, 17.0));
        /* The hazard window ends before the weather window does. */
        int he = storms_hazard_end (&ev, 17.0);
        assert_true (he > 0 && (uint32_t) he < ev.n_hours);
        event_free (&ev);
    }
    if (strcmp (preset, "city") == 0) {
        uint32_t mild = 0, strong = 0;
        for (int i = 0; i < 5; i++) {
            mild += peak[i] < 25.0f;
            strong += peak[i] >= 30.0f;
        }
        assert_true (mild >= 1 && strong >= 2);
        /* storms_strongest has the highest peak gust. */
        int s = storms_find (storms_strongest ());
        for (int i = 0; i < 5; i++)
            assert_true (peak[s] >= peak[i]);
    }
    area_destroy (&a);
}

static void test_events_city (void **state)
{
    (void) state;
    check_area ("city");
}

static void test_events_tiny (void **state)
{
    (void) state;
    check_area ("tiny");
}

/* Start time of the first event, computed independently with
 * `date -u -d '2023-03-03 15:00' +%s`. */
static void test_start_time (void **state)
{
    (void) state;
    area_t *a = synth_area ("tiny", 1, err, sizeof err);
    event_t ev;
    assert_int_equal (storms_event ("2023-03-03-front", a, &ev, err, sizeof err), 0);
    assert_int_equal (ev.start_unix, 1677855600);
    event_free (&ev);
    area_destroy (&a);
}

static void test_determinism (void **state)
{
    (void) state;
    area_t *a = synth_area ("city", 7, err, sizeof err);
    area_t *b = synth_area ("city", 8, err, sizeof err);
    for (uint32_t i = 0; i < storms_count (); i++) {
        event_t x, y, z;
        assert_int_equal (storms_event (storms_name (i), a, &x, err, sizeof err), 0);
        assert_int_equal (storms_event (storms_name (i), a, &y, err, sizeof err), 0);
        /* Another seed of the same preset has the same patches, so the
         * same gusts: events depend on the patch boxes only. */
        assert_int_equal (storms_event (storms_name (i), b, &z, err, sizeof err), 0);
        size_t bytes = (size_t) x.n_hours * x.n_patches * sizeof *x.gust;
        assert_memory_equal (x.gust, y.gust, bytes);
        assert_memory_equal (x.gust, z.gust, bytes);
        assert_int_equal (x.start_unix, y.start_unix);
        event_free (&x);
        event_free (&y);
        event_free (&z);
    }
    area_destroy (&a);
    area_destroy (&b);
}

static void test_errors (void **state)
{
    (void) state;
    area_t *a = synth_area ("tiny", 1, err, sizeof err);
    event_t ev;
    err[0] = '\0';
    assert_int_equal (storms_event ("2023-13-01-nothing", a, &ev, err, sizeof err), -1);
    assert_non_null (strstr (err, "2023-13-01-nothing"));
    assert_non_null (strstr (err, "2024-04-02-gale"));
    uint32_t saved = a->n_patches;
    a->n_patches = 0;
    assert_int_equal (storms_event ("2024-04-02-gale", a, &ev, err, sizeof err), -1);
    a->n_patches = saved;
    area_destroy (&a);
}

/* A hand-built event with given hourly rows. */
static void build (event_t *ev, uint32_t n_hours, uint32_t n_patches, const float *values)
{
    memset (ev, 0, sizeof *ev);
    assert_int_equal (event_alloc (ev, n_hours, n_patches, 0), 0);
    memcpy (ev->gust, values, (size_t) n_hours * n_patches * sizeof *values);
    strcpy (ev->name, "hand-built");
}

/* Hazard end = one past the last hour whose spatial max >= the safety gust;
 * equality counts; 0 when no hour reaches it. */
static void test_hazard_end (void **state)
{
    (void) state;
    const float g[6 * 3] = {
        5, 6, 7,      /* h0 */
        10, 18, 9,    /* h1: max 18 */
        12, 11, 10,   /* h2 */
        17, 3, 4,     /* h3: max exactly 17 */
        16.9f, 2, 1,  /* h4 */
        8, 8, 8,      /* h5 */
    };
    event_t ev;
    build (&ev, 6, 3, g);
    assert_int_equal (storms_hazard_end (&ev, 17.0), 4);
    assert_int_equal (storms_hazard_end (&ev, 17.5), 2);
    assert_int_equal (storms_hazard_end (&ev, 16.5), 5);
    assert_int_equal (storms_hazard_end (&ev, 18.5), 0);
    assert_int_equal (storms_hazard_end (&ev, 1.0), 6);
    event_free (&ev);
    assert_int_equal (storms_hazard_end (NULL, 17.0), 0);
}

/* Wind typing: >= 2 hours with spatial p95 >= 17 or max >= 22. With 20
 * patches, p95 = v[18] + 0.05 (v[19] - v[18]) of the sorted values
 * (percentile_cont): 16.9 and 21 give 17.105 (a hit although no patch but
 * one reaches 17 and none 22); 16.5 and 21.9 give 16.77 (no hit). */
static void fill_hour (float *row, float v18, float v19)
{
    for (int p = 0; p < 18; p++)
        row[p] = 5.0f + (float) p * 0.5f; /* 5 .. 13.5 */
    row[18] = v19; /* order in the array must not matter */
    row[19] = v18;
}

static void test_wind_typed (void **state)
{
    (void) state;
    float g[3 * 20];
    event_t ev;

    /* Two p95 hits (max < 22 everywhere): typed. */
    fill_hour (g, 16.9f, 21.0f);
    fill_hour (g + 20, 10.0f, 11.0f);
    fill_hour (g + 40, 16.9f, 21.0f);
    build (&ev, 3, 20, g);
    assert_int_equal (storms_wind_typed (&ev), 1);
    event_free (&ev);

    /* One p95 hit and one near miss: not typed. */
    fill_hour (g, 16.9f, 21.0f);
    fill_hour (g + 20, 16.5f, 21.9f);
    fill_hour (g + 40, 10.0f, 11.0f);
    build (&ev, 3, 20, g);
    assert_int_equal (storms_wind_typed (&ev), 0);
    event_free (&ev);

    /* One max hit (22 exactly) and one p95 hit: typed (either rule counts
     * per hour). */
    fill_hour (g, 10.0f, 22.0f);
    fill_hour (g + 20, 16.9f, 21.0f);
    fill_hour (g + 40, 10.0f, 11.0f);
    build (&ev, 3, 20, g);
    assert_int_equal (storms_wind_typed (&ev), 1);
    event_free (&ev);

    /* A single hour of 40 m/s is not enough. */
    fill_hour (g, 10.0f, 40.0f);
    fill_hour (g + 20, 10.0f, 11.0f);
    fill_hour (g + 40, 10.0f, 11.0f);
    build (&ev, 3, 20, g);
    assert_int_equal (storms_wind_typed (&ev), 0);
    event_free (&ev);

    /* One patch: p95 is its value. */
    const float one[2] = {17.0f, 17.0f};
    build (&ev, 2, 1, one);
    assert_int_equal (storms_wind_typed (&ev), 1);
    event_free (&ev);
    assert_int_equal (storms_wind_typed (NULL), 0);
}

static void test_event_copy (void **state)
{
    (void) state;
    area_t *a = synth_area ("tiny", 1, err, sizeof err);
    event_t src, dst;
    assert_int_equal (storms_event ("2023-03-25-squall", a, &src, err, sizeof err), 0);
    src.n_observed = 3;
    src.observed = calloc (3, sizeof *src.observed);
    src.observed[0] = 4;
    src.observed[1] = 9;
    assert_int_equal (event_copy (&dst, &src), 0);
    assert_string_equal (dst.name, src.name);
    assert_int_equal (dst.start_unix, src.start_unix);
    assert_int_equal (dst.n_hours, src.n_hours);
    assert_int_equal (dst.n_patches, src.n_patches);
    assert_int_equal (dst.n_observed, 3);
    assert_ptr_not_equal (dst.gust, src.gust);
    assert_memory_equal (dst.gust, src.gust, (size_t) src.n_hours * src.n_patches * sizeof (float));
    assert_memory_equal (dst.observed, src.observed, 3 * sizeof (uint32_t));
    /* Independent storage. */
    dst.gust[0] += 1.0f;
    assert_true (dst.gust[0] != src.gust[0]);
    event_free (&dst);
    event_free (&src);
    area_destroy (&a);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_catalogue),
        cmocka_unit_test (test_events_city),
        cmocka_unit_test (test_events_tiny),
        cmocka_unit_test (test_start_time),
        cmocka_unit_test (test_determinism),
        cmocka_unit_test (test_errors),
        cmocka_unit_test (test_hazard_end),
        cmocka_unit_test (test_wind_typed),
        cmocka_unit_test (test_event_copy),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
