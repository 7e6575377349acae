/*
 * synth_survey.c - the synthetic outage-experience survey (synth_survey.h).
 *
 * Four stages, each with its own stream keyed (seed, area name, stage,
 * RNG_STREAM_SURVEY):
 *   0. invitation: selection sampling (Knuth's Algorithm S) over the
 *      households in customer-point order, one uniform per household
 *      looked at, so the sample is a simple random sample of exactly the
 *      wanted size;
 *   1. response: one uniform per invited household;
 *   2. recall: per invited household one uniform (other outages recalled
 *      or not), one exponential and one normal, drawn whether or not it
 *      answers;
 *   3. displacement: per invited household a direction and a radius.
 */
#include "synth_survey.h"

#include "errmsg.h"
#include "rng.h"
#include "storms.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { STAGE_INVITE = 0, STAGE_RESPOND = 1, STAGE_RECALL = 2, STAGE_SHIFT = 3 };

void synth_survey_defaults (synth_survey_params_t *p)
{
    memset (p, 0, sizeof *p);
    p->invite_share = 0.03;
    p->min_invites = 200;
    p->respond_base = 0.18;
    p->respond_hit = 0.12;
    p->respond_full_h = 24.0;
    p->other_share = 0.35;
    p->other_mean_h = 6.0;
    p->recall_log_sd = 0.5;
    p->heaping = true;
    p->shift_min_m = 50.0;
    p->shift_max_m = 250.0;
}

void synth_survey_free (synth_survey_t *s)
{
    if (!s)
        return;
    free (s->inv_cust);
    free (s->inv_truth_h);
    free (s->inv_responded);
    free (s->inv);
    free (s->x);
    free (s->y);
    free (s->response);
    memset (s, 0, sizeof *s);
}

double synth_survey_heap (double h)
{
    if (!(h >= 0.5))
        return 0.0;
    if (h < 12.0)
        return floor (h + 0.5);
    if (h < 48.0)
        return 6.0 * floor (h / 6.0 + 0.5);
    return 24.0 * floor (h / 24.0 + 0.5);
}

/* Length of the union of n intervals [a[i], b[i]), sorted here by start
 * (n is the number of failed components on one path: a handful). */
static double s_union_length (double *a, double *b, uint32_t n)
{
    for (uint32_t i = 1; i < n; i++)
        for (uint32_t j = i; j > 0 && a[j - 1] > a[j]; j--) {
            double t = a[j];
            a[j] = a[j - 1], a[j - 1] = t;
            t = b[j];
            b[j] = b[j - 1], b[j - 1] = t;
        }
    double total = 0.0, lo = 0.0, hi = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        if (i == 0 || a[i] > hi) {
            total += hi - lo;
            lo = a[i];
            hi = b[i];
        } else if (b[i] > hi)
            hi = b[i];
    }
    return n ? total + (hi - lo) : 0.0;
}

int synth_survey_truth_hours (const area_t *area, const truth_outage_t *outages,
                              uint32_t n_events, double *hours, char *err, size_t err_len)
{
    int rc = -1;
    uint32_t *in = malloc ((area->n_nodes ? area->n_nodes : 1) * sizeof *in);
    int32_t *job = malloc ((area->n_edges ? area->n_edges : 1) * sizeof *job);
    /* The failed components on one path: at most every edge of it. */
    uint32_t cap = 64;
    double *a = malloc (cap * sizeof *a), *b = malloc (cap * sizeof *b);
    if (!in || !job || !a || !b) {
        err_set (err, err_len, "survey: out of memory for the truth hours");
        goto done;
    }
    for (uint32_t v = 0; v < area->n_nodes; v++)
        in[v] = UINT32_MAX;
    for (uint32_t e = 0; e < area->n_edges; e++)
        in[area->edge_to[e]] = e;
    memset (hours, 0, area->n_customers * sizeof *hours);
    for (uint32_t k = 0; k < n_events; k++) {
        const truth_outage_t *t = &outages[k];
        for (uint32_t e = 0; e < area->n_edges; e++)
            job[e] = -1;
        for (uint32_t i = 0; i < t->n_failed; i++) {
            if (t->edge[i] >= area->n_edges || !(t->rest_t[i] >= t->fail_t[i])) {
                err_set (err, err_len, "survey: event %u failure %u (edge %u) does not fit the "
                         "area's %u components", k, i, t->edge[i], area->n_edges);
                goto done;
            }
            job[t->edge[i]] = (int32_t) i;
        }
        if (t->n_failed == 0)
            continue;
        for (uint32_t c = 0; c < area->n_customers; c++) {
            uint32_t n = 0;
            for (uint32_t e = in[area->cust_node[c]]; e != UINT32_MAX;
                 e = in[area->edge_from[e]]) {
                int32_t j = job[e];
                if (j < 0)
                    continue;
                if (n == cap) {
                    double *na = realloc (a, 2 * cap * sizeof *a);
                    if (na)
                        a = na;
                    double *nb = na ? realloc (b, 2 * cap * sizeof *b) : NULL;
                    if (!nb) {
                        err_set (err, err_len, "survey: out of memory for the truth hours");
                        goto done;
                    }
                    b = nb;
                    cap *= 2;
                }
                a[n] = t->fail_t[j];
                b[n] = t->rest_t[j];
                n++;
            }
            hours[c] += s_union_length (a, b, n);
        }
    }
    rc = 0;
done:
    free (in);
    free (job);
    free (a);
    free (b);
    return rc;
}

static int s_check_params (const synth_survey_params_t *p, char *err, size_t err_len)
{
    if (!(p->invite_share > 0 && p->invite_share <= 1) || !(p->respond_base >= 0)
        || !(p->respond_hit >= 0) || !(p->respond_base + p->respond_hit <= 1)
        || !(p->respond_full_h > 0) || !(p->other_share >= 0 && p->other_share <= 1)
        || !(p->other_mean_h > 0) || !(p->recall_log_sd >= 0) || !isfinite (p->recall_log_sd)
        || !(p->shift_min_m >= 0) || !(p->shift_max_m >= p->shift_min_m)
        || !isfinite (p->shift_max_m) || !isfinite (p->other_mean_h)
        || !isfinite (p->respond_full_h))
        return err_fail (err, err_len, "survey: parameters out of range (shares and "
                         "probabilities in [0, 1], means and radii finite, positive and "
                         "shift_min_m <= shift_max_m)");
    return 0;
}

/* Stage 0: the invited households, ascending customer point. */
static int s_invite (const area_t *area, uint64_t seed, const synth_survey_params_t *p,
                     synth_survey_t *s, char *err, size_t err_len)
{
    uint64_t total = s->n_households;
    double want = floor (p->invite_share * (double) total + 0.5);
    if (want < p->min_invites)
        want = p->min_invites;
    uint64_t n = want > (double) total ? total : (uint64_t) want;
    if (n > UINT32_MAX)
        return err_fail (err, err_len, "survey: %llu invitations are too many",
                         (unsigned long long) n);
    s->inv_cust = malloc ((n ? n : 1) * sizeof *s->inv_cust);
    if (!s->inv_cust)
        return err_fail (err, err_len, "survey: out of memory for %llu invitations",
                         (unsigned long long) n);
    rng_t r;
    rng_seed (&r, seed, area->name, STAGE_INVITE, RNG_STREAM_SURVEY);
    uint64_t seen = 0, taken = 0;
    for (uint32_t c = 0; c < area->n_customers && taken < n; c++)
        for (uint32_t k = 0; k < area->cust_count[c] && taken < n; k++, seen++)
            if ((double) (total - seen) * rng_uniform (&r) < (double) (n - taken))
                s->inv_cust[taken++] = c;
    s->n_invited = (uint32_t) taken;
    return 0;
}

/* Stages 1-3 for every invited household; the respondents are kept. */
static int s_answer (const area_t *area, uint64_t seed, const synth_survey_params_t *p,
                     const double *hours, synth_survey_t *s, char *err, size_t err_len)
{
    uint32_t n = s->n_invited, cap = n ? n : 1;
    s->inv_truth_h = malloc (cap * sizeof *s->inv_truth_h);
    s->inv_responded = calloc (cap, sizeof *s->inv_responded);
    s->inv = malloc (cap * sizeof *s->inv);
    s->x = malloc (cap * sizeof *s->x);
    s->y = malloc (cap * sizeof *s->y);
    s->response = malloc (cap * sizeof *s->response);
    if (!s->inv_truth_h || !s->inv_responded || !s->inv || !s->x || !s->y || !s->response)
        return err_fail (err, err_len, "survey: out of memory for %u invitations", n);
    rng_t rr, rc, rs;
    rng_seed (&rr, seed, area->name, STAGE_RESPOND, RNG_STREAM_SURVEY);
    rng_seed (&rc, seed, area->name, STAGE_RECALL, RNG_STREAM_SURVEY);
    rng_seed (&rs, seed, area->name, STAGE_SHIFT, RNG_STREAM_SURVEY);
    const double sd = p->recall_log_sd, r1 = p->shift_min_m, r2 = p->shift_max_m;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t c = s->inv_cust[i];
        double h = hours[c];
        s->inv_truth_h[i] = h;
        /* Every stream draws for every invited household, answering or not. */
        double u_resp = rng_uniform (&rr);
        double u_other = rng_uniform (&rc);
        double other = -p->other_mean_h * log (rng_uniform (&rc));
        double z = rng_normal (&rc);
        double angle = 2.0 * M_PI * rng_uniform (&rs);
        double radius = sqrt (r1 * r1 + (r2 * r2 - r1 * r1) * rng_uniform (&rs));

        double rate = p->respond_base + p->respond_hit * fmin (1.0, h / p->respond_full_h);
        if (!(u_resp < rate))
            continue;
        double recalled = h + (u_other < p->other_share ? other : 0.0);
        double answer = recalled * exp (sd * z - 0.5 * sd * sd);
        s->inv_responded[i] = 1;
        s->inv[s->n] = i;
        s->x[s->n] = area->cust_x[c] + radius * cos (angle);
        s->y[s->n] = area->cust_y[c] + radius * sin (angle);
        s->response[s->n] = p->heaping ? synth_survey_heap (answer) : answer;
        s->n++;
    }
    return 0;
}

int synth_survey_make (const area_t *area, const truth_outage_t *outages, uint32_t n_events,
                       uint64_t seed, const synth_survey_params_t *p, synth_survey_t *out,
                       char *err, size_t err_len)
{
    memset (out, 0, sizeof *out);
    synth_survey_params_t defaults;
    if (!p) {
        synth_survey_defaults (&defaults);
        p = &defaults;
    }
    if (!area || (n_events > 0 && !outages))
        return err_fail (err, err_len, "survey: missing area or outages");
    if (s_check_params (p, err, err_len) != 0)
        return -1;
    out->n_households = area_total_customers (area);
    if (out->n_households == 0)
        return err_fail (err, err_len, "survey: area %s has no households", area->name);
    double *hours = malloc (area->n_customers * sizeof *hours);
    if (!hours)
        return err_fail (err, err_len, "survey: out of memory for %u customer points",
                         area->n_customers);
    int rc = synth_survey_truth_hours (area, outages, n_events, hours, err, err_len);
    if (rc == 0)
        rc = s_invite (area, seed, p, out, err, err_len);
    if (rc == 0)
        rc = s_answer (area, seed, p, hours, out, err, err_len);
    free (hours);
    if (rc != 0)
        synth_survey_free (out);
    return rc;
}

int synth_survey_bundled (const area_t *area, uint64_t seed, const synth_survey_params_t *p,
                          synth_survey_t *out, char *err, size_t err_len)
{
    memset (out, 0, sizeof *out);
    uint32_t n = storms_count (), built = 0;
    truth_outage_t *tr = calloc (n ? n : 1, sizeof *tr);
    if (!tr)
        return err_fail (err, err_len, "survey: out of memory");
    int rc = 0;
    for (; rc == 0 && built < n; built++) {
        event_t ev;
        memset (&ev, 0, sizeof ev);
        rc = storms_event (storms_name (built), area, &ev, err, err_len);
        if (rc == 0)
            rc = truth_outage (area, &ev, &tr[built], err, err_len);
        event_free (&ev);
    }
    if (rc == 0)
        rc = synth_survey_make (area, tr, n, seed, p, out, err, err_len);
    for (uint32_t k = 0; k < built; k++)
        truth_outage_free (&tr[k]);
    free (tr);
    return rc;
}
