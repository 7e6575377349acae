/*
 * test_synth_survey.c - the synthetic outage-experience survey
 * (synth/synth_survey.c) on the synthetic city after the five bundled
 * storms' truth outages.
 *
 * Exact checks: the same seed gives the same bytes and another seed another
 * survey; the truth hours of every customer point, weighted by its
 * customers, sum per feeder to the engine's own customer-hours of the
 * truth episode (engine_feeder_hours, run here independently of truth.c's
 * caller); invitations are a sample of exactly the designed size; answers
 * are the rounding of the unrounded answers, and every displacement lies
 * in the annulus; changing the response rate changes who answers but not
 * any answer or point.
 *
 * Statistical checks, each against the design with a tolerance of four
 * standard errors of its own sampling error (the seeds are fixed, so each
 * passes or fails the same way every time):
 *   - response: among invited households never out, the share answering
 *     is respond_base; among those out, the number answering is the sum of
 *     their designed probabilities (variance the sum of p (1 - p));
 *   - recall (rounding off): E[answer | truth hours H] = H + other_share x
 *     other_mean_h, so the mean of answer - H is 2.1 h and the least-squares
 *     slope of the answer on H is 1 (heteroscedasticity-robust standard
 *     error, since the recall error is multiplicative);
 *   - displacement: directions uniform (mean cosine and sine 0) and the
 *     squared radius uniform on [r1^2, r2^2] (mean (r1^2 + r2^2) / 2).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "damage.h"
#include "engine.h"
#include "storms.h"
#include "synth.h"
#include "synth_survey.h"
#include "truth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Four standard errors: the tolerance of every statistical check. */
#define Z_TOL 4.0

typedef struct {
    area_t *area;
    uint32_t n_events;
    truth_outage_t *tr;
    double *hours;       /* per customer point, all events */
    synth_survey_t sv;   /* the default survey */
} city_t;

static char s_err[512];

static int setup (void **state)
{
    city_t *c = calloc (1, sizeof *c);
    if (!c)
        return -1;
    *state = c;
    c->area = synth_area ("city", 7, s_err, sizeof s_err);
    if (!c->area)
        return -1;
    c->n_events = storms_count ();
    c->tr = calloc (c->n_events, sizeof *c->tr);
    c->hours = malloc (c->area->n_customers * sizeof *c->hours);
    if (!c->tr || !c->hours)
        return -1;
    for (uint32_t k = 0; k < c->n_events; k++) {
        event_t ev;
        memset (&ev, 0, sizeof ev);
        int rc = storms_event (storms_name (k), c->area, &ev, s_err, sizeof s_err);
        if (rc == 0)
            rc = truth_outage (c->area, &ev, &c->tr[k], s_err, sizeof s_err);
        event_free (&ev);
        if (rc != 0) {
            fprintf (stderr, "setup: %s\n", s_err);
            return -1;
        }
    }
    if (synth_survey_truth_hours (c->area, c->tr, c->n_events, c->hours, s_err,
                                  sizeof s_err) != 0
        || synth_survey_make (c->area, c->tr, c->n_events, SYNTH_SURVEY_SEED, NULL, &c->sv,
                              s_err, sizeof s_err) != 0) {
        fprintf (stderr, "setup: %s\n", s_err);
        return -1;
    }
    return 0;
}

static int teardown (void **state)
{
    city_t *c = *state;
    if (!c)
        return 0;
    for (uint32_t k = 0; c->tr && k < c->n_events; k++)
        truth_outage_free (&c->tr[k]);
    free (c->tr);
    free (c->hours);
    synth_survey_free (&c->sv);
    area_destroy (&c->area);
    free (c);
    return 0;
}

static void same_survey (const synth_survey_t *a, const synth_survey_t *b)
{
    assert_int_equal (a->n_households, b->n_households);
    assert_int_equal (a->n_invited, b->n_invited);
    assert_int_equal (a->n, b->n);
    assert_memory_equal (a->inv_cust, b->inv_cust, a->n_invited * sizeof *a->inv_cust);
    assert_memory_equal (a->inv_truth_h, b->inv_truth_h, a->n_invited * sizeof *a->inv_truth_h);
    assert_memory_equal (a->inv_responded, b->inv_responded, a->n_invited);
    assert_memory_equal (a->inv, b->inv, a->n * sizeof *a->inv);
    assert_memory_equal (a->x, b->x, a->n * sizeof *a->x);
    assert_memory_equal (a->y, b->y, a->n * sizeof *a->y);
    assert_memory_equal (a->response, b->response, a->n * sizeof *a->response);
}

/* The same inputs give the same bytes, through synth_survey_bundled's own
 * truth outages too; another seed gives another sample. */
static void test_deterministic (void **state)
{
    city_t *c = *state;
    synth_survey_t a, b;
    assert_int_equal (synth_survey_make (c->area, c->tr, c->n_events, SYNTH_SURVEY_SEED, NULL,
                                         &a, s_err, sizeof s_err), 0);
    same_survey (&a, &c->sv);
    assert_int_equal (synth_survey_bundled (c->area, SYNTH_SURVEY_SEED, NULL, &b, s_err,
                                            sizeof s_err), 0);
    same_survey (&b, &c->sv);
    synth_survey_free (&a);
    synth_survey_free (&b);
    assert_int_equal (synth_survey_make (c->area, c->tr, c->n_events, SYNTH_SURVEY_SEED + 1,
                                         NULL, &a, s_err, sizeof s_err), 0);
    assert_int_equal (a.n_invited, c->sv.n_invited);
    assert_true (memcmp (a.inv_cust, c->sv.inv_cust, a.n_invited * sizeof *a.inv_cust) != 0);
    synth_survey_free (&a);
}

/* Per event, the truth hours of the customer points weighted by their
 * customers sum on each feeder to the engine's customer-hours of the truth
 * episode, run here as truth.h documents it. */
static void test_truth_hours_are_the_engine_s (void **state)
{
    city_t *c = *state;
    const area_t *a = c->area;
    uint32_t *node_feeder = malloc (a->n_nodes * sizeof *node_feeder);
    double *h = malloc (a->n_customers * sizeof *h), *fsum = calloc (a->n_feeders, sizeof *fsum);
    assert_non_null (node_feeder);
    assert_non_null (h);
    assert_non_null (fsum);
    for (uint32_t v = 0; v < a->n_nodes; v++)
        node_feeder[v] = UINT32_MAX;
    for (uint32_t e = 0; e < a->n_edges; e++)
        node_feeder[a->edge_to[e]] = a->edge_feeder[e];
    engine_t *eng = engine_new (a, s_err, sizeof s_err);
    assert_non_null (eng);
    uint32_t *feeders = NULL, nf = 0;
    double *ch = NULL, total = 0.0;
    size_t cap = 0;
    for (uint32_t k = 0; k < c->n_events; k++) {
        event_t ev, shadow;
        memset (&ev, 0, sizeof ev);
        assert_int_equal (storms_event (storms_name (k), a, &ev, s_err, sizeof s_err), 0);
        config_t cfg;
        truth_config (ev.name, &cfg);
        shadow = ev;
        int len = snprintf (shadow.name, sizeof shadow.name, "%s/truth", ev.name);
        assert_true (len > 0 && (size_t) len < sizeof shadow.name);
        damage_t *dmg = damage_new (engine_area (eng), &shadow, &cfg, s_err, sizeof s_err);
        assert_non_null (dmg);
        episode_result_t res;
        memset (&res, 0, sizeof res);
        assert_int_equal (engine_run_episode (eng, dmg, &shadow, &cfg, TRUTH_SEED, 0, &res,
                                              s_err, sizeof s_err), 0);
        assert_int_equal (res.n_failed, c->tr[k].n_failed);
        assert_int_equal (engine_feeder_hours (eng, &feeders, &ch, &nf, &cap, s_err,
                                               sizeof s_err), 0);
        assert_int_equal (synth_survey_truth_hours (a, &c->tr[k], 1, h, s_err, sizeof s_err), 0);
        memset (fsum, 0, a->n_feeders * sizeof *fsum);
        for (uint32_t p = 0; p < a->n_customers; p++) {
            uint32_t f = node_feeder[a->cust_node[p]];
            if (f == UINT32_MAX)
                assert_true (h[p] == 0.0); /* on a root bus: never out */
            else
                fsum[f] += h[p] * a->cust_count[p];
        }
        uint32_t j = 0;
        for (uint32_t f = 0; f < a->n_feeders; f++) {
            double want = j < nf && feeders[j] == f ? ch[j++] : 0.0;
            if (fabs (fsum[f] - want) > 1e-9 * (1.0 + want))
                fail_msg ("%s feeder %u: points sum to %.9f customer-hours, the engine says "
                          "%.9f", ev.name, f, fsum[f], want);
            total += want;
        }
        assert_int_equal (j, nf);
        episode_result_free (&res);
        damage_destroy (&dmg);
        event_free (&ev);
    }
    /* The sum over events is what the survey uses. */
    double all = 0.0;
    for (uint32_t p = 0; p < a->n_customers; p++)
        all += c->hours[p] * a->cust_count[p];
    assert_true (fabs (all - total) <= 1e-9 * total);
    assert_true (total > 0.0);
    free (feeders);
    free (ch);
    engine_destroy (&eng);
    free (node_feeder);
    free (h);
    free (fsum);
}

/* Invitations: 3 % of the households, ascending customer point, no point
 * more often than it has households; the respondents point back at them. */
static void test_invitations (void **state)
{
    city_t *c = *state;
    const synth_survey_t *s = &c->sv;
    assert_int_equal (s->n_households, area_total_customers (c->area));
    assert_int_equal (s->n_invited, (uint32_t) floor (0.03 * (double) s->n_households + 0.5));
    uint32_t run = 0;
    for (uint32_t i = 0; i < s->n_invited; i++) {
        assert_true (s->inv_cust[i] < c->area->n_customers);
        run = i > 0 && s->inv_cust[i] == s->inv_cust[i - 1] ? run + 1 : 1;
        if (i > 0)
            assert_true (s->inv_cust[i] >= s->inv_cust[i - 1]);
        assert_true (run <= c->area->cust_count[s->inv_cust[i]]);
        assert_true (s->inv_truth_h[i] == c->hours[s->inv_cust[i]]);
    }
    uint32_t answered = 0;
    for (uint32_t i = 0; i < s->n_invited; i++)
        answered += s->inv_responded[i];
    assert_int_equal (answered, s->n);
    for (uint32_t r = 0; r < s->n; r++) {
        assert_true (s->inv_responded[s->inv[r]]);
        if (r > 0)
            assert_true (s->inv[r] > s->inv[r - 1]);
    }

    /* A survey asking more households than there are asks every one once. */
    area_t *tiny = synth_area ("tiny", 7, s_err, sizeof s_err);
    assert_non_null (tiny);
    synth_survey_params_t p;
    synth_survey_defaults (&p);
    synth_survey_t t;
    assert_int_equal (synth_survey_make (tiny, NULL, 0, 1, NULL, &t, s_err, sizeof s_err), 0);
    assert_int_equal (t.n_invited, p.min_invites);
    synth_survey_free (&t);
    p.min_invites = 100000;
    assert_int_equal (synth_survey_make (tiny, NULL, 0, 1, &p, &t, s_err, sizeof s_err), 0);
    assert_int_equal (t.n_invited, area_total_customers (tiny));
    for (uint32_t i = 0, k = 0; k < tiny->n_customers; k++)
        for (uint32_t u = 0; u < tiny->cust_count[k]; u++, i++)
            assert_int_equal (t.inv_cust[i], k);
    /* Nobody out: every answer is other outages only. */
    for (uint32_t i = 0; i < t.n_invited; i++)
        assert_true (t.inv_truth_h[i] == 0.0);
    synth_survey_free (&t);
    area_destroy (&tiny);
}

/* Non-response as designed: p = base + hit x min(1, H / full). */
static void test_response_rates (void **state)
{
    city_t *c = *state;
    const synth_survey_t *s = &c->sv;
    synth_survey_params_t p;
    synth_survey_defaults (&p);
    uint32_t n0 = 0, k0 = 0, n1 = 0, k1 = 0;
    double e1 = 0.0, v1 = 0.0;
    for (uint32_t i = 0; i < s->n_invited; i++) {
        double h = s->inv_truth_h[i];
        if (h == 0.0) {
            n0++;
            k0 += s->inv_responded[i];
        } else {
            double q = p.respond_base + p.respond_hit * fmin (1.0, h / p.respond_full_h);
            n1++;
            k1 += s->inv_responded[i];
            e1 += q;
            v1 += q * (1.0 - q);
        }
    }
    double r0 = (double) k0 / n0, se0 = sqrt (p.respond_base * (1 - p.respond_base) / n0);
    printf ("never out: %u invited, %u answered (%.4f, designed %.2f +- %.4f)\n", n0, k0, r0,
            p.respond_base, se0);
    printf ("out: %u invited, %u answered (designed %.1f +- %.1f)\n", n1, k1, e1, sqrt (v1));
    assert_true (n0 > 1000 && n1 > 500);
    assert_true (fabs (r0 - p.respond_base) <= Z_TOL * se0);
    assert_true (fabs ((double) k1 - e1) <= Z_TOL * sqrt (v1));
}

/* Recall as designed, on the unrounded answers (the same draws: the
 * rounded survey is exactly their rounding). */
static void test_recall (void **state)
{
    city_t *c = *state;
    synth_survey_params_t p;
    synth_survey_defaults (&p);
    p.heaping = false;
    synth_survey_t raw;
    assert_int_equal (synth_survey_make (c->area, c->tr, c->n_events, SYNTH_SURVEY_SEED, &p, &raw,
                                         s_err, sizeof s_err), 0);
    assert_int_equal (raw.n, c->sv.n);
    assert_memory_equal (raw.inv, c->sv.inv, raw.n * sizeof *raw.inv);
    for (uint32_t r = 0; r < raw.n; r++) {
        assert_true (raw.response[r] >= 0.0);
        assert_true (c->sv.response[r] == synth_survey_heap (raw.response[r]));
    }

    uint32_t n = raw.n, n_out = 0;
    double sh = 0, sr = 0, sd = 0, sdd = 0;
    for (uint32_t r = 0; r < n; r++) {
        double h = raw.inv_truth_h[raw.inv[r]], d = raw.response[r] - h;
        sh += h;
        sr += raw.response[r];
        sd += d;
        sdd += d * d;
        n_out += h > 0;
    }
    double mean_d = sd / n, se_d = sqrt ((sdd / n - mean_d * mean_d) / (n - 1));
    double want_d = p.other_share * p.other_mean_h;
    printf ("answer - truth: %.3f h (designed %.3f +- %.3f), %u of %u respondents out\n", mean_d,
            want_d, se_d, n_out, n);
    assert_true (fabs (mean_d - want_d) <= Z_TOL * se_d);

    double hbar = sh / n, rbar = sr / n, sxx = 0, sxy = 0;
    for (uint32_t r = 0; r < n; r++) {
        double h = raw.inv_truth_h[raw.inv[r]] - hbar;
        sxx += h * h;
        sxy += h * (raw.response[r] - rbar);
    }
    double slope = sxy / sxx, icpt = rbar - slope * hbar, hc0 = 0;
    for (uint32_t r = 0; r < n; r++) {
        double h = raw.inv_truth_h[raw.inv[r]];
        double e = raw.response[r] - icpt - slope * h;
        hc0 += (h - hbar) * (h - hbar) * e * e;
    }
    double se_slope = sqrt (hc0) / sxx;
    printf ("answer on truth: slope %.3f +- %.3f (designed 1), intercept %.3f\n", slope, se_slope,
            icpt);
    assert_true (n_out > 100);
    assert_true (fabs (slope - 1.0) <= Z_TOL * se_slope);
    assert_true (se_slope < 0.25); /* the check has power: a survey ignoring H would fail it */
    synth_survey_free (&raw);
}

/* The privacy displacement: in the annulus, uniform in direction and area. */
static void test_displacement (void **state)
{
    city_t *c = *state;
    const synth_survey_t *s = &c->sv;
    synth_survey_params_t p;
    synth_survey_defaults (&p);
    double sc = 0, ss = 0, sq = 0;
    for (uint32_t r = 0; r < s->n; r++) {
        uint32_t k = s->inv_cust[s->inv[r]];
        double dx = s->x[r] - c->area->cust_x[k], dy = s->y[r] - c->area->cust_y[k];
        double d = hypot (dx, dy);
        assert_true (d >= p.shift_min_m - 1e-6 && d <= p.shift_max_m + 1e-6);
        sc += dx / d;
        ss += dy / d;
        sq += d * d;
    }
    uint32_t n = s->n;
    double se_dir = sqrt (0.5 / n);
    double a2 = p.shift_min_m * p.shift_min_m, b2 = p.shift_max_m * p.shift_max_m;
    double se_sq = (b2 - a2) / sqrt (12.0 * n);
    printf ("displacement: mean cos %.4f, sin %.4f (+- %.4f); mean r^2 %.0f (designed %.0f +- "
            "%.0f)\n", sc / n, ss / n, se_dir, sq / n, (a2 + b2) / 2, se_sq);
    assert_true (fabs (sc / n) <= Z_TOL * se_dir);
    assert_true (fabs (ss / n) <= Z_TOL * se_dir);
    assert_true (fabs (sq / n - (a2 + b2) / 2) <= Z_TOL * se_sq);
}

/* Another response rate: other respondents, the same answers and points. */
static void test_stages_independent (void **state)
{
    city_t *c = *state;
    synth_survey_params_t p;
    synth_survey_defaults (&p);
    p.respond_base = 0.5;
    synth_survey_t b;
    assert_int_equal (synth_survey_make (c->area, c->tr, c->n_events, SYNTH_SURVEY_SEED, &p, &b,
                                         s_err, sizeof s_err), 0);
    const synth_survey_t *a = &c->sv;
    assert_int_equal (b.n_invited, a->n_invited);
    assert_memory_equal (b.inv_cust, a->inv_cust, a->n_invited * sizeof *a->inv_cust);
    assert_true (b.n > a->n);
    uint32_t both = 0;
    for (uint32_t i = 0, j = 0; i < a->n; i++) {
        while (j < b.n && b.inv[j] < a->inv[i])
            j++;
        /* Everyone who answered at 18 % answers at 50 % (one uniform each). */
        assert_true (j < b.n && b.inv[j] == a->inv[i]);
        assert_true (b.response[j] == a->response[i]);
        assert_true (b.x[j] == a->x[i] && b.y[j] == a->y[i]);
        both++;
    }
    assert_int_equal (both, a->n);
    synth_survey_free (&b);
}

static void test_heap (void **state)
{
    (void) state;
    static const double in[] = {0.0, 0.49, 0.5, 3.4, 11.4, 11.6, 13.0, 15.0, 44.9, 47.0, 59.0,
                                61.0, 100.0, -1.0, NAN};
    static const double want[] = {0, 0, 1, 3, 11, 12, 12, 18, 42, 48, 48, 72, 96, 0, 0};
    for (size_t i = 0; i < sizeof in / sizeof in[0]; i++)
        if (synth_survey_heap (in[i]) != want[i])
            fail_msg ("heap(%g) = %g, want %g", in[i], synth_survey_heap (in[i]), want[i]);
    /* Rounded values are fixed points. */
    for (double h = 0; h < 400; h += 0.25)
        assert_true (synth_survey_heap (synth_survey_heap (h)) == synth_survey_heap (h));
}

static void test_refusals (void **state)
{
    city_t *c = *state;
    synth_survey_params_t p;
    synth_survey_t s;
    synth_survey_defaults (&p);
    p.shift_min_m = 300;
    assert_int_equal (synth_survey_make (c->area, c->tr, c->n_events, 1, &p, &s, s_err,
                                         sizeof s_err), -1);
    assert_non_null (strstr (s_err, "parameters out of range"));
    synth_survey_defaults (&p);
    p.respond_base = 0.95;
    assert_int_equal (synth_survey_make (c->area, c->tr, c->n_events, 1, &p, &s, s_err,
                                         sizeof s_err), -1);
    synth_survey_defaults (&p);
    p.invite_share = 0;
    assert_int_equal (synth_survey_make (c->area, c->tr, c->n_events, 1, &p, &s, s_err,
                                         sizeof s_err), -1);

    /* An outage of another area. */
    area_t *tiny = synth_area ("tiny", 7, s_err, sizeof s_err);
    assert_non_null (tiny);
    assert_int_equal (synth_survey_make (tiny, c->tr, c->n_events, 1, NULL, &s, s_err,
                                         sizeof s_err), -1);
    assert_non_null (strstr (s_err, "does not fit"));
    assert_int_equal (s.n, 0);
    assert_null (s.x);
    /* An area without households. */
    for (uint32_t k = 0; k < tiny->n_customers; k++)
        tiny->cust_count[k] = 0;
    assert_int_equal (synth_survey_make (tiny, NULL, 0, 1, NULL, &s, s_err, sizeof s_err), -1);
    assert_non_null (strstr (s_err, "no households"));
    area_destroy (&tiny);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_deterministic),
        cmocka_unit_test (test_truth_hours_are_the_engine_s),
        cmocka_unit_test (test_invitations),
        cmocka_unit_test (test_response_rates),
        cmocka_unit_test (test_recall),
        cmocka_unit_test (test_displacement),
        cmocka_unit_test (test_stages_independent),
        cmocka_unit_test (test_heap),
        cmocka_unit_test (test_refusals),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
