/*
 * truth.h - the "observed" hourly customers-out trajectory of a bundled
 * event: the stand-in for utility outage polygons intersected with the
 * customer points (MODEL.md section 9) that the synthetic study compares its
 * simulations against.
 *
 * The truth process deliberately differs from the simulator's reference
 * assumptions, the way a real utility differs from a public-data model:
 * its own fragility factor per event, more crews working during the storm
 * whenever the gusts allow, a wider repair-time range, criticality-first
 * dispatch, and an observation effect on top (polygon coverage bias and
 * hour-to-hour multiplicative noise, rounded to whole customers). The
 * ratios of simulated to observed metrics are therefore a real calibration
 * exercise, never trivially 1. docs/synthetic.md gives the numbers and why.
 */
#ifndef RESIL_TRUTH_H
#define RESIL_TRUTH_H

#include "area.h"
#include "study.h"
#include <stddef.h>
#include <stdint.h>

/* The fixed study seed of the truth process: observed trajectories do not
 * change with a study's master seed (a real event happened once). */
#define TRUTH_SEED UINT64_C(0x5452555448)

/* Fills cfg with the truth process's configuration for the named event
 * (config_defaults, then F from the per-event table - 0.85 for a name not
 * in the table - 18 crews, U(1.5, 4) h repairs, criticality ordering,
 * repair during the storm). Name "truth". */
void truth_config (const char *event_name, config_t *cfg);

/* Replaces ev->observed / n_observed with the observed trajectory of the
 * event on the area: one episode of the engine under truth_config, seeded
 * by (TRUTH_SEED, "<name>/truth", 0), then the observation effect drawn
 * from RNG_STREAM_TRUTH of (TRUTH_SEED, name, 0). Hour marks 0, 1, ... from
 * the event start to full restoration, like a simulated trajectory.
 * Deterministic for (area, event). ev's gusts must fit the area
 * (n_patches = area->n_patches). Returns 0, or -1 with a message in err
 * (ev->observed is then left as it was). The area is only borrowed. */
int truth_observe (const area_t *area, event_t *ev, char *err, size_t err_len);

/* The "real" outage behind an event's observation, stage 1 of
 * truth_observe without the observation effect: per failed component its
 * edge and its failure and restoration times (hours from the event start),
 * and the real customers-out trajectory at hour marks 0 .. n_traj-1 (the
 * engine's; truth_observe's observed series is this times the observation
 * effect). A customer is out at mark h exactly when some component on its
 * path to the substation has fail_t <= h < rest_t. Consumers that draw
 * their own observation (synth_outages.h: outage polygons) start here. */
typedef struct {
    uint32_t n_failed;
    uint32_t *edge;          /* n_failed component ids, by failure hour then id */
    double *fail_t, *rest_t; /* n_failed times in hours, rest_t >= fail_t */
    uint32_t n_traj;
    uint32_t *traj;          /* real customers out at each hour mark */
} truth_outage_t;

/* Fills *out (which must hold no arrays: zeroed or truth_outage_free'd)
 * with the truth episode of the event on the area: the same engine episode,
 * seeds and configuration as truth_observe, so the two agree exactly.
 * Deterministic for (area, event). Returns 0, or -1 with a message in err
 * (out is then left empty). The caller owns out's arrays
 * (truth_outage_free); area and ev are only borrowed. */
int truth_outage (const area_t *area, const event_t *ev, truth_outage_t *out,
                  char *err, size_t err_len);

/* Frees the arrays inside t (not t itself) and zeroes it. Safe on NULL. */
void truth_outage_free (truth_outage_t *t);

#endif
