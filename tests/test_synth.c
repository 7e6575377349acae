/*
 * test_synth.c - the synthetic study-area generator: both presets are valid
 * radial areas with the documented structure, the city reaches Detroit
 * scale, every component sits in the patch holding its midpoint, and the
 * output is a pure function of (preset, seed). The sewer layer: Detroit
 * scale in the city, a tree of conduits draining to pumps and outfalls,
 * polyline lengths, the documented lift-station supply, and area_validate
 * refusing broken sewer invariants with a message.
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
    assert_int_equal (a->n_sewer_nodes, b->n_sewer_nodes);
    assert_int_equal (a->n_conduits, b->n_conduits);
    assert_int_equal (a->n_vertices, b->n_vertices);
    assert_int_equal (a->n_pumps, b->n_pumps);
    SAME_ARRAY (a, b, sewer_x, a->n_sewer_nodes);
    SAME_ARRAY (a, b, sewer_y, a->n_sewer_nodes);
    SAME_ARRAY (a, b, conduit_from, a->n_conduits);
    SAME_ARRAY (a, b, conduit_to, a->n_conduits);
    SAME_ARRAY (a, b, conduit_length, a->n_conduits);
    SAME_ARRAY (a, b, conduit_vert, a->n_conduits + 1);
    SAME_ARRAY (a, b, vert_x, a->n_vertices);
    SAME_ARRAY (a, b, vert_y, a->n_vertices);
    SAME_ARRAY (a, b, pump_node, a->n_pumps);
    SAME_ARRAY (a, b, pump_power_node, a->n_pumps);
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


/* ---- Sewer layer ---------------------------------------------------------- */

/* Structure every preset's sewer layer must have (docs/synthetic.md, "Sewer
 * network"), checked from the arrays alone. */
static void check_sewer (const area_t *a)
{
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    assert_true (a->n_pumps > 0 && a->n_conduits > 0);
    assert_int_equal (a->conduit_vert[0], 0);
    assert_int_equal (a->conduit_vert[a->n_conduits], a->n_vertices);
    uint32_t *down = malloc (a->n_sewer_nodes * sizeof *down);
    uint8_t *is_pump = calloc (a->n_sewer_nodes, 1);
    assert_non_null (down);
    assert_non_null (is_pump);
    for (uint32_t n = 0; n < a->n_sewer_nodes; n++)
        down[n] = UINT32_MAX;
    for (uint32_t c = 0; c < a->n_conduits; c++) {
        uint32_t v0 = a->conduit_vert[c], v1 = a->conduit_vert[c + 1];
        assert_true (v1 - v0 >= 2 && v1 - v0 <= 4);
        /* The polyline runs from the upstream manhole to the downstream one
         * and the conduit's length is the polyline's. */
        uint32_t f = a->conduit_from[c], t = a->conduit_to[c];
        assert_true (a->vert_x[v0] == a->sewer_x[f] && a->vert_y[v0] == a->sewer_y[f]);
        assert_true (a->vert_x[v1 - 1] == a->sewer_x[t] && a->vert_y[v1 - 1] == a->sewer_y[t]);
        double len = 0;
        for (uint32_t v = v0 + 1; v < v1; v++)
            len += hypot (a->vert_x[v] - a->vert_x[v - 1], a->vert_y[v] - a->vert_y[v - 1]);
        assert_true (fabs (len - a->conduit_length[c]) < 1e-6);
        assert_true (a->conduit_length[c] > 20.0);
        /* Tree-like collection: one way out of every manhole. */
        assert_int_equal (down[f], UINT32_MAX);
        down[f] = c;
    }
    for (uint32_t p = 0; p < a->n_pumps; p++) {
        assert_true (a->pump_node[p] < a->n_sewer_nodes);
        assert_true (a->pump_power_node[p] < a->n_nodes);
        assert_false (is_pump[a->pump_node[p]]);
        is_pump[a->pump_node[p]] = 1;
        /* The wet well stands 25 m beside the bus that feeds it. */
        uint32_t bus = a->pump_power_node[p], w = a->pump_node[p];
        assert_true (fabs (hypot (a->sewer_x[w] - a->node_x[bus],
                                  a->sewer_y[w] - a->node_y[bus]) - 25.0) < 1e-6);
    }
    /* Every manhole drains downstream through exactly one wet well to an
     * outfall (a node without an outgoing conduit), so a backup front from
     * any pump reaches a well-defined part of the network. */
    uint32_t outfalls = 0;
    for (uint32_t n = 0; n < a->n_sewer_nodes; n++) {
        if (down[n] == UINT32_MAX) {
            outfalls++;
            continue;
        }
        uint32_t cur = n, wells = 0, steps = 0;
        while (down[cur] != UINT32_MAX) {
            wells += is_pump[cur];
            cur = a->conduit_to[down[cur]];
            assert_true (++steps <= a->n_conduits);
        }
        assert_int_equal (wells, 1);
    }
    assert_int_equal (outfalls, a->n_pumps);
    free (down);
    free (is_pump);
}

/* Edges of the supply path of a bus, from the bus up to its feeder root. */
static uint32_t supply_path (const area_t *a, const uint32_t *in, uint32_t bus,
                             uint32_t *overhead, uint32_t *kinds_above_lateral)
{
    uint32_t n = 0;
    *overhead = 0;
    *kinds_above_lateral = 0;
    for (uint32_t cur = bus; in[cur] != UINT32_MAX; cur = a->edge_from[in[cur]]) {
        uint32_t e = in[cur];
        n++;
        *overhead += a->edge_overhead[e];
        *kinds_above_lateral += a->edge_kind[e] > KIND_LATERAL;
    }
    return n;
}

static uint32_t *incoming (const area_t *a)
{
    uint32_t *in = malloc (a->n_nodes * sizeof *in);
    assert_non_null (in);
    for (uint32_t n = 0; n < a->n_nodes; n++)
        in[n] = UINT32_MAX;
    for (uint32_t e = 0; e < a->n_edges; e++)
        in[a->edge_to[e]] = e;
    return in;
}

static void test_sewer_city (void **state)
{
    (void) state;
    area_t *a = make ("city", 7);
    check_sewer (a);
    fprintf (stderr, "city sewer: %u nodes, %u conduits, %u vertices, %u pumps\n",
             a->n_sewer_nodes, a->n_conduits, a->n_vertices, a->n_pumps);
    assert_true (a->n_conduits >= 10000);
    assert_true (a->n_pumps >= 20 && a->n_pumps <= 40);
    /* Lift-station supply: all but three draw from a feeder root (no wind
     * failure can reach them); the three overhead-fed ones sit below exactly
     * one overhead span, on the primary trunk. */
    uint32_t *in = incoming (a);
    uint32_t at_root = 0, exposed = 0;
    for (uint32_t p = 0; p < a->n_pumps; p++) {
        uint32_t oh, low;
        uint32_t spans = supply_path (a, in, a->pump_power_node[p], &oh, &low);
        if (spans == 0) {
            at_root++;
            continue;
        }
        assert_int_equal (low, 0);
        assert_true (oh <= 1);
        exposed += oh;
    }
    assert_int_equal (at_root, a->n_pumps - 3);
    assert_true (exposed >= 1);
    /* The sewers cover the footprint. */
    for (uint32_t n = 0; n < a->n_sewer_nodes; n++) {
        assert_true (a->sewer_x[n] >= 314900.0 && a->sewer_x[n] <= 340100.0);
        assert_true (a->sewer_y[n] >= 4679900.0 && a->sewer_y[n] <= 4700100.0);
    }
    free (in);
    area_destroy (&a);
}

static void test_sewer_tiny (void **state)
{
    (void) state;
    for (uint64_t seed = 1; seed <= 4; seed++) {
        area_t *a = make ("tiny", seed == 4 ? 7 : seed);
        check_sewer (a);
        assert_true (a->n_conduits >= 30 && a->n_conduits <= 60);
        assert_int_equal (a->n_pumps, 2);
        /* Both pumps can lose power: their supply paths have overhead spans
         * (the tiny area exists to exercise the coupled layer). */
        uint32_t *in = incoming (a);
        for (uint32_t p = 0; p < a->n_pumps; p++) {
            uint32_t oh, low;
            assert_true (supply_path (a, in, a->pump_power_node[p], &oh, &low) > 0);
            assert_true (oh > 0);
        }
        free (in);
        area_destroy (&a);
    }
}

/* area_validate refuses each broken sewer invariant with a message naming
 * the element; the area is repaired after each case. */
static void expect_invalid (const area_t *a, const char *needle)
{
    err[0] = '\0';
    assert_int_equal (area_validate (a, err, sizeof err), -1);
    if (!strstr (err, needle))
        fail_msg ("expected \"%s\" in \"%s\"", needle, err);
}

static void test_sewer_invalid (void **state)
{
    (void) state;
    area_t *a = make ("tiny", 7);
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    /* A second sewer layer is refused. */
    assert_int_equal (area_add_sewer (a, 1, 0, 0, 0), -1);

    uint32_t keep = a->conduit_to[5];
    a->conduit_to[5] = a->n_sewer_nodes;
    expect_invalid (a, "area: conduit 5 references sewer node");
    a->conduit_to[5] = keep;

    keep = a->pump_node[1];
    a->pump_node[1] = a->n_sewer_nodes + 3;
    expect_invalid (a, "area: pump 1 on sewer node");
    a->pump_node[1] = keep;

    keep = a->pump_power_node[0];
    a->pump_power_node[0] = a->n_nodes;
    expect_invalid (a, "area: pump 0 power node");
    a->pump_power_node[0] = keep;

    /* A conduit with one vertex: move the boundary between conduits 2 and
     * 3 so that conduit 2 keeps only its first vertex. */
    keep = a->conduit_vert[3];
    a->conduit_vert[3] = a->conduit_vert[2] + 1;
    expect_invalid (a, "area: conduit 2 has 1 vertices, needs at least 2");
    /* Offsets going backwards. */
    a->conduit_vert[3] = a->conduit_vert[2] - 1;
    expect_invalid (a, "area: conduit 2 vertex offsets");
    a->conduit_vert[3] = keep;

    /* Offsets that do not end at the vertex count. */
    a->conduit_vert[a->n_conduits]++;
    expect_invalid (a, "area: conduit vertex offsets must end at the vertex count");
    a->conduit_vert[a->n_conduits]--;
    a->conduit_vert[0] = 1;
    expect_invalid (a, "area: conduit vertex offsets must start at 0");
    a->conduit_vert[0] = 0;

    double len = a->conduit_length[4];
    a->conduit_length[4] = 0.0;
    expect_invalid (a, "area: conduit 4 length must be a finite value > 0");
    a->conduit_length[4] = len;

    a->conduit_from[6] = a->conduit_to[6];
    expect_invalid (a, "area: conduit 6 is a self-loop");
    area_destroy (&a);

    /* The repaired area is valid again (every case restored its field). */
    a = make ("tiny", 7);
    double x = a->sewer_x[0];
    a->sewer_x[0] = NAN;
    expect_invalid (a, "area: sewer node 0 has a non-finite coordinate");
    a->sewer_x[0] = x;
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    area_destroy (&a);

    /* An area without a sewer layer is valid; counts without arrays are not. */
    a = area_new (2, 1, 1, 0, 1, 0);
    assert_non_null (a);
    a->edge_from[0] = 0;
    a->edge_to[0] = 1;
    a->edge_length[0] = 10.0;
    a->patch_box[2] = a->patch_box[3] = 1.0;
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    a->n_pumps = 1;
    expect_invalid (a, "area: sewer counts are set but the sewer layer is not allocated");
    a->n_pumps = 0;
    assert_int_equal (area_add_sewer (a, 2, 1, 2, 1), 0);
    a->sewer_x[1] = 5.0;
    a->conduit_from[0] = 0;
    a->conduit_to[0] = 1;
    a->conduit_length[0] = 5.0;
    a->conduit_vert[0] = 0;
    a->conduit_vert[1] = 2;
    a->vert_x[1] = 5.0;
    a->pump_node[0] = 1;
    a->pump_power_node[0] = 1;
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    area_destroy (&a);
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
        cmocka_unit_test (test_sewer_city),
        cmocka_unit_test (test_sewer_tiny),
        cmocka_unit_test (test_sewer_invalid),
        cmocka_unit_test (test_unknown_preset),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
