/*
 * curate.c - historical event curation rules of MODEL.md section 9 (see
 * curate.h for the rules and the artifact-hour choice).
 *
 * One pass classifies the hours, a second groups candidate hours into
 * events; everything is O(n_hours * n_feeders) with no hidden state.
 */
#include "curate.h"
#include "errmsg.h"

#include "stats.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void curate_params_defaults (curate_params_t *p)
{
    p->artifact_share = 0.90;
    p->feeder_share = 0.05;
    p->min_feeders = 2;
    p->max_gap = 3;
    p->min_span = 6;
}

int curate_params_check (const curate_params_t *p, char *err, size_t err_len)
{
    if (!p) {
        err_set (err, err_len, "curation: no parameters");
        return -1;
    }
    if (!isfinite (p->artifact_share) || p->artifact_share < 0 || p->artifact_share > 1) {
        err_set (err, err_len, "curation: artifact_share must be in [0, 1], got %g",
                 p->artifact_share);
        return -1;
    }
    if (!isfinite (p->feeder_share) || p->feeder_share < 0 || p->feeder_share > 1) {
        err_set (err, err_len, "curation: feeder_share must be in [0, 1], got %g",
                 p->feeder_share);
        return -1;
    }
    if (p->min_feeders < 1) {
        err_set (err, err_len, "curation: min_feeders must be at least 1, got %u",
                 p->min_feeders);
        return -1;
    }
    if (p->min_span < 1) {
        err_set (err, err_len, "curation: min_span must be at least 1 hour, got %u",
                 p->min_span);
        return -1;
    }
    return 0;
}

void curate_result_destroy (curate_result_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    curate_result_t *self = *self_p;
    for (uint32_t i = 0; i < self->n_events; i++)
        free (self->events[i].observed);
    free (self->events);
    free (self->total_out);
    free (self->feeders_over);
    free (self->artifact);
    free (self->candidate);
    free (self);
    *self_p = NULL;
}

/* Rounds a non-negative interpolated total to the nearest count; halves go
 * up, which keeps the result independent of the direction of the slope. */
static uint32_t s_round_count (double v)
{
    double r = floor (v + 0.5);
    if (r < 0)
        return 0;
    if (r > (double) UINT32_MAX)
        return UINT32_MAX;
    return (uint32_t) r;
}

/* Builds event [first, last] from the classified hours. Artifact hours are
 * replaced by the line between the nearest non-artifact hours on each side;
 * both exist because first and last are candidates, hence not artifacts. */
static int s_make_event (curate_result_t *r, uint32_t first, uint32_t last, curate_event_t *ev)
{
    memset (ev, 0, sizeof *ev);
    ev->first_hour = first;
    ev->last_hour = last;
    ev->n_hours = last - first + 1;
    ev->observed = malloc (ev->n_hours * sizeof *ev->observed);
    if (!ev->observed)
        return -1;
    uint32_t prev = first; /* last non-artifact hour seen so far */
    for (uint32_t h = first; h <= last; h++) {
        ev->n_candidate += r->candidate[h];
        if (!r->artifact[h]) {
            uint64_t t = r->total_out[h];
            ev->observed[h - first] = t > UINT32_MAX ? UINT32_MAX : (uint32_t) t;
            prev = h;
            continue;
        }
        ev->n_artifact++;
        uint32_t next = h + 1;
        while (r->artifact[next])
            next++;
        double a = (double) r->total_out[prev], b = (double) r->total_out[next];
        double w = (double) (h - prev) / (double) (next - prev);
        ev->observed[h - first] = s_round_count (a + (b - a) * w);
    }
    uint32_t pk = 0;
    for (uint32_t i = 0; i < ev->n_hours; i++)
        if (ev->observed[i] > ev->observed[pk])
            pk = i;
    ev->peak_hour = pk;
    stats_observed_metrics (ev->observed, ev->n_hours, &ev->peak, &ev->duration, &ev->auc);
    return 0;
}

int curate_run (const uint32_t *out, uint32_t n_hours, uint32_t n_feeders,
                const uint32_t *customers, const curate_params_t *p,
                curate_result_t **result_p, char *err, size_t err_len)
{
    if (!result_p) {
        err_set (err, err_len, "curation: no result pointer");
        return -1;
    }
    *result_p = NULL;
    if (curate_params_check (p, err, err_len) != 0)
        return -1;
    if (n_feeders == 0 || !customers) {
        err_set (err, err_len, "curation: the area has no feeders");
        return -1;
    }
    if (n_hours > 0 && !out) {
        err_set (err, err_len, "curation: no counts for %u hours", n_hours);
        return -1;
    }
    uint64_t total = 0;
    for (uint32_t f = 0; f < n_feeders; f++)
        total += customers[f];
    if (total == 0) {
        err_set (err, err_len, "curation: the area's feeders serve no customers");
        return -1;
    }
    for (uint32_t h = 0; h < n_hours; h++)
        for (uint32_t f = 0; f < n_feeders; f++)
            if (out[(size_t) h * n_feeders + f] > customers[f]) {
                err_set (err, err_len,
                         "curation: hour %u feeder %u has %u customers out of %u", h, f,
                         out[(size_t) h * n_feeders + f], customers[f]);
                return -1;
            }

    curate_result_t *r = calloc (1, sizeof *r);
    if (!r)
        goto oom;
    r->n_hours = n_hours;
    r->n_feeders = n_feeders;
    r->total_customers = total;
    size_t nh = n_hours ? n_hours : 1;
    r->total_out = calloc (nh, sizeof *r->total_out);
    r->feeders_over = calloc (nh, sizeof *r->feeders_over);
    r->artifact = calloc (nh, 1);
    r->candidate = calloc (nh, 1);
    if (!r->total_out || !r->feeders_over || !r->artifact || !r->candidate)
        goto oom;

    /* Shares are compared as correctly rounded quotients, so a count of
     * exactly 5 % (5 of 100) gives the same double as the literal 0.05 and
     * is not "more than" it, whatever the feeder size. */
    for (uint32_t h = 0; h < n_hours; h++) {
        const uint32_t *row = out + (size_t) h * n_feeders;
        uint64_t sum = 0;
        uint32_t over = 0;
        for (uint32_t f = 0; f < n_feeders; f++) {
            sum += row[f];
            if (customers[f] > 0 && (double) row[f] / (double) customers[f] > p->feeder_share)
                over++;
        }
        r->total_out[h] = sum;
        r->feeders_over[h] = over;
        r->artifact[h] = (double) sum / (double) total > p->artifact_share;
        r->candidate[h] = !r->artifact[h] && over >= p->min_feeders;
        r->n_artifact_hours += r->artifact[h];
        r->n_candidate_hours += r->candidate[h];
    }

    /* Group candidate hours: a new event starts when the previous candidate
     * is more than max_gap non-candidate hours back. */
    r->events = calloc (r->n_candidate_hours ? r->n_candidate_hours : 1, sizeof *r->events);
    if (!r->events)
        goto oom;
    int open = 0;
    uint32_t first = 0, last = 0;
    for (uint32_t h = 0; h <= n_hours; h++) {
        int is_cand = h < n_hours && r->candidate[h];
        int closes = open && (h == n_hours || (is_cand && h - last - 1 > p->max_gap));
        if (closes) {
            if (last - first + 1 < p->min_span)
                r->n_dropped++;
            else if (s_make_event (r, first, last, &r->events[r->n_events++]) != 0)
                goto oom;
            open = 0;
        }
        if (is_cand) {
            if (!open)
                first = h, open = 1;
            last = h;
        }
    }
    *result_p = r;
    return 0;

oom:
    curate_result_destroy (&r);
    err_set (err, err_len, "curation: out of memory for %u hours x %u feeders", n_hours,
             n_feeders);
    return -1;
}
