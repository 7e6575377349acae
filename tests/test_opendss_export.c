/*
 * test_opendss_export.c - resil's OpenDSS export read back by its importer:
 * the synthetic areas (tiny and city presets) and every shared OpenDSS
 * model (imported, exported, imported again) give the same tree, customers,
 * kinds, overhead flags, lengths and coordinates. Node and edge ids differ
 * (the importer numbers breadth-first); the exported bus names "n<id>" map
 * them back.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "opendss.h"
#include "synth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char err[1024];

static void s_rmrf (const char *dir)
{
    char cmd[512];
    snprintf (cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal (system (cmd), 0);
}

/* Exports a, imports it back and checks the two are the same network. */
static void s_round_trip (const area_t *a, const char *what)
{
    char dir[] = "/tmp/test_opendss_export_XXXXXX";
    assert_non_null (mkdtemp (dir));
    if (opendss_export (a, dir, err, sizeof err) != 0)
        fail_msg ("%s: export: %s", what, err);
    char master[256];
    snprintf (master, sizeof master, "%s/Master.dss", dir);
    opendss_opts_t o;
    opendss_opts_defaults (&o);
    o.srid = a->srid;
    opendss_report_t r;
    opendss_names_t *nm = NULL;
    area_t *b = opendss_import_names (master, &o, &r, &nm, err, sizeof err);
    if (!b)
        fail_msg ("%s: import of the export: %s", what, err);
    assert_int_equal (area_validate (b, err, sizeof err), 0);
    if (b->n_nodes != a->n_nodes || b->n_edges != a->n_edges || b->n_feeders != a->n_feeders
        || b->n_customers != a->n_customers)
        fail_msg ("%s: %u/%u nodes, %u/%u edges, %u/%u feeders, %u/%u customer points", what,
                  b->n_nodes, a->n_nodes, b->n_edges, a->n_edges, b->n_feeders, a->n_feeders,
                  b->n_customers, a->n_customers);
    assert_int_equal (r.buses_placed, 0);
    assert_int_equal (r.dropped_loads, 0);
    /* b's node -> a's node, from the bus names. */
    uint32_t *map = malloc (b->n_nodes * sizeof *map), *in_a = malloc (a->n_nodes * sizeof *in_a);
    assert_non_null (map);
    assert_non_null (in_a);
    for (uint32_t n = 0; n < b->n_nodes; n++) {
        unsigned id;
        if (sscanf (nm->node_name[n], "n%u", &id) != 1 || id >= a->n_nodes)
            fail_msg ("%s: node %u is bus '%s'", what, n, nm->node_name[n]);
        map[n] = id;
        assert_true (b->node_x[n] == a->node_x[id] && b->node_y[n] == a->node_y[id]);
    }
    for (uint32_t n = 0; n < a->n_nodes; n++)
        in_a[n] = UINT32_MAX;
    for (uint32_t e = 0; e < a->n_edges; e++)
        in_a[a->edge_to[e]] = e;
    for (uint32_t f = 0; f < b->n_feeders; f++)
        assert_int_equal (map[b->feeder_root[f]], a->feeder_root[f]);
    unsigned bad = 0;
    for (uint32_t e = 0; e < b->n_edges; e++) {
        uint32_t to = map[b->edge_to[e]], ea = in_a[to];
        if (ea == UINT32_MAX || a->edge_from[ea] != map[b->edge_from[e]]
            || a->edge_kind[ea] != b->edge_kind[e] || a->edge_overhead[ea] != b->edge_overhead[e]
            || a->edge_feeder[ea] != b->edge_feeder[e]
            || fabs (a->edge_length[ea] - b->edge_length[e]) > 1e-9 * fmax (1.0, a->edge_length[ea])) {
            if (bad++ < 5)
                print_error ("%s: edge %s (%u -> %u): kind %d/%d overhead %d/%d feeder %u/%u "
                             "length %.17g/%.17g\n", what, nm->edge_name[e], map[b->edge_from[e]],
                             to, ea == UINT32_MAX ? -1 : a->edge_kind[ea], b->edge_kind[e],
                             ea == UINT32_MAX ? -1 : a->edge_overhead[ea], b->edge_overhead[e],
                             ea == UINT32_MAX ? 0 : a->edge_feeder[ea], b->edge_feeder[e],
                             ea == UINT32_MAX ? NAN : a->edge_length[ea], b->edge_length[e]);
        }
    }
    if (bad)
        fail_msg ("%s: %u of %u edges differ", what, bad, b->n_edges);
    /* Customers: the same points (count and customers) at every node. */
    uint64_t *ca = calloc (a->n_nodes, sizeof *ca), *cb = calloc (a->n_nodes, sizeof *cb);
    assert_non_null (ca);
    assert_non_null (cb);
    for (uint32_t c = 0; c < a->n_customers; c++)
        ca[a->cust_node[c]] += ((uint64_t) a->cust_count[c] << 20) + 1;
    for (uint32_t c = 0; c < b->n_customers; c++)
        cb[map[b->cust_node[c]]] += ((uint64_t) b->cust_count[c] << 20) + 1;
    assert_memory_equal (ca, cb, a->n_nodes * sizeof *ca);
    free (ca);
    free (cb);
    free (map);
    free (in_a);
    opendss_names_destroy (&nm);
    area_destroy (&b);
    s_rmrf (dir);
}

static void test_synthetic (void **state)
{
    (void) state;
    static const char *presets[] = {"tiny", "city"};
    for (size_t i = 0; i < 2; i++) {
        area_t *a = synth_area (presets[i], 7, err, sizeof err);
        if (!a)
            fail_msg ("%s", err);
        s_round_trip (a, presets[i]);
        area_destroy (&a);
    }
}

static void test_shared_models (void **state)
{
    (void) state;
    static const char *models[] = {
        "ieee/13Bus/IEEE13Nodeckt.dss", "ieee/34Bus/Run_IEEE34Mod1.dss", "ieee/37Bus/ieee37.dss",
        "ieee/123Bus/Run_IEEE123Bus.DSS", "epri-j1/Master_noPV.dss", "epri-ckt5/Master_ckt5.dss",
        "epri-ckt7/Master_ckt7.dss", "smart-ds-gso-udt14717/Master.dss"};
    const char *d = getenv ("RESIL_DATA_DIR");
    if (!d || !*d)
        fail_msg ("RESIL_DATA_DIR is not set: run the test through ctest");
    for (size_t i = 0; i < sizeof models / sizeof models[0]; i++) {
        char path[4096];
        snprintf (path, sizeof path, "%s/opendss/%s", d, models[i]);
        opendss_opts_t o;
        opendss_opts_defaults (&o);
        area_t *a = opendss_import (path, &o, NULL, err, sizeof err);
        if (!a)
            fail_msg ("%s: %s", models[i], err);
        s_round_trip (a, models[i]);
        area_destroy (&a);
    }
}

/* A folder that cannot be made is a clear error. */
static void test_bad_folder (void **state)
{
    (void) state;
    area_t *a = synth_area ("tiny", 7, err, sizeof err);
    assert_non_null (a);
    assert_int_equal (opendss_export (a, "/proc/no/such/place", err, sizeof err), -1);
    assert_non_null (strstr (err, "/proc/no/such/place"));
    area_destroy (&a);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_synthetic),
        cmocka_unit_test (test_shared_models),
        cmocka_unit_test (test_bad_folder),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
