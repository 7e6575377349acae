/*
 * synth_survey.h - an outage-experience survey of a synthetic area's
 * households after the bundled storms, so that the external comparison of
 * MODEL.md section 8 (survey points joined to feeders against the simulated
 * outage hours per customer) runs on the synthetic city as it does on an
 * imported area with a real survey (`resil import survey`).
 *
 * What the respondents went through is the truth process of truth.h: the
 * "real" outage of every event (truth_outage), in which a customer is out
 * while some component on its path to the substation is failed and not yet
 * repaired. The survey is a mailed questionnaire with one question, "for
 * how many hours in total was your home without power in these storms?",
 * and everything a real one adds between the outage and the published
 * file:
 *   - invitation: a simple random sample of the area's households (each
 *     customer of a customer point is one household);
 *   - non-response: a base response rate that rises with the hours the
 *     household was out (those hit hard answer more often);
 *   - recall: the answer is the storm hours plus other outages the
 *     respondent folds in (a share of them recall some, exponentially
 *     distributed), times a lognormal recall error of mean one, then
 *     rounded as people answer (0 below half an hour, whole hours, then
 *     quarter days, then days);
 *   - privacy: each published point is moved from the home in a uniformly
 *     random direction by a distance drawn uniformly over an annulus
 *     (donut geomasking), so some points land nearer another feeder's
 *     customers than their own.
 * docs/synthetic.md ("Survey points") gives the numbers and why.
 *
 * Everything is a pure function of (area, the events' truth outages, seed,
 * parameters): the random draws come from rng_seed (seed, area name, stage,
 * RNG_STREAM_SURVEY), one stream per stage (invitation, response, recall,
 * displacement). Given the invitations, each later stage draws the same
 * values for every invited household whatever the other stages'
 * parameters, so that changing the response rate, say, changes who
 * answers but not what anyone answers or where their point lies.
 */
#ifndef RESIL_SYNTH_SURVEY_H
#define RESIL_SYNTH_SURVEY_H

#include "area.h"
#include "truth.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* The fixed seed of the synthetic city's survey: like the truth process it
 * happened once, whatever a study's seed. */
#define SYNTH_SURVEY_SEED UINT64_C(0x5355525645)

/* The survey design; synth_survey_defaults gives the documented values. */
typedef struct {
    double invite_share;      /* share of households invited (0.03) */
    uint32_t min_invites;     /* at least this many, or every household (200) */
    double respond_base;      /* response probability of a household never out (0.18) */
    double respond_hit;       /* added at respond_full_h or more hours out (0.12) */
    double respond_full_h;    /* hours out at which the full increase applies (24) */
    double other_share;       /* share of respondents folding in other outages (0.35) */
    double other_mean_h;      /* mean hours of those other outages, exponential (6) */
    double recall_log_sd;     /* sd of the log recall error, mean one (0.5) */
    bool heaping;             /* round answers the way people answer (true) */
    double shift_min_m;       /* privacy displacement, inner radius (50 m) */
    double shift_max_m;       /* outer radius (250 m) */
} synth_survey_params_t;

void synth_survey_defaults (synth_survey_params_t *p);

/* A survey: the invited households (ascending customer point, a point with
 * several households once per invited household) and the respondents among
 * them, in invitation order. A zeroed synth_survey_t is empty. */
typedef struct {
    uint64_t n_households;   /* households of the area (sum of cust_count) */
    uint32_t n_invited;
    uint32_t *inv_cust;      /* customer point of each invited household */
    double *inv_truth_h;     /* hours that point was really out, over all events */
    uint8_t *inv_responded;  /* 1 when the household answered */
    uint32_t n;              /* respondents */
    uint32_t *inv;           /* invitation index of each respondent */
    double *x, *y;           /* published location (area SRID, metres) */
    double *response;        /* reported hours without power */
} synth_survey_t;

/* The survey of the area after the events whose truth outages are
 * outages[0 .. n_events-1] (truth_outage on this area; n_events may be 0:
 * nobody was out). p NULL means synth_survey_defaults. Fills *out (zeroed
 * first). Returns 0, or -1 with a message in err for an area with no
 * households, an outage that does not fit the area, parameters out of
 * range or out of memory (out is then left empty). The caller owns out's
 * arrays (synth_survey_free); area, outages and p are borrowed. */
int synth_survey_make (const area_t *area, const truth_outage_t *outages, uint32_t n_events,
                       uint64_t seed, const synth_survey_params_t *p, synth_survey_t *out,
                       char *err, size_t err_len);

/* synth_survey_make after every bundled storm (storms.h, catalogue order)
 * on the area, each one's truth outage computed here: the survey the
 * synthetic study stores with its area and `resil synth survey` writes.
 * Costs one truth episode per storm (about a second in all on the city). */
int synth_survey_bundled (const area_t *area, uint64_t seed, const synth_survey_params_t *p,
                          synth_survey_t *out, char *err, size_t err_len);

/* Hours each customer point was really out over the events, into
 * hours[0 .. area->n_customers-1]: per event the length of the union of
 * [fail_t, rest_t) of the failed components on the point's path to its
 * substation (the engine's rule, so that a feeder's points weighted by
 * their customers sum to the feeder's customer-hours), summed over the
 * events. Returns 0, or -1 with a message in err (an outage naming an edge
 * the area does not have, out of memory). Borrows everything. */
int synth_survey_truth_hours (const area_t *area, const truth_outage_t *outages,
                              uint32_t n_events, double *hours, char *err, size_t err_len);

/* The answer rounding: 0 below 0.5 h, whole hours below 12 h, multiples of
 * 6 h below 48 h, whole days from there. */
double synth_survey_heap (double hours);

/* Frees the arrays inside s (not s itself) and zeroes it. Safe on NULL. */
void synth_survey_free (synth_survey_t *s);

#endif
