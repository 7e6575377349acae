/*
 * curate.h - historical event curation (MODEL.md section 9): from hourly
 * per-feeder counts of customers out, flag artifact hours, find candidate
 * event hours, merge runs separated by short gaps, drop short events, and
 * give each event its observed hourly trajectory and metrics.
 *
 * Pure C with no I/O, so the rules are unit-tested on hand-made counts;
 * outages.c feeds it the counts PostGIS derives from outage polygons.
 *
 * The rules, with the study-spec parameters of curate_params_t:
 *   - share of feeder f in hour h = out[h][f] / customers[f]; a feeder is
 *     "over" when its share is strictly greater than feeder_share (exactly
 *     5 % is not over). A feeder with no customers is never over.
 *   - systemwide share of hour h = sum_f out[h][f] / sum_f customers[f]; an
 *     hour whose systemwide share is strictly greater than artifact_share is
 *     an artifact (a feed glitch that paints the whole territory out).
 *   - a candidate hour has at least min_feeders feeders over and is not an
 *     artifact. Artifact hours are non-candidate hours like any other, so
 *     they count towards a gap.
 *   - candidate hours whose distance is at most max_gap + 1 (at most max_gap
 *     non-candidate hours between them) belong to one event: hours 10 and 14
 *     merge, 10 and 15 do not. An event spans its first to its last
 *     candidate hour inclusive; one spanning fewer than min_span hours is
 *     dropped.
 *   - the observed trajectory of an event is, for each of its hours, the
 *     total customers out over all feeders. An artifact hour inside an event
 *     (it can only sit strictly inside, since both ends are candidates) gets
 *     the linear interpolation, rounded to the nearest integer, between the
 *     nearest non-artifact hours before and after it, so that the glitch
 *     neither inflates the peak and AUC nor punches a false hole in the
 *     duration. The raw totals stay available in curate_result_t.total_out.
 *   - peak, duration and AUC come from stats_observed_metrics on that
 *     trajectory, the same rule as every other observed event.
 */
#ifndef RESIL_CURATE_H
#define RESIL_CURATE_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    double artifact_share; /* systemwide out share above which an hour is an artifact; 0.90 */
    double feeder_share;   /* a feeder is over when its share is strictly above this; 0.05 */
    uint32_t min_feeders;  /* feeders over needed for a candidate hour; 2 */
    uint32_t max_gap;      /* non-candidate hours allowed inside an event; 3 */
    uint32_t min_span;     /* shortest event kept, in hours; 6 */
} curate_params_t;

/* Fills p with the MODEL.md defaults above. */
void curate_params_defaults (curate_params_t *p);

/* Checks the parameters: both shares finite and in [0, 1], min_feeders >= 1,
 * min_span >= 1. 0, or -1 with the offending field named in err. */
int curate_params_check (const curate_params_t *p, char *err, size_t err_len);

/* One curated event, hours counted from hour 0 of the input. */
typedef struct {
    uint32_t first_hour, last_hour; /* inclusive; both are candidate hours */
    uint32_t n_hours;               /* last_hour - first_hour + 1 */
    uint32_t *observed;             /* n_hours totals, artifacts interpolated */
    uint32_t n_candidate;           /* candidate hours inside the event */
    uint32_t n_artifact;            /* artifact hours inside the event */
    uint32_t peak_hour;             /* offset in the event of the first peak hour */
    double peak, duration, auc;     /* stats_observed_metrics (observed) */
} curate_event_t;

typedef struct {
    uint32_t n_hours, n_feeders;
    uint64_t total_customers; /* sum of the feeders' customers */
    uint64_t *total_out;      /* n_hours raw systemwide customers out */
    uint32_t *feeders_over;   /* n_hours feeders strictly over feeder_share */
    uint8_t *artifact;        /* n_hours: 1 when the hour is an artifact */
    uint8_t *candidate;       /* n_hours: 1 when the hour is a candidate */
    uint32_t n_artifact_hours, n_candidate_hours;
    uint32_t n_events;
    curate_event_t *events;   /* ascending by first_hour */
    uint32_t n_dropped;       /* merged runs shorter than min_span */
} curate_result_t;

/* Curates out[h * n_feeders + f] (customers of feeder f out in hour h,
 * h < n_hours) given customers[f] per feeder. n_hours may be 0 (no events).
 * Refused with -1 and a message: NULL arrays with non-zero sizes, no
 * feeders, no customers at all, a count above its feeder's customers (hour
 * and feeder named), bad parameters. On success *result_p gets a new
 * result the caller owns (curate_result_destroy). */
int curate_run (const uint32_t *out, uint32_t n_hours, uint32_t n_feeders,
                const uint32_t *customers, const curate_params_t *p,
                curate_result_t **result_p, char *err, size_t err_len);

/* Frees a result and sets *self_p to NULL. Safe on NULL. */
void curate_result_destroy (curate_result_t **self_p);

#endif
