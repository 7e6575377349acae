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
#include <stdbool.h>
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

/* ---- Reference: the plain O(k) scan per pick, kept here (not in the
 * library) to check that restore.c's indexed picks change no result. Same
 * event order as restore.h states; the hybrid and random picks are the
 * library's formulas verbatim. */
static int ref_run (const config_t *cfg, const double *dx_, const double *dy_, uint32_t n_dep,
                    uint32_t n_feeders, const restore_jobs_t *jobs, const restore_window_t *w,
                    outage_t *out, rng_t *rng, double *restored, uint32_t *order)
{
    uint32_t n = jobs->n, crews = cfg->crews;
    uint32_t *cand = malloc (n * sizeof *cand), *job = malloc (crews * sizeof *job);
    uint32_t *backlog = calloc (n_feeders, sizeof *backlog);
    uint8_t *busy = calloc (crews, 1);
    double *done = malloc (crews * sizeof *done), *cx = malloc (crews * sizeof *cx),
           *cy = malloc (crews * sizeof *cy);
    for (uint32_t c = 0; c < crews; c++) {
        cx[c] = dx_[c % n_dep];
        cy[c] = dy_[c % n_dep];
    }
    uint32_t fi = 0, nc = 0, nr = 0, np = 0, nb = 0;
    double now = 0.0;
    while (nr < n) {
        double t = fi < n ? jobs->fail_t[fi] : INFINITY;
        for (uint32_t c = 0; c < crews; c++)
            if (busy[c] && done[c] < t)
                t = done[c];
        double ok = INFINITY;
        if (nc > 0 && nb < crews) {
            double h = floor (now);
            ok = h >= (double) w->n_hours ? now
                 : w->next_ok[(uint32_t) h] == (uint32_t) h ? now
                                                            : (double) w->next_ok[(uint32_t) h];
        }
        t = ok < t ? ok : t;
        assert_true (isfinite (t));
        now = t;
        while (fi < n && jobs->fail_t[fi] <= now) {
            outage_fail (out, fi);
            backlog[jobs->feeder[fi]]++;
            cand[nc++] = fi++;
        }
        for (uint32_t c = 0; c < crews; c++) {
            if (!busy[c] || done[c] != now)
                continue;
            uint32_t i = job[c];
            outage_repair (out, i);
            backlog[jobs->feeder[i]]--;
            restored[i] = now;
            cx[c] = jobs->x[i];
            cy[c] = jobs->y[i];
            busy[c] = 0;
            nb--;
            nr++;
        }
        double h = floor (now);
        bool allowed = h >= (double) w->n_hours || w->next_ok[(uint32_t) h] == (uint32_t) h;
        if (nc == 0 || nb == crews || !allowed)
            continue;
        for (uint32_t c = 0; c < crews && nc > 0; c++) {
            if (busy[c])
                continue;
            uint32_t best = 0;
            if (cfg->policy == POLICY_RANDOM)
                best = rng_below (rng, nc);
            else {
                uint64_t max_c = 0;
                uint32_t max_b = 0;
                double max_d = 0.0;
                for (uint32_t k = 0; k < nc; k++) {
                    uint32_t i = cand[k];
                    double ddx = jobs->x[i] - cx[c], ddy = jobs->y[i] - cy[c];
                    double d = sqrt (ddx * ddx + ddy * ddy);
                    uint64_t cr = outage_criticality (out, i);
                    max_c = cr > max_c ? cr : max_c;
                    max_b = backlog[jobs->feeder[i]] > max_b ? backlog[jobs->feeder[i]] : max_b;
                    max_d = d > max_d ? d : max_d;
                }
                double bt = 1.0;
                if (cfg->backlog_ramp_h > 0.0) {
                    bt = (now - w->t0) / cfg->backlog_ramp_h;
                    bt = bt < 0.0 ? 0.0 : bt > 1.0 ? 1.0 : bt;
                }
                double bs = 0, bd = 0;
                uint64_t bc = 0;
                for (uint32_t k = 0; k < nc; k++) {
                    uint32_t i = cand[k];
                    double ddx = jobs->x[i] - cx[c], ddy = jobs->y[i] - cy[c];
                    double d2 = ddx * ddx + ddy * ddy, d = sqrt (d2);
                    /* hybrid breaks ties on the distance, the others on
                     * its square (restore.c) */
                    if (cfg->policy == POLICY_HYBRID)
                        d2 = d;
                    uint64_t cr = outage_criticality (out, i);
                    double s = 0.0;
                    if (cfg->policy == POLICY_HYBRID) {
                        double cn = max_c > 0 ? (double) cr / (double) max_c : 0.0;
                        double bn = max_b > 0 ? (double) backlog[jobs->feeder[i]] / (double) max_b : 0.0;
                        double dn = max_d > 0.0 ? d / max_d : 0.0;
                        s = cfg->w_c * cn + cfg->w_b * bt * bn - cfg->w_d * dn;
                    }
                    bool better;
                    if (k == 0)
                        better = true;
                    else if (cfg->policy == POLICY_CRITICALITY && cr != bc)
                        better = cr > bc;
                    else if (cfg->policy == POLICY_HYBRID && s != bs)
                        better = s > bs;
                    else
                        better = d2 < bd || (d2 == bd && jobs->edge[i] < jobs->edge[cand[best]]);
                    if (better) {
                        best = k;
                        bs = s;
                        bd = d2;
                        bc = cr;
                    }
                }
            }
            uint32_t i = cand[best];
            cand[best] = cand[--nc];
            double ddx = jobs->x[i] - cx[c], ddy = jobs->y[i] - cy[c];
            busy[c] = 1;
            job[c] = i;
            done[c] = now + sqrt (ddx * ddx + ddy * ddy) / (cfg->speed_kmh * 1000.0)
                      + jobs->duration[i];
            nb++;
            order[np++] = i;
        }
    }
    free (cand);
    free (job);
    free (backlog);
    free (busy);
    free (done);
    free (cx);
    free (cy);
    return 0;
}

/* A random radial area of n_edges edges over 3 feeders: each new node
 * hangs off a uniformly chosen earlier node (deep and bushy forests), with
 * 0-3 customers on it (zeros make criticality ties, at 0 too). */
static area_t *random_area (rng_t *r, uint32_t n_edges)
{
    const uint32_t nf = 3, nn = n_edges + nf;
    area_t *a = area_new (nn, n_edges, nf, n_edges, 1, 1);
    for (uint32_t f = 0; f < nf; f++)
        a->feeder_root[f] = f;
    uint32_t *feeder_of = malloc (nn * sizeof *feeder_of);
    for (uint32_t f = 0; f < nf; f++)
        feeder_of[f] = f;
    for (uint32_t e = 0; e < n_edges; e++) {
        uint32_t to = nf + e, from = rng_below (r, to);
        a->edge_from[e] = from;
        a->edge_to[e] = to;
        a->edge_length[e] = 50.0;
        feeder_of[to] = feeder_of[from];
        a->edge_feeder[e] = feeder_of[to];
        a->cust_node[e] = to;
        a->cust_count[e] = rng_below (r, 4);
    }
    free (feeder_of);
    a->patch_box[2] = a->patch_box[3] = 1.0;
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    return a;
}

/* Many random episodes on a tiny and on a mid-size area, every policy and
 * both start rules: restoration times and pick order equal the reference
 * scan's exactly. Sites lie on a coarse lattice (and sometimes all at one
 * point) and failure times on whole hours so that distance, criticality
 * and time ties are frequent; depots may lie outside the sites' box. */
static void test_matches_reference_scan (void **state)
{
    (void) state;
    rng_t r;
    rng_seed64 (&r, 20261214);
    const uint32_t sizes[2] = {12, 700};
    const int episodes[2] = {1500, 150};
    for (int z = 0; z < 2; z++) {
        area_t *a = random_area (&r, sizes[z]);
        outage_tree_t *tree = outage_tree_new (a, err, sizeof err);
        assert_non_null (tree);
        outage_t *o1 = outage_new (tree), *o2 = outage_new (tree);
        restore_t *rs = restore_new ();
        uint32_t ne = a->n_edges;
        uint32_t *edge = malloc (ne * sizeof *edge), *feeder = malloc (ne * sizeof *feeder);
        double *t = malloc (ne * sizeof *t), *x = malloc (ne * sizeof *x),
               *y = malloc (ne * sizeof *y), *dur = malloc (ne * sizeof *dur);
        double *rt1 = malloc (ne * sizeof *rt1), *rt2 = malloc (ne * sizeof *rt2);
        uint32_t *ord1 = malloc (ne * sizeof *ord1), *ord2 = malloc (ne * sizeof *ord2);
        uint8_t *used = malloc (ne);
        for (int ep = 0; ep < episodes[z]; ep++) {
            /* A random subset of the edges, in (time, edge id) order. */
            memset (used, 0, ne);
            uint32_t n = 1 + rng_below (&r, ne);
            for (uint32_t k = 0; k < n;) {
                uint32_t e = rng_below (&r, ne);
                if (!used[e]) {
                    used[e] = 1;
                    k++;
                }
            }
            uint32_t hours = 1 + rng_below (&r, 6), k = 0;
            for (uint32_t h = 0; h < hours; h++)
                for (uint32_t e = 0; e < ne; e++)
                    if (used[e] && (rng_below (&r, hours - h) == 0)) {
                        used[e] = 0;
                        edge[k] = e;
                        t[k] = (double) h;
                        k++;
                    }
            assert_int_equal (k, n);
            uint32_t lattice = 1 + rng_below (&r, 40);
            double step = rng_below (&r, 10) == 0 ? 0.0 : 250.0 + rng_below (&r, 1000);
            for (uint32_t i = 0; i < n; i++) {
                x[i] = step * rng_below (&r, lattice);
                y[i] = step * rng_below (&r, lattice);
                feeder[i] = a->edge_feeder[edge[i]];
                dur[i] = rng_below (&r, 3) == 0 ? 1.0 : 0.5 + rng_uniform (&r) * 3.0;
            }
            restore_jobs_t jobs = {n, edge, t, x, y, feeder, dur};
            config_t cfg;
            config_defaults (&cfg);
            cfg.policy = (policy_t) rng_below (&r, 4);
            cfg.crews = 1 + rng_below (&r, 5);
            cfg.speed_kmh = 10.0 + rng_below (&r, 50);
            cfg.repair_start = rng_below (&r, 2) ? REPAIR_DURING : REPAIR_AFTER;
            cfg.backlog_ramp_h = 4.0 * rng_below (&r, 3);
            if (rng_below (&r, 4) == 0)
                cfg.w_c = 0.0; /* ties in score: the distance decides */
            float gust[8];
            for (int h = 0; h < 8; h++)
                gust[h] = (float) (5 + rng_below (&r, 20));
            uint32_t next_ok[8];
            restore_window_t w;
            restore_window_init (&w, next_ok, gust, 8, &cfg);
            double depx[2] = {-5000.0 + rng_below (&r, 20000), rng_uniform (&r) * 3000.0};
            double depy[2] = {rng_uniform (&r) * 3000.0, -2000.0};
            uint64_t seed = rng_next (&r);
            rng_t p1, p2;
            rng_seed64 (&p1, seed);
            rng_seed64 (&p2, seed);
            assert_int_equal (outage_reset (o1, n, edge, err, sizeof err), 0);
            assert_int_equal (outage_reset (o2, n, edge, err, sizeof err), 0);
            assert_int_equal (restore_run (rs, &cfg, depx, depy, 2, a->n_feeders, &jobs, &w, o1,
                                           &p1, rt1, ord1, err, sizeof err), 0);
            ref_run (&cfg, depx, depy, 2, a->n_feeders, &jobs, &w, o2, &p2, rt2, ord2);
            assert_memory_equal (ord1, ord2, n * sizeof *ord1);
            assert_memory_equal (rt1, rt2, n * sizeof *rt1);
        }
        free (edge);
        free (feeder);
        free (t);
        free (x);
        free (y);
        free (dur);
        free (rt1);
        free (rt2);
        free (ord1);
        free (ord2);
        free (used);
        restore_destroy (&rs);
        outage_destroy (&o1);
        outage_destroy (&o2);
        outage_tree_destroy (&tree);
        area_destroy (&a);
    }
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
        cmocka_unit_test (test_matches_reference_scan),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
