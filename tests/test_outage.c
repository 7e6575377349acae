/*
 * test_outage.c - customers out on hand-built radial trees, and the area
 * validation the tree code relies on.
 *
 * The hand cases fix the answers in comments; a randomised case checks the
 * incremental forest against a brute-force walk of every customer's path
 * to its root, which shares no code with outage.c.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "area.h"
#include "outage.h"
#include "rng.h"

#include <stdlib.h>
#include <string.h>

static char err[256];

/*
 * Node 0 is the root of feeder 0.
 *   e0: 0->1   e1: 1->2   e2: 2->3   e3: 1->4   e4: 4->5   e5: 0->6
 * Customers: node1 10, node2 20, node3 30, node4 40, node5 50, node6 60.
 * Subtree customers: e0 150, e1 50, e2 30, e3 90, e4 50, e5 60; total 210.
 */
static area_t *hand_area (void)
{
    area_t *a = area_new (7, 6, 1, 6, 1, 1);
    uint32_t from[] = {0, 1, 2, 1, 4, 0}, to[] = {1, 2, 3, 4, 5, 6};
    for (uint32_t e = 0; e < 6; e++) {
        a->edge_from[e] = from[e];
        a->edge_to[e] = to[e];
        a->edge_length[e] = 100.0;
        a->edge_overhead[e] = 1;
    }
    for (uint32_t c = 0; c < 6; c++) {
        a->cust_node[c] = c + 1;
        a->cust_count[c] = 10 * (c + 1);
    }
    a->feeder_root[0] = 0;
    a->patch_box[2] = a->patch_box[3] = 1.0;
    return a;
}

static void test_tree (void **state)
{
    (void) state;
    area_t *a = hand_area ();
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    outage_tree_t *t = outage_tree_new (a, err, sizeof err);
    assert_non_null (t);
    uint64_t want[] = {150, 50, 30, 90, 50, 60};
    for (int e = 0; e < 6; e++)
        assert_int_equal (t->sub_cust[e], want[e]);
    assert_int_equal (t->total_customers, 210);
    /* e2 is below e0 and e1, not below e3 or e5. */
    assert_true (t->tin[0] < t->tin[2] && t->tin[2] < t->tout[0]);
    assert_true (t->tin[1] < t->tin[2] && t->tin[2] < t->tout[1]);
    assert_false (t->tin[3] < t->tin[2] && t->tin[2] < t->tout[3]);
    assert_false (t->tin[5] < t->tin[2] && t->tin[2] < t->tout[5]);
    outage_tree_destroy (&t);
    assert_null (t);
    area_destroy (&a);
}

/* Nested failures e2 (local 0), e0 (local 1), e1 (local 2). */
static void test_nested (void **state)
{
    (void) state;
    area_t *a = hand_area ();
    outage_tree_t *t = outage_tree_new (a, err, sizeof err);
    outage_t *o = outage_new (t);
    uint32_t edges[] = {2, 0, 1};
    assert_int_equal (outage_reset (o, 3, edges, err, sizeof err), 0);
    assert_int_equal (outage_forest_parent (o, 1), OUTAGE_NONE);
    assert_int_equal (outage_forest_parent (o, 2), 1);
    assert_int_equal (outage_forest_parent (o, 0), 2);

    outage_fail (o, 0); /* e2: node 3 out */
    assert_int_equal (outage_customers_out (o), 30);
    assert_int_equal (outage_criticality (o, 0), 30);
    outage_fail (o, 1); /* e0: everything below node 0 except feeder e5 */
    assert_int_equal (outage_customers_out (o), 150);
    assert_int_equal (outage_criticality (o, 0), 0);   /* e0 above it */
    assert_int_equal (outage_criticality (o, 1), 120); /* 150 - 30 under e2 */
    outage_fail (o, 2); /* e1 between them: nothing new is out */
    assert_int_equal (outage_customers_out (o), 150);
    assert_int_equal (outage_criticality (o, 1), 100); /* 150 - 50 under e1 */
    assert_int_equal (outage_criticality (o, 2), 0);

    /* Repairing e0 restores only what has no failure upstream: 100. */
    outage_repair (o, 1);
    assert_int_equal (outage_customers_out (o), 50);
    assert_int_equal (outage_criticality (o, 2), 20); /* 50 - 30 under e2 */
    assert_int_equal (outage_criticality (o, 0), 0);
    outage_repair (o, 0); /* e2 under e1: restores nothing yet */
    assert_int_equal (outage_customers_out (o), 50);
    assert_int_equal (outage_criticality (o, 2), 50);
    outage_repair (o, 2);
    assert_int_equal (outage_customers_out (o), 0);
    assert_int_equal (outage_criticality (o, 2), 0); /* not active */

    /* Same failures, repairs bottom-up: e1 then e2 change nothing while e0
     * is down; e0 then restores all 150. */
    assert_int_equal (outage_reset (o, 3, edges, err, sizeof err), 0);
    outage_fail (o, 0);
    outage_fail (o, 1);
    outage_fail (o, 2);
    outage_repair (o, 2);
    assert_int_equal (outage_customers_out (o), 150);
    assert_int_equal (outage_criticality (o, 1), 120);
    outage_repair (o, 0);
    assert_int_equal (outage_customers_out (o), 150);
    assert_int_equal (outage_criticality (o, 1), 150);
    outage_repair (o, 1);
    assert_int_equal (outage_customers_out (o), 0);
    outage_destroy (&o);
    outage_tree_destroy (&t);
    area_destroy (&a);
}

/* Siblings and a failure on another branch: e1 and e3 out together cut
 * 50 + 90; e5 adds 60; repairing e3 leaves e4's 50 in only if e4 failed. */
static void test_siblings (void **state)
{
    (void) state;
    area_t *a = hand_area ();
    outage_tree_t *t = outage_tree_new (a, err, sizeof err);
    outage_t *o = outage_new (t);
    uint32_t edges[] = {1, 3, 5, 4};
    assert_int_equal (outage_reset (o, 4, edges, err, sizeof err), 0);
    outage_fail (o, 0);
    outage_fail (o, 1);
    assert_int_equal (outage_customers_out (o), 140);
    outage_fail (o, 2);
    assert_int_equal (outage_customers_out (o), 200);
    outage_fail (o, 3); /* e4 below e3 */
    assert_int_equal (outage_criticality (o, 1), 40);
    outage_repair (o, 1);
    assert_int_equal (outage_customers_out (o), 160); /* node 5's 50 still out */
    outage_destroy (&o);
    outage_tree_destroy (&t);
    area_destroy (&a);
}

static void test_reset_errors (void **state)
{
    (void) state;
    area_t *a = hand_area ();
    outage_tree_t *t = outage_tree_new (a, err, sizeof err);
    outage_t *o = outage_new (t);
    uint32_t dup[] = {1, 3, 1};
    assert_int_equal (outage_reset (o, 3, dup, err, sizeof err), -1);
    assert_non_null (strstr (err, "twice"));
    uint32_t range[] = {6};
    assert_int_equal (outage_reset (o, 1, range, err, sizeof err), -1);
    assert_non_null (strstr (err, "out of range"));
    outage_destroy (&o);
    outage_tree_destroy (&t);
    area_destroy (&a);
}

/* Brute force: customers out = those whose root path crosses an active edge. */
static uint64_t brute_out (const area_t *a, const uint32_t *in_edge, const uint8_t *down)
{
    uint64_t out = 0;
    for (uint32_t c = 0; c < a->n_customers; c++) {
        for (uint32_t n = a->cust_node[c]; in_edge[n] != UINT32_MAX; n = a->edge_from[in_edge[n]])
            if (down[in_edge[n]]) {
                out += a->cust_count[c];
                break;
            }
    }
    return out;
}

/* Random trees (each new node hangs off a random earlier node), random
 * failure sets and random interleavings of failures and repairs. After
 * every step the total and the criticality of every active component
 * (brute force: the drop in customers out if it alone were repaired, when
 * nothing above it is down) must match. */
static void test_random_vs_brute (void **state)
{
    (void) state;
    rng_t r;
    rng_seed64 (&r, 42);
    for (int round = 0; round < 20; round++) {
        uint32_t nn = 60 + rng_below (&r, 100);
        area_t *a = area_new (nn, nn - 2, 2, nn, 1, 1);
        uint32_t *in_edge = malloc (nn * sizeof *in_edge);
        a->feeder_root[0] = 0;
        a->feeder_root[1] = 1;
        in_edge[0] = in_edge[1] = UINT32_MAX;
        for (uint32_t n = 2; n < nn; n++) {
            uint32_t e = n - 2;
            a->edge_from[e] = rng_below (&r, n);
            a->edge_to[e] = n;
            a->edge_length[e] = 50.0;
            in_edge[n] = e;
        }
        for (uint32_t c = 0; c < nn; c++) {
            a->cust_node[c] = c;
            a->cust_count[c] = 1 + rng_below (&r, 9);
        }
        a->patch_box[2] = a->patch_box[3] = 1.0;
        assert_int_equal (area_validate (a, err, sizeof err), 0);
        outage_tree_t *t = outage_tree_new (a, err, sizeof err);
        assert_non_null (t);
        outage_t *o = outage_new (t);

        uint32_t ne = nn - 2, k = 0;
        uint32_t *edges = malloc (ne * sizeof *edges);
        for (uint32_t e = 0; e < ne; e++)
            if (rng_below (&r, 3) == 0)
                edges[k++] = e;
        assert_int_equal (outage_reset (o, k, edges, err, sizeof err), 0);
        uint8_t *down = calloc (ne, 1);
        uint8_t *state_of = calloc (k ? k : 1, 1); /* 0 pending, 1 active, 2 repaired */
        uint32_t done = 0;
        while (done < k) {
            uint32_t i = rng_below (&r, k);
            if (state_of[i] == 0) {
                outage_fail (o, i);
                state_of[i] = 1;
                down[edges[i]] = 1;
            } else if (state_of[i] == 1) {
                outage_repair (o, i);
                state_of[i] = 2;
                down[edges[i]] = 0;
                done++;
            } else
                continue;
            uint64_t want = brute_out (a, in_edge, down);
            assert_int_equal (outage_customers_out (o), want);
            for (uint32_t j = 0; j < k; j++) {
                if (state_of[j] != 1)
                    continue;
                down[edges[j]] = 0;
                uint64_t gain = want - brute_out (a, in_edge, down);
                down[edges[j]] = 1;
                assert_int_equal (outage_criticality (o, j), gain);
            }
        }
        free (edges);
        free (down);
        free (state_of);
        free (in_edge);
        outage_destroy (&o);
        outage_tree_destroy (&t);
        area_destroy (&a);
    }
}

/* area_validate names the first broken invariant. */
static void test_area_validate (void **state)
{
    (void) state;
    area_t *a = hand_area ();
    a->edge_to[3] = 2; /* node 2 gets two incoming edges */
    assert_int_equal (area_validate (a, err, sizeof err), -1);
    assert_non_null (strstr (err, "two incoming edges"));
    area_destroy (&a);

    a = hand_area ();
    a->edge_from[0] = 2; /* 1 -> 2 -> 1 ... a cycle cut off from the root */
    assert_int_equal (area_validate (a, err, sizeof err), -1);
    assert_non_null (strstr (err, "cycle"));
    area_destroy (&a);

    a = hand_area ();
    a->edge_from[5] = 7; /* out of range */
    assert_int_equal (area_validate (a, err, sizeof err), -1);
    assert_non_null (strstr (err, "edge 5"));
    area_destroy (&a);

    a = hand_area ();
    a->edge_patch[2] = 1;
    assert_int_equal (area_validate (a, err, sizeof err), -1);
    assert_non_null (strstr (err, "patch"));
    area_destroy (&a);

    a = hand_area ();
    a->feeder_root[0] = 1; /* node 1 has an incoming edge; node 0 unreachable */
    assert_int_equal (area_validate (a, err, sizeof err), -1);
    assert_non_null (strstr (err, "root"));
    area_destroy (&a);

    assert_string_equal (comp_kind_name (KIND_SERVICE), "service");
    assert_int_equal (comp_kind_from_name ("lateral"), KIND_LATERAL);
    assert_int_equal (comp_kind_from_name ("tower"), -1);
    assert_null (comp_kind_name (KIND_COUNT));
    a = hand_area ();
    assert_int_equal (area_total_customers (a), 210);
    area_destroy (&a);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_tree),
        cmocka_unit_test (test_nested),
        cmocka_unit_test (test_siblings),
        cmocka_unit_test (test_reset_errors),
        cmocka_unit_test (test_random_vs_brute),
        cmocka_unit_test (test_area_validate),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
