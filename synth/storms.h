/*
 * storms.h - the project's five bundled wind events, and the event rules
 * every module shares: wind typing and the end of the hazard window
 * (MODEL.md section 2).
 *
 * Each bundled event is a moving gust front described by a handful of
 * parameters (track, speed, strength, life cycle; docs/synthetic.md lists
 * them). storms_event evaluates that description on the weather patches of
 * any area, so the same event drives the tiny test area and the city. The
 * catalogue order is fixed: "all" in a study means this order.
 */
#ifndef RESIL_STORMS_H
#define RESIL_STORMS_H

#include "area.h"
#include "study.h"
#include <stddef.h>
#include <stdint.h>

/* Number of bundled events and the name of event i (NULL out of range). */
uint32_t storms_count (void);
const char *storms_name (uint32_t i);
/* Index of a bundled event by name, or -1 when unknown. */
int storms_find (const char *name);

/* Name of the strongest bundled event (highest peak gust), for benchmarks. */
const char *storms_strongest (void);

/* Fills *out (which must hold no arrays: zeroed or event_free'd) with the
 * named event's name, start time and hourly gusts on every patch of area
 * (out->n_patches = area->n_patches). The observed trajectory is left empty
 * (n_observed 0; truth.h adds it). Deterministic: depends only on the name
 * and the patch boxes. Returns 0, or -1 with a message in err for an
 * unknown name, an area without patches, or out of memory. On success the
 * caller owns the arrays (event_free). */
int storms_event (const char *name, const area_t *area, event_t *out,
                  char *err, size_t err_len);

/* 1 when the event is wind-typed (MODEL.md section 2): in at least 2 hours
 * of the window the spatial p95 of patch gusts is >= 17 m/s or the spatial
 * max is >= 22 m/s; p95 by linear interpolation (percentile_cont). 0
 * otherwise, for an event without gusts, and when the n_patches scratch
 * buffer cannot be allocated. */
int storms_wind_typed (const event_t *ev);

/* The end of the hazard window as an hour index: one past the last hour
 * whose spatial max gust is >= safety_gust, or 0 when no hour reaches it.
 * With repair_start = after, crews start at t = this value (hours from the
 * event start). Delegates to restore_hazard_end, the one implementation of
 * the rule, which the engine uses; -1 when out of memory. */
int storms_hazard_end (const event_t *ev, double safety_gust);

/* Deep copy of src into dst (dst must hold no arrays). 0, or -1 when out of
 * memory (dst is then left empty). Caller owns dst's arrays (event_free). */
int event_copy (event_t *dst, const event_t *src);

#endif
