/*
 * test_db_area.c - common/db_area.c against a real PostgreSQL/PostGIS: the
 * synthetic tiny area (power graph and sewer layer) stored with
 * db_store_area and loaded back with db_load_area equals the original in
 * every array, bit for bit; storing it twice keeps one copy and the same id;
 * an unknown name is an error that lists the stored names; a table damaged
 * by hand is an error naming it; each area's nodes, components and
 * customers are a partition of their own with the parents' indexes, and a
 * store that fails half-way leaves no partition behind. The database is created fresh for this
 * program and dropped at the end.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>

#include <cmocka.h>

#include "db.h"
#include "db_area.h"
#include "synth.h"
#include "testdb.h"

static char s_db[128], s_ci[4096];
static PGconn *s_conn;

static int setup (void **state)
{
    return tu_db_open ("resil_test_db_area", s_db, sizeof s_db, s_ci, sizeof s_ci, &s_conn);
}

static int teardown (void **state)
{
    tu_db_close (s_db, &s_conn);
    return 0;
}

#define SAME(field, n)                                                                  \
    do {                                                                                \
        if ((n) > 0)                                                                    \
            assert_memory_equal (a->field, b->field, (size_t) (n) * sizeof *a->field); \
    } while (0)

static void assert_areas_equal (const area_t *a, const area_t *b)
{
    assert_string_equal (a->name, b->name);
    assert_int_equal (a->srid, b->srid);
    assert_int_equal (a->n_nodes, b->n_nodes);
    assert_int_equal (a->n_edges, b->n_edges);
    assert_int_equal (a->n_feeders, b->n_feeders);
    assert_int_equal (a->n_customers, b->n_customers);
    assert_int_equal (a->n_patches, b->n_patches);
    assert_int_equal (a->n_depots, b->n_depots);
    SAME (node_x, a->n_nodes);
    SAME (node_y, a->n_nodes);
    SAME (edge_from, a->n_edges);
    SAME (edge_to, a->n_edges);
    SAME (edge_kind, a->n_edges);
    SAME (edge_overhead, a->n_edges);
    SAME (edge_veg, a->n_edges);
    SAME (edge_length, a->n_edges);
    SAME (edge_patch, a->n_edges);
    SAME (edge_feeder, a->n_edges);
    SAME (feeder_root, a->n_feeders);
    SAME (cust_x, a->n_customers);
    SAME (cust_y, a->n_customers);
    SAME (cust_count, a->n_customers);
    SAME (cust_node, a->n_customers);
    SAME (patch_box, 4 * a->n_patches);
    SAME (depot_x, a->n_depots);
    SAME (depot_y, a->n_depots);
    assert_int_equal (a->n_sewer_nodes, b->n_sewer_nodes);
    assert_int_equal (a->n_conduits, b->n_conduits);
    assert_int_equal (a->n_vertices, b->n_vertices);
    assert_int_equal (a->n_pumps, b->n_pumps);
    SAME (sewer_x, a->n_sewer_nodes);
    SAME (sewer_y, a->n_sewer_nodes);
    SAME (conduit_from, a->n_conduits);
    SAME (conduit_to, a->n_conduits);
    SAME (conduit_length, a->n_conduits);
    SAME (conduit_vert, a->n_conduits + (a->n_conduits ? 1 : 0));
    SAME (vert_x, a->n_vertices);
    SAME (vert_y, a->n_vertices);
    SAME (pump_node, a->n_pumps);
    SAME (pump_power_node, a->n_pumps);
}

static void test_round_trip_exact (void **state)
{
    char err[1024];
    area_t *a = synth_area ("tiny", 7, err, sizeof err);
    assert_non_null (a);
    /* The tiny preset has a sewer layer, so both halves are compared. */
    assert_true (a->n_pumps > 0 && a->n_conduits > 0);
    int32_t id1 = -1, id2 = -1, id3 = -1;
    assert_int_equal (db_store_area (s_conn, a, &id1, err, sizeof err), 0);
    assert_true (id1 > 0);
    area_t *b = NULL;
    int rc = db_load_area (s_conn, a->name, &b, &id2, err, sizeof err);
    if (rc != 0)
        fprintf (stderr, "%s\n", err);
    assert_int_equal (rc, 0);
    assert_int_equal (id1, id2);
    assert_areas_equal (a, b);
    area_destroy (&b);

    /* Idempotent: a second store finds the area by name and adds nothing. */
    long before = tu_query_long (s_ci, "SELECT count(*) FROM resil.components");
    assert_int_equal (db_store_area (s_conn, a, &id3, err, sizeof err), 0);
    assert_int_equal (id3, id1);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.areas"), 1);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.components"), before);
    assert_int_equal (before, (long) a->n_edges);
    assert_int_equal (PQtransactionStatus (s_conn), PQTRANS_IDLE);
    area_destroy (&a);
}

static void test_unknown_lists_names (void **state)
{
    char err[1024];
    area_t *a = synth_area ("tiny", 7, err, sizeof err);
    assert_non_null (a);
    assert_int_equal (db_store_area (s_conn, a, NULL, err, sizeof err), 0);
    area_t *b = (area_t *) 1;
    assert_int_equal (db_load_area (s_conn, "no-such-area", &b, NULL, err, sizeof err), -1);
    assert_null (b);
    assert_non_null (strstr (err, "\"no-such-area\" is not stored"));
    assert_non_null (strstr (err, a->name));
    area_destroy (&a);
}

static void test_damaged_table (void **state)
{
    char err[1024];
    area_t *a = synth_area ("tiny", 11, err, sizeof err);
    assert_non_null (a);
    snprintf (a->name, sizeof a->name, "damaged");
    int32_t id = 0;
    assert_int_equal (db_store_area (s_conn, a, &id, err, sizeof err), 0);
    char sql[256];
    snprintf (sql, sizeof sql, "DELETE FROM resil.customers WHERE area_id = %d AND cust_id = 0",
              (int) id);
    assert_int_equal (tu_exec (s_ci, sql), 0);
    area_t *b = NULL;
    assert_int_equal (db_load_area (s_conn, "damaged", &b, NULL, err, sizeof err), -1);
    assert_null (b);
    assert_non_null (strstr (err, "resil.customers"));
    area_destroy (&a);
}

/* How many partitions named resil_parts.<table>_<id> resil.<table> has (0
 * or 1), and how many of that partition's indexes are attached to the
 * parent's. */
static void s_partition (const char *table, int id, long *n_parts, long *n_indexes)
{
    char sql[512];
    snprintf (sql, sizeof sql,
              "SELECT count(*) FROM pg_inherits i JOIN pg_class c ON c.oid = i.inhrelid "
              "JOIN pg_namespace n ON n.oid = c.relnamespace WHERE i.inhparent = "
              "'resil.%s'::regclass AND n.nspname = 'resil_parts' AND c.relname = '%s_%d'",
              table, table, id);
    *n_parts = tu_query_long (s_ci, sql);
    snprintf (sql, sizeof sql,
              "SELECT count(*) FROM pg_index x JOIN pg_inherits i ON i.inhrelid = "
              "x.indexrelid WHERE x.indrelid = 'resil_parts.%s_%d'::regclass",
              table, id);
    *n_indexes = tu_query_long (s_ci, sql);
}

static void test_partitions (void **state)
{
    char err[1024];
    area_t *a = synth_area ("tiny", 3, err, sizeof err);
    assert_non_null (a);
    snprintf (a->name, sizeof a->name, "partition-a");
    int32_t ida = 0, idb = 0;
    assert_int_equal (db_store_area (s_conn, a, &ida, err, sizeof err), 0);
    snprintf (a->name, sizeof a->name, "partition-b");
    assert_int_equal (db_store_area (s_conn, a, &idb, err, sizeof err), 0);
    assert_true (ida != idb);
    static const char *const tables[3] = {"nodes", "components", "customers"};
    /* Primary key and GiST each; components and customers also the
     * (area_id, feeder) btree. */
    static const long n_index[3] = {2, 3, 3};
    for (int t = 0; t < 3; t++) {
        long np = 0, ni = 0;
        s_partition (tables[t], ida, &np, &ni);
        assert_int_equal (np, 1);
        assert_int_equal (ni, n_index[t]);
        s_partition (tables[t], idb, &np, &ni);
        assert_int_equal (np, 1);
        assert_int_equal (ni, n_index[t]);
    }
    char sql[256];
    snprintf (sql, sizeof sql, "SELECT count(*) FROM resil.components WHERE area_id = %d",
              (int) idb);
    assert_int_equal (tu_query_long (s_ci, sql), (long) a->n_edges);
    snprintf (sql, sizeof sql, "SELECT count(*) FROM resil_parts.customers_%d", (int) ida);
    assert_int_equal (tu_query_long (s_ci, sql), (long) a->n_customers);
    /* The customers partition has statistics for the spatial joins. */
    snprintf (sql, sizeof sql, "SELECT count(*) FROM pg_stats WHERE schemaname = "
              "'resil_parts' AND tablename = 'customers_%d'", (int) ida);
    assert_true (tu_query_long (s_ci, sql) > 0);

    /* A value the components table refuses (veg > 1) fails the store after
     * the nodes partition was made: nothing of the area is left. */
    long parts = tu_query_long (s_ci, "SELECT count(*) FROM pg_tables WHERE schemaname = "
                                      "'resil_parts'");
    snprintf (a->name, sizeof a->name, "partition-bad");
    a->edge_veg[0] = 2.0f;
    assert_int_equal (db_store_area (s_conn, a, NULL, err, sizeof err), -1);
    assert_non_null (strstr (err, "resil.components"));
    assert_int_equal (PQtransactionStatus (s_conn), PQTRANS_IDLE);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM pg_tables WHERE schemaname = "
                                           "'resil_parts'"), parts);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.areas WHERE name = "
                                           "'partition-bad'"), 0);
    area_destroy (&a);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_round_trip_exact),
        cmocka_unit_test (test_unknown_lists_names),
        cmocka_unit_test (test_damaged_table),
        cmocka_unit_test (test_partitions),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
