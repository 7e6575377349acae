/*
 * test_params.c - parameter uncertainty in the model layer: the
 * distributions (model/dist.c) and the per-episode draws of a
 * configuration's uncertain fields (model/params.c).
 *
 *   - the normal quantile inverts erfc's normal CDF to 1e-13 over the
 *     whole range of draws, tails included;
 *   - each kind's quantile inverts its CDF (written out here, not taken
 *     from dist.c), is monotone and stays in its support; medians and
 *     extremes are what the docs say;
 *   - 20,000 draws per kind through params_draw, one per episode as the
 *     worker makes them: Kolmogorov-Smirnov distance below the 0.1 %
 *     critical value 1.95 / sqrt(N), mean and variance within 4.5 standard
 *     errors (the variance's estimated from the sample's fourth moment);
 *   - seeded draws are exact: the documented stream, a fixed value, the
 *     same value for every configuration with the same distribution, and
 *     draws of different fields uncorrelated;
 *   - the field table and the checks of a distribution.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "dist.h"
#include "params.h"
#include "rng.h"
#include "study.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double phi (double z)
{
    return 0.5 * erfc (-z * M_SQRT1_2);
}

/* Phi^-1 against erfc: relative error of the tail probability below 1e-13
 * (the smaller of u and 1 - u, so that the upper tail is not lost in
 * 1 - u's rounding), and antisymmetry. */
static void test_normal_quantile (void **state)
{
    (void) state;
    double worst = 0.0;
    for (int k = 1; k < 2000; k++) {
        double u = k / 2000.0;
        double z = dist_normal_quantile (u);
        double want = u < 0.5 ? u : 1.0 - u;
        double got = u < 0.5 ? phi (z) : phi (-z);
        worst = fmax (worst, fabs (got - want) / want);
        assert_true (fabs (z + dist_normal_quantile (1.0 - u)) < 1e-12 * fmax (1.0, fabs (z)));
    }
    /* The tails, down to rng_uniform's smallest draw 2^-54. */
    for (int e = 3; e <= 54; e++) {
        double u = ldexp (1.0, -e);
        double z = dist_normal_quantile (u);
        worst = fmax (worst, fabs (phi (z) - u) / u);
        worst = fmax (worst, fabs (phi (-dist_normal_quantile (1.0 - u)) - u) / u);
    }
    assert_true (worst < 1e-13);
    assert_true (dist_normal_quantile (0.5) == 0.0);
    assert_true (fabs (dist_normal_quantile (0.975) - 1.959963984540054) < 1e-14);
}

/* The CDFs, written out independently of dist.c. */
static double cdf (const dist_t *d, double x)
{
    switch (d->kind) {
    case DIST_UNIFORM:
        return x <= d->p[0] ? 0.0 : x >= d->p[1] ? 1.0 : (x - d->p[0]) / (d->p[1] - d->p[0]);
    case DIST_TRIANGULAR: {
        double a = d->p[0], c = d->p[1], b = d->p[2];
        if (x <= a)
            return 0.0;
        if (x >= b)
            return 1.0;
        if (x <= c)
            return (x - a) * (x - a) / ((b - a) * (c - a));
        return 1.0 - (b - x) * (b - x) / ((b - a) * (b - c));
    }
    case DIST_LOGNORMAL:
        return phi (log (x / d->p[0]) / d->p[1]);
    default:
        return NAN;
    }
}

static const dist_t s_cases[] = {
    {DIST_UNIFORM, {0.7, 0.9, 0}},
    {DIST_UNIFORM, {20, 60, 0}},
    {DIST_TRIANGULAR, {0.5, 1.0, 3.0}},
    {DIST_TRIANGULAR, {60, 60, 90}},      /* mode at min */
    {DIST_TRIANGULAR, {0.1, 0.4, 0.4}},   /* mode at max */
    {DIST_LOGNORMAL, {0.8, 0.1, 0}},
    {DIST_LOGNORMAL, {40, 0.5, 0}},
};
#define N_CASES (sizeof s_cases / sizeof s_cases[0])

static void test_quantiles (void **state)
{
    (void) state;
    for (size_t i = 0; i < N_CASES; i++) {
        const dist_t *d = &s_cases[i];
        char why[128];
        assert_int_equal (dist_check (d, why, sizeof why), 0);
        double lo, hi, prev = -INFINITY;
        dist_extremes (d, &lo, &hi);
        for (int k = 1; k < 1000; k++) {
            double u = k / 1000.0, x = dist_quantile (d, u);
            assert_true (x >= prev); /* monotone */
            prev = x;
            assert_true (x >= lo && x <= hi);
            assert_true (fabs (cdf (d, x) - u) < 1e-12);
        }
        double med = dist_median (d);
        assert_true (fabs (med - dist_quantile (d, 0.5)) <= 1e-12 * med);
        assert_true (fabs (cdf (d, med) - 0.5) < 1e-12);
        if (d->kind == DIST_LOGNORMAL) {
            /* The extremes are the quantiles at 2^-54 and 1 - 2^-53. */
            assert_true (fabs (lo / (d->p[0] * exp (-8.2923610758135951 * d->p[1])) - 1) < 1e-12);
            assert_true (fabs (hi / (d->p[0] * exp (8.209536151601386 * d->p[1])) - 1) < 1e-12);
        } else {
            assert_true (lo == d->p[0]);
            assert_true (hi == d->p[d->kind == DIST_UNIFORM ? 1 : 2]);
        }
        /* A draw of exactly 0 or 1 (rng_uniform's rounding can give 1)
         * stays finite and in the support. */
        assert_true (isfinite (dist_quantile (d, 1.0)) && dist_quantile (d, 1.0) <= hi);
        assert_true (isfinite (dist_quantile (d, 0.0)) && dist_quantile (d, 0.0) >= lo);
    }
    /* Degenerate distributions are constants. */
    const dist_t point[] = {
        {DIST_UNIFORM, {2, 2, 0}}, {DIST_TRIANGULAR, {2, 2, 2}}, {DIST_LOGNORMAL, {2, 0, 0}},
    };
    for (size_t i = 0; i < 3; i++) {
        char why[128];
        assert_int_equal (dist_check (&point[i], why, sizeof why), 0);
        assert_true (dist_quantile (&point[i], 0.01) == 2.0);
        assert_true (dist_quantile (&point[i], 0.99) == 2.0);
        assert_true (dist_median (&point[i]) == 2.0);
    }
}

/* One field's distribution as base configuration's only uncertainty. */
static void with_dist (config_t *c, int p, const dist_t *d)
{
    config_defaults (c);
    c->dist[p] = *d;
    param_set (c, p, dist_median (d));
}

static int cmp_double (const void *a, const void *b)
{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

static void moments (const dist_t *d, double *mean, double *var)
{
    double a = d->p[0], b = d->p[1], c = d->p[2], s2 = d->p[1] * d->p[1];
    switch (d->kind) {
    case DIST_UNIFORM:
        *mean = 0.5 * (a + b);
        *var = (b - a) * (b - a) / 12.0;
        return;
    case DIST_TRIANGULAR: /* p = min, mode, max */
        *mean = (a + b + c) / 3.0;
        *var = (a * a + b * b + c * c - a * b - a * c - b * c) / 18.0;
        return;
    default:
        *mean = a * exp (0.5 * s2);
        *var = (exp (s2) - 1.0) * a * a * exp (s2);
        return;
    }
}

static void test_samples (void **state)
{
    (void) state;
    enum { N = 20000 };
    double *x = malloc (N * sizeof *x);
    const int fields[N_CASES] = {PARAM_FRAGILITY_FACTOR, PARAM_SPEED_KMH, PARAM_FLOOD_DELAY_H,
                                 PARAM_THETA_PRIMARY, PARAM_K_V, PARAM_FRAGILITY_FACTOR,
                                 PARAM_SAFETY_GUST};
    for (size_t i = 0; i < N_CASES; i++) {
        config_t base, ep;
        with_dist (&base, fields[i], &s_cases[i]);
        param_draw_t draws[PARAM_COUNT];
        double sum = 0.0;
        for (uint32_t e = 0; e < N; e++) {
            assert_int_equal (params_draw (&base, 20240601, "2023-03-03-front", e, &ep, draws), 1);
            assert_int_equal (draws[0].field, fields[i]);
            x[e] = draws[0].value;
            assert_true (param_get (&ep, fields[i]) == x[e]);
            sum += x[e];
        }
        double mean = sum / N, m2 = 0.0, m4 = 0.0;
        for (uint32_t e = 0; e < N; e++) {
            double dv = x[e] - mean;
            m2 += dv * dv;
            m4 += dv * dv * dv * dv;
        }
        double var = m2 / (N - 1);
        m4 /= N;
        double want_mean, want_var;
        moments (&s_cases[i], &want_mean, &want_var);
        assert_true (fabs (mean - want_mean) < 4.5 * sqrt (want_var / N));
        assert_true (fabs (var - want_var) < 4.5 * sqrt ((m4 - var * var) / N));
        qsort (x, N, sizeof *x, cmp_double);
        double dmax = 0.0;
        for (uint32_t e = 0; e < N; e++) {
            double f = cdf (&s_cases[i], x[e]);
            dmax = fmax (dmax, fmax (f - (double) e / N, (double) (e + 1) / N - f));
        }
        if (dmax >= 1.95 / sqrt (N))
            fail_msg ("case %zu: KS distance %g", i, dmax);
    }
    free (x);
}

/* The documented stream, a value fixed for good (it is what every stored
 * study with this key holds), the same value whatever else the
 * configuration says, and different values for another episode, event,
 * seed or field. */
static void test_seeded_exact (void **state)
{
    (void) state;
    const dist_t logn = {DIST_LOGNORMAL, {0.8, 0.1, 0}};
    config_t base, other, ep;
    with_dist (&base, PARAM_FRAGILITY_FACTOR, &logn);
    param_draw_t d1[PARAM_COUNT], d2[PARAM_COUNT];
    assert_int_equal (params_draw (&base, 20240601, "2023-03-03-front", 7, &ep, d1), 1);
    rng_t r;
    rng_seed (&r, 20240601, "2023-03-03-front", 7, param_stream (PARAM_FRAGILITY_FACTOR));
    double u = rng_uniform (&r);
    assert_true (d1[0].value == dist_quantile (&logn, u));
    assert_true (d1[0].value == 0x1.b8329928b32acp-1 /* 0.85976103421997641 */);
    assert_true (param_stream (PARAM_FRAGILITY_FACTOR) == 0x80000000u
                                                             + (uint32_t) (rng_hash_str ("fragility_factor")
                                                                           & 0x7fffffffu));
    /* Another configuration with the same distribution: the same draw
     * (there is no configuration index in the key). */
    other = base;
    strcpy (other.name, "crit");
    other.policy = POLICY_CRITICALITY;
    other.crews = 3;
    other.dist[PARAM_SPEED_KMH] = (dist_t) {DIST_UNIFORM, {20, 60, 0}};
    assert_int_equal (params_draw (&other, 20240601, "2023-03-03-front", 7, &ep, d2), 2);
    assert_int_equal (d2[0].field, PARAM_FRAGILITY_FACTOR);
    assert_true (d2[0].value == d1[0].value);
    assert_int_equal (d2[1].field, PARAM_SPEED_KMH);
    assert_true (ep.fragility_factor == d1[0].value && ep.speed_kmh == d2[1].value);
    assert_true (ep.crews == 3 && ep.policy == POLICY_CRITICALITY);
    /* Another episode, event or seed: another value. */
    assert_int_equal (params_draw (&base, 20240601, "2023-03-03-front", 8, &ep, d2), 1);
    assert_true (d2[0].value != d1[0].value);
    assert_int_equal (params_draw (&base, 20240601, "2024-04-02-gale", 7, &ep, d2), 1);
    assert_true (d2[0].value != d1[0].value);
    assert_int_equal (params_draw (&base, 20240602, "2023-03-03-front", 7, &ep, d2), 1);
    assert_true (d2[0].value != d1[0].value);
    /* No distribution, no draw: the configuration comes back as it was. */
    config_t plain;
    config_defaults (&plain);
    assert_int_equal (params_draw (&plain, 1, "e", 0, &ep, d2), 0);
    assert_memory_equal (&ep, &plain, sizeof ep);

    /* Two fields of one episode are independent: over 20,000 episodes
     * the correlation of their uniforms is within 4.5 / sqrt(N) of 0. */
    const dist_t unif = {DIST_UNIFORM, {0, 1, 0}};
    config_t two;
    config_defaults (&two);
    two.dist[PARAM_K_V] = unif;
    two.dist[PARAM_W_C] = unif;
    enum { N = 20000 };
    double sx = 0, sy = 0, sxy = 0, sxx = 0, syy = 0;
    for (uint32_t e = 0; e < N; e++) {
        assert_int_equal (params_draw (&two, 99, "2023-03-03-front", e, &ep, d2), 2);
        double a = d2[0].value, b = d2[1].value;
        sx += a, sy += b, sxy += a * b, sxx += a * a, syy += b * b;
    }
    double cov = sxy / N - sx / N * sy / N;
    double rho = cov / sqrt ((sxx / N - sx / N * sx / N) * (syy / N - sy / N * sy / N));
    assert_true (fabs (rho) < 4.5 / sqrt (N));
}

/* Every field: its name reads back, its offset is its config_t field, its
 * stream is its own and none of the model's. */
static void test_param_table (void **state)
{
    (void) state;
    config_t c;
    config_defaults (&c);
    for (int p = 0; p < PARAM_COUNT; p++) {
        assert_non_null (param_name (p));
        assert_int_equal (param_from_name (param_name (p)), p);
        assert_true (param_stream (p) >= 0x80000000u);
        for (int q = 0; q < p; q++)
            assert_true (param_stream (p) != param_stream (q));
        param_set (&c, p, 1000.0 + p);
    }
    assert_null (param_name (PARAM_COUNT));
    assert_int_equal (param_from_name ("fragility.primary.beta"), -1);
    assert_int_equal (param_from_name ("crews"), -1);
    assert_true (c.fragility_factor == 1000.0 + PARAM_FRAGILITY_FACTOR);
    assert_true (c.kind[KIND_SERVICE].theta == 1000.0 + PARAM_THETA_SERVICE);
    assert_true (c.kind[KIND_LATERAL].theta == 1000.0 + PARAM_THETA_LATERAL);
    assert_true (c.w_b == 1000.0 + PARAM_W_B);
    assert_true (c.backlog_ramp_h == 1000.0 + PARAM_BACKLOG_RAMP_H);
    assert_true (c.flood_delay_h == 1000.0 + PARAM_FLOOD_DELAY_H);
    assert_true (c.r_max_m == 1000.0 + PARAM_R_MAX_M);
    assert_int_equal (param_of_offset (offsetof (config_t, k_v)), PARAM_K_V);
    assert_int_equal (param_of_offset (offsetof (config_t, crews)), -1);
    assert_int_equal (param_of_offset (offsetof (config_t, kind) + offsetof (kind_frag_t, beta)),
                      -1);
    assert_string_equal (param_name (PARAM_THETA_SECONDARY), "fragility.secondary.theta");
    assert_string_equal (param_name (PARAM_W_D), "hybrid.w_d");
    assert_string_equal (param_name (PARAM_FRONT_EXTRA_M), "flood.front_extra_m");
    assert_int_equal (params_count (&c), 0);
    c.dist[PARAM_L_REF].kind = DIST_UNIFORM;
    assert_int_equal (params_count (&c), 1);
}

static void expect_bad (dist_t d, const char *why)
{
    char err[128] = "";
    assert_int_equal (dist_check (&d, err, sizeof err), -1);
    assert_string_equal (err, why);
}

static void test_dist_check (void **state)
{
    (void) state;
    expect_bad ((dist_t) {DIST_LOGNORMAL, {0.8, -0.1, 0}}, "sigma must be >= 0, got -0.1");
    expect_bad ((dist_t) {DIST_LOGNORMAL, {0, 0.1, 0}}, "median must be a positive number, got 0");
    expect_bad ((dist_t) {DIST_UNIFORM, {0.9, 0.7, 0}}, "min 0.9 must not exceed max 0.7");
    expect_bad ((dist_t) {DIST_TRIANGULAR, {1, 0.5, 0.7}}, "min 1 must not exceed max 0.7");
    expect_bad ((dist_t) {DIST_TRIANGULAR, {0.5, 1, 0.7}},
                "mode 1 must lie between min 0.5 and max 0.7");
    expect_bad ((dist_t) {DIST_UNIFORM, {NAN, 1, 0}}, "min must be a finite number, got nan");
    expect_bad ((dist_t) {DIST_NONE, {0, 0, 0}}, "unknown distribution kind 0");
    expect_bad ((dist_t) {(dist_kind_t) 9, {0, 0, 0}}, "unknown distribution kind 9");
    assert_string_equal (dist_name (DIST_TRIANGULAR), "triangular");
    assert_int_equal (dist_from_name ("lognormal"), DIST_LOGNORMAL);
    assert_int_equal (dist_from_name ("normal"), -1);
    assert_null (dist_name (DIST_NONE));
    assert_int_equal (dist_n_params (DIST_TRIANGULAR), 3);
    assert_string_equal (dist_param_name (DIST_TRIANGULAR, 1), "mode");
    assert_null (dist_param_name (DIST_UNIFORM, 2));
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_normal_quantile), cmocka_unit_test (test_quantiles),
        cmocka_unit_test (test_samples),         cmocka_unit_test (test_seeded_exact),
        cmocka_unit_test (test_param_table),     cmocka_unit_test (test_dist_check),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
