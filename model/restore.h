/*
 * restore.h - crews repairing an episode's failures in continuous time
 * (MODEL.md section 5).
 *
 * An event-driven simulation: events are failures (at their hour), job
 * completions and crew picks. At one time t the engine applies, in order,
 * (1) every failure at t, (2) every job completing at t in crew-index order,
 * (3) the picks of free crews in crew-index order, so a crew deciding at t
 * sees every state change made at t. Cost: O((failures + repairs) * crews)
 * for the event loop plus, per pick with k candidates (hundreds to a few
 * thousand at city scale), a grid query (proximity), a heap's top ties
 * (criticality), O(1) (random) or an O(k) scan (hybrid); the choice is
 * always the one a plain scan with the tie-breaks below would make.
 *
 * Policies (ties always broken by the nearest, then the lowest edge id):
 *   proximity   - nearest to the crew;
 *   random      - uniform among the candidates (RNG_STREAM_POLICY);
 *   criticality - most customers its repair restores now;
 *   hybrid      - max  w_c crit/max_crit + w_b b(t) backlog/max_backlog
 *                      - w_d dist/max_dist  over the candidates, where
 *                 backlog = the feeder's failed, unrestored components
 *                 (claimed ones included), b(t) = min(1, (t - T0)/ramp),
 *                 clamped at 0 before T0 (repair_start = during) and 1 when
 *                 ramp <= 0; a normaliser that is 0 makes its term 0.
 */
#ifndef RESIL_RESTORE_H
#define RESIL_RESTORE_H

#include "metrics.h"
#include "outage.h"
#include "rng.h"
#include "study.h"
#include <stddef.h>
#include <stdint.h>

/* The jobs of an episode, local index 0..n-1 in (failure time, edge id)
 * order, the same order as the edge list given to outage_reset. */
typedef struct {
    uint32_t n;
    const uint32_t *edge;     /* edge id (the "lowest id" tie-break) */
    const double *fail_t;     /* failure time in hours, non-decreasing */
    const double *x, *y;      /* repair site: the component's midpoint */
    const uint32_t *feeder;   /* feeder of the component */
    const double *duration;   /* repair duration in hours, >= 0 */
} restore_jobs_t;

/* When crews may start a job. Hours h < n_hours with hour_ok[h] = 0 forbid
 * starts; from n_hours on starts are always allowed. t0 is the end of the
 * hazard window, the origin of b(t). */
typedef struct {
    uint32_t n_hours;
    double t0;
    const uint32_t *next_ok; /* next_ok[h] = first hour >= h allowing starts, or n_hours */
} restore_window_t;

/* End of the hazard window: (last hour whose spatial max gust is
 * >= safety_gust) + 1, or 0 when no hour reaches it. */
double restore_hazard_end (const float *hour_max_gust, uint32_t n_hours, double safety_gust);

/* Fills *w for cfg (repair_start, safety_gust) from the spatial max gust of
 * each hour. next_ok_buf must hold n_hours values; *w points into it and
 * into nothing else. */
void restore_window_init (restore_window_t *w, uint32_t *next_ok_buf,
                          const float *hour_max_gust, uint32_t n_hours,
                          const config_t *cfg);

typedef struct restore_t restore_t;

/* Allocates a reusable workspace. Returns NULL on allocation failure.
 * Caller owns the result. */
restore_t *restore_new (void);
void restore_destroy (restore_t **self_p);

/* Runs the restoration of jobs under cfg (crews, speed, policy, weights,
 * ramp). Crew i starts at depot i % n_depots. outage must have been reset
 * with jobs->edge; restore_run drives it (failures and repairs) and records
 * the customers-out step function (restore_steps). policy_rng is drawn only
 * by the random policy. Outputs, each optional (NULL) and n long:
 * restored_t[i] = time job i's component is restored; pick_order = local
 * indices in the order crews claimed them. Feeder ids must be < n_feeders.
 * Returns 0, or -1 with a message in err (no crews, no depot, bad input,
 * allocation failure). Borrows everything for the call only. */
int restore_run (restore_t *self, const config_t *cfg,
                 const double *depot_x, const double *depot_y, uint32_t n_depots,
                 uint32_t n_feeders, const restore_jobs_t *jobs,
                 const restore_window_t *win, outage_t *outage, rng_t *policy_rng,
                 double *restored_t, uint32_t *pick_order,
                 char *err, size_t err_len);

/* The step function of the last restore_run: *n change points in time
 * order, owned by self and valid until its next run. */
const step_t *restore_steps (const restore_t *self, size_t *n);

#endif
