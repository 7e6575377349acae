/*
 * test_compile.c - study compilation: "all" resolves to the five bundled
 * events in catalogue order, names are resolved as given, every error names
 * what is wrong, the result is deterministic, and the observed trajectories
 * come from the documented truth process.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "compile.h"
#include "storms.h"
#include "truth.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char err[512];

/* A study with the given area source and event names. */
static void make_study (study_t *s, const char *generator, const char *preset, uint64_t seed,
                        const char *const *names, uint32_t n)
{
    memset (s, 0, sizeof *s);
    snprintf (s->name, sizeof s->name, "test");
    s->seed = 1;
    s->episodes = 1;
    snprintf (s->area_source.generator, sizeof s->area_source.generator, "%s", generator);
    snprintf (s->area_source.preset, sizeof s->area_source.preset, "%s", preset);
    s->area_source.seed = seed;
    s->n_event_names = n;
    s->event_names = calloc (n ? n : 1, sizeof *s->event_names);
    assert_non_null (s->event_names);
    for (uint32_t i = 0; i < n; i++)
        snprintf (s->event_names[i], sizeof s->event_names[i], "%s", names[i]);
}

static void test_all (void **state)
{
    (void) state;
    const char *names[] = {"all"};
    study_t s;
    make_study (&s, "synthetic", "tiny", 5, names, 1);
    area_t *area;
    event_t *ev;
    uint32_t n;
    if (study_compile (&s, NULL, &area, &ev, &n, err, sizeof err) != 0)
        fail_msg ("study_compile: %s", err);
    assert_int_equal (n, 5);
    assert_string_equal (area->name, "synthetic-tiny-5");
    uint64_t total = area_total_customers (area);
    for (uint32_t i = 0; i < n; i++) {
        assert_string_equal (ev[i].name, storms_name (i));
        assert_int_equal (ev[i].n_patches, area->n_patches);
        assert_true (ev[i].n_observed >= 1);
        /* Hour marks run to full restoration: the last mark is 0 out. */
        assert_int_equal (ev[i].observed[ev[i].n_observed - 1], 0);
        uint32_t peak = 0;
        for (uint32_t h = 0; h < ev[i].n_observed; h++)
            peak = ev[i].observed[h] > peak ? ev[i].observed[h] : peak;
        /* Observation noise cannot create more outages than customers
         * (the coverage bias 0.93 times a noise factor of at most e^0.6 in
         * any plausible draw stays below 1.7). */
        assert_true (peak <= 1.7 * (double) total);
        fprintf (stderr, "%s: observed %u hours, peak %u of %llu\n", ev[i].name,
                 ev[i].n_observed, peak, (unsigned long long) total);
    }
    study_compiled_free (&area, &ev, &n);
    assert_null (area);
    assert_null (ev);
    assert_int_equal (n, 0);
    study_clear (&s);
}

static void test_subset_order (void **state)
{
    (void) state;
    const char *names[] = {"2024-04-02-gale", "2023-03-03-front"};
    study_t s;
    make_study (&s, "synthetic", "tiny", 5, names, 2);
    area_t *area;
    event_t *ev;
    uint32_t n;
    assert_int_equal (study_compile (&s, NULL, &area, &ev, &n, err, sizeof err), 0);
    assert_int_equal (n, 2);
    assert_string_equal (ev[0].name, "2024-04-02-gale");
    assert_string_equal (ev[1].name, "2023-03-03-front");
    study_compiled_free (&area, &ev, &n);
    study_clear (&s);
}

/* Compiling fails with a message containing each of want[]. */
static void expect_error (study_t *s, const char *want1, const char *want2)
{
    area_t *area = (area_t *) 1;
    event_t *ev = (event_t *) 1;
    uint32_t n = 99;
    err[0] = '\0';
    assert_int_equal (study_compile (s, NULL, &area, &ev, &n, err, sizeof err), -1);
    assert_null (area);
    assert_null (ev);
    assert_int_equal (n, 0);
    if (!strstr (err, want1) || (want2 && !strstr (err, want2)))
        fail_msg ("error \"%s\" does not name \"%s\" / \"%s\"", err, want1, want2 ? want2 : "");
    study_clear (s);
}

static void test_errors (void **state)
{
    (void) state;
    study_t s;
    const char *unknown[] = {"2023-03-03-front", "1999-12-31-nothing"};
    make_study (&s, "synthetic", "tiny", 5, unknown, 2);
    expect_error (&s, "1999-12-31-nothing", "2023-08-24-derecho");

    const char *twice[] = {"2023-03-03-front", "2023-03-03-front"};
    make_study (&s, "synthetic", "tiny", 5, twice, 2);
    expect_error (&s, "twice", "2023-03-03-front");

    const char *all_plus[] = {"all", "2023-03-03-front"};
    make_study (&s, "synthetic", "tiny", 5, all_plus, 2);
    expect_error (&s, "all", NULL);

    make_study (&s, "synthetic", "tiny", 5, NULL, 0);
    expect_error (&s, "no events", NULL);

    const char *ok[] = {"all"};
    make_study (&s, "opendss", "tiny", 5, ok, 1);
    expect_error (&s, "opendss", "synthetic");

    make_study (&s, "synthetic", "village", 5, ok, 1);
    expect_error (&s, "village", NULL);
}

static void test_determinism (void **state)
{
    (void) state;
    const char *names[] = {"all"};
    study_t s;
    make_study (&s, "synthetic", "tiny", 11, names, 1);
    area_t *a1, *a2;
    event_t *e1, *e2;
    uint32_t n1, n2;
    assert_int_equal (study_compile (&s, NULL, &a1, &e1, &n1, err, sizeof err), 0);
    assert_int_equal (study_compile (&s, NULL, &a2, &e2, &n2, err, sizeof err), 0);
    assert_int_equal (n1, n2);
    assert_int_equal (a1->n_edges, a2->n_edges);
    assert_memory_equal (a1->node_x, a2->node_x, a1->n_nodes * sizeof (double));
    assert_memory_equal (a1->edge_veg, a2->edge_veg, a1->n_edges * sizeof (float));
    for (uint32_t i = 0; i < n1; i++) {
        assert_string_equal (e1[i].name, e2[i].name);
        assert_int_equal (e1[i].start_unix, e2[i].start_unix);
        assert_int_equal (e1[i].n_hours, e2[i].n_hours);
        assert_memory_equal (e1[i].gust, e2[i].gust,
                             (size_t) e1[i].n_hours * e1[i].n_patches * sizeof (float));
        assert_int_equal (e1[i].n_observed, e2[i].n_observed);
        assert_memory_equal (e1[i].observed, e2[i].observed, e1[i].n_observed * sizeof (uint32_t));
    }
    study_compiled_free (&a1, &e1, &n1);
    study_compiled_free (&a2, &e2, &n2);

    /* The observation does not depend on the study's master seed (a real
     * event happened once), only on the area and the event. */
    s.seed = 987654321;
    assert_int_equal (study_compile (&s, NULL, &a1, &e1, &n1, err, sizeof err), 0);
    assert_int_equal (study_compile (&s, NULL, &a2, &e2, &n2, err, sizeof err), 0);
    for (uint32_t i = 0; i < n1; i++)
        assert_memory_equal (e1[i].observed, e2[i].observed, e1[i].n_observed * sizeof (uint32_t));
    study_compiled_free (&a1, &e1, &n1);
    study_compiled_free (&a2, &e2, &n2);
    study_clear (&s);
}

/* The truth configuration differs from the reference where the docs say. */
static void test_truth_config (void **state)
{
    (void) state;
    config_t ref, t;
    config_defaults (&ref);
    for (uint32_t i = 0; i < storms_count (); i++) {
        truth_config (storms_name (i), &t);
        assert_string_equal (t.name, "truth");
        assert_true (t.fragility_factor >= 0.6 && t.fragility_factor <= 1.1);
        assert_int_equal (t.crews, 18);
        assert_true (t.repair_min_h == 1.5 && t.repair_max_h == 4.0);
        assert_int_equal (t.policy, POLICY_CRITICALITY);
        assert_int_equal (t.repair_start, REPAIR_DURING);
        /* Damage model otherwise as the reference. */
        assert_memory_equal (t.kind, ref.kind, sizeof ref.kind);
        assert_true (t.k_v == ref.k_v && t.l_ref == ref.l_ref);
        assert_false (t.services_overhead);
    }
    truth_config ("not-bundled", &t);
    assert_true (t.fragility_factor == 0.85);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_all),
        cmocka_unit_test (test_subset_order),
        cmocka_unit_test (test_errors),
        cmocka_unit_test (test_determinism),
        cmocka_unit_test (test_truth_config),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
