/*
 * test_restore.c - each repair-ordering policy and both repair-start rules
 * on hand-built cases whose pick order and restoration times are worked
 * out by hand in the comments. Speed is 40 km/h = 40 000 m/h throughout,
 * so 20 km of travel is 0.5 h.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "area.h"
#include "outage.h"
#include "restore.h"
#include "rng.h"
#include "study.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static char err[256];

/* Two feeders: feeder 0 rooted at node 0, feeder 1 at node 5.
 *   e0: 0->1 (node 1: c0 customers)   e4: 1->6 (node 6: c4)
 *   e1: 5->2 (c1)  e2: 5->3 (c2)  e3: 5->4 (c3)
 * Positions of jobs are given directly in restore_jobs_t; node coordinates
 * do not matter to restore.c. */
typedef struct {
    area_t *area;
    outage_tree_t *tree;
    outage_t *outage;
    restore_t *rs;
} fixture_t;

static void fixture_init (fixture_t *f, const uint32_t cust[5])
{
    area_t *a = area_new (7, 5, 2, 5, 1, 1);
    uint32_t from[] = {0, 5, 5, 5, 1}, to[] = {1, 2, 3, 4, 6};
    for (uint32_t e = 0; e < 5; e++) {
        a->edge_from[e] = from[e];
        a->edge_to[e] = to[e];
        a->edge_length[e] = 100.0;
        a->edge_feeder[e] = e == 0 || e == 4 ? 0 : 1;
        a->cust_node[e] = to[e];
        a->cust_count[e] = cust[e];
    }
    a->feeder_root[0] = 0;
    a->feeder_root[1] = 5;
    a->patch_box[2] = a->patch_box[3] = 1.0;
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    f->area = a;
    f->tree = outage_tree_new (a, err, sizeof err);
    assert_non_null (f->tree);
    f->outage = outage_new (f->tree);
    f->rs = restore_new ();
    assert_non_null (f->outage);
    assert_non_null (f->rs);
}

static void fixture_fini (fixture_t *f)
{
    restore_destroy (&f->rs);
    outage_destroy (&f->outage);
    outage_tree_destroy (&f->tree);
    area_destroy (&f->area);
}

static void base_cfg (config_t *cfg, policy_t p)
{
    config_defaults (cfg);
    cfg->crews = 1;
    cfg->speed_kmh = 40.0;
    cfg->policy = p;
}

/* No hour reaches the safety gust: T0 = 0, starts always allowed. */
static const float calm[3] = {5.0f, 5.0f, 5.0f};

static int run (fixture_t *f, const config_t *cfg, const restore_jobs_t *jobs,
                const float *hour_max, uint32_t n_hours, uint64_t seed,
                double *restored, uint32_t *order)
{
    uint32_t next_ok[16];
    restore_window_t w;
    restore_window_init (&w, next_ok, hour_max, n_hours, cfg);
    if (outage_reset (f->outage, jobs->n, jobs->edge, err, sizeof err) != 0)
        return -1;
    rng_t r;
    rng_seed64 (&r, seed);
    double depot[1] = {0.0};
    return restore_run (f->rs, cfg, depot, depot, 1, f->area->n_feeders, jobs, &w,
                        f->outage, &r, restored, order, err, sizeof err);
}

/* Three jobs failed at t = 0, customers A (e1) 10, B (e2) 20, C (e3) 30;
 * sites A (40 km, 0), B (-20 km, 0), C (0, 80 km); one crew at the depot
 * (0, 0); every repair takes 2 h. */
static const uint32_t abc_edge[] = {1, 2, 3};
static const double abc_t[] = {0, 0, 0};
static const double abc_x[] = {40000, -20000, 0};
static const double abc_y[] = {0, 0, 80000};
static const uint32_t abc_feeder[] = {1, 1, 1};
static const double abc_dur[] = {2, 2, 2};
static const restore_jobs_t abc = {3, abc_edge, abc_t, abc_x, abc_y, abc_feeder, abc_dur};
static const uint32_t abc_cust[5] = {0, 10, 20, 30, 0};

/* proximity: B (0.5 h away) done 2.5; from B, A is 60 km (1.5 h) and C
 * 82.5 km: A done 6.0; from A, C is sqrt(40^2+80^2) km = 2.2360680 h: done
 * 10.2360680. Customers out: 60 on [0, 2.5), 40 to 6, 30 to 10.236. */
static void test_proximity (void **state)
{
    (void) state;
    fixture_t f;
    fixture_init (&f, abc_cust);
    config_t cfg;
    base_cfg (&cfg, POLICY_PROXIMITY);
    double rt[3];
    uint32_t order[3];
    assert_int_equal (run (&f, &cfg, &abc, calm, 3, 1, rt, order), 0);
    assert_int_equal (order[0], 1);
    assert_int_equal (order[1], 0);
    assert_int_equal (order[2], 2);
    assert_true (fabs (rt[1] - 2.5) < 1e-12);
    assert_true (fabs (rt[0] - 6.0) < 1e-12);
    assert_true (fabs (rt[2] - (8.0 + sqrt (5.0))) < 1e-12);
    size_t n;
    const step_t *s = restore_steps (f.rs, &n);
    assert_int_equal (n, 4);
    assert_true (s[0].t == 0.0 && s[0].out == 60);
    assert_true (fabs (s[1].t - 2.5) < 1e-12 && s[1].out == 40);
    assert_true (fabs (s[2].t - 6.0) < 1e-12 && s[2].out == 30);
    assert_true (s[3].out == 0);
    fixture_fini (&f);
}

/* criticality: C (30) then B (20) then A (10). C: 2 h travel, done 4; B is
 * sqrt(20^2+80^2) km = 2.0615528 h away, done 8.0615528; A is 60 km
 * (1.5 h): done 11.5615528. */
static void test_criticality (void **state)
{
    (void) state;
    fixture_t f;
    fixture_init (&f, abc_cust);
    config_t cfg;
    base_cfg (&cfg, POLICY_CRITICALITY);
    double rt[3];
    uint32_t order[3];
    assert_int_equal (run (&f, &cfg, &abc, calm, 3, 1, rt, order), 0);
    assert_int_equal (order[0], 2);
    assert_int_equal (order[1], 1);
    assert_int_equal (order[2], 0);
    double b = 4.0 + 2.0 + sqrt (20.0 * 20 + 80 * 80) / 40.0;
    assert_true (fabs (rt[2] - 4.0) < 1e-12);
    assert_true (fabs (rt[1] - b) < 1e-12);
    assert_true (fabs (rt[0] - (b + 3.5)) < 1e-12);
    fixture_fini (&f);
}

/* Criticality counts only what a repair restores now: e0 (10 customers on
 * node 1) sits above e4 (100 on node 6). With e0, e4 and e1 (40) down,
 * repairing e4 restores 0, e0 restores 10 and e1 40: e1 goes first, then
 * e0 (10 > 0), then e4 (now 100). Ties at equal criticality go nearest:
 * checked by making e0 and e1 equal below. */
static void test_criticality_nested (void **state)
{
    (void) state;
    uint32_t cust[5] = {10, 40, 0, 0, 100};
    fixture_t f;
    fixture_init (&f, cust);
    config_t cfg;
    base_cfg (&cfg, POLICY_CRITICALITY);
    uint32_t edge[] = {0, 1, 4};
    double t[] = {0, 0, 0}, x[] = {1000, 50000, 500}, y[] = {0, 0, 0};
    uint32_t feeder[] = {0, 1, 0};
    double dur[] = {1, 1, 1};
    restore_jobs_t jobs = {3, edge, t, x, y, feeder, dur};
    uint32_t order[3];
    assert_int_equal (run (&f, &cfg, &jobs, calm, 3, 1, NULL, order), 0);
    assert_int_equal (order[0], 1);
    assert_int_equal (order[1], 0);
    assert_int_equal (order[2], 2);
    fixture_fini (&f);

    uint32_t tie[5] = {40, 40, 0, 0, 100};
    fixture_init (&f, tie);
    assert_int_equal (run (&f, &cfg, &jobs, calm, 3, 1, NULL, order), 0);
    assert_int_equal (order[0], 0); /* 40 = 40, e0's site is nearer */
    fixture_fini (&f);
}

/* hybrid: X (e0, feeder 0, 100 customers, 40 km), Y (e1, feeder 1, 50,
 * 10 km), Z1 (e2, feeder 1, 10, 80 km north), Z2 (e3, feeder 1, 10, 80 km
 * south). max crit 100, max backlog 3 (feeder 1), max distance 80 km.
 * With b = 1: X 1 + 1/3 - 0.5 = 0.833, Y 0.5 + 1 - 0.125 = 1.375, Z 0.1:
 * Y first. With b(t) = 0 (t = T0 with a 24 h ramp) or w_b = 0: X 0.5,
 * Y 0.375: X first. */
static void test_hybrid (void **state)
{
    (void) state;
    uint32_t cust[5] = {100, 50, 10, 10, 0};
    fixture_t f;
    fixture_init (&f, cust);
    config_t cfg;
    base_cfg (&cfg, POLICY_HYBRID);
    uint32_t edge[] = {0, 1, 2, 3};
    double t[] = {0, 0, 0, 0};
    double x[] = {40000, 10000, 0, 0}, y[] = {0, 0, 80000, -80000};
    uint32_t feeder[] = {0, 1, 1, 1};
    double dur[] = {2, 2, 2, 2};
    restore_jobs_t jobs = {4, edge, t, x, y, feeder, dur};
    uint32_t order[4];

    cfg.backlog_ramp_h = 0.0; /* b = 1 at once */
    assert_int_equal (run (&f, &cfg, &jobs, calm, 3, 1, NULL, order), 0);
    assert_int_equal (order[0], 1);

    cfg.backlog_ramp_h = 24.0; /* b(0) = 0 */
    assert_int_equal (run (&f, &cfg, &jobs, calm, 3, 1, NULL, order), 0);
    assert_int_equal (order[0], 0);

    cfg.backlog_ramp_h = 0.0;
    cfg.w_b = 0.0;
    assert_int_equal (run (&f, &cfg, &jobs, calm, 3, 1, NULL, order), 0);
    assert_int_equal (order[0], 0);

    /* Distance only: the proximity order Y (10 km), X (30 km on from Y),
     * then Z1 / Z2 at equal distance from X: the lower edge id, Z1. */
    cfg.w_c = 0.0;
    cfg.w_d = 1.0;
    assert_int_equal (run (&f, &cfg, &jobs, calm, 3, 1, NULL, order), 0);
    assert_int_equal (order[0], 1);
    assert_int_equal (order[1], 0);
    assert_int_equal (order[2], 2);
    assert_int_equal (order[3], 3);
    fixture_fini (&f);
}

/* random: over many seeds, the first pick among 3 candidates is uniform
 * (chi-square, 2 degrees of freedom, threshold 18.42 = the 1e-4 upper
 * quantile), each run's picks are a permutation, and equal seeds repeat. */
static void test_random (void **state)
{
    (void) state;
    fixture_t f;
    fixture_init (&f, abc_cust);
    config_t cfg;
    base_cfg (&cfg, POLICY_RANDOM);
    uint32_t count[3] = {0};
    const int n = 3000;
    for (int s = 0; s < n; s++) {
        uint32_t order[3], again[3];
        assert_int_equal (run (&f, &cfg, &abc, calm, 3, (uint64_t) s, NULL, order), 0);
        assert_int_equal (order[0] + order[1] + order[2], 3);
        assert_true (order[0] != order[1] && order[1] != order[2] && order[0] != order[2]);
        count[order[0]]++;
        assert_int_equal (run (&f, &cfg, &abc, calm, 3, (uint64_t) s, NULL, again), 0);
        assert_memory_equal (order, again, sizeof order);
    }
    double chi = 0.0, e = n / 3.0;
    for (int i = 0; i < 3; i++)
        chi += (count[i] - e) * (count[i] - e) / e;
    assert_true (chi < 18.42);
    fixture_fini (&f);
}

/* Repair start. Hour max gusts 20, 20, 10, 20, 5, 5 with safety 17: the
 * hazard window ends at T0 = 4. A job at the depot (no travel), 2 h:
 *   after:  starts at 4, restored at 6;
 *   during: starts at 2 (hour 2 is calm), runs through the windy hour 3
 *           (a started job completes), restored at 4.
 * A job failing in hour 3 under "during" waits for hour 4: restored 6. */
static void test_repair_start (void **state)
{
    (void) state;
    static const float gust[6] = {20, 20, 10, 20, 5, 5};
    assert_true (restore_hazard_end (gust, 6, 17.0) == 4.0);
    assert_true (restore_hazard_end (calm, 3, 17.0) == 0.0);
    fixture_t f;
    fixture_init (&f, abc_cust);
    config_t cfg;
    base_cfg (&cfg, POLICY_PROXIMITY);
    uint32_t edge[] = {1};
    double t0[] = {0}, t3[] = {3}, xy[] = {0}, dur[] = {2};
    uint32_t feeder[] = {1};
    restore_jobs_t jobs = {1, edge, t0, xy, xy, feeder, dur};
    double rt[1];
    cfg.repair_start = REPAIR_AFTER;
    assert_int_equal (run (&f, &cfg, &jobs, gust, 6, 1, rt, NULL), 0);
    assert_true (rt[0] == 6.0);
    cfg.repair_start = REPAIR_DURING;
    assert_int_equal (run (&f, &cfg, &jobs, gust, 6, 1, rt, NULL), 0);
    assert_true (rt[0] == 4.0);
    jobs.fail_t = t3;
    assert_int_equal (run (&f, &cfg, &jobs, gust, 6, 1, rt, NULL), 0);
    assert_true (rt[0] == 6.0);
    fixture_fini (&f);
}

/* Two crews at one depot, proximity: crew 0 picks first (B, the nearest),
 * crew 1 the nearest of the rest (A). A crew that finds nothing waits for
 * the next failure: C fails at hour 1 and crew 0... is busy until 2.5,
 * crew 1 until 3.0; crew 0 takes C at 2.5 from B: sqrt(20^2+80^2) km. */
static void test_two_crews_and_waiting (void **state)
{
    (void) state;
    fixture_t f;
    fixture_init (&f, abc_cust);
    config_t cfg;
    base_cfg (&cfg, POLICY_PROXIMITY);
    cfg.crews = 2;
    double t[] = {0, 0, 1};
    restore_jobs_t jobs = abc;
    jobs.fail_t = t;
    double rt[3];
    uint32_t order[3];
    assert_int_equal (run (&f, &cfg, &jobs, calm, 3, 1, rt, order), 0);
    assert_int_equal (order[0], 1);
    assert_int_equal (order[1], 0);
    assert_int_equal (order[2], 2);
    assert_true (fabs (rt[1] - 2.5) < 1e-12);
    assert_true (fabs (rt[0] - 3.0) < 1e-12);
    assert_true (fabs (rt[2] - (4.5 + sqrt (20.0 * 20 + 80 * 80) / 40.0)) < 1e-12);

    /* A lone crew with one job that fails late idles until it fails. */
    cfg.crews = 1;
    uint32_t e1[] = {3};
    double tl[] = {2}, x0[] = {0}, d[] = {2};
    uint32_t fd[] = {1};
    restore_jobs_t late = {1, e1, tl, x0, x0, fd, d};
    assert_int_equal (run (&f, &cfg, &late, calm, 3, 1, rt, NULL), 0);
    assert_true (rt[0] == 4.0);

    cfg.crews = 0;
    assert_int_equal (run (&f, &cfg, &late, calm, 3, 1, rt, NULL), -1);
    assert_non_null (strstr (err, "crews"));
    fixture_fini (&f);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_proximity),
        cmocka_unit_test (test_criticality),
        cmocka_unit_test (test_criticality_nested),
        cmocka_unit_test (test_hybrid),
        cmocka_unit_test (test_random),
        cmocka_unit_test (test_repair_start),
        cmocka_unit_test (test_two_crews_and_waiting),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
