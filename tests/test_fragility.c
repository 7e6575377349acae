/*
 * test_fragility.c - fragility values against numbers computed
 * independently (mpmath at 40 digits, or closed forms noted beside each),
 * monotonicity in F, underground components and the services ablation.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "area.h"
#include "engine.h"
#include "damage.h"
#include "fragility.h"
#include "study.h"

#include <math.h>
#include <string.h>

static char err[256];

static double rel (double a, double b)
{
    return fabs (a - b) / fabs (b);
}

/* A configuration with round numbers: theta 50 for every kind, beta 0.25,
 * F = 1, k_v = 0.5, L_ref = 100. */
static void round_cfg (config_t *cfg)
{
    config_defaults (cfg);
    for (int k = 0; k < KIND_COUNT; k++) {
        cfg->kind[k].theta = 50.0;
        cfg->kind[k].beta = 0.25;
    }
    cfg->fragility_factor = 1.0;
    cfg->k_v = 0.5;
    cfg->l_ref = 100.0;
}

/* At the median (z = 0) P = 1 - 0.5^(L / L_ref). */
static void test_median (void **state)
{
    (void) state;
    config_t cfg;
    round_cfg (&cfg);
    assert_true (rel (fragility_hour_prob (&cfg, KIND_PRIMARY, 100.0, 0.0, 50.0), 0.5) < 1e-14);
    assert_true (rel (fragility_hour_prob (&cfg, KIND_PRIMARY, 200.0, 0.0, 50.0), 0.75) < 1e-14);
    assert_true (rel (fragility_hour_prob (&cfg, KIND_PRIMARY, 50.0, 0.0, 50.0),
                      1.0 - sqrt (0.5)) < 1e-14);
    /* F = 0.8 and v = 1 with k_v 0.5: theta_eff = 50 / (0.8 * 1.5) = 41.6667. */
    cfg.fragility_factor = 0.8;
    assert_true (rel (fragility_hour_prob (&cfg, KIND_SERVICE, 100.0, 1.0, 50.0 / 1.2), 0.5) < 1e-14);
    assert_true (fabs (fragility_ln_theta_eff (&cfg, KIND_SERVICE, 1.0) - log (50.0 / 1.2)) < 1e-14);
}

/* z = 1 and z = -2: P = Phi(z) for L = L_ref;
 * Phi(1) = 0.84134474606854294859, Phi(-2) = 0.0227501319481792072.
 * For L = 300: P = 1 - (1 - Phi(1))^3 = 1 - 0.15865525393145705141^3. */
static void test_hand_values (void **state)
{
    (void) state;
    config_t cfg;
    round_cfg (&cfg);
    double g1 = 50.0 * exp (0.25), gm2 = 50.0 * exp (-0.5);
    assert_true (rel (fragility_hour_prob (&cfg, KIND_LATERAL, 100.0, 0.0, g1),
                      0.84134474606854294859) < 1e-12);
    assert_true (rel (fragility_hour_prob (&cfg, KIND_LATERAL, 100.0, 0.0, gm2),
                      0.0227501319481792072) < 1e-12);
    double q = 0.15865525393145705141;
    assert_true (rel (fragility_hour_prob (&cfg, KIND_LATERAL, 300.0, 0.0, g1),
                      1.0 - q * q * q) < 1e-12);
    /* The hazard is additive: 3 x the hazard of 100 m. */
    assert_true (rel (fragility_hour_hazard (&cfg, KIND_LATERAL, 300.0, 0.0, g1),
                      3.0 * 1.8410216450092635058) < 1e-12);
    /* No wind, no length: no hazard. */
    assert_true (fragility_hour_hazard (&cfg, KIND_LATERAL, 100.0, 0.0, 0.0) == 0.0);
    assert_true (fragility_hour_hazard (&cfg, KIND_LATERAL, 100.0, 0.0, -3.0) == 0.0);
    assert_true (fragility_hour_hazard (&cfg, KIND_LATERAL, 0.0, 0.0, 60.0) == 0.0);
}

/* -ln(1 - Phi(z)) over the whole range, including where 1 - Phi(z)
 * underflows (z >= 38) and where Phi(z) is far below epsilon (z = -10,
 * -30), against mpmath. */
static void test_tail (void **state)
{
    (void) state;
    struct { double z, want, tol; } c[] = {
        {0.5, 1.1759117615936186089, 1e-13},
        {5.0, 15.064998393988725736, 1e-13},
        {10.0, 53.231285150512470578, 1e-13},
        {20.0, 203.91715537109726394, 1e-13},
        {36.9, 685.33288316535061216, 1e-12},
        {37.1, 692.73828071562329266, 1e-12},
        {40.0, 804.60844201375378817, 1e-12},
        {60.0, 1805.0135606805671387, 1e-12},
        {-10.0, 7.6198530241605260704e-24, 1e-12},
        {-30.0, 4.9067139271481870595e-198, 1e-10},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++)
        assert_true (rel (fragility_neg_log_sf (c[i].z), c[i].want) < c[i].tol);
    /* Continuous across the switch to the asymptotic series. */
    assert_true (rel (fragility_neg_log_sf (37.0 - 1e-9), fragility_neg_log_sf (37.0 + 1e-9)) < 1e-9);
}

/* Raising F lowers theta_eff: P strictly increases with F at fixed gust
 * (away from 0 and 1), and with vegetation exposure. */
static void test_monotone (void **state)
{
    (void) state;
    config_t cfg;
    round_cfg (&cfg);
    double prev = 0.0;
    for (double F = 0.5; F <= 1.5; F += 0.05) {
        cfg.fragility_factor = F;
        double p = fragility_hour_prob (&cfg, KIND_SECONDARY, 120.0, 0.3, 40.0);
        assert_true (p > prev);
        prev = p;
    }
    cfg.fragility_factor = 1.0;
    assert_true (fragility_hour_prob (&cfg, KIND_SECONDARY, 120.0, 0.8, 40.0)
                 > fragility_hour_prob (&cfg, KIND_SECONDARY, 120.0, 0.2, 40.0));
}

/* One feeder: e0 primary overhead, e1 lateral underground, e2 service
 * (flag overhead, but services follow the ablation), e3 service (flag
 * underground). */
static void test_exposure_and_ablation (void **state)
{
    (void) state;
    area_t *a = area_new (5, 4, 1, 1, 1, 1);
    uint32_t from[] = {0, 1, 2, 2}, to[] = {1, 2, 3, 4};
    uint8_t kind[] = {KIND_PRIMARY, KIND_LATERAL, KIND_SERVICE, KIND_SERVICE};
    uint8_t oh[] = {1, 0, 1, 0};
    for (int e = 0; e < 4; e++) {
        a->edge_from[e] = from[e];
        a->edge_to[e] = to[e];
        a->edge_kind[e] = kind[e];
        a->edge_overhead[e] = oh[e];
        a->edge_length[e] = 100.0;
    }
    a->cust_node[0] = 3;
    a->cust_count[0] = 1;
    a->patch_box[2] = a->patch_box[3] = 1.0;
    config_t cfg;
    round_cfg (&cfg);
    assert_true (fragility_exposed (a, &cfg, 0));
    assert_false (fragility_exposed (a, &cfg, 1));
    assert_false (fragility_exposed (a, &cfg, 2)); /* reference: services underground */
    assert_false (fragility_exposed (a, &cfg, 3));
    cfg.services_overhead = true;
    assert_true (fragility_exposed (a, &cfg, 2));
    assert_true (fragility_exposed (a, &cfg, 3));
    assert_false (fragility_exposed (a, &cfg, 1));

    /* The sampler only carries exposed components: 1 in the reference, 3
     * with overhead services; the underground lateral never appears. */
    engine_t *eng = engine_new (a, err, sizeof err);
    assert_non_null (eng);
    event_t ev = {0};
    strcpy (ev.name, "gale");
    assert_int_equal (event_alloc (&ev, 2, 1, 0), 0);
    ev.gust[0] = 45.0f;
    ev.gust[1] = 55.0f;
    cfg.services_overhead = false;
    damage_t *d = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err);
    assert_non_null (d);
    assert_int_equal (damage_n_exposed (d), 1);
    /* Expected failures = p of the primary over both hours. */
    double h = fragility_hour_hazard (&cfg, KIND_PRIMARY, 100.0, 0.0, 45.0)
               + fragility_hour_hazard (&cfg, KIND_PRIMARY, 100.0, 0.0, 55.0);
    assert_true (rel (damage_expected_failures (d), -expm1 (-h)) < 1e-14);
    uint64_t k_ref = damage_key (&ev, &cfg);
    damage_destroy (&d);
    assert_null (d);
    cfg.services_overhead = true;
    d = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err);
    assert_int_equal (damage_n_exposed (d), 3);
    assert_true (damage_key (&ev, &cfg) != k_ref);
    damage_destroy (&d);

    /* Bad damage parameters are refused with the field named. */
    cfg.kind[KIND_LATERAL].beta = 0.0;
    assert_null (damage_new (engine_area (eng), &ev, &cfg, err, sizeof err));
    assert_non_null (strstr (err, "lateral.beta"));
    round_cfg (&cfg);
    cfg.fragility_factor = -1.0;
    assert_int_equal (fragility_check_config (&cfg, err, sizeof err), -1);
    assert_non_null (strstr (err, "fragility_factor"));
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&a);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_median),
        cmocka_unit_test (test_hand_values),
        cmocka_unit_test (test_tail),
        cmocka_unit_test (test_monotone),
        cmocka_unit_test (test_exposure_and_ablation),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
