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

#endif
