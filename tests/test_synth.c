/*
 * test_synth.c - the synthetic study-area generator: both presets are valid
 * radial areas with the documented structure, the city reaches Detroit
 * scale, every component sits in the patch holding its midpoint, and the
 * output is a pure function of (preset, seed).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "synth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static char err[256];

static area_t *make (const char *preset, uint64_t seed)
{
    area_t *a = synth_area (preset, seed, err, sizeof err);
    if (!a)
        fail_msg ("synth_area(%s, %llu): %s", preset, (unsigned long long) seed, err);
    return a;
}

/* Structure every preset must have, checked from the arrays alone. */
static void check_structure (const area_t *a)
{
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    assert_int_equal (a->srid, 32617);
    assert_true (a->n_depots >= 2);

    /* Each edge length is the distance between its endpoints, within the
     * documented span ranges of its kind (service drops 15-40 m plus up to
     * 8 m of along-street offset: at most sqrt(40^2 + 8^2) = 40.8 m). */
    static const double lo[KIND_COUNT] = {100.0, 30.0, 30.0, 15.0};
    static const double hi[KIND_COUNT] = {300.0, 300.0, 80.0, 40.8};
    uint32_t per_kind[KIND_COUNT] = {0};
    for (uint32_t e = 0; e < a->n_edges; e++) {
        uint32_t f = a->edge_from[e], t = a->edge_to[e];
        double d = hypot (a->node_x[t] - a->node_x[f], a->node_y[t] - a->node_y[f]);
        assert_true (fabs (d - a->edge_length[e]) < 1e-6);
        int k = a->edge_kind[e];
        assert_true (k >= 0 && k < KIND_COUNT);
        per_kind[k]++;
        if (a->edge_length[e] < lo[k] - 1e-9 || a->edge_length[e] > hi[k] + 1e-9)
            fail_msg ("edge %u (%s) is %.2f m long", e, comp_kind_name (k), a->edge_length[e]);
        assert_true (a->edge_veg[e] >= 0.0f && a->edge_veg[e] <= 1.0f);
        assert_true (a->edge_overhead[e] <= 1);
        assert_true (a->edge_feeder[e] < a->n_feeders);
    }
    for (int k = 0; k < KIND_COUNT; k++)
        assert_true (per_kind[k] > 0);

    /* One service drop per premise: every customer sits on the downstream
     * node of exactly one service, and every service feeds one customer. */
    uint8_t *is_service_end = calloc (a->n_nodes, 1);
    uint8_t *has_cust = calloc (a->n_nodes, 1);
    assert_non_null (is_service_end);
    assert_non_null (has_cust);
    for (uint32_t e = 0; e < a->n_edges; e++)
        if (a->edge_kind[e] == KIND_SERVICE)
            is_service_end[a->edge_to[e]] = 1;
    uint32_t single = 0;
    for (uint32_t c = 0; c < a->n_customers; c++) {
        uint32_t n = a->cust_node[c];
        assert_true (is_service_end[n]);
        assert_false (has_cust[n]);
        has_cust[n] = 1;
        assert_true (a->cust_x[c] == a->node_x[n] && a->cust_y[c] == a->node_y[n]);
        assert_true (a->cust_count[c] >= 1 && a->cust_count[c] <= 20);
        single += a->cust_count[c] == 1;
    }
    assert_int_equal (per_kind[KIND_SERVICE], a->n_customers);
    /* Mostly single-customer premises. */
    assert_true (single > 0.8 * a->n_customers);
    free (is_service_end);
    free (has_cust);
}

/* Every edge_patch is a valid index and its 3 km box holds the midpoint. */
static void check_patches (const area_t *a)
{
    for (uint32_t p = 0; p < a->n_patches; p++) {
        const double *b = a->patch_box + 4 * (size_t) p;
        assert_true (fabs (b[2] - b[0] - 3000.0) < 1e-9);
        assert_true (fabs (b[3] - b[1] - 3000.0) < 1e-9);
    }
    for (uint32_t e = 0; e < a->n_edges; e++) {
        uint32_t p = a->edge_patch[e];
        assert_true (p < a->n_patches);
        const double *b = a->patch_box + 4 * (size_t) p;
        double mx = 0.5 * (a->node_x[a->edge_from[e]] + a->node_x[a->edge_to[e]]);
        double my = 0.5 * (a->node_y[a->edge_from[e]] + a->node_y[a->edge_to[e]]);
        if (!(b[0] <= mx && mx <= b[2] && b[1] <= my && my <= b[3]))
            fail_msg ("edge %u midpoint (%.1f, %.1f) outside patch %u", e, mx, my, p);
    }
}

static void test_tiny (void **state)
{
    (void) state;
    area_t *a = make ("tiny", 1);
    check_structure (a);
    check_patches (a);
    assert_int_equal (a->n_feeders, 4);
    assert_int_equal (a->n_depots, 2);
    uint64_t total = area_total_customers (a);
    assert_true (total >= 150 && total <= 300);
    assert_true (a->n_patches >= 2);
    assert_string_equal (a->name, "synthetic-tiny-1");
    /* Two substations: the feeder roots stand at two distinct places
     * (breaker buses of one substation are a few metres apart). */
    uint32_t sites = 0;
    for (uint32_t f = 0; f < a->n_feeders; f++) {
        int fresh = 1;
        for (uint32_t g = 0; g < f; g++)
            if (hypot (a->node_x[a->feeder_root[f]] - a->node_x[a->feeder_root[g]],
                       a->node_y[a->feeder_root[f]] - a->node_y[a->feeder_root[g]]) < 50.0)
                fresh = 0;
        sites += fresh;
    }
    assert_int_equal (sites, 2);
    area_destroy (&a);
    assert_null (a);
}

static void test_city (void **state)
{
    (void) state;
    struct timespec t0, t1;
    clock_gettime (CLOCK_MONOTONIC, &t0);
    area_t *a = make ("city", 7);
    clock_gettime (CLOCK_MONOTONIC, &t1);
    double secs = (double) (t1.tv_sec - t0.tv_sec) + (double) (t1.tv_nsec - t0.tv_nsec) / 1e9;
    uint64_t total = area_total_customers (a);
    fprintf (stderr, "city: %u nodes, %u edges, %u feeders, %llu customers, %u patches, "
                     "generated in %.3f s\n", a->n_nodes, a->n_edges, a->n_feeders,
             (unsigned long long) total, a->n_patches, secs);
    check_structure (a);
    check_patches (a);
    assert_true (a->n_feeders >= 600);
    assert_true (total >= 300000);
    assert_true (a->n_depots >= 6 && a->n_depots <= 8);
    assert_string_equal (a->name, "synthetic-city-7");
    /* The Detroit footprint in UTM 17N, give or take a span. */
    for (uint32_t n = 0; n < a->n_nodes; n++) {
        assert_true (a->node_x[n] >= 314900.0 && a->node_x[n] <= 340100.0);
        assert_true (a->node_y[n] >= 4679900.0 && a->node_y[n] <= 4700100.0);
    }
    /* Patches tile the footprint: 9 x 7 cells of 3 km cover 25 x 20 km. */
    assert_int_equal (a->n_patches, 63);

    /* Vegetation is spatially correlated: consecutive service drops of the
     * same secondary node (metres apart) differ far less than random pairs
     * of drops across the city. Independent values in [0, 1] would give
     * equal mean absolute differences. */
    double near = 0, far = 0;
    uint32_t n_near = 0, n_far = 0;
    uint64_t lcg = 12345;
    for (uint32_t e = 1; e < a->n_edges; e++)
        if (a->edge_kind[e] == KIND_SERVICE && a->edge_kind[e - 1] == KIND_SERVICE &&
            a->edge_from[e] == a->edge_from[e - 1]) {
            near += fabs (a->edge_veg[e] - a->edge_veg[e - 1]);
            n_near++;
            lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
            uint32_t r = (uint32_t) ((lcg >> 33) % a->n_edges);
            far += fabs (a->edge_veg[e] - a->edge_veg[r]);
            n_far++;
        }
    assert_true (n_near > 1000);
    near /= n_near;
    far /= n_far;
    fprintf (stderr, "vegetation: mean |dv| neighbours %.3f, random pairs %.3f\n", near, far);
    assert_true (near < 0.6 * far);

    /* Downtown is more underground than the rest: primaries within 3 km of
     * the core centre (331000, 4686500) against those beyond 6 km. */
    uint32_t core_n = 0, core_ug = 0, out_n = 0, out_ug = 0;
    for (uint32_t e = 0; e < a->n_edges; e++) {
        if (a->edge_kind[e] != KIND_PRIMARY)
            continue;
        double d = hypot (a->node_x[a->edge_to[e]] - 331000.0, a->node_y[a->edge_to[e]] - 4686500.0);
        if (d < 3000.0) {
            core_n++;
            core_ug += !a->edge_overhead[e];
        } else if (d > 6000.0) {
            out_n++;
            out_ug += !a->edge_overhead[e];
        }
    }
    assert_true (core_n > 100 && out_n > 1000);
    assert_true ((double) core_ug / core_n > 2.0 * (double) out_ug / out_n);
    area_destroy (&a);
}

#define SAME_ARRAY(a, b, field, n) \
    assert_memory_equal ((a)->field, (b)->field, (size_t) (n) * sizeof *(a)->field)

static void check_identical (const area_t *a, const area_t *b)
{
    assert_string_equal (a->name, b->name);
    assert_int_equal (a->n_nodes, b->n_nodes);
    assert_int_equal (a->n_edges, b->n_edges);
    assert_int_equal (a->n_feeders, b->n_feeders);
    assert_int_equal (a->n_customers, b->n_customers);
    assert_int_equal (a->n_patches, b->n_patches);
    assert_int_equal (a->n_depots, b->n_depots);
    SAME_ARRAY (a, b, node_x, a->n_nodes);
    SAME_ARRAY (a, b, node_y, a->n_nodes);
    SAME_ARRAY (a, b, edge_from, a->n_edges);
    SAME_ARRAY (a, b, edge_to, a->n_edges);
    SAME_ARRAY (a, b, edge_kind, a->n_edges);
    SAME_ARRAY (a, b, edge_overhead, a->n_edges);
    SAME_ARRAY (a, b, edge_veg, a->n_edges);
    SAME_ARRAY (a, b, edge_length, a->n_edges);
    SAME_ARRAY (a, b, edge_patch, a->n_edges);
    SAME_ARRAY (a, b, edge_feeder, a->n_edges);
    SAME_ARRAY (a, b, feeder_root, a->n_feeders);
    SAME_ARRAY (a, b, cust_x, a->n_customers);
    SAME_ARRAY (a, b, cust_y, a->n_customers);
    SAME_ARRAY (a, b, cust_count, a->n_customers);
    SAME_ARRAY (a, b, cust_node, a->n_customers);
    SAME_ARRAY (a, b, patch_box, 4 * a->n_patches);
    SAME_ARRAY (a, b, depot_x, a->n_depots);
    SAME_ARRAY (a, b, depot_y, a->n_depots);
}

static void test_determinism (void **state)
{
    (void) state;
    const char *presets[] = {"tiny", "city"};
    for (int i = 0; i < 2; i++) {
        area_t *a = make (presets[i], 42), *b = make (presets[i], 42), *c = make (presets[i], 43);
        check_identical (a, b);
        /* Another seed: another area (different layout or attributes). */
        int differs = a->n_nodes != c->n_nodes || a->n_customers != c->n_customers ||
                      memcmp (a->node_x, c->node_x, a->n_nodes * sizeof *a->node_x) != 0 ||
                      memcmp (a->edge_veg, c->edge_veg, a->n_edges * sizeof *a->edge_veg) != 0;
        assert_true (differs);
        /* The vegetation itself must change, not only the geometry. */
        if (a->n_edges == c->n_edges)
            assert_memory_not_equal (a->edge_veg, c->edge_veg, a->n_edges * sizeof *a->edge_veg);
        area_destroy (&a);
        area_destroy (&b);
        area_destroy (&c);
    }
}

/* Counts hold for other seeds too, not only the one the numbers were
 * tuned on. */
static void test_city_seeds (void **state)
{
    (void) state;
    for (uint64_t seed = 1; seed <= 3; seed++) {
        area_t *a = make ("city", seed * 1000003);
        assert_int_equal (area_validate (a, err, sizeof err), 0);
        assert_true (a->n_feeders >= 600);
        assert_true (area_total_customers (a) >= 300000);
        area_destroy (&a);
        a = make ("tiny", seed * 1000003);
        check_structure (a);
        check_patches (a);
        uint64_t total = area_total_customers (a);
        assert_true (total >= 150 && total <= 300);
        area_destroy (&a);
    }
}

static void test_unknown_preset (void **state)
{
    (void) state;
    err[0] = '\0';
    assert_null (synth_area ("metropolis", 1, err, sizeof err));
    assert_non_null (strstr (err, "metropolis"));
    assert_non_null (strstr (err, "city"));
    assert_null (synth_area (NULL, 1, err, sizeof err));
    assert_int_equal (synth_preset_count (), 2);
    assert_string_equal (synth_preset_name (0), "city");
    assert_string_equal (synth_preset_name (1), "tiny");
    assert_null (synth_preset_name (2));
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_tiny),
        cmocka_unit_test (test_city),
        cmocka_unit_test (test_determinism),
        cmocka_unit_test (test_city_seeds),
        cmocka_unit_test (test_unknown_preset),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
