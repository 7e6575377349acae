/*
 * test_flood.c - the coupled flood layer and the pump outages it reads.
 *
 *   - one sewer line (6 conduits of 50 m, pump at the downstream end) fed
 *     by a feeder that fails at hour 3 and is restored at hour 8 by one
 *     crew: the node outage, then with fixed growth / recession the front
 *     reach, the flooded conduits and their radii, the flooded customers
 *     per hour (customers at known distances from the line), the metrics
 *     and the recession after power returns, all worked out by hand;
 *   - the same line with random ranges: same seed, same bytes (also after
 *     other episodes and on a second flood_t), and every draw in range;
 *   - a comb-shaped sewer with three pumps whose outages end at different
 *     hours: at every hour the incremental union's area equals a union of
 *     all buffers from scratch (1e-6 relative) and the flooded customers
 *     equal a point-by-point count, across cache rebuilds of both kinds;
 *   - fast path: no pump down long enough gives zero metrics, empty WKB
 *     and no GEOS work;
 *   - engine_node_outages against the engine's own customers-out
 *     trajectory, AUC and peak on a two-feeder tree under a strong storm.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "area.h"
#include "engine.h"
#include "flood.h"
#include "rng.h"
#include "study.h"
#include "testarea.h"

#include <geos_c.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char err[512];

/* ---- the sewer line -------------------------------------------------- */

/* Power: root (0, -500) -> node 1 (100, -500), one overhead primary span of
 * 100 m; the pump and all customers hang on node 1. Sewer: nodes at
 * x = 0, 50, ..., 300 on y = 0; conduit i runs from node i+1 down to node
 * i, so the pump at node 0 has conduit i at upstream distance 50 i. */
static const double line_cx[5] = {75, 75, 200, 290, 100};
static const double line_cy[5] = {20, 50, 35, 5, 200};

static area_t *line_area (void)
{
    area_t *a = area_new (2, 1, 1, 5, 1, 1);
    assert_non_null (a);
    strcpy (a->name, "flood-line");
    a->srid = 32617;
    a->node_x[0] = 0;
    a->node_y[0] = -500;
    a->node_x[1] = 100;
    a->node_y[1] = -500;
    a->edge_from[0] = 0;
    a->edge_to[0] = 1;
    a->edge_kind[0] = KIND_PRIMARY;
    a->edge_overhead[0] = 1;
    a->edge_length[0] = 100.0;
    a->feeder_root[0] = 0;
    for (uint32_t i = 0; i < 5; i++) {
        a->cust_x[i] = line_cx[i];
        a->cust_y[i] = line_cy[i];
        a->cust_count[i] = 1u << i;
        a->cust_node[i] = 1;
    }
    a->patch_box[0] = -2000;
    a->patch_box[1] = -2000;
    a->patch_box[2] = 2000;
    a->patch_box[3] = 2000;
    a->depot_x[0] = 50;
    a->depot_y[0] = -500;
    assert_int_equal (area_add_sewer (a, 7, 6, 12, 1), 0);
    for (uint32_t v = 0; v < 7; v++) {
        a->sewer_x[v] = 50.0 * v;
        a->sewer_y[v] = 0;
    }
    for (uint32_t c = 0; c < 6; c++) {
        a->conduit_from[c] = c + 1;
        a->conduit_to[c] = c;
        a->conduit_length[c] = 50.0;
        a->conduit_vert[c] = 2 * c;
        a->vert_x[2 * c] = 50.0 * (c + 1);
        a->vert_y[2 * c] = 0;
        a->vert_x[2 * c + 1] = 50.0 * c;
        a->vert_y[2 * c + 1] = 0;
    }
    a->conduit_vert[6] = 12;
    a->pump_node[0] = 0;
    a->pump_power_node[0] = 1;
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    return a;
}

static void fixed_flood (config_t *cfg)
{
    config_defaults (cfg);
    cfg->flood = true;
    cfg->flood_delay_h = 1;
    cfg->front_min_m = 100;
    cfg->front_extra_m = 0;
    cfg->grow_min_m = cfg->grow_max_m = 40;
    cfg->r_max_m = 60;
    cfg->shrink_min_m = cfg->shrink_max_m = 30;
}

static void random_flood (config_t *cfg)
{
    config_defaults (cfg);
    cfg->flood = true;
    cfg->flood_delay_h = 1;
    cfg->front_min_m = 100;
    cfg->front_extra_m = 50;
    cfg->grow_min_m = 30;
    cfg->grow_max_m = 60;
    cfg->r_max_m = 250;
    cfg->shrink_min_m = 30;
    cfg->shrink_max_m = 60;
}

/* What the observer saw, hour by hour. */
#define MAXH 200
#define MAXC 256
#define MAXP 4
typedef struct {
    uint32_t n;
    uint32_t hour[MAXH];
    double reach[MAXH][MAXP];
    double radius[MAXH][MAXC];
    uint64_t cust[MAXH];
    double area[MAXH];
} trace_t;

static void record (void *arg, uint32_t hour, const double *reach, uint32_t n_pumps,
                    const double *radius, uint32_t n_conduits, uint64_t cust, double area)
{
    trace_t *tr = arg;
    assert_true (tr->n < MAXH && n_pumps <= MAXP && n_conduits <= MAXC);
    tr->hour[tr->n] = hour;
    memcpy (tr->reach[tr->n], reach, n_pumps * sizeof *reach);
    memcpy (tr->radius[tr->n], radius, n_conduits * sizeof *radius);
    tr->cust[tr->n] = cust;
    tr->area[tr->n] = area;
    tr->n++;
}

/* Area of the buffer of a straight segment of length L at radius r with 4
 * segments per quarter circle: a 2L x 2r rectangle plus two half 16-gons. */
static double segment_buffer_area (double L, double r)
{
    return 2.0 * L * r + 8.0 * r * r * sin (M_PI / 8.0);
}

/* A feeder failing for sure in hour 3 and restored at 8: gust far above
 * every threshold in hour 3 only; one crew at the span's midpoint with a
 * 4 h repair starting when the hazard window ends (hour 4). */
static void line_storm (event_t *ev)
{
    memset (ev, 0, sizeof *ev);
    strcpy (ev->name, "line-storm");
    assert_int_equal (event_alloc (ev, 8, 1, 0), 0);
    for (uint32_t h = 0; h < 8; h++)
        ev->gust[h] = h == 3 ? 5000.0f : 1.0f;
}

static void test_line_exact (void **state)
{
    (void) state;
    area_t *a = line_area ();
    engine_t *eng = engine_new (a, err, sizeof err);
    assert_non_null (eng);
    event_t ev;
    line_storm (&ev);
    config_t cfg;
    fixed_flood (&cfg);
    cfg.crews = 1;
    cfg.repair_min_h = cfg.repair_max_h = 4;

    interval_t *iv = NULL;
    uint32_t n_iv = 0;
    size_t cap = 0;
    uint32_t node = a->pump_power_node[0];
    assert_int_equal (engine_node_outages (eng, &node, 1, &iv, &n_iv, &cap, err, sizeof err), -1);

    damage_t *d = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err);
    assert_non_null (d);
    episode_result_t er = {0};
    assert_int_equal (engine_run_episode (eng, d, &ev, &cfg, 7, 0, &er, err, sizeof err), 0);
    assert_int_equal (er.n_failed, 1);
    assert_int_equal (engine_node_outages (eng, &node, 1, &iv, &n_iv, &cap, err, sizeof err), 0);
    assert_int_equal (n_iv, 1);
    assert_true (iv[0].start == 3.0 && iv[0].end == 8.0);
    uint32_t bad = 2, n_bad;
    assert_int_equal (engine_node_outages (eng, &bad, 1, &iv, &n_bad, &cap, err, sizeof err), -1);
    assert_non_null (strstr (err, "out of range"));

    flood_t *fl = flood_new (a, err, sizeof err);
    assert_non_null (fl);
    trace_t *tr = calloc (1, sizeof *tr);
    flood_set_observer (fl, record, tr);
    rng_t r;
    rng_seed (&r, 7, ev.name, 0, RNG_STREAM_FLOOD);
    flood_result_t res = {0};
    const interval_t *ivs[1] = {iv};
    assert_int_equal (flood_run (fl, &cfg, ivs, &n_iv, &r, &res, err, sizeof err), 0);

    /* Hours 4..9: the front is active from hour 4 (down 1 h), its reach
     * 100 m per hour; conduit i is reached when reach >= 50 i and grows
     * 40 m per hour after the hour it was reached, capped at 60; from hour
     * 8 (pump powered) everything shrinks 30 m per hour. */
    static const double want_r[6][6] = {
        /* t=4 */ {0, 0, 0, -1, -1, -1},
        /* t=5 */ {40, 40, 40, 0, 0, -1},
        /* t=6 */ {60, 60, 60, 40, 40, 0},
        /* t=7 */ {60, 60, 60, 60, 60, 40},
        /* t=8 */ {30, 30, 30, 30, 30, 10},
        /* t=9 */ {-1, -1, -1, -1, -1, -1},
    };
    static const double want_reach[6] = {100, 200, 300, 400, 0, 0};
    /* Customers (counts 1, 2, 4, 8, 16): A (75,20) is within 40 m of the
     * line from hour 5; B (75,50) needs 60 m; C (200,35) needs conduit 3 at
     * 40 m (hour 6); D (290,5) lies 40.3 m from the end of conduit 4, so it
     * waits for conduit 5 (hour 7, then 10 m still covers y = 5); E never. */
    static const uint64_t want_cust[6] = {0, 1, 7, 15, 9, 0};
    assert_int_equal (tr->n, 6);
    for (uint32_t h = 0; h < 6; h++) {
        assert_int_equal (tr->hour[h], 4 + h);
        assert_true (tr->reach[h][0] == want_reach[h]);
        for (uint32_t c = 0; c < 6; c++) {
            if (want_r[h][c] < 0)
                assert_true (tr->radius[h][c] < 0);
            else
                assert_true (tr->radius[h][c] == want_r[h][c]);
        }
        assert_int_equal (tr->cust[h], want_cust[h]);
    }
    assert_true (tr->area[0] == 0.0 && tr->area[5] == 0.0);
    double a5 = segment_buffer_area (150, 40);
    assert_true (fabs (tr->area[1] - a5) <= 1e-9 * a5);
    double a8 = tr->area[4];
    /* Hour 8: the 250 m line at 30 m plus the last conduit at 10 m, whose
     * buffer adds only its far end cap beyond the 30 m one's. */
    assert_true (a8 > segment_buffer_area (250, 30) && a8 < segment_buffer_area (300, 30));
    assert_true (tr->area[3] > tr->area[2] && tr->area[2] > tr->area[1]);

    assert_true (res.cust_peak == 15.0);
    assert_true (res.cust_auc == 32.0);
    assert_true (res.persistence_h == 4.0);
    assert_int_equal (res.peak_hour, 7);
    assert_true (res.area_peak_m2 == tr->area[3]);
    double auc = tr->area[1] + tr->area[2] + tr->area[3] + tr->area[4];
    assert_true (fabs (res.area_auc_m2h - auc) <= 1e-9 * auc);
    assert_int_equal (res.n_flooded, 4);
    for (uint32_t i = 0; i < 4; i++)
        assert_int_equal (res.flooded[i], i);

    /* The footprint is a 2D MultiPolygon of the peak area. */
    GEOSContextHandle_t g = GEOS_init_r ();
    GEOSWKBReader *rd = GEOSWKBReader_create_r (g);
    GEOSGeometry *fp = GEOSWKBReader_read_r (g, rd, res.peak_wkb, res.peak_wkb_len);
    assert_non_null (fp);
    assert_int_equal (GEOSGeomTypeId_r (g, fp), GEOS_MULTIPOLYGON);
    assert_int_equal (GEOSGeom_getCoordinateDimension_r (g, fp), 2);
    assert_int_equal (GEOSGetSRID_r (g, fp), 0);
    double fa;
    assert_int_equal (GEOSArea_r (g, fp, &fa), 1);
    assert_true (fabs (fa - res.area_peak_m2) <= 1e-9 * fa);
    assert_int_equal (GEOSisValid_r (g, fp), 1);
    GEOSGeom_destroy_r (g, fp);
    GEOSWKBReader_destroy_r (g, rd);
    GEOS_finish_r (g);

    flood_result_free (&res);
    free (tr);
    free (iv);
    flood_destroy (&fl);
    assert_null (fl);
    episode_result_free (&er);
    damage_destroy (&d);
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&a);
}

static int same_result (const flood_result_t *x, const flood_result_t *y)
{
    return x->cust_peak == y->cust_peak && x->persistence_h == y->persistence_h
           && x->cust_auc == y->cust_auc && x->area_peak_m2 == y->area_peak_m2
           && x->area_auc_m2h == y->area_auc_m2h && x->peak_hour == y->peak_hour
           && x->peak_wkb_len == y->peak_wkb_len
           && (x->peak_wkb_len == 0 || !memcmp (x->peak_wkb, y->peak_wkb, x->peak_wkb_len))
           && x->n_flooded == y->n_flooded
           && (x->n_flooded == 0 || !memcmp (x->flooded, y->flooded, x->n_flooded * sizeof (uint32_t)));
}

static void test_line_random (void **state)
{
    (void) state;
    area_t *a = line_area ();
    config_t cfg;
    random_flood (&cfg);
    flood_t *f1 = flood_new (a, err, sizeof err), *f2 = flood_new (a, err, sizeof err);
    assert_non_null (f1);
    assert_non_null (f2);
    trace_t *tr = calloc (1, sizeof *tr);
    interval_t iv[2] = {{2, 9.5}, {11, 14}};
    uint32_t n_iv = 2;
    const interval_t *ivs[1] = {iv};
    flood_result_t r1 = {0}, r2 = {0}, r3 = {0};
    rng_t r;

    rng_seed (&r, 99, "random-line", 3, RNG_STREAM_FLOOD);
    flood_set_observer (f1, record, tr);
    assert_int_equal (flood_run (f1, &cfg, ivs, &n_iv, &r, &r1, err, sizeof err), 0);
    flood_set_observer (f1, NULL, NULL);
    assert_true (r1.cust_peak > 0 && r1.peak_wkb_len > 0);

    /* Another episode in between must not change anything. */
    interval_t other = {0, 30};
    const interval_t *ovs[1] = {&other};
    uint32_t n_other = 1;
    rng_seed (&r, 99, "random-line", 4, RNG_STREAM_FLOOD);
    assert_int_equal (flood_run (f1, &cfg, ovs, &n_other, &r, &r2, err, sizeof err), 0);
    rng_seed (&r, 99, "random-line", 3, RNG_STREAM_FLOOD);
    assert_int_equal (flood_run (f1, &cfg, ivs, &n_iv, &r, &r2, err, sizeof err), 0);
    assert_true (same_result (&r1, &r2));
    rng_seed (&r, 99, "random-line", 3, RNG_STREAM_FLOOD);
    assert_int_equal (flood_run (f2, &cfg, ivs, &n_iv, &r, &r3, err, sizeof err), 0);
    assert_true (same_result (&r1, &r3));
    rng_seed (&r, 99, "random-line", 5, RNG_STREAM_FLOOD);
    assert_int_equal (flood_run (f2, &cfg, ivs, &n_iv, &r, &r3, err, sizeof err), 0);
    assert_false (same_result (&r1, &r3));

    /* Every draw in its range: the front advances 100 + U(0, 50) m per
     * active hour (hours 3..9 and 12..13, then resets); radii change by
     * U(30, 60) or stop at the 250 m cap; recession only after hour 9. */
    assert_true (tr->n > 12);
    for (uint32_t h = 1; h < tr->n; h++) {
        uint32_t t = tr->hour[h];
        double dr = tr->reach[h][0] - tr->reach[h - 1][0];
        bool active = (t >= 3 && t <= 9) || (t >= 12 && t <= 13);
        if (active)
            assert_true (dr >= 100.0 && dr < 150.0);
        else if (!active)
            assert_true (tr->reach[h][0] == 0.0);
        for (uint32_t c = 0; c < 6; c++) {
            double p = tr->radius[h - 1][c], q = tr->radius[h][c];
            if (p < 0 || q < 0 || q == 0)
                continue;
            double step = q - p;
            if (t <= 9)
                assert_true ((step >= 30.0 && step < 60.0) || (q == 250.0 && step >= 0.0));
            else if (t <= 11)
                assert_true (-step >= 30.0 && -step < 60.0);
        }
    }
    flood_result_free (&r1);
    flood_result_free (&r2);
    flood_result_free (&r3);
    free (tr);
    flood_destroy (&f1);
    flood_destroy (&f2);
    area_destroy (&a);
}

/* ---- the comb: the union against a direct computation ---------------- */

/* A trunk of 20 conduits of 100 m along y = 0 from x = 2000 down to the
 * pump A at x = 0, and at every trunk node x = 100 i (i >= 1) a branch of
 * three 100 m conduits coming down from y = 300. Pump B sits on the trunk
 * at x = 1500. A separate line of 5 conduits 3 km east (x 5000..5500)
 * drains to pump C at x = 5000. Customers on a 50 m grid over both. */
static area_t *comb_area (void)
{
    const uint32_t nt = 20, nb = 3, nsep = 5;
    uint32_t n_nodes = (nt + 1) + nt * nb + (nsep + 1);
    uint32_t n_cond = nt + nt * nb + nsep;
    uint32_t gx = 2400 / 50 + 1, gy = 500 / 50 + 1, gx2 = 700 / 50 + 1;
    uint32_t n_cust = gx * gy + gx2 * gy;
    area_t *a = area_new (2, 1, 1, n_cust, 1, 1);
    assert_non_null (a);
    strcpy (a->name, "flood-comb");
    a->node_x[1] = 100;
    a->edge_to[0] = 1;
    a->edge_length[0] = 100;
    a->patch_box[0] = -9000;
    a->patch_box[1] = -9000;
    a->patch_box[2] = 9000;
    a->patch_box[3] = 9000;
    uint32_t k = 0;
    for (uint32_t i = 0; i < gx; i++)
        for (uint32_t j = 0; j < gy; j++, k++) {
            a->cust_x[k] = -200.0 + 50.0 * i + 7.0;
            a->cust_y[k] = -200.0 + 50.0 * j + 3.0;
            a->cust_count[k] = 1 + k % 4;
            a->cust_node[k] = 1;
        }
    for (uint32_t i = 0; i < gx2; i++)
        for (uint32_t j = 0; j < gy; j++, k++) {
            a->cust_x[k] = 4900.0 + 50.0 * i + 7.0;
            a->cust_y[k] = -200.0 + 50.0 * j + 3.0;
            a->cust_count[k] = 1 + k % 4;
            a->cust_node[k] = 1;
        }
    assert_int_equal (area_add_sewer (a, n_nodes, n_cond, 2 * n_cond, 3), 0);
    /* Nodes: trunk 0..nt, branch b of trunk node i (i = 1..nt) level l
     * (1..3, y = 100 l) at nt + 1 + (i - 1) * 3 + (l - 1), separate line
     * after that. */
    for (uint32_t i = 0; i <= nt; i++) {
        a->sewer_x[i] = 100.0 * i;
        a->sewer_y[i] = 0;
    }
    for (uint32_t i = 1; i <= nt; i++)
        for (uint32_t l = 1; l <= nb; l++) {
            uint32_t v = nt + 1 + (i - 1) * nb + (l - 1);
            a->sewer_x[v] = 100.0 * i;
            a->sewer_y[v] = 100.0 * l;
        }
    uint32_t s0 = nt + 1 + nt * nb;
    for (uint32_t i = 0; i <= nsep; i++) {
        a->sewer_x[s0 + i] = 5000.0 + 100.0 * i;
        a->sewer_y[s0 + i] = 0;
    }
    uint32_t c = 0;
#define CONDUIT(from, to) \
    do { \
        a->conduit_from[c] = (from); \
        a->conduit_to[c] = (to); \
        a->conduit_length[c] = 100.0; \
        a->conduit_vert[c] = 2 * c; \
        a->vert_x[2 * c] = a->sewer_x[from]; \
        a->vert_y[2 * c] = a->sewer_y[from]; \
        a->vert_x[2 * c + 1] = a->sewer_x[to]; \
        a->vert_y[2 * c + 1] = a->sewer_y[to]; \
        c++; \
    } while (0)
    for (uint32_t i = 0; i < nt; i++)
        CONDUIT (i + 1, i);
    for (uint32_t i = 1; i <= nt; i++)
        for (uint32_t l = 1; l <= nb; l++) {
            uint32_t v = nt + 1 + (i - 1) * nb + (l - 1);
            CONDUIT (v, l == 1 ? i : v - 1);
        }
    for (uint32_t i = 0; i < nsep; i++)
        CONDUIT (s0 + i + 1, s0 + i);
#undef CONDUIT
    a->conduit_vert[c] = 2 * c;
    a->pump_node[0] = 0;
    a->pump_node[1] = 15;
    a->pump_node[2] = s0;
    for (uint32_t p = 0; p < 3; p++)
        a->pump_power_node[p] = 1;
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    return a;
}

typedef struct {
    const area_t *a;
    GEOSContextHandle_t g;
    GEOSGeometry **line;
    uint32_t checked;
    double worst;
} direct_t;

/* Called every hour: the union of every buffer from scratch, its area and
 * the customers it covers, point by point. */
static void check_direct (void *arg, uint32_t hour, const double *reach, uint32_t n_pumps,
                          const double *radius, uint32_t n_conduits, uint64_t cust, double area)
{
    (void) hour;
    (void) reach;
    (void) n_pumps;
    direct_t *d = arg;
    GEOSGeometry **bufs = malloc (n_conduits * sizeof *bufs);
    uint32_t n = 0;
    for (uint32_t c = 0; c < n_conduits; c++)
        if (radius[c] > 0)
            bufs[n++] = GEOSBuffer_r (d->g, d->line[c], radius[c], 4);
    if (n == 0) {
        assert_true (area == 0.0 && cust == 0);
        free (bufs);
        return;
    }
    GEOSGeometry *coll = GEOSGeom_createCollection_r (d->g, GEOS_GEOMETRYCOLLECTION, bufs, n);
    GEOSGeometry *u = GEOSUnaryUnion_r (d->g, coll);
    assert_non_null (u);
    double want;
    assert_int_equal (GEOSArea_r (d->g, u, &want), 1);
    double rel = fabs (area - want) / want;
    if (rel > d->worst)
        d->worst = rel;
    assert_true (rel <= 1e-6);
    uint64_t count = 0;
    const GEOSPreparedGeometry *prep = GEOSPrepare_r (d->g, u);
    for (uint32_t i = 0; i < d->a->n_customers; i++) {
        GEOSGeometry *pt = GEOSGeom_createPointFromXY_r (d->g, d->a->cust_x[i], d->a->cust_y[i]);
        char in = GEOSPreparedIntersects_r (d->g, prep, pt);
        assert_true (in == 0 || in == 1);
        count += in ? d->a->cust_count[i] : 0;
        GEOSGeom_destroy_r (d->g, pt);
    }
    assert_int_equal (cust, count);
    GEOSPreparedGeom_destroy_r (d->g, prep);
    GEOSGeom_destroy_r (d->g, u);
    GEOSGeom_destroy_r (d->g, coll);
    free (bufs);
    d->checked++;
}

static void test_union_direct (void **state)
{
    (void) state;
    area_t *a = comb_area ();
    flood_t *fl = flood_new (a, err, sizeof err);
    assert_non_null (fl);
    direct_t d = {.a = a, .g = GEOS_init_r ()};
    d.line = malloc (a->n_conduits * sizeof *d.line);
    for (uint32_t c = 0; c < a->n_conduits; c++) {
        GEOSCoordSequence *s = GEOSCoordSeq_create_r (d.g, 2, 2);
        for (uint32_t j = 0; j < 2; j++)
            GEOSCoordSeq_setXY_r (d.g, s, j, a->vert_x[2 * c + j], a->vert_y[2 * c + j]);
        d.line[c] = GEOSGeom_createLineString_r (d.g, s);
    }
    flood_set_observer (fl, check_direct, &d);
    config_t cfg;
    random_flood (&cfg);
    /* C (far away) recedes first while B's conduits are stable: a local
     * cache rebuild, nothing stable near C. Then A recedes while B, whose
     * stable conduits all lie within reach of A's receding ones, holds: a
     * full rebuild. A's front runs into B's area, so some conduits are
     * held by both and stay. */
    interval_t ia[1] = {{5, 25}}, ib[1] = {{0, 60}}, ic[1] = {{1, 16}};
    const interval_t *ivs[3] = {ia, ib, ic};
    uint32_t n_iv[3] = {1, 1, 1};
    flood_result_t res = {0};
    rng_t r;
    for (uint32_t ep = 0; ep < 4; ep++) {
        rng_seed (&r, 5, "comb", ep, RNG_STREAM_FLOOD);
        assert_int_equal (flood_run (fl, &cfg, ivs, n_iv, &r, &res, err, sizeof err), 0);
        assert_true (res.cust_peak > 0 && res.persistence_h > 30);
    }
    flood_stats_t st;
    flood_stats (fl, &st);
    assert_true (d.checked > 100);
    assert_true (st.cache_local > 0);
    assert_true (st.cache_full > 0);
    assert_true (st.hours_reused > 0);
    print_message ("union vs direct: %u hours, worst relative area difference %.3g; "
                   "%llu local and %llu full cache rebuilds, %llu hours reused\n", d.checked,
                   d.worst, (unsigned long long) st.cache_local, (unsigned long long) st.cache_full,
                   (unsigned long long) st.hours_reused);
    flood_result_free (&res);
    for (uint32_t c = 0; c < a->n_conduits; c++)
        GEOSGeom_destroy_r (d.g, d.line[c]);
    free (d.line);
    GEOS_finish_r (d.g);
    flood_destroy (&fl);
    area_destroy (&a);
}

/* ---- fast path and bad input ------------------------------------------ */

static void test_fast_path (void **state)
{
    (void) state;
    area_t *a = line_area ();
    flood_t *fl = flood_new (a, err, sizeof err);
    assert_non_null (fl);
    config_t cfg;
    random_flood (&cfg);
    flood_result_t res = {0};
    rng_t r;
    rng_seed64 (&r, 1);
    uint32_t n0 = 0;
    const interval_t *none[1] = {NULL};
    flood_stats_t s0, s1;
    flood_stats (fl, &s0);
    assert_int_equal (flood_run (fl, &cfg, none, &n0, &r, &res, err, sizeof err), 0);
    /* Down 0.9 h, below the 1 h delay at every hour mark. */
    interval_t brief[1] = {{3, 3.9}};
    const interval_t *bv[1] = {brief};
    uint32_t n1 = 1;
    assert_int_equal (flood_run (fl, &cfg, bv, &n1, &r, &res, err, sizeof err), 0);
    flood_stats (fl, &s1);
    assert_int_equal (s1.fast_runs - s0.fast_runs, 2);
    assert_int_equal (s1.hours, s0.hours);
    assert_int_equal (s1.buffers, s0.buffers);
    assert_int_equal (s1.unions, s0.unions);
    assert_true (res.cust_peak == 0 && res.persistence_h == 0 && res.cust_auc == 0
                 && res.area_peak_m2 == 0 && res.area_auc_m2h == 0 && res.peak_hour == 0);
    assert_int_equal (res.peak_wkb_len, 0);
    assert_int_equal (res.n_flooded, 0);

    /* Down long enough for the front to reach conduits (hour 4) but up
     * before any buffer grows: stepped, still no polygon and no GEOS. */
    interval_t edge[1] = {{3, 4.5}};
    const interval_t *ev[1] = {edge};
    assert_int_equal (flood_run (fl, &cfg, ev, &n1, &r, &res, err, sizeof err), 0);
    flood_stats (fl, &s0);
    assert_true (s0.hours > s1.hours);
    assert_int_equal (s0.buffers, s1.buffers);
    assert_true (res.persistence_h == 0 && res.peak_wkb_len == 0 && res.n_flooded == 0);

    /* Bad input is an error with a message, never a crash. */
    interval_t bad[2] = {{5, 6}, {5.5, 7}};
    const interval_t *bvs[1] = {bad};
    uint32_t n2 = 2;
    assert_int_equal (flood_run (fl, &cfg, bvs, &n2, &r, &res, err, sizeof err), -1);
    assert_non_null (strstr (err, "pump 0"));
    cfg.shrink_min_m = 0;
    assert_int_equal (flood_run (fl, &cfg, ev, &n1, &r, &res, err, sizeof err), -1);
    assert_non_null (strstr (err, "shrink_min_m"));
    random_flood (&cfg);
    cfg.grow_max_m = 10;
    assert_int_equal (flood_check_config (&cfg, err, sizeof err), -1);
    assert_non_null (strstr (err, "grow_max_m"));

    area_t *b = area_new (2, 1, 1, 0, 1, 1);
    assert_null (flood_new (b, err, sizeof err));
    assert_non_null (strstr (err, "no sewer layer"));
    area_destroy (&b);

    flood_result_free (&res);
    flood_destroy (&fl);
    flood_destroy (&fl);
    area_destroy (&a);
}

/* ---- engine_node_outages against the engine's own trajectory ---------- */

static void test_node_outages (void **state)
{
    (void) state;
    area_t *a = ta_tree_area (2);
    engine_t *eng = engine_new (a, err, sizeof err);
    assert_non_null (eng);
    event_t ev;
    memset (&ev, 0, sizeof ev);
    strcpy (ev.name, "node-storm");
    assert_int_equal (event_alloc (&ev, 6, 2, 0), 0);
    const float g0[6] = {10, 30, 45, 50, 20, 8}, g1[6] = {5, 40, 60, 70, 36, 12};
    for (int h = 0; h < 6; h++) {
        ev.gust[h * 2 + 0] = g0[h];
        ev.gust[h * 2 + 1] = g1[h];
    }
    uint32_t nn = a->n_nodes;
    uint32_t *nodes = malloc (nn * sizeof *nodes);
    for (uint32_t v = 0; v < nn; v++)
        nodes[v] = v;
    interval_t **iv = calloc (nn, sizeof *iv);
    uint32_t *n_iv = calloc (nn, sizeof *n_iv);
    size_t *caps = calloc (nn, sizeof *caps);
    episode_result_t er = {0};
    uint32_t nested = 0, total_failed = 0;
    for (int pol = 0; pol < POLICY_COUNT; pol++) {
        config_t cfg;
        config_defaults (&cfg);
        cfg.fragility_factor = 1.3;
        cfg.services_overhead = true;
        cfg.policy = (policy_t) pol;
        cfg.crews = 2;
        cfg.repair_start = pol % 2 ? REPAIR_DURING : REPAIR_AFTER;
        damage_t *d = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err);
        assert_non_null (d);
        for (uint32_t ep = 0; ep < 40; ep++) {
            assert_int_equal (engine_run_episode (eng, d, &ev, &cfg, 11, ep, &er, err, sizeof err), 0);
            total_failed += er.n_failed;
            assert_int_equal (engine_node_outages (eng, nodes, nn, iv, n_iv, caps, err, sizeof err), 0);
            /* Sorted, disjoint and non-empty; and a child node is out
             * whenever its parent is (checked at each parent interval's
             * midpoint, through every edge). */
            for (uint32_t v = 0; v < nn; v++)
                for (uint32_t i = 0; i < n_iv[v]; i++) {
                    assert_true (iv[v][i].end > iv[v][i].start);
                    if (i > 0)
                        assert_true (iv[v][i].start > iv[v][i - 1].end);
                }
            for (uint32_t e = 0; e < a->n_edges; e++) {
                uint32_t p = a->edge_from[e], ch = a->edge_to[e];
                for (uint32_t i = 0; i < n_iv[p]; i++) {
                    double mid = 0.5 * (iv[p][i].start + iv[p][i].end);
                    bool in = false;
                    for (uint32_t j = 0; j < n_iv[ch]; j++)
                        in |= iv[ch][j].start <= mid && mid < iv[ch][j].end;
                    assert_true (in);
                }
                double lp = 0.0, lc = 0.0;
                for (uint32_t i = 0; i < n_iv[p]; i++)
                    lp += iv[p][i].end - iv[p][i].start;
                for (uint32_t i = 0; i < n_iv[ch]; i++)
                    lc += iv[ch][i].end - iv[ch][i].start;
                /* A child out longer than its out parent: two failed
                 * components on one path, the case the merge is for. */
                if (lp > 0.0 && lc > lp)
                    nested++;
            }
            /* Customers out at hour mark m, the AUC and the peak, from the
             * node intervals alone, against the engine's outage forest. */
            for (uint32_t m = 0; m < er.n_traj; m++) {
                uint64_t out = 0;
                for (uint32_t c = 0; c < a->n_customers; c++) {
                    uint32_t v = a->cust_node[c];
                    for (uint32_t i = 0; i < n_iv[v]; i++)
                        if (iv[v][i].start <= m && m < iv[v][i].end)
                            out += a->cust_count[c];
                }
                assert_int_equal (out, er.traj[m]);
            }
            double auc = 0.0, peak = 0.0;
            for (uint32_t c = 0; c < a->n_customers; c++) {
                uint32_t v = a->cust_node[c];
                for (uint32_t i = 0; i < n_iv[v]; i++) {
                    auc += a->cust_count[c] * (iv[v][i].end - iv[v][i].start);
                    double t = iv[v][i].start, out = 0.0;
                    for (uint32_t c2 = 0; c2 < a->n_customers; c2++) {
                        uint32_t v2 = a->cust_node[c2];
                        for (uint32_t j = 0; j < n_iv[v2]; j++)
                            if (iv[v2][j].start <= t && t < iv[v2][j].end)
                                out += a->cust_count[c2];
                    }
                    peak = fmax (peak, out);
                }
            }
            assert_true (fabs (auc - er.auc) <= 1e-9 * fmax (1.0, er.auc));
            assert_true (peak == er.peak);
        }
        damage_destroy (&d);
    }
    print_message ("node outages: %u failures, %u parent/child pairs with nested failures\n",
                   total_failed, nested);
    assert_true (total_failed > 200);
    assert_true (nested > 0);
    for (uint32_t v = 0; v < nn; v++)
        free (iv[v]);
    free (iv);
    free (n_iv);
    free (caps);
    free (nodes);
    episode_result_free (&er);
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&a);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_line_exact),
        cmocka_unit_test (test_line_random),
        cmocka_unit_test (test_union_direct),
        cmocka_unit_test (test_fast_path),
        cmocka_unit_test (test_node_outages),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
