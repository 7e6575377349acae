/*
 * flood.h - the coupled power-flooding layer of one episode (MODEL.md 7).
 *
 * A pump is down while its power node is de-energised (the power episode
 * says when: engine_node_outages). Once down for flood_delay_h hours, a
 * backup front walks the reversed sewer graph upstream from the pump,
 * advancing at least front_min_m of conduit length each hour; every conduit
 * it has reached is flooded with a buffer radius growing U(grow_min,
 * grow_max) m per hour up to r_max. When the pump is powered again, conduits
 * no longer reached by any still-down pump's front shrink U(shrink_min,
 * shrink_max) m per hour and leave the flood set at radius 0. The flood
 * polygon of an hour is the union of the buffers; customers inside it are
 * flooded; its area is the flooded area.
 *
 * Time is stepped at hour marks t = 0, 1, ... from event start, the same
 * marks as the power trajectory, until no pump is down and no conduit is
 * flooded.
 *
 * Geometry goes through GEOS's reentrant API: flood_t owns one GEOS context
 * (one per worker thread), the conduit linestrings, an STRtree over the
 * conduits and one over the customers (items are array indexes), and uses
 * prepared geometries for the containment tests. The hourly union is not
 * rebuilt from scratch when little changed (see flood.c).
 *
 * Ownership: flood_new borrows the area (it must outlive the flood_t); the
 * result owns its buffers and is reused across episodes. A flood_t is used by
 * one thread at a time.
 */
#ifndef RESIL_FLOOD_H
#define RESIL_FLOOD_H

#include "area.h"
#include "engine.h"
#include "rng.h"
#include "study.h"
#include <stddef.h>
#include <stdint.h>

typedef struct flood_t flood_t;

typedef struct {
    double cust_peak;        /* max flooded customers (sum of cust_count) over hours */
    double persistence_h;    /* hours with a non-empty flood polygon */
    double cust_auc;         /* sum over hour marks of flooded customers x 1 h */
    double area_peak_m2;     /* max flooded area */
    double area_auc_m2h;     /* sum over hour marks of flooded area x 1 h */
    uint32_t peak_hour;      /* hour mark of the peak flooded area */
    uint8_t *peak_wkb;       /* MultiPolygon WKB of the peak polygon (no SRID) */
    size_t peak_wkb_len, peak_wkb_cap;
    uint32_t n_flooded;      /* customers flooded at any hour, ascending ids */
    uint32_t *flooded;
    size_t flooded_cap;
} flood_result_t;

void flood_result_free (flood_result_t *r);

/* Builds the per-area geometry. NULL with a message when the area has no
 * sewer layer or a conduit geometry is invalid. Caller owns the result. */
flood_t *flood_new (const area_t *area, char *err, size_t err_len);
void flood_destroy (flood_t **self_p);

/* Runs the flood layer for one episode. outages[p] / n_outages[p] are the
 * de-energised intervals of pump p (sorted, disjoint), as filled by
 * engine_node_outages for the pumps' power nodes. Draws come from rng (the
 * caller seeds it with RNG_STREAM_FLOOD). Fills *out. 0 / -1 with message. */
int flood_run (flood_t *self, const config_t *cfg, const interval_t *const *outages,
               const uint32_t *n_outages, rng_t *rng, flood_result_t *out,
               char *err, size_t err_len);

/* Checks the flood fields of a configuration (finite, ordered ranges,
 * shrink_min_m > 0 so that every flood recedes). 0 / -1 with a message
 * naming the field. flood_run calls it; spec validation may too. */
int flood_check_config (const config_t *cfg, char *err, size_t err_len);

/* Optional per-hour observer, for tests and diagnostics: called after every
 * stepped hour mark with each pump's front reach (0 while its front is not
 * active), each conduit's buffer radius (negative when the conduit is not in
 * the flood set; 0 for a conduit reached this hour), the flooded customers
 * and the flooded area of that hour. The arrays belong to the flood_t and
 * are valid only during the call. NULL switches it off. */
typedef void (flood_observer_fn) (void *arg, uint32_t hour,
                                  const double *reach, uint32_t n_pumps,
                                  const double *radius, uint32_t n_conduits,
                                  uint64_t flooded_customers, double area_m2);
void flood_set_observer (flood_t *self, flood_observer_fn *fn, void *arg);

/* Work counters since flood_new, to check the fast path and the
 * incremental union and to report in benchmarks. */
typedef struct {
    uint64_t runs;              /* flood_run calls that succeeded */
    uint64_t fast_runs;         /* runs with no pump down long enough: no stepping, no GEOS */
    uint64_t hours;             /* hour marks stepped */
    uint64_t hours_reused;      /* stepped hours whose polygon did not change */
    uint64_t buffers;           /* GEOSBuffer calls */
    uint64_t unions;            /* union operations (unary or binary) */
    uint64_t cache_full;        /* stable-cache rebuilds from all stable conduits */
    uint64_t cache_local;       /* stable-cache rebuilds local to the receding conduits */
    uint64_t point_tests;       /* prepared point-in-polygon tests */
} flood_stats_t;
void flood_stats (const flood_t *self, flood_stats_t *out);

#endif
