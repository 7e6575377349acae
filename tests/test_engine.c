/*
 * test_engine.c - the damage sampler and whole episodes.
 *
 *   - failure counts match sum p_c (p_c computed here from the per-hour
 *     probabilities, 1 - prod(1 - P_h), not from the sampler's hazards),
 *     overall and per component, within 4.5 standard errors;
 *   - the failure hour follows the per-hour Bernoulli model;
 *   - common random numbers: configurations differing only in restoration
 *     fields draw identical failures;
 *   - bit-for-bit determinism whatever ran before on the engine;
 *   - an episode on a two-edge area whose metrics are worked out by hand;
 *   - parameter uncertainty: a covering sampler's thinned draws fail each
 *     component with the episode configuration's own p_c and hour
 *     distribution; the covering levels; whole uncertain episodes match
 *     their expected failures, repeat bit for bit with a cold cache, and
 *     keep common random numbers across restoration-only differences.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "area.h"
#include "damage.h"
#include "dist.h"
#include "engine.h"
#include "fragility.h"
#include "params.h"
#include "rng.h"
#include "study.h"
#include "testarea.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static char err[256];

static void storm (event_t *ev)
{
    memset (ev, 0, sizeof *ev);
    strcpy (ev->name, "test-storm");
    assert_int_equal (event_alloc (ev, 6, 2, 0), 0);
    const float g0[6] = {10, 18, 26, 30, 16, 8}, g1[6] = {5, 22, 33, 48, 36, 12};
    for (int h = 0; h < 6; h++) {
        ev->gust[h * 2 + 0] = g0[h];
        ev->gust[h * 2 + 1] = g1[h];
    }
}

/* p_c from the per-hour probabilities, independently of damage.c. */
static double p_window (const area_t *a, const config_t *cfg, const event_t *ev, uint32_t e)
{
    if (!fragility_exposed (a, cfg, e))
        return 0.0;
    double surv = 1.0;
    for (uint32_t h = 0; h < ev->n_hours; h++)
        surv *= 1.0 - fragility_hour_prob (cfg, a->edge_kind[e], a->edge_length[e],
                                           a->edge_veg[e], ev->gust[h * ev->n_patches + a->edge_patch[e]]);
    return 1.0 - surv;
}

static void test_counts (void **state)
{
    (void) state;
    area_t *a = ta_tree_area (1);
    engine_t *eng = engine_new (a, err, sizeof err);
    assert_non_null (eng);
    event_t ev;
    storm (&ev);
    config_t cfg;
    config_defaults (&cfg);
    cfg.fragility_factor = 1.1;
    cfg.services_overhead = true;
    damage_t *d = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err);
    assert_non_null (d);

    double sum_p = 0.0, var = 0.0, pmin = 1.0, pmax = 0.0;
    for (uint32_t e = 0; e < a->n_edges; e++) {
        double p = p_window (a, &cfg, &ev, e);
        sum_p += p;
        var += p * (1.0 - p);
        if (p > 0.0 && p < pmin)
            pmin = p;
        if (p > pmax)
            pmax = p;
    }
    /* The case is only a test of the bands if p spans many of them. */
    assert_true (pmax > 0.5 && pmin < 1.0 / 64);
    assert_true (fabs (damage_expected_failures (d) - sum_p) < 1e-9 * sum_p);

    const uint32_t N = 20000;
    uint32_t *per_edge = calloc (a->n_edges, sizeof *per_edge);
    uint64_t *buf = NULL;
    size_t cap = 0;
    double total = 0.0;
    for (uint32_t i = 0; i < N; i++) {
        rng_t r;
        rng_seed (&r, 2024, ev.name, i, RNG_STREAM_DAMAGE);
        int64_t n = damage_sample (d, &r, &buf, &cap, err, sizeof err);
        assert_true (n >= 0);
        total += (double) n;
        for (int64_t k = 0; k < n; k++) {
            if (k > 0)
                assert_true (buf[k] > buf[k - 1]); /* (hour, edge) order, no repeats */
            per_edge[buf[k] & 0xffffffffu]++;
        }
    }
    assert_true (fabs (total - N * sum_p) < 4.5 * sqrt (N * var));
    for (uint32_t e = 0; e < a->n_edges; e++) {
        double p = p_window (a, &cfg, &ev, e);
        double se = sqrt (N * p * (1.0 - p));
        assert_true (fabs (per_edge[e] - N * p) <= 4.5 * se + 1e-9);
    }
    free (buf);
    free (per_edge);
    damage_destroy (&d);
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&a);
}

/* One exposed span (the reference keeps services underground, and only
 * edge 0 is left overhead) over four hours with per-hour probabilities
 * P_h: it fails in hour h with prod_{h' < h} (1 - P_h') P_h, and never with
 * prod (1 - P_h). Each cell within 4.5 binomial standard errors. */
static void test_failure_hour (void **state)
{
    (void) state;
    area_t *a = ta_tree_area (1);
    for (uint32_t e = 1; e < a->n_edges; e++)
        a->edge_overhead[e] = 0;
    a->edge_length[0] = 100.0;
    a->edge_veg[0] = 0.0f;
    engine_t *eng = engine_new (a, err, sizeof err);
    event_t ev = {0};
    strcpy (ev.name, "hours");
    assert_int_equal (event_alloc (&ev, 4, 2, 0), 0);
    config_t cfg;
    config_defaults (&cfg);
    const float g[4] = {65.0f, 0.0f, 75.0f, 70.0f};
    for (int h = 0; h < 4; h++)
        ev.gust[h * 2] = ev.gust[h * 2 + 1] = g[h];
    double P[4], want[5], surv = 1.0;
    for (int h = 0; h < 4; h++) {
        P[h] = fragility_hour_prob (&cfg, KIND_PRIMARY, a->edge_length[0], a->edge_veg[0], g[h]);
        want[h] = surv * P[h];
        surv *= 1.0 - P[h];
    }
    want[4] = surv;
    assert_true (P[0] > 0.1 && P[2] > 0.1 && P[3] > 0.1 && P[1] == 0.0);

    damage_t *d = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err);
    assert_non_null (d);
    assert_int_equal (damage_n_exposed (d), 1);
    const uint32_t N = 40000;
    uint32_t cnt[5] = {0};
    uint64_t *buf = NULL;
    size_t cap = 0;
    for (uint32_t i = 0; i < N; i++) {
        rng_t r;
        rng_seed (&r, 5, ev.name, i, RNG_STREAM_DAMAGE);
        int64_t n = damage_sample (d, &r, &buf, &cap, err, sizeof err);
        assert_true (n == 0 || n == 1);
        if (n == 1) {
            assert_int_equal (buf[0] & 0xffffffffu, 0);
            cnt[buf[0] >> 32]++;
        } else
            cnt[4]++;
    }
    assert_int_equal (cnt[1], 0);
    for (int h = 0; h < 5; h++) {
        double se = sqrt (N * want[h] * (1.0 - want[h]));
        assert_true (fabs (cnt[h] - N * want[h]) <= 4.5 * se + 1e-9);
    }
    free (buf);
    damage_destroy (&d);
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&a);
}

static uint64_t failures_of (const damage_t *d, const char *ev_name, uint32_t ep,
                             uint64_t **buf, size_t *cap, int64_t *n)
{
    rng_t r;
    rng_seed (&r, 77, ev_name, ep, RNG_STREAM_DAMAGE);
    *n = damage_sample (d, &r, buf, cap, err, sizeof err);
    uint64_t h = 1469598103934665603ULL;
    for (int64_t k = 0; k < *n; k++)
        h = (h ^ (*buf)[k]) * 1099511628211ULL;
    return h;
}

/* Common random numbers: crews, repair times, speed, policy, weights and
 * repair start do not touch the damage key, and two samplers built for the
 * two configurations draw the same failure list in every episode; the
 * engine reports the same failure count under both. A change of F does
 * change the key and the failures. */
static void test_crn (void **state)
{
    (void) state;
    area_t *a = ta_tree_area (1);
    engine_t *eng = engine_new (a, err, sizeof err);
    event_t ev;
    storm (&ev);
    config_t ref, alt, hot;
    config_defaults (&ref);
    ref.fragility_factor = 1.1;
    alt = ref;
    strcpy (alt.name, "alt");
    alt.crews = 3;
    alt.repair_min_h = 1.0;
    alt.repair_max_h = 5.0;
    alt.speed_kmh = 20.0;
    alt.policy = POLICY_RANDOM;
    alt.repair_start = REPAIR_DURING;
    alt.w_c = 2.0;
    alt.backlog_ramp_h = 6.0;
    hot = ref;
    hot.fragility_factor = 1.3;
    assert_true (damage_key (&ev, &ref) == damage_key (&ev, &alt));
    assert_true (damage_key (&ev, &ref) != damage_key (&ev, &hot));

    damage_t *dr = damage_new (engine_area (eng), &ev, &ref, err, sizeof err);
    damage_t *da = damage_new (engine_area (eng), &ev, &alt, err, sizeof err);
    damage_t *dh = damage_new (engine_area (eng), &ev, &hot, err, sizeof err);
    assert_non_null (dr);
    assert_non_null (da);
    assert_non_null (dh);
    uint64_t *b1 = NULL, *b2 = NULL;
    size_t c1 = 0, c2 = 0;
    int differs_hot = 0, nonempty = 0;
    episode_result_t rr = {0}, ra = {0};
    for (uint32_t ep = 0; ep < 200; ep++) {
        int64_t n1, n2;
        uint64_t h1 = failures_of (dr, ev.name, ep, &b1, &c1, &n1);
        uint64_t h2 = failures_of (da, ev.name, ep, &b2, &c2, &n2);
        assert_true (n1 == n2);
        assert_true (h1 == h2);
        nonempty += n1 > 0;
        differs_hot += failures_of (dh, ev.name, ep, &b2, &c2, &n2) != h1;
        assert_int_equal (engine_run_episode (eng, dr, &ev, &ref, 77, ep, &rr, err, sizeof err), 0);
        assert_int_equal (engine_run_episode (eng, da, &ev, &alt, 77, ep, &ra, err, sizeof err), 0);
        assert_int_equal (rr.n_failed, (uint32_t) n1);
        assert_int_equal (ra.n_failed, (uint32_t) n1);
    }
    assert_true (nonempty > 100);
    assert_true (differs_hot > 50);
    /* A sampler built for a lower F is refused (one built for a higher F
     * covers the configuration: test_covered_counts). */
    assert_int_equal (engine_run_episode (eng, dr, &ev, &hot, 77, 0, &rr, err, sizeof err), -1);
    assert_non_null (strstr (err, "not built"));
    free (b1);
    free (b2);
    episode_result_free (&rr);
    episode_result_free (&ra);
    damage_destroy (&dr);
    damage_destroy (&da);
    damage_destroy (&dh);
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&a);
}

static int same_result (const episode_result_t *x, const episode_result_t *y)
{
    return memcmp (&x->peak, &y->peak, sizeof x->peak) == 0
           && memcmp (&x->duration, &y->duration, sizeof x->duration) == 0
           && memcmp (&x->auc, &y->auc, sizeof x->auc) == 0 && x->n_failed == y->n_failed
           && x->n_traj == y->n_traj
           && memcmp (x->traj, y->traj, x->n_traj * sizeof *x->traj) == 0;
}

/* Episodes give identical bytes run forward on one engine and backward on
 * another engine that also ran other configurations in between, for every
 * policy. */
static void test_determinism (void **state)
{
    (void) state;
    area_t *a = ta_tree_area (1);
    engine_t *e1 = engine_new (a, err, sizeof err), *e2 = engine_new (a, err, sizeof err);
    event_t ev;
    storm (&ev);
    config_t cfg;
    config_defaults (&cfg);
    cfg.fragility_factor = 1.1;
    cfg.crews = 2;
    damage_t *d = damage_new (engine_area (e1), &ev, &cfg, err, sizeof err);
    enum { N = 30 };
    episode_result_t fwd[N] = {{0}}, other = {0}, back = {0};
    for (int p = 0; p < POLICY_COUNT; p++) {
        cfg.policy = (policy_t) p;
        for (uint32_t i = 0; i < N; i++)
            assert_int_equal (engine_run_episode (e1, d, &ev, &cfg, 9, i, &fwd[i], err, sizeof err), 0);
        config_t noise = cfg;
        noise.policy = (policy_t) ((p + 1) % POLICY_COUNT);
        noise.crews = 1;
        for (uint32_t i = N; i > 0; i--) {
            assert_int_equal (engine_run_episode (e2, d, &ev, &noise, 9, i + 100, &other, err, sizeof err), 0);
            assert_int_equal (engine_run_episode (e2, d, &ev, &cfg, 9, i - 1, &back, err, sizeof err), 0);
            assert_true (same_result (&fwd[i - 1], &back));
        }
        /* The metrics agree with the trajectory: the hour marks sample the
         * step function, so none exceeds the peak, the last mark is 0. */
        for (uint32_t i = 0; i < N; i++) {
            assert_true (fwd[i].traj[fwd[i].n_traj - 1] == 0);
            for (uint32_t m = 0; m < fwd[i].n_traj; m++)
                assert_true (fwd[i].traj[m] <= fwd[i].peak);
            assert_true (fwd[i].n_failed == 0 ? fwd[i].duration == 0.0 : 1);
        }
    }
    for (int i = 0; i < N; i++)
        episode_result_free (&fwd[i]);
    episode_result_free (&other);
    episode_result_free (&back);
    damage_destroy (&d);
    event_free (&ev);
    engine_destroy (&e1);
    engine_destroy (&e2);
    area_destroy (&a);
}

/* Two spans: e0 overhead primary 0 -> 1, e1 underground 1 -> 2; 5 customers
 * on node 1, 7 on node 2. Node 1 at (20 km, 0): e0's midpoint is 10 km
 * from the depot at the origin, 0.25 h at 40 km/h. Gusts 1000, 10, 30, 0
 * in the one patch: e0 fails in hour 0 for certain (its hazard is ~70),
 * the hazard window ends at T0 = 3 (hour 2 is >= 17 m/s). One crew,
 * repairs of exactly 2 h.
 *   after:  start 3, restored 3 + 0.25 + 2 = 5.25; 12 out on [0, 5.25):
 *           peak 12, duration 5.25, AUC 63, marks 0..6 = 12 x 6, 0.
 *   during: hour 1 (10 m/s) allows a start at 1: restored 3.25,
 *           AUC 39, marks 0..4 = 12 x 4, 0. */
static void test_known_episode (void **state)
{
    (void) state;
    area_t *a = area_new (3, 2, 1, 2, 1, 1);
    a->node_x[1] = 20000.0;
    a->node_x[2] = 20000.0;
    a->node_y[2] = 100.0;
    a->edge_from[0] = 0; a->edge_to[0] = 1;
    a->edge_from[1] = 1; a->edge_to[1] = 2;
    a->edge_kind[0] = KIND_PRIMARY;
    a->edge_kind[1] = KIND_LATERAL;
    a->edge_overhead[0] = 1;
    a->edge_length[0] = a->edge_length[1] = 100.0;
    a->cust_node[0] = 1; a->cust_count[0] = 5;
    a->cust_node[1] = 2; a->cust_count[1] = 7;
    a->patch_box[0] = -1e5; a->patch_box[1] = -1e5; a->patch_box[2] = 1e5; a->patch_box[3] = 1e5;
    engine_t *eng = engine_new (a, err, sizeof err);
    assert_non_null (eng);
    event_t ev = {0};
    strcpy (ev.name, "known");
    assert_int_equal (event_alloc (&ev, 4, 1, 0), 0);
    ev.gust[0] = 1000.0f; ev.gust[1] = 10.0f; ev.gust[2] = 30.0f; ev.gust[3] = 0.0f;
    config_t cfg;
    config_defaults (&cfg);
    cfg.crews = 1;
    cfg.repair_min_h = cfg.repair_max_h = 2.0;
    damage_t *d = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err);
    assert_non_null (d);
    episode_result_t r = {0};
    for (uint32_t ep = 0; ep < 5; ep++) {
        cfg.repair_start = REPAIR_AFTER;
        assert_int_equal (engine_run_episode (eng, d, &ev, &cfg, 1, ep, &r, err, sizeof err), 0);
        assert_int_equal (r.n_failed, 1);
        assert_true (r.peak == 12.0);
        assert_true (fabs (r.duration - 5.25) < 1e-12);
        assert_true (fabs (r.auc - 63.0) < 1e-10);
        assert_int_equal (r.n_traj, 7);
        for (int m = 0; m < 6; m++)
            assert_int_equal (r.traj[m], 12);
        assert_int_equal (r.traj[6], 0);
        cfg.repair_start = REPAIR_DURING;
        assert_int_equal (engine_run_episode (eng, d, &ev, &cfg, 1, ep, &r, err, sizeof err), 0);
        assert_true (fabs (r.duration - 3.25) < 1e-12);
        assert_true (fabs (r.auc - 39.0) < 1e-10);
        assert_int_equal (r.n_traj, 5);
        assert_int_equal (r.traj[3], 12);
        assert_int_equal (r.traj[4], 0);
    }
    /* Calm: nothing fails, trajectory [0]. */
    ev.gust[0] = 5.0f;
    ev.gust[2] = 5.0f;
    damage_t *calm = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err);
    assert_int_equal (engine_run_episode (eng, calm, &ev, &cfg, 1, 0, &r, err, sizeof err), 0);
    assert_int_equal (r.n_failed, 0);
    assert_true (r.peak == 0.0 && r.duration == 0.0 && r.auc == 0.0);
    assert_int_equal (r.n_traj, 1);
    assert_int_equal (r.traj[0], 0);
    /* Gusts for the wrong number of patches are refused. */
    ev.n_patches = 2;
    ev.n_hours = 2;
    assert_null (damage_new (engine_area (eng), &ev, &cfg, err, sizeof err));
    assert_non_null (strstr (err, "patches"));
    ev.n_patches = 1;
    ev.n_hours = 4;
    episode_result_free (&r);
    damage_destroy (&calm);
    damage_destroy (&d);
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&a);
}

/* ---- parameter uncertainty: covering samplers ------------------------ */

/* An episode configuration under base's covering sampler: F and k_v lower,
 * theta and l_ref higher, so every hazard is lower. */
static void lower_hazard (const config_t *base, config_t *ep)
{
    *ep = *base;
    strcpy (ep->name, "episode");
    ep->fragility_factor = base->fragility_factor * 0.85;
    ep->kind[KIND_PRIMARY].theta = base->kind[KIND_PRIMARY].theta * 1.08;
    ep->kind[KIND_SERVICE].theta = base->kind[KIND_SERVICE].theta * 1.02;
    ep->k_v = base->k_v * 0.6;
    ep->l_ref = base->l_ref * 1.2;
}

/* A configuration drawn from a covering sampler fails each component
 * with its own p_c: counts per edge and in total within 4.5 standard
 * errors of the episode configuration's p_c (not the sampler's), in
 * (hour, edge) order. damage_covers says which configurations a sampler
 * covers, and the engine refuses one it does not. */
static void test_covered_counts (void **state)
{
    (void) state;
    area_t *a = ta_tree_area (1);
    engine_t *eng = engine_new (a, err, sizeof err);
    event_t ev;
    storm (&ev);
    config_t cover, ep;
    config_defaults (&cover);
    cover.fragility_factor = 1.1;
    cover.services_overhead = true;
    lower_hazard (&cover, &ep);
    damage_t *d = damage_new (engine_area (eng), &ev, &cover, err, sizeof err);
    assert_non_null (d);
    assert_true (damage_covers (d, &ev, &cover));
    assert_true (damage_covers (d, &ev, &ep));
    assert_true (damage_key (&ev, &ep) != damage_key (&ev, &cover));

    double sum_p = 0.0, var = 0.0, sum_cover = 0.0;
    for (uint32_t e = 0; e < a->n_edges; e++) {
        double p = p_window (a, &ep, &ev, e);
        sum_p += p;
        var += p * (1.0 - p);
        sum_cover += p_window (a, &cover, &ev, e);
    }
    assert_true (sum_p < 0.8 * sum_cover); /* the thinning has work to do */
    const uint32_t N = 20000;
    uint32_t *per_edge = calloc (a->n_edges, sizeof *per_edge);
    uint64_t *buf = NULL;
    size_t cap = 0;
    double total = 0.0;
    for (uint32_t i = 0; i < N; i++) {
        rng_t r;
        rng_seed (&r, 2024, ev.name, i, RNG_STREAM_DAMAGE);
        int64_t n = damage_sample_covered (d, a, &ep, &r, &buf, &cap, err, sizeof err);
        assert_true (n >= 0);
        total += (double) n;
        for (int64_t k = 0; k < n; k++) {
            if (k > 0)
                assert_true (buf[k] > buf[k - 1]);
            per_edge[buf[k] & 0xffffffffu]++;
        }
    }
    assert_true (fabs (total - N * sum_p) < 4.5 * sqrt (N * var));
    for (uint32_t e = 0; e < a->n_edges; e++) {
        double p = p_window (a, &ep, &ev, e);
        assert_true (fabs (per_edge[e] - N * p) <= 4.5 * sqrt (N * p * (1.0 - p)) + 1e-9);
    }

    /* What a sampler does not cover. */
    config_t x = ep;
    x.fragility_factor = cover.fragility_factor * 1.01;
    assert_false (damage_covers (d, &ev, &x));
    x = ep;
    x.kind[KIND_LATERAL].theta = cover.kind[KIND_LATERAL].theta * 0.99;
    assert_false (damage_covers (d, &ev, &x));
    x = ep;
    x.kind[KIND_SERVICE].beta *= 1.01; /* failure rates are not monotone in beta */
    assert_false (damage_covers (d, &ev, &x));
    x = ep;
    x.k_v = cover.k_v + 0.01;
    assert_false (damage_covers (d, &ev, &x));
    x = ep;
    x.l_ref = cover.l_ref * 0.99;
    assert_false (damage_covers (d, &ev, &x));
    x = ep;
    x.services_overhead = false;
    assert_false (damage_covers (d, &ev, &x));
    ev.gust[5] += 1.0f; /* another event */
    assert_false (damage_covers (d, &ev, &ep));
    ev.gust[5] -= 1.0f;
    x = ep;
    x.fragility_factor = cover.fragility_factor * 1.01;
    episode_result_t res = {0};
    assert_int_equal (engine_run_episode (eng, d, &ev, &x, 1, 0, &res, err, sizeof err), -1);
    assert_non_null (strstr (err, "nor does it cover"));
    assert_int_equal (engine_run_episode (eng, d, &ev, &ep, 1, 0, &res, err, sizeof err), 0);
    episode_result_free (&res);
    free (buf);
    free (per_edge);
    damage_destroy (&d);
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&a);
}

/* The covered configuration's failure hour follows its own per-hour
 * Bernoulli model (test_failure_hour's span, F 0.85 under a sampler built
 * at F 1.2). */
static void test_covered_hour (void **state)
{
    (void) state;
    area_t *a = ta_tree_area (1);
    for (uint32_t e = 1; e < a->n_edges; e++)
        a->edge_overhead[e] = 0;
    a->edge_length[0] = 100.0;
    a->edge_veg[0] = 0.0f;
    event_t ev = {0};
    strcpy (ev.name, "hours");
    assert_int_equal (event_alloc (&ev, 4, 2, 0), 0);
    const float g[4] = {65.0f, 0.0f, 75.0f, 70.0f};
    for (int h = 0; h < 4; h++)
        ev.gust[h * 2] = ev.gust[h * 2 + 1] = g[h];
    config_t cover, cfg;
    config_defaults (&cover);
    cover.fragility_factor = 1.2;
    cfg = cover;
    cfg.fragility_factor = 0.85;
    double P[4], want[5], surv = 1.0;
    for (int h = 0; h < 4; h++) {
        P[h] = fragility_hour_prob (&cfg, KIND_PRIMARY, a->edge_length[0], a->edge_veg[0], g[h]);
        want[h] = surv * P[h];
        surv *= 1.0 - P[h];
    }
    want[4] = surv;
    assert_true (P[0] > 0.05 && P[2] > 0.05 && P[3] > 0.05);
    damage_t *d = damage_new (a, &ev, &cover, err, sizeof err);
    assert_non_null (d);
    const uint32_t N = 40000;
    uint32_t cnt[5] = {0};
    uint64_t *buf = NULL;
    size_t cap = 0;
    for (uint32_t i = 0; i < N; i++) {
        rng_t r;
        rng_seed (&r, 5, ev.name, i, RNG_STREAM_DAMAGE);
        int64_t n = damage_sample_covered (d, a, &cfg, &r, &buf, &cap, err, sizeof err);
        assert_true (n == 0 || n == 1);
        cnt[n ? buf[0] >> 32 : 4]++;
    }
    assert_int_equal (cnt[1], 0);
    for (int h = 0; h < 5; h++)
        assert_true (fabs (cnt[h] - N * want[h]) <= 4.5 * sqrt (N * want[h] * (1.0 - want[h])) + 1e-9);
    free (buf);
    damage_destroy (&d);
    event_free (&ev);
    area_destroy (&a);
}

/* The covering levels: the lowest of quantiles 0.5, 0.9, 0.99, 0.999,
 * 0.9999 (on the side of more failures) that covers every drawn damage
 * value, one level for all fields; beyond the last, none. */
static void test_cover_levels (void **state)
{
    (void) state;
    config_t base, ep, cover;
    config_defaults (&base);
    const dist_t f = {DIST_LOGNORMAL, {0.8, 0.1, 0}}, th = {DIST_UNIFORM, {60, 80, 0}};
    base.dist[PARAM_FRAGILITY_FACTOR] = f;
    base.fragility_factor = 0.8;
    base.dist[PARAM_THETA_SERVICE] = th;
    base.kind[KIND_SERVICE].theta = 70;
    base.dist[PARAM_SPEED_KMH] = (dist_t) {DIST_UNIFORM, {10, 50, 0}};
    assert_true (damage_uncertain (&base));
    config_t plain;
    config_defaults (&plain);
    plain.dist[PARAM_SPEED_KMH] = base.dist[PARAM_SPEED_KMH];
    assert_false (damage_uncertain (&plain));

    struct { double uf, ut; int level; } c[] = {
        {0.3, 0.7, 0}, {0.5, 0.5, 0}, {0.6, 0.5, 1}, {0.95, 0.5, 2}, {0.3, 0.05, 2},
        {0.9995, 0.9, 4}, {0.5, 0.002, 3}, {0.5, 0.0005, 4},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        ep = base;
        ep.fragility_factor = dist_quantile (&f, c[i].uf);
        ep.kind[KIND_SERVICE].theta = dist_quantile (&th, c[i].ut);
        ep.speed_kmh = 33;
        int level = damage_cover_config (&base, &ep, &cover);
        if (level != c[i].level)
            fail_msg ("case %zu: level %d, want %d", i, level, c[i].level);
        const double u[] = {0.5, 0.9, 0.99, 0.999, 0.9999};
        assert_true (cover.fragility_factor == dist_quantile (&f, u[level]));
        assert_true (cover.kind[KIND_SERVICE].theta == dist_quantile (&th, 1.0 - u[level]));
        assert_true (cover.fragility_factor >= ep.fragility_factor);
        assert_true (cover.kind[KIND_SERVICE].theta <= ep.kind[KIND_SERVICE].theta);
        assert_true (cover.speed_kmh == 33 && cover.k_v == base.k_v);
    }
    ep = base;
    ep.fragility_factor = dist_quantile (&f, 0.99995);
    assert_int_equal (damage_cover_config (&base, &ep, &cover), -1);
    assert_true (cover.fragility_factor == ep.fragility_factor);
}

/* The runner's way with one episode of an uncertain configuration: draw,
 * find the covering level's sampler (built once per level into cache[]),
 * or build one for the episode beyond the last level, and run it. */
static void run_uncertain (engine_t *eng, const event_t *ev, const config_t *base, uint32_t ep,
                           damage_t *cache[5], episode_result_t *res, double *f_drawn)
{
    config_t cfg, cover;
    param_draw_t draws[PARAM_COUNT];
    assert_true (params_draw (base, 77, ev->name, ep, &cfg, draws) > 0);
    *f_drawn = cfg.fragility_factor;
    int level = damage_cover_config (base, &cfg, &cover);
    damage_t *own = NULL;
    const damage_t *d;
    if (level < 0)
        d = own = damage_new (engine_area (eng), ev, &cfg, err, sizeof err);
    else {
        if (!cache[level])
            cache[level] = damage_new (engine_area (eng), ev, &cover, err, sizeof err);
        d = cache[level];
    }
    assert_non_null (d);
    assert_int_equal (engine_run_episode (eng, d, ev, &cfg, 77, ep, res, err, sizeof err), 0);
    damage_destroy (&own);
}

/* Whole episodes with F ~ lognormal(1.0, 0.15): the failures of 4000
 * episodes sum to the sum of each episode's own expected failures, within
 * 4.5 standard errors; the same episodes run backwards on a fresh engine
 * with no sampler built give the same bytes; a configuration differing in
 * restoration fields only sees the same failures (common random numbers
 * hold under parameter uncertainty, since its draws are the same). */
static void test_uncertain_episodes (void **state)
{
    (void) state;
    area_t *a = ta_tree_area (1);
    engine_t *e1 = engine_new (a, err, sizeof err), *e2 = engine_new (a, err, sizeof err);
    event_t ev;
    storm (&ev);
    config_t base, alt;
    config_defaults (&base);
    base.services_overhead = true;
    base.dist[PARAM_FRAGILITY_FACTOR] = (dist_t) {DIST_LOGNORMAL, {1.0, 0.15, 0}};
    base.fragility_factor = 1.0;
    alt = base;
    alt.policy = POLICY_CRITICALITY;
    alt.crews = 2;
    alt.dist[PARAM_SPEED_KMH] = (dist_t) {DIST_UNIFORM, {10, 30, 0}};
    enum { N = 4000 };
    damage_t *c1[5] = {NULL}, *c2[5] = {NULL}, *c3[5] = {NULL};
    episode_result_t *fwd = calloc (N, sizeof *fwd);
    episode_result_t back = {0}, other = {0};
    double sum_n = 0.0, sum_e = 0.0, sum_v = 0.0, f;
    for (uint32_t i = 0; i < N; i++) {
        run_uncertain (e1, &ev, &base, i, c1, &fwd[i], &f);
        config_t cfg = base;
        cfg.fragility_factor = f;
        for (uint32_t e = 0; e < a->n_edges; e++) {
            double p = p_window (a, &cfg, &ev, e);
            sum_e += p;
            sum_v += p * (1.0 - p);
        }
        sum_n += fwd[i].n_failed;
    }
    assert_true (fabs (sum_n - sum_e) < 4.5 * sqrt (sum_v));
    int levels = 0;
    for (int k = 0; k < 5; k++)
        levels += c1[k] != NULL;
    assert_true (levels >= 3); /* the draws spread over several levels */
    for (uint32_t i = N; i > N - 300; i--) {
        run_uncertain (e2, &ev, &base, i - 1, c2, &back, &f);
        assert_true (same_result (&fwd[i - 1], &back));
        run_uncertain (e2, &ev, &alt, i - 1, c3, &other, &f);
        assert_int_equal (other.n_failed, fwd[i - 1].n_failed);
    }
    for (int k = 0; k < 5; k++) {
        damage_destroy (&c1[k]);
        damage_destroy (&c2[k]);
        damage_destroy (&c3[k]);
    }
    for (uint32_t i = 0; i < N; i++)
        episode_result_free (&fwd[i]);
    free (fwd);
    episode_result_free (&back);
    episode_result_free (&other);
    event_free (&ev);
    engine_destroy (&e1);
    engine_destroy (&e2);
    area_destroy (&a);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_counts),
        cmocka_unit_test (test_failure_hour),
        cmocka_unit_test (test_crn),
        cmocka_unit_test (test_determinism),
        cmocka_unit_test (test_known_episode),
        cmocka_unit_test (test_covered_counts),
        cmocka_unit_test (test_covered_hour),
        cmocka_unit_test (test_cover_levels),
        cmocka_unit_test (test_uncertain_episodes),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
